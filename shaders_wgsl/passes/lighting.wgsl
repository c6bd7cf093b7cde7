// Deferred lighting: one full-screen pass that shades every visible pixel
// once. Sky pixels are skipped by the depth test: this triangle sits at
// z = 0 and the G-buffer depth is bound read-only with `less`, so only
// pixels where geometry wrote depth > 0 run the shader. The shading itself
// (lights, tiles, shadows, IBL) is common/shading.wgsl, which the transparent
// forward pass shares.
//

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"
#include "common/brdf.wgsl"
#include "common/lights.wgsl"
#include "common/gbuffer.wgsl"
#if SHADOWS
#include "common/shadow.wgsl"
#endif
#if IBL
#include "common/envmap.wgsl"
#include "common/ibl.wgsl"
#endif
#if LAYERED
#include "common/layer_input.wgsl"
#include "common/layers.wgsl"
#endif
#include "common/shading.wgsl"

override OUTPUT_MODE: u32 = OUTPUT_MODE_LIT; // or a lighting debug view

#if SSAO
override HALF_RES_AO: bool = true;

// Screen-space AO at this pixel. Half-resolution AO is upsampled with a joint
// bilateral filter: the four nearest AO texels, bilinear weights times a
// view-depth similarity, so occlusion does not leak across silhouettes. The four
// texels come from two gathers at their shared corner (AO, then view depth): the
// same texels as four loads, clamped to the edge as they were, for two taps
// instead of four (bench --floor; the image is bit for bit the same).
struct AoSum {
    sum: f32,
    wsum: f32,
    nearest: f32,
    nearest_dz: f32,
};

// one AO texel s = (ao, view depth) with bilinear weight wb: weighted by depth similarity, and the nearest in depth kept
fn ao_add(a_in: AoSum, s: vec2f, wb: f32, view_depth: f32) -> AoSum {
    var a = a_in;
    let dz = abs(s.g - view_depth) / max(view_depth * 0.05, 1e-4);
    let w = wb * exp(-dz * dz);
    a.sum += s.r * w;
    a.wsum += w;
    if (abs(s.g - view_depth) < a.nearest_dz) {
        a.nearest_dz = abs(s.g - view_depth);
        a.nearest = s.r;
    }
    return a;
}

fn screen_ao(px: vec2f, view_depth: f32) -> f32 {
    if (!HALF_RES_AO) {
        return textureLoad(t_ssao, vec2i(px), 0).r;
    }
    let size = vec2i(textureDimensions(t_ssao));
    let p = px * vec2f(size) / u_frame.viewport - 0.5;
    let base = vec2i(floor(p));
    let f = p - floor(p);
    // gather order: x (0, 1), y (1, 1), z (1, 0), w (0, 0) from the footprint's top-left texel, base
    let corner = (vec2f(base) + 1.0) / vec2f(size);
    let ao = textureGather(0, t_ssao, smp_ao, corner);
    let dz4 = textureGather(1, t_ssao, smp_ao, corner);
    var a: AoSum;
    a.nearest = 1.0;
    a.nearest_dz = 1e30;
    // (i, j) = (0, 0), (1, 0), (0, 1), (1, 1): the order the sums had
    a = ao_add(a, vec2f(ao.w, dz4.w), (1.0 - f.x) * (1.0 - f.y), view_depth);
    a = ao_add(a, vec2f(ao.z, dz4.z), f.x * (1.0 - f.y), view_depth);
    a = ao_add(a, vec2f(ao.x, dz4.x), (1.0 - f.x) * f.y, view_depth);
    a = ao_add(a, vec2f(ao.y, dz4.y), f.x * f.y, view_depth);
    let sum = a.sum;
    let wsum = a.wsum;
    let nearest = a.nearest;
    return select(nearest, sum / wsum, wsum > 1e-3);
}
#endif

struct LightingOut {
    @location(0) color: vec4f,
#if BRIGHT
    // the original's second target: pixels whose luminance passes the bloom threshold
    @location(1) bright: vec4f,
#endif
};

