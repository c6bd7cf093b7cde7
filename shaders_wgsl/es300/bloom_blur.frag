#version 300 es
// The original's bloom blur (LearnOpenGL, "Bloom"): a separable 9-tap
// Gaussian; `horizontal` picks the direction, passes alternate (ping-pong).
// GLSL ES 3.00 reference for passes/bloom_blur.wgsl: the same weights, each
// tap sanitised as common/math.wgsl sanitize_hdr does.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D image;
uniform bool horizontal;

const float weight[5] = float[](0.227027, 0.1945946, 0.1216216, 0.054054, 0.016216);
const float HALF_MAX = 65504.0;

// ES 3.00 has no #include: isFinite / sanitizeHdr repeat common/math.wgsl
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

void main() {
    vec2 texel = 1.0 / vec2(textureSize(image, 0));
    vec2 dir = horizontal ? vec2(texel.x, 0.0) : vec2(0.0, texel.y);
    vec3 result = sanitizeHdr(textureLod(image, TexCoords, 0.0).rgb) * weight[0];
    for (int i = 1; i < 5; ++i) {
        vec2 o = dir * float(i);
        result += sanitizeHdr(textureLod(image, TexCoords + o, 0.0).rgb) * weight[i];
        result += sanitizeHdr(textureLod(image, TexCoords - o, 0.0).rgb) * weight[i];
    }
    FragColor = vec4(result, 1.0);
}
