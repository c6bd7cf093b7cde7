#version 300 es
// SSAO blur. useBox: the original's 4x4 average (offsets -2..1). Otherwise
// a 4x4 bilateral filter: each tap weighted by view-depth similarity and
// normal agreement. GLSL ES 3.00 reference for passes/ssao_blur.wgsl (taps
// clamped to the image, as its textureLoad calls are).
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D ssaoInput; // R: AO, G: view depth
uniform sampler2D gNormal;
uniform bool useBox;

vec3 normalAt(ivec2 p, vec2 scale) {
    return texelFetch(gNormal, ivec2(vec2(p) * scale), 0).xyz;
}

void main() {
    ivec2 size = textureSize(ssaoInput, 0);
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec4 center = texelFetch(ssaoInput, px, 0);
    vec2 scale = vec2(textureSize(gNormal, 0)) / vec2(size);
    float result = 0.0;
    float wsum = 0.0;
    vec3 n0 = normalAt(px, scale);
    for (int y = -2; y < 2; ++y) {
        for (int x = -2; x < 2; ++x) {
            ivec2 q = clamp(px + ivec2(x, y), ivec2(0), size - 1);
            vec4 s = texelFetch(ssaoInput, q, 0);
            float w = 1.0;
            if (!useBox) {
                // depth: relative difference against 10% of the centre's depth; normals: cosine^8
                float dz = abs(s.g - center.g) / max(center.g * 0.1, 1e-4);
                float nd = max(dot(n0, normalAt(q, scale)), 0.0);
                float nd2 = nd * nd;
                float nd4 = nd2 * nd2;
                w = exp(-dz * dz) * nd4 * nd4 + 1e-6;
            }
            result += s.r * w;
            wsum += w;
        }
    }
    FragColor = vec4(result / wsum, center.g, 0.0, 1.0);
}
