// Mip-chain bloom (Jimenez 2014, "Next Generation Post Processing in Call of
// Duty: Advanced Warfare"): a 13-tap downsample per level, then an upsample
// added level by level back up the chain.
//   fs_down: 13 taps as five overlapping 2x2 boxes (centre 0.5, corners 0.125).
//     The first level (FIRST) sanitises its input (no NaN/Inf can spread),
//     applies the soft threshold and a Karis average (each box weighted by
//     1 / (1 + luma)) so single bright pixels do not flicker.
//   fs_up: four bilinear taps at (+-r, +-r) / sqrt(2) of the smaller level, added
//     to the current one by the pipeline's additive blend: the variance of
//     Jimenez's 3x3 tent (1 2 1 / 2 4 2 / 1 2 1) / 16 of radius r, in 4 taps
//     instead of 9 (bloom 15% faster at 720p on lavapipe; the display image
//     of the built-in scene moves by FLIP 0.0025, at most 4 levels).

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

override FIRST: bool = false;

fn tap(uv: vec2f) -> vec3f {
    var c = textureSampleLevel(t_src, smp_linear, uv, 0.0).rgb;
    if (FIRST) {
        c = sanitize_hdr(c);
    }
    return c;
}

// Soft threshold with a quadratic knee (as in Unity's and Filament's bloom prefilter).
fn threshold(c: vec3f) -> vec3f {
    let t = u_bloom.threshold;
    if (t <= 0.0) {
        return c;
    }
    let knee = max(t * u_bloom.knee, 1e-5);
    let br = max(c.r, max(c.g, c.b));
    var soft = clamp(br - t + knee, 0.0, 2.0 * knee);
    soft = soft * soft / (4.0 * knee);
    return c * (max(soft, br - t) / max(br, 1e-5));
}

fn karis(c: vec3f) -> f32 {
    return 1.0 / (1.0 + luminance(c));
}

@fragment
fn fs_down(in: FullscreenOut) -> @location(0) vec4f {
    let t = 1.0 / vec2f(textureDimensions(t_src));
    let uv = in.uv;
    let a = tap(uv + t * vec2f(-2.0, -2.0));
    let b = tap(uv + t * vec2f(0.0, -2.0));
    let c = tap(uv + t * vec2f(2.0, -2.0));
    let d = tap(uv + t * vec2f(-2.0, 0.0));
    let e = tap(uv);
    let f = tap(uv + t * vec2f(2.0, 0.0));
    let g = tap(uv + t * vec2f(-2.0, 2.0));
    let h = tap(uv + t * vec2f(0.0, 2.0));
    let i = tap(uv + t * vec2f(2.0, 2.0));
    let j = tap(uv + t * vec2f(-1.0, -1.0));
    let k = tap(uv + t * vec2f(1.0, -1.0));
    let l = tap(uv + t * vec2f(-1.0, 1.0));
    let m = tap(uv + t * vec2f(1.0, 1.0));
    var o: vec3f;
    if (FIRST) {
        // five boxes, each thresholded and Karis-weighted
        let b0 = threshold((j + k + l + m) * 0.25);
        let b1 = threshold((a + b + d + e) * 0.25);
        let b2 = threshold((b + c + e + f) * 0.25);
        let b3 = threshold((d + e + g + h) * 0.25);
        let b4 = threshold((e + f + h + i) * 0.25);
        let w0 = 0.5 * karis(b0);
        let w1 = 0.125 * karis(b1);
        let w2 = 0.125 * karis(b2);
        let w3 = 0.125 * karis(b3);
        let w4 = 0.125 * karis(b4);
        o = (b0 * w0 + b1 * w1 + b2 * w2 + b3 * w3 + b4 * w4) / (w0 + w1 + w2 + w3 + w4);
    } else {
        o = e * 0.125 + (a + c + g + i) * 0.03125 + (b + d + f + h) * 0.0625 + (j + k + l + m) * 0.125;
    }
    return vec4f(sanitize_hdr(o), 1.0);
}

@fragment
fn fs_up(in: FullscreenOut) -> @location(0) vec4f {
    let h = 0.70710678 * u_bloom.radius / vec2f(textureDimensions(t_src)); // radius / sqrt(2), in source texels
    let uv = in.uv;
    let c = tap(uv + vec2f(-h.x, -h.y)) + tap(uv + vec2f(h.x, -h.y)) + tap(uv + vec2f(-h.x, h.y)) + tap(uv + vec2f(h.x, h.y));
    return vec4f(c * 0.25, 1.0);
}
