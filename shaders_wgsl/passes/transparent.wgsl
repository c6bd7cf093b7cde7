// Transparent forward pass (wgpu_cars/passes/transparent.py): blended surfaces,
// sorted back to front on the CPU, drawn over the lit HDR image with
// premultiplied alpha. The material is the G-buffer's (common/material.wgsl),
// the shading the lighting pass's (common/shading.wgsl: lights, light tiles,
// shadows, IBL); the tile masks are this pass's own (light_tiles_front: the
// lights in front of each tile's opaque depth). Depth-tested against the
// G-buffer depth, never written.

#include "common/math.wgsl"
#include "common/vertex.wgsl"
#include "common/camera.wgsl"
#include "common/brdf.wgsl"
#include "common/lights.wgsl"
#include "common/map_uv.wgsl"
#include "common/material.wgsl"
#if SHADOWS
#include "common/shadow.wgsl"
#endif
#if IBL
#include "common/envmap.wgsl"
#include "common/ibl.wgsl"
#endif
#include "common/shading.wgsl"

#if DEFORMED
#include "common/deform.wgsl"

@vertex
fn vs_main(v: VertexIn, @builtin(vertex_index) vertex_index: u32) -> SurfaceVsOut {  // skins, morph targets
    return surface_vertex(deformed_surface(v, vertex_index));
}
#else
@vertex
fn vs_main(v: VertexIn) -> SurfaceVsOut {
    return surface_vertex(v);
}
#endif

@fragment
fn fs_main(in: SurfaceVsOut, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    let m = sample_material(in, front);
    let alpha = clamp(finite_or(coverage(m), 0.0), 0.0, 1.0);
    // this fragment's camera-relative position, from its own depth, as the lighting pass rebuilds a pixel's
    let p = rel_position(in.position.xy * u_frame.inv_viewport, in.position.z);
    let n = m.n;
    let v = safe_normalize(-p, n);
    var s: Surface;
    s.albedo = clamp(m.base.rgb, vec3f(0.0), vec3f(1.0));
    s.roughness = clamp_roughness(m.roughness);
    s.metallic = m.metallic;
    s.ao = m.ao;
    s.specular = m.specular;
    let bs = shading_surface(n, v, s);
    let view_dist = -(u_frame.view * vec4f(p, 0.0)).z;
    let d = direct_light(p, n, bs, view_dist, in.position.xy);
    var color = d.color + ambient_light(n, v, s, in.position.xy) + m.emissive;
    // unlit materials: the base colour is the radiance
    color = select(color, s.albedo, u_material.unlit != 0u);
    // premultiplied: the whole shaded colour times the coverage (glTF BLEND's "over")
    return vec4f(sanitize_hdr(color) * alpha, alpha);
}
