// Deferred lighting: one full-screen pass that shades every visible pixel
// once. Sky pixels are skipped by the depth test: this triangle sits at
// z = 0 and the G-buffer depth is bound read-only with `less`, so only
// pixels where geometry wrote depth > 0 run the shader.
//
// Lights come from a uniform array (u_lights, up to MAX_LIGHTS): directional
// lights first (every pixel loops over them), then shadowed point and spot
// lights, then the rest through the pixel's screen-tile bitmask
// (t_tile_masks, culled on the GPU by passes/light_tiles.wgsl). A uniform array reads about twice as fast as
// a storage array on lavapipe (measured 21 vs 37 ms for 8 lights, 720p).
//

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"
#include "common/brdf.wgsl"
#include "common/lights.wgsl"
#if SHADOWS
#include "common/shadow.wgsl"
#endif
#if IBL
#include "common/envmap.wgsl"
#include "common/ibl.wgsl"
#endif

override LIGHTING_MODEL: u32 = LIGHTING_MODEL_PBR;
override OUTPUT_MODE: u32 = OUTPUT_MODE_LIT; // or a lighting debug view

struct Surface {
    albedo: vec3f,
    roughness: f32,
    metallic: f32,
    ao: f32,
};

fn surface_brdf(b: BrdfSurface, l: vec3f) -> vec3f {
    if (LIGHTING_MODEL == LIGHTING_MODEL_BLINN_PHONG) {
        return eval_blinn_phong(b, l);
    }
    return eval_cook_torrance(b, l);
}

// Radiance reflected towards v from light i, before shadowing. Directional
// and local lights have separate functions: lavapipe runs both sides of a
// branch whenever it cannot prove a lane skips it, so one function with a
// kind switch made the sun pay for the point and spot code as well
// (measured: 39 -> 29 ms for the sun alone at 720p). Members are read one
// at a time, and only when needed: copying the whole Light struct costs four
// times as much as one vec4 member. Shadow lookups are done by the caller at
// the top level of fs_main (see frame/lights.py for why).
fn directional_light(i: u32, b: BrdfSurface) -> vec3f {
    return surface_brdf(b, -u_lights.lights[i].direction) * u_lights.lights[i].color;
}

fn local_light(i: u32, p: vec3f, b: BrdfSurface) -> vec3f {
    let to_light = u_lights.lights[i].position - p;
    let d2 = dot(to_light, to_light);
    var atten = distance_attenuation(d2, u_lights.lights[i].inv_range);
    if (atten <= 0.0) {
        return vec3f(0.0); // out of range: skip the BRDF
    }
    let l = to_light * inverseSqrt(max(d2, 1e-30));
    if (u_lights.lights[i].kind == LIGHT_KIND_SPOT) {
        atten *= spot_attenuation(dot(-l, u_lights.lights[i].direction), u_lights.lights[i].cos_outer, u_lights.lights[i].inv_cone);
        if (atten <= 0.0) {
            return vec3f(0.0);
        }
    }
    return surface_brdf(b, l) * (u_lights.lights[i].color * atten);
}

#if SSAO
override HALF_RES_AO: bool = true;

// Screen-space AO at this pixel. Half-resolution AO is upsampled with a joint
// bilateral filter: the four nearest AO texels, bilinear weights times a
// view-depth similarity, so occlusion does not leak across silhouettes.
fn screen_ao(px: vec2f, view_depth: f32) -> f32 {
    if (!HALF_RES_AO) {
        return textureLoad(t_ssao, vec2i(px), 0).r;
    }
    let size = vec2i(textureDimensions(t_ssao));
    let p = px * vec2f(size) / u_frame.viewport - 0.5;
    let base = vec2i(floor(p));
    let f = p - floor(p);
    var sum = 0.0;
    var wsum = 0.0;
    var nearest = 1.0;
    var nearest_dz = 1e30;
    for (var j = 0; j < 2; j++) {
        for (var i = 0; i < 2; i++) {
            let q = clamp(base + vec2i(i, j), vec2i(0), size - 1);
            let s = textureLoad(t_ssao, q, 0).rg;
            let wb = select(1.0 - f.x, f.x, i == 1) * select(1.0 - f.y, f.y, j == 1);
            let dz = abs(s.g - view_depth) / max(view_depth * 0.05, 1e-4);
            let w = wb * exp(-dz * dz);
            sum += s.r * w;
            wsum += w;
            if (abs(s.g - view_depth) < nearest_dz) {
                nearest_dz = abs(s.g - view_depth);
                nearest = s.r;
            }
        }
    }
    return select(nearest, sum / wsum, wsum > 1e-3);
}
#endif

