#version 300 es
// Tone mapping and display encoding, the original's post_process.frag: the
// blurred bloom image is added to the HDR colour, then exposure, a tone
// mapper, and the display curve. GLSL ES 3.00 reference for
// passes/tonemap.wgsl and common/tonemap.wgsl: the same five operators with
// the same constants, the same sanitising of both inputs.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D scene; // linear HDR, read texel by texel
uniform sampler2D bloomBlur; // sampled bilinearly at TexCoords (it may be smaller)
uniform bool useBloom;
uniform float exposure;
uniform float bloomStrength;
uniform int toneMapper; // 0 exposure, 1 Reinhard, 2 ACES fitted, 3 AgX, 4 Khronos PBR Neutral
uniform int encoding; // 0 sRGB curve, 1 the original's pow(1/2.2)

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

// The original's exposure operator (LearnOpenGL, HDR); exposure is applied by the caller
vec3 tonemapExposure(vec3 c) {
    return vec3(1.0) - exp(-c);
}

// Reinhard et al. 2002, simple global operator
vec3 tonemapReinhard(vec3 c) {
    return c / (vec3(1.0) + c);
}

// Hill 2016, "ACES fitted" (BakingLab); v * mat3(r0, r1, r2) is M v for the matrix with rows r0, r1, r2
vec3 tonemapAces(vec3 c) {
    mat3 inputM = mat3(vec3(0.59719, 0.35458, 0.04823), vec3(0.07600, 0.90834, 0.01566), vec3(0.02840, 0.13383, 0.83777));
    mat3 outputM = mat3(vec3(1.60475, -0.53108, -0.07367), vec3(-0.10208, 1.10813, -0.00605), vec3(-0.00327, -0.07276, 1.07602));
    vec3 v = c * inputM;
    vec3 a = v * (v + 0.0245786) - 0.000090537;
    vec3 b = v * (0.983729 * v + 0.4329510) + 0.238081;
    return clamp((a / b) * outputM, vec3(0.0), vec3(1.0));
}

// Sobotka 2023, AgX base with the 6th-order contrast fit ("AgX minimal"), returned linear
vec3 tonemapAgx(vec3 c) {
    mat3 inset = mat3(vec3(0.842479062253094, 0.0423282422610123, 0.0423756549057051),
                      vec3(0.0784335999999992, 0.878468636469772, 0.0784336),
                      vec3(0.0792237451477643, 0.0791661274605434, 0.879142973793104));
    mat3 outset = mat3(vec3(1.19687900512017, -0.0528968517574562, -0.0529716355144438),
                       vec3(-0.0980208811401368, 1.15190312990417, -0.0980434501171241),
                       vec3(-0.0990297440797205, -0.0989611768448433, 1.15107367264116));
    const float minEv = -12.47393;
    const float maxEv = 4.026069;
    vec3 v = inset * max(c, vec3(1e-10));
    v = clamp(log2(max(v, vec3(1e-10))), vec3(minEv), vec3(maxEv));
    v = (v - minEv) / (maxEv - minEv);
    vec3 x2 = v * v;
    vec3 x4 = x2 * x2;
    v = 15.5 * x4 * x2 - 40.14 * x4 * v + 31.96 * x4 - 6.868 * x2 * v + 0.4298 * x2 + 0.1191 * v - 0.00232;
    v = clamp(outset * clamp(v, vec3(0.0), vec3(1.0)), vec3(0.0), vec3(1.0));
    return pow(v, vec3(2.2));
}

// Khronos 2024, "PBR Neutral" tone mapper
vec3 tonemapNeutral(vec3 cIn) {
    const float start = 0.8 - 0.04;
    const float desat = 0.15;
    vec3 c = cIn;
    float x = min(c.r, min(c.g, c.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    c = c - offset;
    float peak = max(c.r, max(c.g, c.b));
    if (peak < start) {
        return clamp(c, vec3(0.0), vec3(1.0));
    }
    float d = 1.0 - start;
    float newPeak = 1.0 - d * d / (peak + d - start);
    c = c * (newPeak / peak);
    float g = 1.0 - 1.0 / (desat * (peak - newPeak) + 1.0);
    return clamp(mix(c, vec3(newPeak), g), vec3(0.0), vec3(1.0));
}

vec3 toneMap(int op, vec3 c) {
    if (op == 0) return tonemapExposure(c);
    if (op == 1) return tonemapReinhard(c);
    if (op == 2) return tonemapAces(c);
    if (op == 3) return tonemapAgx(c);
    return tonemapNeutral(c);
}

// IEC 61966-2-1 sRGB encoding
vec3 encodeSrgb(vec3 c) {
    vec3 x = clamp(c, vec3(0.0), vec3(1.0));
    vec3 lo = x * 12.92;
    vec3 hi = 1.055 * pow(x, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, lessThanEqual(x, vec3(0.0031308)));
}

void main() {
    vec3 hdrColor = sanitizeHdr(texelFetch(scene, ivec2(gl_FragCoord.xy), 0).rgb);
    if (useBloom) {
        hdrColor += sanitizeHdr(textureLod(bloomBlur, TexCoords, 0.0).rgb) * bloomStrength;
    }
    vec3 result = toneMap(toneMapper, hdrColor * exposure);
    if (encoding == 1) {
        const float gamma = 2.2;
        result = pow(clamp(result, vec3(0.0), vec3(1.0)), vec3(1.0 / gamma));
    } else {
        result = encodeSrgb(result);
    }
    FragColor = vec4(result, 1.0);
}
