// SSAO, the original's algorithm (LearnOpenGL): a hemisphere kernel of
// SAMPLES points scaled toward the centre, oriented per pixel by a TBN built
// from the 4x4 tiling rotation-noise texture and the view-space normal, a
// range check, then a blur (passes/ssao_blur.wgsl). Runs at full or half
// resolution; the output keeps the pixel's view depth in G for the bilateral
// blur and upsampling.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"

override SAMPLES: u32 = 16u;

// The TBN of the original, with a guard: when the noise vector is parallel to
// the normal (or zero) Gram-Schmidt gives a zero tangent, so fall back to an
// orthonormal frame around n (Duff et al. 2017) instead of normalising zero.
fn ssao_tbn(n: vec3f, noise: vec3f) -> mat3x3f {
    let t_raw = noise - n * dot(noise, n);
    var t: vec3f;
    if (dot(t_raw, t_raw) > 1e-8) {
        t = t_raw * inverseSqrt(dot(t_raw, t_raw));
    } else {
        let s = select(-1.0, 1.0, n.z >= 0.0);
        let a = -1.0 / (s + n.z);
        t = vec3f(1.0 + s * n.x * n.x * a, s * n.x * n.y * a, -s * n.x);
    }
    return mat3x3f(t, cross(n, t), n);
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let full = u_ssao.full_size;
    let out_size = u_ssao.out_size;
    // the full-resolution texel this output texel stands for (top-left of its 2x2 block at half resolution)
    let src = vec2i(floor(in.position.xy * full / out_size));
    let depth = textureLoad(t_depth, src, 0);
    if (depth <= 0.0) {
        return vec4f(1.0, 0.0, 0.0, 1.0); // sky: nothing to occlude
    }
    let uv = (vec2f(src) + 0.5) / full;
    let frag = view_position(uv, depth);
    let n = safe_normalize((u_frame.view * vec4f(textureLoad(t_gb_normal, src, 0).xyz, 0.0)).xyz, vec3f(0.0, 0.0, 1.0));
    let noise = textureLoad(t_noise, vec2i(in.position.xy) & vec2i(3), 0).xyz;
    let tbn = ssao_tbn(n, noise);
    let radius = u_ssao.radius;
    let bias = u_ssao.bias;
    var occlusion = 0.0;
    for (var i = 0u; i < SAMPLES; i++) {
        let sample_pos = frag + tbn * u_ssao.kernel[i].xyz * radius;
        let clip = u_frame.proj * vec4f(sample_pos, 1.0);
        let suv = vec2f(clip.x / clip.w * 0.5 + 0.5, 0.5 - clip.y / clip.w * 0.5);
        if (any(suv < vec2f(0.0)) || any(suv >= vec2f(1.0))) {
            continue; // off screen: no information, count as unoccluded
        }
        let sd = textureLoad(t_depth, vec2i(suv * full), 0);
        let scene_z = -linear_depth(max(sd, 1e-7));
        let range = smoothstep(0.0, 1.0, radius / max(abs(frag.z - scene_z), 1e-6));
        occlusion += select(0.0, 1.0, scene_z >= sample_pos.z + bias) * range;
    }
    let ao = clamp(1.0 - occlusion / f32(SAMPLES), 0.0, 1.0);
    return vec4f(ao, -frag.z, 0.0, 1.0);
}
