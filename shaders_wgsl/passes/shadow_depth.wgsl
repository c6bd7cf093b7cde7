// Shadow depth pass: casters seen from a light. One view (cascade, cube face
// or spot) per render pass; u_view holds that view's matrix.
//   directional cascades: orthographic, hardware depth (vertex stage only
//     unless the material is alpha-tested)
//   point and spot lights (LINEAR_DEPTH): the fragment writes the distance to
//     the light divided by the light's range, so lookups compare distances
//     (the original's depth map plus the cube maps its author listed as missing)

#include "common/math.wgsl"
#include "common/vertex.wgsl"

struct ShadowVsOut {
    @builtin(position) position: vec4f,
    @location(0) rel_pos: vec3f,
    @location(1) uv: vec2f,
};

@vertex
fn vs_main(v: VertexIn) -> ShadowVsOut {  // VertexIn: position and uv only (passes/shadow.py SHADOW_ATTRIBUTES)
    let world = instance_matrix(v) * vec4f(v.position, 1.0);
    var o: ShadowVsOut;
    o.position = u_view.view_proj * world;
    o.rel_pos = world.xyz;
    o.uv = v.uv;
    return o;
}

#if FRAGMENT
fn alpha_test(in: ShadowVsOut) {
#if ALPHA_TEST
    let uv = in.uv * u_material.uv_scale + u_material.uv_offset;
    let alpha = textureSample(t_base_color, smp_material, uv).a * u_material.base_color.a;
    if (u_material.alpha_mode == ALPHA_MODE_MASK && alpha < u_material.alpha_cutoff) {
        discard;
    }
    if (u_material.alpha_mode == ALPHA_MODE_DITHER && u_material.opacity < bayer4(vec2u(in.position.xy))) {
        discard;
    }
#endif
}

#if LINEAR_DEPTH
@fragment
fn fs_main(in: ShadowVsOut) -> @builtin(frag_depth) f32 {
    alpha_test(in);
    return clamp(length(in.rel_pos - u_view.light_pos) * u_view.inv_range, 0.0, 1.0);
}
#else
@fragment
fn fs_main(in: ShadowVsOut) {
    alpha_test(in);
}
#endif
#endif