@fragment
fn fs_main(in: FullscreenOut) -> LightingOut {
    let px = vec2i(in.position.xy);
    let depth = textureLoad(t_depth, px, 0);
    let uv = in.position.xy * u_frame.inv_viewport;
    let p = rel_position(uv, depth);
    let normal = textureLoad(t_gb_normal, px, 0);
    let n = safe_normalize(normal.xyz, vec3f(0.0, 1.0, 0.0));
    let v = safe_normalize(-p, n); // the camera sits at the origin of camera-relative space
    let albedo = textureLoad(t_gb_albedo, px, 0).rgb;
    let arm = textureLoad(t_gb_arm, px, 0);
    var s: Surface;
    s.albedo = clamp(albedo, vec3f(0.0), vec3f(1.0));
    s.ao = clamp(finite_or(arm.r, 1.0), 0.0, 1.0);
    s.roughness = clamp_roughness(arm.g);
    s.metallic = clamp(finite_or(arm.b, 0.0), 0.0, 1.0);
    s.specular = decode_specular_level(finite_or(arm.a, 0.5));
#if LAYERED
    // the glTF extensions' layers of this pixel, from their G-buffer targets (the neutral values for those not present)
    s.layers = neutral_layers(n);
#if CLEARCOAT
    let cc = textureLoad(t_gb_clearcoat, px, 0);
    s.layers.clearcoat = clamp(finite_or(cc.x, 0.0), 0.0, 1.0);
    s.layers.clearcoat_roughness = clamp(finite_or(cc.y, 0.0), 0.0, 1.0);
    s.layers.clearcoat_n = oct_decode(cc.zw);
#endif
#if SHEEN
    let sh = textureLoad(t_gb_sheen, px, 0);
    s.layers.sheen_color = sh.rgb;
    s.layers.sheen_roughness = sh.a;
#endif
#if SPECULAR_COLOR
    let sp = textureLoad(t_gb_specular, px, 0);
    s.layers.specular_tint = max(sp.rgb, vec3f(0.0));
    s.layers.specular_weight = clamp(finite_or(sp.a, 1.0), 0.0, 1.0);
#endif
#endif

    let bs = shading_surface(n, v, s);
    let view_dist = -(u_frame.view * vec4f(p, 0.0)).z;
    let fpx = in.position.xy;
    let d = direct_light(p, n, bs, view_dist, fpx);

    var color = d.color;
    var lit = 1.0; // the alpha of the lit image: 0 where an unlit material shows its colour (the tone mapper's UNLIT flag)
    if (OUTPUT_MODE == OUTPUT_MODE_LIT) {
#if SSAO
        color += ambient_light(n, v, s, fpx) * screen_ao(in.position.xy, view_dist);
#else
        color += ambient_light(n, v, s, fpx);
#endif
#if EMISSIVE
        // emission needs no light and casts no shadow: added after lighting (the original's order)
#if LAYERED
        color += textureLoad(t_gb_emissive, px, 0).rgb * layer_emission_scale(g_layers); // under the sheen and the coat
#else
        color += textureLoad(t_gb_emissive, px, 0).rgb;
#endif
#endif
        // unlit materials: the base colour is the radiance, no light, no shadow, no AO
        color = select(color, s.albedo, is_unlit(normal.w));
        lit = select(1.0, 0.0, is_unlit(normal.w));
    } else if (OUTPUT_MODE == OUTPUT_MODE_LIGHT_COUNT) {
        color = vec3f(f32(d.tile_lights + u_lighting.directional_count + u_lighting.shadowed_local_count), 0.0, 0.0);
    }
#if DIR_SHADOWS
    if (OUTPUT_MODE == OUTPUT_MODE_SHADOW_FACTOR) {
        // the sun's visibility alone (1 lit, 0 shadowed), over the whole surface
        color = vec3f(dir_shadow(p, n, -u_lights.lights[0].direction, view_dist, in.position.xy));
    } else if (OUTPUT_MODE == OUTPUT_MODE_CASCADES) {
        var ci = 0u;
        while (ci + 1u < u_shadow.cascade_count && view_dist > u_shadow.cascades[ci].split_end) {
            ci++;
        }
        color = vec3f(f32(ci), dir_shadow(p, n, -u_lights.lights[0].direction, view_dist, in.position.xy), 0.0);
    }
#endif
    var o: LightingOut;
    let out_c = sanitize_hdr(color);
    o.color = vec4f(out_c, lit);
#if BRIGHT
    o.bright = select(vec4f(0.0, 0.0, 0.0, 1.0), vec4f(out_c, 1.0), luminance(out_c) > u_lighting.bright_threshold);
#endif
    return o;
}
