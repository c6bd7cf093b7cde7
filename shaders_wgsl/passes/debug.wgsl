// Debug views: one G-buffer target, depth or HDR buffer shown as an image,
// like the original's RenderDoc captures.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"
#include "common/tonemap.wgsl"
#include "common/envmap.wgsl"

override VIEW: u32 = 0u;
override LOD: f32 = 0.0; // cube-map views: mip level

// A compact rainbow (Turbo-like) ramp for false colour, t in [0, 1].
fn false_colour(t_in: f32) -> vec3f {
    let t = clamp(t_in, 0.0, 1.0);
    let r = clamp(1.5 - abs(4.0 * t - 3.0), 0.0, 1.0);
    let g = clamp(1.5 - abs(4.0 * t - 2.0), 0.0, 1.0);
    let b = clamp(1.5 - abs(4.0 * t - 1.0), 0.0, 1.0);
    return vec3f(r, g, b);
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let px = vec2i(in.position.xy);
    let depth = textureLoad(t_depth, px, 0);
    let geometry = depth > 0.0;
#if INPUT
    // inputs may be at another resolution (half-resolution SSAO): address by uv
    let v = textureLoad(t_input, vec2i(in.uv * vec2f(textureDimensions(t_input))), 0);
#elif CUBE
    // a cube map unwrapped as an equirectangular panorama (u: azimuth, v: polar angle)
    let phi = (in.uv.x - 0.5) * TWO_PI;
    let theta = in.uv.y * PI;
    let dir = vec3f(sin(theta) * cos(phi), cos(theta), sin(theta) * sin(phi));
    var v = textureSampleLevel(t_cube, smp_linear, dir, LOD);
#elif SHADOW_MAP
    // the directional shadow map (cascade 0), stretched over the screen
    let size = vec2f(textureDimensions(t_shadow_map));
    let sp = vec2i(in.uv * size);
    var v = vec4f(textureLoad(t_shadow_map, sp, 0, 0));
#else
    // a `var`, not a `let`: naga's override processing (wgpu 0.32) rejects this
    // pipeline when a constant `let` reaches the switch below
    var v = vec4f(0.0);
#endif
    var c = vec3f(0.0);
    switch VIEW {
        case 0u: { // normal: n * 0.5 + 0.5
            c = select(vec3f(0.0), v.xyz * 0.5 + 0.5, geometry);
        }
        case 1u: { // albedo (stored linear, shown sRGB-encoded)
            c = select(vec3f(0.0), encode_srgb(v.rgb), geometry);
        }
        case 2u: { // ARM: R = AO, G = roughness, B = metallic
            c = select(vec3f(0.0), v.rgb, geometry);
        }
        case 3u: { // emissive, Reinhard-mapped
            c = encode_srgb(tonemap_reinhard(v.rgb));
        }
        case 4u: { // depth: log of view distance between near and far
            let ld = linear_depth(depth);
            let t = log(ld / u_frame.near) / log(u_frame.far / u_frame.near);
            c = select(vec3f(0.0), vec3f(1.0 - t), geometry);
        }
        case 5u: { // world position, scaled by the scene radius into [0, 1]
            let w = rel_position(in.position.xy * u_frame.inv_viewport, depth) + u_frame.camera_pos;
            c = select(vec3f(0.0), clamp(w / (2.0 * u_frame.scene_radius) + 0.5, vec3f(0.0), vec3f(1.0)), geometry);
        }
        case 6u: { // HDR colour, Reinhard-mapped (lighting_direct)
            c = encode_srgb(tonemap_reinhard(v.rgb));
        }
        case 7u: { // HDR luminance, false colour over 1e-3 .. 1e3 (log10)
            let l = luminance(v.rgb);
            c = false_colour((log(max(l, 1e-6)) / log(10.0) + 3.0) / 6.0);
        }
        case 8u: { // lights per tile, false colour up to 32
            c = select(vec3f(0.0), false_colour(v.r / 32.0), geometry);
        }
        case 9u: { // sun visibility: white lit, black shadowed
            c = select(vec3f(0.0, 0.0, 0.3), vec3f(v.r), geometry);
        }
        case 10u: { // cascade index in colour, darkened in shadow
            var tint = array<vec3f, 4>(vec3f(1.0, 0.3, 0.3), vec3f(0.3, 1.0, 0.3), vec3f(0.3, 0.4, 1.0), vec3f(1.0, 1.0, 0.3));
            c = select(vec3f(0.0), tint[min(u32(v.r), 3u)] * (0.35 + 0.65 * v.g), geometry);
        }
        case 11u: { // shadow map depth (near white, far black)
            c = vec3f(1.0 - v.r);
        }
        case 12u: { // ambient occlusion: white open, black occluded
            c = vec3f(v.r);
        }
        case 13u: { // an environment cube (irradiance, prefilter mip), Reinhard-mapped
            c = encode_srgb(tonemap_reinhard(v.rgb));
        }
        case 14u: { // the BRDF LUT: R = scale A, G = bias B; x = n.v, y = roughness (down)
            c = vec3f(v.r, v.g, 0.0);
        }
        default: { // a single-channel buffer in R
            c = vec3f(v.r);
        }
    }
    return vec4f(c, 1.0);
}
