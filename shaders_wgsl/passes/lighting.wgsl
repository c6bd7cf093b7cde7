// Deferred lighting: one full-screen pass that shades every visible pixel
// once. Sky pixels are skipped by the depth test: this triangle sits at
// z = 0 and the G-buffer depth is bound read-only with `less`, so only
// pixels where geometry wrote depth > 0 run the shader.
//
// Lights come from a uniform array (u_lights, up to MAX_LIGHTS): directional
// lights first (every pixel loops over them), then point and spot lights
// through the pixel's screen tile list (sb_tiles), built on the CPU
// (wgpu_cars/frame/lights.py). A uniform array reads about twice as fast as
// a storage array on lavapipe (measured 21 vs 37 ms for 8 lights, 720p).
//
// Bindings (wgpu_cars/passes/lighting.py): u_frame; u_lighting, t_depth,
// t_gb_normal, t_gb_albedo, t_gb_arm, [t_gb_emissive], u_lights, sb_tiles.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"
#include "common/brdf.wgsl"
#include "common/lights.wgsl"

override LIGHTING_MODEL: u32 = 0u; // 0 Cook-Torrance PBR, 1 Blinn-Phong
override OUTPUT_MODE: u32 = 0u; // 0 lit, 1 direct light only, 2 tile light count

struct Surface {
    albedo: vec3f,
    roughness: f32,
    metallic: f32,
    ao: f32,
};

fn surface_brdf(b: BrdfSurface, l: vec3f) -> vec3f {
    if (LIGHTING_MODEL == 1u) {
        return eval_blinn_phong(b, l);
    }
    return eval_cook_torrance(b, l);
}

// Radiance reflected towards v from light i, before shadowing. Members are
// read one at a time, and only when needed: on lavapipe copying the whole
// Light struct costs four times as much as one vec4 member, and an
// out-of-range light then costs a single load.
fn light_contribution(i: u32, p: vec3f, b: BrdfSurface) -> vec3f {
    let pos_range = u_lights.lights[i].position_range;
    if (pos_range.w == 0.0) { // directional: no position, no range
        return surface_brdf(b, -u_lights.lights[i].direction_kind.xyz) * u_lights.lights[i].color_shadow.rgb;
    }
    let to_light = pos_range.xyz - p;
    let d2 = dot(to_light, to_light);
    var atten = distance_attenuation(d2, pos_range.w);
    if (atten <= 0.0) {
        return vec3f(0.0); // out of range: skip the BRDF
    }
    let l = to_light * inverseSqrt(max(d2, 1e-30));
    let dir_kind = u_lights.lights[i].direction_kind;
    if (dir_kind.w == 2.0) {
        let spot = u_lights.lights[i].spot;
        atten *= spot_attenuation(dot(-l, dir_kind.xyz), spot.x, spot.y);
        if (atten <= 0.0) {
            return vec3f(0.0);
        }
    }
    return surface_brdf(b, l) * (u_lights.lights[i].color_shadow.rgb * atten);
}

// Ambient term. Constant ambient x AO until an environment provides IBL.
fn ambient_light(n: vec3f, v: vec3f, s: Surface) -> vec3f {
    return u_lighting.ambient.rgb * s.albedo * s.ao;
}

struct LightingOut {
    @location(0) color: vec4f,
};

@fragment
fn fs_main(in: FullscreenOut) -> LightingOut {
    let px = vec2i(in.position.xy);
    let depth = textureLoad(t_depth, px, 0);
    let uv = in.position.xy * u_frame.viewport.zw;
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
    var direct = vec3f(0.0);
    for (var i = 0u; i < u_lighting.counts.y; i++) {
        direct += light_contribution(i, p, bs);
    }
    let tile = vec2u(in.position.xy) / u_lighting.counts.w;
    let ti = min(tile.y, u_lighting.tiles.y - 1u) * u_lighting.counts.z + min(tile.x, u_lighting.counts.z - 1u);
    let first = sb_tiles[2u * ti];
    let count = sb_tiles[2u * ti + 1u];
    for (var j = 0u; j < count; j++) {
        direct += light_contribution(sb_tiles[first + j], p, bs);
    }

    var color = direct;
    if (OUTPUT_MODE == 0u) {
        color += ambient_light(n, v, s);
#if EMISSIVE
        // emission needs no light and casts no shadow: added after lighting (the original's order)
        color += textureLoad(t_gb_emissive, px, 0).rgb;
#endif
    } else if (OUTPUT_MODE == 2u) {
        color = vec3f(f32(count + u_lighting.counts.y), 0.0, 0.0);
    }
    var o: LightingOut;
    o.color = vec4f(sanitize_hdr(color), 1.0);
    return o;
}
