// Shared constants and numerically safe helpers. Included by every pass.

const PI: f32 = 3.14159265358979;
const TWO_PI: f32 = 6.28318530717959;
const INV_PI: f32 = 0.31830988618379;
// Largest finite half float: HDR targets are rgba16float, so a value above
// this would be stored as +Inf.
const HALF_MAX: f32 = 65504.0;

// NaN and Inf checks on the bits: a compiler may assume `x != x` is false.
fn is_finite(x: f32) -> bool {
    return (bitcast<u32>(x) & 0x7f800000u) != 0x7f800000u;
}

fn finite_or(x: f32, fallback: f32) -> f32 {
    return select(fallback, x, is_finite(x));
}

// HDR radiance made safe to store: NaN -> 0, negative -> 0, > HALF_MAX -> HALF_MAX.
// STRICT_HDR (the stress run's variant, never compiled for production frames): NaN, Inf and
// negative values pass through, so the read-back of every target counts them; only finite
// values above the fp16 range are clamped (the target's saturation, not a hidden fault).
fn sanitize_hdr(c: vec3f) -> vec3f {
#if STRICT_HDR
    var s = c;
    for (var i = 0; i < 3; i++) {
        if (is_finite(c[i])) {
            s[i] = min(c[i], HALF_MAX);
        }
    }
    return s;
#else
    var o = vec3f(0.0);
    for (var i = 0; i < 3; i++) {
        let x = c[i];
        if (is_finite(x)) {
            o[i] = clamp(x, 0.0, HALF_MAX);
        } else if (x > 0.0) {
            o[i] = HALF_MAX; // +Inf
        }
    }
    return o;
#endif
}

// normalize() of a zero (or NaN) vector is NaN; return `fallback` instead.
fn safe_normalize(v: vec3f, fallback: vec3f) -> vec3f {
#if STRICT_HDR
    // the stress run's variant: a non-finite vector is a fault upstream, passed on to be counted
    if (!(is_finite(v.x) && is_finite(v.y) && is_finite(v.z))) {
        return v;
    }
#endif
    let l2 = dot(v, v);
    if (l2 > 1e-24 && is_finite(l2)) {
        return v * inverseSqrt(l2);
    }
    return fallback;
}

// Rec. 709 luminance of linear RGB.
fn luminance(c: vec3f) -> f32 {
    return dot(c, vec3f(0.2126, 0.7152, 0.0722));
}

// The original's rand() (Khronos forum one-liner), for the per-pixel Poisson rotation.
fn rand2(co: vec2f) -> f32 {
    return fract(sin(dot(co, vec2f(12.9898, 78.233))) * 43758.5453);
}

// Interleaved gradient noise (Jimenez 2014): stable per pixel, cheap.
fn ign(px: vec2f) -> f32 {
    return fract(52.9829189 * fract(dot(px, vec2f(0.06711056, 0.00583715))));
}

// 4x4 ordered-dither threshold in (0, 1), for screen-door transparency.
fn bayer4(px: vec2u) -> f32 {
    var m = array<f32, 16>(0.0, 8.0, 2.0, 10.0, 12.0, 4.0, 14.0, 6.0, 3.0, 11.0, 1.0, 9.0, 15.0, 7.0, 13.0, 5.0);
    return (m[(px.y & 3u) * 4u + (px.x & 3u)] + 0.5) / 16.0;
}
