// Shading a surface point under the frame's lights: the deferred lighting pass
// (passes/lighting.wgsl, a G-buffer pixel) and the transparent forward pass
// (passes/transparent.wgsl, a fragment of a blended surface) call the same functions.
// Requires u_lighting (LightingParams), u_lights, t_tile_masks, the BRDF library and,
// with the flags SHADOWS / DIR_SHADOWS / POINT_SHADOWS / SPOT_SHADOWS and IBL, the
// shadow maps (common/shadow.wgsl) and the IBL maps (common/ibl.wgsl).
// With LAYERED (a material layer in view: CLEARCOAT, SHEEN, SPECULAR_COLOR), the layers of common/layers.wgsl
// (and common/layer_input.wgsl) are shaded over the base: Surface.layers holds their inputs, g_layers what
// shading_surface derives from them for this pixel, and every light and the ambient term go through them.
//
// Lights come from a uniform array (u_lights, up to MAX_LIGHTS): directional
// lights first (every pixel loops over them), then shadowed point and spot
// lights, then the rest through the pixel's screen-tile bitmask
// (t_tile_masks, culled on the GPU by passes/light_tiles.wgsl). A uniform array reads about twice as fast as
// a storage array on lavapipe (measured 21 vs 37 ms for 8 lights, 720p).

override LIGHTING_MODEL: u32 = LIGHTING_MODEL_PBR;

struct Surface {
    albedo: vec3f,
    roughness: f32,
    metallic: f32,
    ao: f32,
    specular: f32, // specular level: F0 of the dielectric part = 0.08 x this
#if LAYERED
    layers: LayerInput,
#endif
};

#if LAYERED
var<private> g_layers: LayerSurface; // this pixel's layers (shading_surface), read by every light and the ambient
#endif

// The light-independent BRDF terms of a surface.
fn shading_surface(n: vec3f, v: vec3f, s: Surface) -> BrdfSurface {
#if LAYERED
    var b = brdf_surface(n, v, s.albedo, s.roughness, s.metallic, s.specular);
    g_layers = layer_surface(b, s);
    b.f0 = g_layers.f0;
    return b;
#else
    return brdf_surface(n, v, s.albedo, s.roughness, s.metallic, s.specular);
#endif
}

fn base_brdf(b: BrdfSurface, l: vec3f) -> vec3f {
    if (LIGHTING_MODEL == LIGHTING_MODEL_BLINN_PHONG) {
        return eval_blinn_phong(b, l);
    }
    return eval_cook_torrance(b, l);
}

fn surface_brdf(b: BrdfSurface, l: vec3f) -> vec3f {
#if LAYERED
    return layered_brdf(g_layers, b, l);
#else
    return base_brdf(b, l);
#endif
}

// Radiance reflected towards v from light i, before shadowing. Directional
// and local lights have separate functions: lavapipe runs both sides of a
// branch whenever it cannot prove a lane skips it, so one function with a
// kind switch made the sun pay for the point and spot code as well
// (measured: 39 -> 29 ms for the sun alone at 720p). Members are read one
// at a time, and only when needed: copying the whole Light struct costs four
// times as much as one vec4 member. Shadow lookups are done in direct_light
// below, outside these per-light helpers (see frame/lights.py for why).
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

// Ambient term, times the material's AO: IBL from the environment (the split sum, or with IBL_FIS filtered
// importance sampling; fpx: the pixel), or the constant ambient when the scene has none.
fn ambient_light(n: vec3f, v: vec3f, s: Surface, fpx: vec2f) -> vec3f {
#if LAYERED
#if IBL
    return layered_ambient(g_layers, ambient_ibl_f0(n, v, s.albedo, s.roughness, s.metallic, g_layers.f0, fpx), n, v, s) * s.ao;
#else
    return layered_ambient(g_layers, u_lighting.ambient * s.albedo, n, v, s) * s.ao;
#endif
#else
#if IBL
    return ambient_ibl(n, v, s.albedo, s.roughness, s.metallic, s.specular, fpx) * s.ao;
#else
    return u_lighting.ambient * s.albedo * s.ao;
#endif
#endif
}

struct DirectLight {
    color: vec3f, // reflected radiance from every light, shadowed
    tile_lights: u32, // tiled lights this pixel's tile lists (the light_count debug view)
};

// Every light's reflected radiance at camera-relative point p with shading normal n.
// fpx: the pixel (the tile, and the Poisson rotation of the shadow lookups).
fn direct_light(p: vec3f, n: vec3f, bs: BrdfSurface, view_dist: f32, fpx: vec2f) -> DirectLight {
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
    var o: DirectLight;
    o.color = direct;
    o.tile_lights = tile_lights;
    return o;
}
