#version 300 es
// Mip-chain bloom (Jimenez 2014, "Next Generation Post Processing in Call of
// Duty: Advanced Warfare", slides 150-165): the 13-tap downsample as five
// overlapping 2x2 boxes (centre box 0.5, corner boxes 0.125 each), on the
// first level each box soft-thresholded (quadratic knee) and weighted by
// 1 / (1 + luma) (Karis average); the upsample: four bilinear taps at (+-r, +-r) / sqrt(2), the
// variance of Jimenez's 3x3 tent (1 2 1 / 2 4 2 / 1 2 1) / 16 of radius r in 4 taps instead of 9.
// GLSL ES 3.00 reference for passes/bloom_mips.wgsl fs_down (FIRST) and fs_up
// (the original renderer had only the Gaussian ping-pong). The upsample's
// additive blend onto the level above is pipeline state, not shader code.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D source; // linear filtering, clamp to edge
uniform int stage; // 0: downsample, 1: first downsample (sanitise, threshold, Karis), 2: tent upsample
uniform float threshold;
uniform float knee; // fraction of the threshold
uniform float radius; // tent radius, source texels

const float HALF_MAX = 65504.0;

bool isFinite(float x) {
    return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u;
}

vec3 sanitizeHdr(vec3 c) {
    vec3 o = vec3(0.0);
    for (int i = 0; i < 3; ++i) {
        float x = c[i];
        if (isFinite(x)) {
            o[i] = clamp(x, 0.0, HALF_MAX);
        } else if (x > 0.0) {
            o[i] = HALF_MAX;
        }
    }
    return o;
}

vec3 tap(vec2 uv) {
    vec3 c = textureLod(source, uv, 0.0).rgb;
    return stage == 1 ? sanitizeHdr(c) : c;
}

// soft threshold with a quadratic knee around the threshold (Unity / Filament's bloom prefilter)
vec3 softThreshold(vec3 c) {
    if (threshold <= 0.0) {
        return c;
    }
    float k = max(threshold * knee, 1e-5);
    float brightness = max(c.r, max(c.g, c.b));
    float soft = clamp(brightness - threshold + k, 0.0, 2.0 * k);
    soft = soft * soft / (4.0 * k);
    return c * (max(soft, brightness - threshold) / max(brightness, 1e-5));
}

float karisWeight(vec3 c) {
    return 1.0 / (1.0 + dot(c, vec3(0.2126, 0.7152, 0.0722)));
}

vec3 downsample(vec2 uv, vec2 t) {
    // the 13 taps: a 5x5 footprint of corners, edge centres and centre (2 texels apart), and an inner 2x2
    vec3 a = tap(uv + t * vec2(-2.0, -2.0));
    vec3 b = tap(uv + t * vec2(0.0, -2.0));
    vec3 c = tap(uv + t * vec2(2.0, -2.0));
    vec3 d = tap(uv + t * vec2(-2.0, 0.0));
    vec3 e = tap(uv);
    vec3 f = tap(uv + t * vec2(2.0, 0.0));
    vec3 g = tap(uv + t * vec2(-2.0, 2.0));
    vec3 h = tap(uv + t * vec2(0.0, 2.0));
    vec3 i = tap(uv + t * vec2(2.0, 2.0));
    vec3 j = tap(uv + t * vec2(-1.0, -1.0));
    vec3 k = tap(uv + t * vec2(1.0, -1.0));
    vec3 l = tap(uv + t * vec2(-1.0, 1.0));
    vec3 m = tap(uv + t * vec2(1.0, 1.0));
    if (stage != 1) {
        // the five boxes with weights 0.5 and 4 x 0.125, expanded per tap
        return e * 0.125 + (a + c + g + i) * 0.03125 + (b + d + f + h) * 0.0625 + (j + k + l + m) * 0.125;
    }
    vec3 boxes[5];
    boxes[0] = softThreshold((j + k + l + m) * 0.25);
    boxes[1] = softThreshold((a + b + d + e) * 0.25);
    boxes[2] = softThreshold((b + c + e + f) * 0.25);
    boxes[3] = softThreshold((d + e + g + h) * 0.25);
    boxes[4] = softThreshold((e + f + h + i) * 0.25);
    vec3 sum = vec3(0.0);
    float wsum = 0.0;
    for (int n = 0; n < 5; ++n) {
        float w = (n == 0 ? 0.5 : 0.125) * karisWeight(boxes[n]);
        sum += boxes[n] * w;
        wsum += w;
    }
    return sum / wsum;
}

vec3 upsample(vec2 uv, vec2 t) {
    vec2 h = 0.70710678 * t;
    return (tap(uv + vec2(-h.x, -h.y)) + tap(uv + vec2(h.x, -h.y)) + tap(uv + vec2(-h.x, h.y)) + tap(uv + vec2(h.x, h.y))) * 0.25;
}

void main() {
    vec2 texel = 1.0 / vec2(textureSize(source, 0));
    if (stage == 2) {
        FragColor = vec4(upsample(TexCoords, texel * radius), 1.0);
    } else {
        FragColor = vec4(sanitizeHdr(downsample(TexCoords, texel)), 1.0);
    }
}
