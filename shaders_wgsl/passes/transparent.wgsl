// Transparent forward pass (wgpu_cars/passes/transparent.py): blended surfaces,
// sorted back to front on the CPU, drawn over the lit HDR image with
// premultiplied alpha. The material is the G-buffer's (common/material.wgsl),
// the shading the lighting pass's (common/shading.wgsl: lights, light tiles,
// shadows, IBL); the tile masks are this pass's own (light_tiles_front: the
// lights in front of each tile's opaque depth). Depth-tested against the
// G-buffer depth, never written.
//
// TRANSMISSION (KHR_materials_transmission with _volume and _ior): the surface transmits the opaque frame behind
// it, a mip-mapped copy of the lit image before this pass (t_backdrop, passes/backdrop.py), refracted through
// the material's thickness and read at a mip chosen by roughness and ior as three.js does; the diffuse part gives
// way to it by the transmission factor, and it is tinted by the base colour and Beer's law.

#include "common/math.wgsl"
#include "common/vertex.wgsl"
#include "common/camera.wgsl"
#include "common/brdf.wgsl"
#include "common/lights.wgsl"
#include "common/map_uv.wgsl"
#if LAYERED
#include "common/layer_input.wgsl"
#endif
#include "common/material.wgsl"
#if SHADOWS
#include "common/shadow.wgsl"
#endif
#if IBL
#include "common/envmap.wgsl"
#include "common/ibl.wgsl"
#endif
#if LAYERED
#include "common/layers.wgsl"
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

#if TRANSMISSION
// The light that comes through: the backdrop where the refracted ray leaves the volume (a thin wall: right behind
// the surface), blurred by roughness (the mip; ior 1 blurs nothing, three.js applyIorToRoughness), attenuated by
// Beer's law over the distance inside (KHR_materials_volume: T = c^(x / d)), tinted by the base colour, less what
// the surface reflects (its specular albedo). Times the transmission factor by the caller.
fn transmitted(m: MaterialSample, s: Surface, n: vec3f, v: vec3f, p: vec3f, in: SurfaceVsOut) -> vec3f {
    let ior = max(u_material.ior, 1.0);
    var exit = p;
    var dist = 0.0;
    if (m.thickness > 0.0) {
        dist = m.thickness * in.model_scale;
        exit = p + safe_normalize(refract(-v, n, 1.0 / ior), -v) * dist;
    }
    let clip = u_frame.view_proj * vec4f(exit, 1.0);
    let ndc = clip.xy / max(clip.w, 1e-6);
    let uv = vec2f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    let size = vec2f(textureDimensions(t_backdrop, 0));
    let lod = log2(max(size.x, size.y)) * s.roughness * clamp(ior * 2.0 - 2.0, 0.0, 1.0);
    var through = textureSampleLevel(t_backdrop, smp_backdrop, uv, lod).rgb;
    if (u_material.attenuation_distance > 0.0 && dist > 0.0) {
        through *= pow(clamp(u_material.attenuation_color, vec3f(0.0), vec3f(1.0)), vec3f(dist / u_material.attenuation_distance));
    }
    let n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    return (vec3f(1.0) - specular_albedo(g_layers, n_dot_v, s.roughness)) * through * s.albedo;
}
#endif

@fragment
fn fs_main(in: SurfaceVsOut, @builtin(front_facing) front: bool) -> @location(0) vec4f {
    let m = sample_material(in, front);
#if TRANSMISSION
    // a transmissive surface's alpha is its coverage alone (u_material.opacity is the fallback where it cannot transmit)
    let alpha = clamp(finite_or(m.base.a * u_material.transmission_opacity, 0.0), 0.0, 1.0);
#else
    let alpha = clamp(finite_or(coverage(m), 0.0), 0.0, 1.0);
#endif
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
#if LAYERED
    s.layers = m.layers;
#endif
#if TRANSMISSION
    var bs = shading_surface(n, v, s);
    // the diffuse part gives way to the transmitted light: (1 - t) f_diffuse + t f_transmission; metals transmit nothing
    let t = m.transmission * (1.0 - s.metallic);
    bs.diffuse *= 1.0 - t;
    var s_ambient = s;
    s_ambient.albedo = s.albedo * (1.0 - t); // the ambient's diffuse (F0 comes from g_layers, not from the albedo)
#else
    let bs = shading_surface(n, v, s);
#endif
    let view_dist = -(u_frame.view * vec4f(p, 0.0)).z;
    let d = direct_light(p, n, bs, view_dist, in.position.xy);
#if TRANSMISSION
    var color = d.color + ambient_light(n, v, s_ambient, in.position.xy) + (m.emissive + transmitted(m, s, n, v, p, in) * t)
        * layer_emission_scale(g_layers);
#else
#if LAYERED
    var color = d.color + ambient_light(n, v, s, in.position.xy) + m.emissive * layer_emission_scale(g_layers);
#else
    var color = d.color + ambient_light(n, v, s, in.position.xy) + m.emissive;
#endif
#endif
    // unlit materials: the base colour is the radiance
    color = select(color, s.albedo, u_material.unlit != 0u);
    // premultiplied: the whole shaded colour times the coverage (glTF BLEND's "over")
    return vec4f(sanitize_hdr(color) * alpha, alpha);
}
