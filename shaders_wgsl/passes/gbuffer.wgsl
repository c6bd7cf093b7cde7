// G-buffer pass: the original's geometry pass. Writes normal, albedo, ARM
// (AO, roughness, metallic) and, when any visible material emits, emissive.
// Position is not stored: the lighting pass reconstructs it from depth
// (reversed-Z depth32float), which keeps full precision at any distance from
// the origin where an fp16 position target would not. The material itself is
// common/material.wgsl (the transparent pass shades the same one).
//

#include "common/math.wgsl"
#include "common/vertex.wgsl"
#include "common/map_uv.wgsl"
#if LAYERED
#include "common/layer_input.wgsl"
#endif
#include "common/material.wgsl"
#include "common/gbuffer.wgsl"

// ALPHA_MODE is 0 opaque (no discard code at all), 1 mask, 2 dither (also blended
// materials under transparency.mode=dither); a material permutation like MAPS.
override ALPHA_MODE: u32 = 0u;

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

struct GBufferOut {
    @location(0) normal: vec4f,
    @location(1) albedo: vec4f,
    @location(2) arm: vec4f,
#if EMISSIVE
    @location(3) emissive: vec4f,
#endif
    // the glTF extensions' layer targets, each only when a material in view has the layer (passes/gbuffer.py);
    // their locations follow the targets present (GB_LOC_*, generated with the program)
#if CLEARCOAT
    @location(GB_LOC_CLEARCOAT) clearcoat: vec4f, // factor, roughness, the coat's normal (octahedral)
#endif
#if SHEEN
    @location(GB_LOC_SHEEN) sheen: vec4f, // colour, roughness
#endif
#if SPECULAR_COLOR
    @location(GB_LOC_SPECULAR) specular: vec4f, // F0 tint, strength (F90)
#endif
};

@fragment
fn fs_main(in: SurfaceVsOut, @builtin(front_facing) front: bool) -> GBufferOut {
    let m = sample_material(in, front);
    if (ALPHA_MODE == ALPHA_MODE_MASK && coverage(m) < u_material.alpha_cutoff) {
        discard;
    }
    if (ALPHA_MODE == ALPHA_MODE_DITHER && coverage(m) < bayer4(vec2u(in.position.xy))) {
        discard;
    }

    var o: GBufferOut;
    o.normal = vec4f(m.n, encode_lit(u_material.unlit != 0u));
    o.albedo = vec4f(clamp(m.base.rgb, vec3f(0.0), vec3f(1.0)), 1.0);
    o.arm = vec4f(m.ao, m.roughness, m.metallic, encode_specular_level(m.specular));
#if EMISSIVE
    o.emissive = vec4f(m.emissive, 1.0);
#endif
#if CLEARCOAT
    o.clearcoat = vec4f(m.layers.clearcoat, m.layers.clearcoat_roughness, oct_encode(m.layers.clearcoat_n));
#endif
#if SHEEN
    o.sheen = vec4f(m.layers.sheen_color, m.layers.sheen_roughness);
#endif
#if SPECULAR_COLOR
    o.specular = vec4f(m.layers.specular_tint, m.layers.specular_weight);
#endif
    return o;
}
