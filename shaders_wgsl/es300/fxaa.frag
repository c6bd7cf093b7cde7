#version 300 es
// FXAA 3.11 "quality" (Lottes 2009, "FXAA", NVIDIA white paper and FXAA3_11.h):
// luma edge detection on the display-encoded image, the edge's direction from
// the 3x3 second differences, an end-point search along the edge in 12 steps
// of growing length, and the sub-pixel blend. GLSL ES 3.00 reference for
// passes/fxaa.wgsl (the original renderer had no FXAA): written from the
// algorithm with GLSL's ternaries where the WGSL uses select().
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D screenTexture; // linear filtering, clamp to edge

const float EDGE_THRESHOLD_MIN = 0.0312;
const float EDGE_THRESHOLD_MAX = 0.125;
const float SUBPIXEL_QUALITY = 0.75;
const int ITERATIONS = 12;

float lumaOf(vec3 c) {
    return dot(c, vec3(0.299, 0.587, 0.114)); // Rec. 601 luma, as FXAA
}

float lumaAt(vec2 uv) {
    return lumaOf(textureLod(screenTexture, uv, 0.0).rgb);
}

// the search's step lengths (FXAA_QUALITY__P0..P11 of preset 39 up to 12 steps)
float stepQuality(int i) {
    return i < 5 ? 1.0 : (i == 5 ? 1.5 : (i < 10 ? 2.0 : (i == 10 ? 4.0 : 8.0)));
}

void main() {
    vec2 inv = 1.0 / vec2(textureSize(screenTexture, 0));
    vec2 uv = gl_FragCoord.xy * inv;
    vec4 center = textureLod(screenTexture, uv, 0.0);
    float lumaM = lumaOf(center.rgb);
    float lumaS = lumaAt(uv + vec2(0.0, inv.y)); // one row down (row 0 is the top)
    float lumaN = lumaAt(uv - vec2(0.0, inv.y));
    float lumaW = lumaAt(uv - vec2(inv.x, 0.0));
    float lumaE = lumaAt(uv + vec2(inv.x, 0.0));
    float lumaMin = min(lumaM, min(min(lumaS, lumaN), min(lumaW, lumaE)));
    float lumaMax = max(lumaM, max(max(lumaS, lumaN), max(lumaW, lumaE)));
    float range = lumaMax - lumaMin;
    if (range < max(EDGE_THRESHOLD_MIN, lumaMax * EDGE_THRESHOLD_MAX)) {
        FragColor = center; // no edge: the pixel as it is
        return;
    }
    float lumaSW = lumaAt(uv + vec2(-inv.x, inv.y));
    float lumaNE = lumaAt(uv + vec2(inv.x, -inv.y));
    float lumaNW = lumaAt(uv - inv);
    float lumaSE = lumaAt(uv + inv);
    float lumaNS = lumaS + lumaN;
    float lumaWE = lumaW + lumaE;
    float lumaWCorners = lumaSW + lumaNW;
    float lumaSCorners = lumaSW + lumaSE;
    float lumaECorners = lumaNE + lumaSE;
    float lumaNCorners = lumaNE + lumaNW;
    // second differences across the columns (a horizontal edge) and across the rows (a vertical one)
    float edgeHorizontal = abs(-2.0 * lumaW + lumaWCorners) + abs(-2.0 * lumaM + lumaNS) * 2.0 + abs(-2.0 * lumaE + lumaECorners);
    float edgeVertical = abs(-2.0 * lumaN + lumaNCorners) + abs(-2.0 * lumaM + lumaWE) * 2.0 + abs(-2.0 * lumaS + lumaSCorners);
    bool isHorizontal = edgeHorizontal >= edgeVertical;
    // the two neighbours across the edge
    float luma1 = isHorizontal ? lumaS : lumaW;
    float luma2 = isHorizontal ? lumaN : lumaE;
    float gradient1 = luma1 - lumaM;
    float gradient2 = luma2 - lumaM;
    bool is1Steepest = abs(gradient1) >= abs(gradient2);
    float gradientScaled = 0.25 * max(abs(gradient1), abs(gradient2));
    float stepLength = isHorizontal ? inv.y : inv.x;
    float lumaLocalAverage;
    if (is1Steepest) {
        stepLength = -stepLength;
        lumaLocalAverage = 0.5 * (luma1 + lumaM);
    } else {
        lumaLocalAverage = 0.5 * (luma2 + lumaM);
    }
    // half a pixel towards the steeper side: on the edge itself
    vec2 currentUv = uv;
    if (isHorizontal) {
        currentUv.y += stepLength * 0.5;
    } else {
        currentUv.x += stepLength * 0.5;
    }
    vec2 offset = isHorizontal ? vec2(inv.x, 0.0) : vec2(0.0, inv.y);
    vec2 uv1 = currentUv - offset;
    vec2 uv2 = currentUv + offset;
    float lumaEnd1 = lumaAt(uv1) - lumaLocalAverage;
    float lumaEnd2 = lumaAt(uv2) - lumaLocalAverage;
    bool reached1 = abs(lumaEnd1) >= gradientScaled;
    bool reached2 = abs(lumaEnd2) >= gradientScaled;
    if (!reached1) {
        uv1 -= offset;
    }
    if (!reached2) {
        uv2 += offset;
    }
    for (int i = 2; i < ITERATIONS; i++) {
        if (reached1 && reached2) {
            break;
        }
        if (!reached1) {
            lumaEnd1 = lumaAt(uv1) - lumaLocalAverage;
            reached1 = abs(lumaEnd1) >= gradientScaled;
            if (!reached1) {
                uv1 -= offset * stepQuality(i);
            }
        }
        if (!reached2) {
            lumaEnd2 = lumaAt(uv2) - lumaLocalAverage;
            reached2 = abs(lumaEnd2) >= gradientScaled;
            if (!reached2) {
                uv2 += offset * stepQuality(i);
            }
        }
    }
    float distance1 = isHorizontal ? (uv.x - uv1.x) : (uv.y - uv1.y);
    float distance2 = isHorizontal ? (uv2.x - uv.x) : (uv2.y - uv.y);
    bool isDirection1 = distance1 < distance2;
    float distanceFinal = min(distance1, distance2);
    float edgeThickness = distance1 + distance2;
    float pixelOffset = -distanceFinal / max(edgeThickness, 1e-8) + 0.5;
    bool isLumaCenterSmaller = lumaM < lumaLocalAverage;
    // only move when the end point that was closer varies the other way from the centre
    bool correctVariation = ((isDirection1 ? lumaEnd1 : lumaEnd2) < 0.0) != isLumaCenterSmaller;
    float finalOffset = correctVariation ? pixelOffset : 0.0;
    // sub-pixel aliasing: the 3x3 average against the centre
    float lumaAverage = (1.0 / 12.0) * (2.0 * (lumaNS + lumaWE) + lumaWCorners + lumaECorners);
    float subPixelOffset1 = clamp(abs(lumaAverage - lumaM) / range, 0.0, 1.0);
    float subPixelOffset2 = (-2.0 * subPixelOffset1 + 3.0) * subPixelOffset1 * subPixelOffset1;
    finalOffset = max(finalOffset, subPixelOffset2 * subPixelOffset2 * SUBPIXEL_QUALITY);
    vec2 finalUv = uv;
    if (isHorizontal) {
        finalUv.y += finalOffset * stepLength;
    } else {
        finalUv.x += finalOffset * stepLength;
    }
    FragColor = vec4(textureLod(screenTexture, finalUv, 0.0).rgb, 1.0);
}