// Ambient term, times the material's AO: split-sum IBL from the environment,
// or the constant ambient when the scene has none.
fn ambient_light(n: vec3f, v: vec3f, s: Surface) -> vec3f {
#if IBL
    return ambient_ibl(n, v, s.albedo, s.roughness, s.metallic) * s.ao;
#else
    return u_lighting.ambient * s.albedo * s.ao;
#endif
}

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
    let n = safe_normalize(textureLoad(t_gb_normal, px, 0).xyz, vec3f(0.0, 1.0, 0.0));
    let v = safe_normalize(-p, n); // the camera sits at the origin of camera-relative space
    let albedo = textureLoad(t_gb_albedo, px, 0).rgb;
    let arm = textureLoad(t_gb_arm, px, 0);
    var s: Surface;
    s.albedo = clamp(albedo, vec3f(0.0), vec3f(1.0));
    s.ao = clamp(finite_or(arm.r, 1.0), 0.0, 1.0);
    s.roughness = clamp_roughness(arm.g);
    s.metallic = clamp(finite_or(arm.b, 0.0), 0.0, 1.0);

    let bs = brdf_surface(n, v, s.albedo, s.roughness, s.metallic);
    let view_dist = -(u_frame.view * vec4f(p, 0.0)).z;
    let fpx = in.position.xy;
    var direct = vec3f(0.0);
    // directional lights; the shadowed sun is light 0 (frame/lights.py orders
    // it first) and is evaluated once, times its visibility
    var first_dir = 0u;
#if DIR_SHADOWS
    if (u_lighting.directional_count > 0u && u_lights.lights[0].shadow_slot >= 0) {
        let sun_l = -u_lights.lights[0].direction;
        var sun = directional_light(0u, bs);
        if (dot(n, sun_l) > 0.0) {
            sun *= dir_shadow(p, n, sun_l, view_dist, fpx);
        }
        direct += sun;
        first_dir = 1u;
    }
#endif
    for (var i = first_dir; i < u_lighting.directional_count; i++) {
        direct += directional_light(i, bs);
    }
    // shadowed point and spot lights, looped over directly
    for (var k = 0u; k < u_lighting.shadowed_local_count; k++) {
        let i = u_lighting.directional_count + k;
        var c = local_light(i, p, bs);
        if (any(c > vec3f(0.0))) {
            let light_pos = u_lights.lights[i].position;
            let inv_range = u_lights.lights[i].inv_range;
            let slot = u32(u_lights.lights[i].shadow_slot);
            let l = safe_normalize(light_pos - p, n);
            if (u_lights.lights[i].kind == LIGHT_KIND_POINT) {
#if POINT_SHADOWS
                c *= point_shadow(slot, p - light_pos, inv_range, n, l, fpx);
#endif
            } else {
#if SPOT_SHADOWS
                c *= spot_shadow(slot, p, light_pos, inv_range, n, l, fpx);
#endif
            }
        }
        direct += c;
    }
    // unshadowed point and spot lights: the set bits of this screen tile's mask
    // (culled per tile on the GPU, passes/light_tiles.wgsl), in index order
    let tile = min(vec2u(fpx) / u_lighting.tile_size, u_lighting.tiles - 1u);
    let mask = textureLoad(t_tile_masks, vec2i(tile), 0);
    let first_tiled = u_lighting.directional_count + u_lighting.shadowed_local_count;
    var tile_lights = 0u;
    // only the words that can hold a candidate: each extra (even empty) word of
    // this loop costs about 5 ms at 720p on lavapipe
    for (var w = 0u; w < u_lighting.mask_words; w++) {
        var bits = mask[w];
        tile_lights += countOneBits(bits);
        while (bits != 0u) {
            let j = firstTrailingBit(bits);
            bits &= bits - 1u;
            direct += local_light(first_tiled + w * 32u + j, p, bs);
        }
    }

    var color = direct;
    if (OUTPUT_MODE == OUTPUT_MODE_LIT) {
#if SSAO
        color += ambient_light(n, v, s) * screen_ao(in.position.xy, view_dist);
#else
        color += ambient_light(n, v, s);
#endif
#if EMISSIVE
        // emission needs no light and casts no shadow: added after lighting (the original's order)
        color += textureLoad(t_gb_emissive, px, 0).rgb;
#endif
    } else if (OUTPUT_MODE == OUTPUT_MODE_LIGHT_COUNT) {
        color = vec3f(f32(tile_lights + u_lighting.directional_count + u_lighting.shadowed_local_count), 0.0, 0.0);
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
    o.color = vec4f(out_c, 1.0);
#if BRIGHT
    o.bright = select(vec4f(0.0, 0.0, 0.0, 1.0), vec4f(out_c, 1.0), luminance(out_c) > u_lighting.bright_threshold);
#endif
    return o;
}
