// Shadow depth pass: casters seen from a light. One view (cascade, cube face
// or spot) per render pass; u_view holds that view's matrix.
//   directional cascades: orthographic, hardware depth (vertex stage only
//     unless the material is alpha-tested)
//   point and spot lights (LINEAR_DEPTH): the fragment writes the distance to
//     the light divided by the light's range, so lookups compare distances
//     (the original's depth map plus the cube maps its author listed as missing)

#include "common/math.wgsl"
#include "common/vertex.wgsl"
#if ALPHA_TEST
#include "common/map_uv.wgsl"
#endif

struct ShadowVsOut {
    @builtin(position) position: vec4f,
    @location(0) rel_pos: vec3f,
    @location(1) uv: vec2f,
#if VERTEX_EXTRAS
    @location(2) alpha: f32, // vertex colour alpha
    @location(3) uv1: vec2f,
#endif
};

#if DEFORMED
#include "common/deform.wgsl"

@vertex
fn vs_main(v_in: VertexIn, @builtin(vertex_index) vertex_index: u32) -> ShadowVsOut {  // skins, morph targets: positions only
    let v = deformed_point(v_in, vertex_index);
#else
@vertex
fn vs_main(v: VertexIn) -> ShadowVsOut {  // VertexIn: position and uv only (passes/shadow.py SHADOW_ATTRIBUTES), [+ the extras]
#endif
    let world = instance_matrix(v) * vec4f(v.position, 1.0);
    var o: ShadowVsOut;
    o.position = u_view.view_proj * world;
    o.rel_pos = world.xyz;
    o.uv = v.uv;
#if VERTEX_EXTRAS
    o.alpha = v.color.a;
    o.uv1 = v.uv1;
#endif
    return o;
}

#if FRAGMENT
// The G-buffer's coverage (common/material.wgsl): base colour alpha x its map (with the map's own
// UV set, transform and sampler) x vertex alpha x opacity, against the cutoff or the dither threshold.
fn alpha_test(in: ShadowVsOut) {
#if ALPHA_TEST
    let t = u_material.uv_base_color;
#if VERTEX_EXTRAS
    let uv = transform_uv(t, uv_set(t, in.uv, in.uv1));
#else
    let uv = transform_uv(t, in.uv);
#endif
    var alpha = textureSample(t_base_color, smp_base_color, uv).a * u_material.base_color.a * u_material.opacity;
#if VERTEX_EXTRAS
    alpha *= in.alpha;
#endif
    if (u_material.alpha_mode == ALPHA_MODE_MASK && alpha < u_material.alpha_cutoff) {
        discard;
    }
    if (u_material.alpha_mode == ALPHA_MODE_DITHER && alpha < bayer4(vec2u(in.position.xy))) {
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
