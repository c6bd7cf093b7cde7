#version 300 es
// SSAO, the original's algorithm (LearnOpenGL): a hemisphere kernel of
// kernelSize points, oriented per pixel by a TBN from the 4x4 tiling noise
// and the view-space normal, with a range check. GLSL ES 3.00 reference for
// passes/ssao.wgsl: view positions come from the depth buffer (our G-buffer
// has no position target), full or half resolution, view depth kept in G.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D gDepth; // reversed-Z depth, read as a float texture
uniform sampler2D gNormal; // world-space normals
uniform sampler2D texNoise; // 4x4 rotation vectors, repeated over the screen

uniform vec3 samples[64];
uniform int kernelSize;
uniform float radius;
uniform float bias;
uniform vec4 size; // output width, height, full-resolution width, height
uniform mat4 projection;
uniform mat4 invProjection;
uniform mat4 view;
uniform vec2 clipRange; // near, far

vec3 safeNormalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    if (l2 > 1e-24 && (floatBitsToUint(l2) & 0x7f800000u) != 0x7f800000u) {
        return v * inversesqrt(l2);
    }
    return fallback;
}

vec3 viewPosition(vec2 uv, float depth) {
    vec4 h = invProjection * vec4(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, depth, 1.0);
    return h.xyz / h.w;
}

// distance along the view axis for a reversed-Z depth: n f / (d (f - n) + n)
float linearDepth(float depth) {
    return clipRange.x * clipRange.y / (depth * (clipRange.y - clipRange.x) + clipRange.x);
}

// The original's Gram-Schmidt TBN, with an orthonormal fallback (Duff et al. 2017)
// when the noise vector is parallel to the normal or zero.
mat3 ssaoTbn(vec3 n, vec3 noise) {
    vec3 tRaw = noise - n * dot(noise, n);
    vec3 t;
    if (dot(tRaw, tRaw) > 1e-8) {
        t = tRaw * inversesqrt(dot(tRaw, tRaw));
    } else {
        float s = n.z >= 0.0 ? 1.0 : -1.0;
        float a = -1.0 / (s + n.z);
        t = vec3(1.0 + s * n.x * n.x * a, s * n.x * n.y * a, -s * n.x);
    }
    return mat3(t, cross(n, t), n);
}

void main() {
    vec2 full = size.zw;
    vec2 outSize = size.xy;
    ivec2 src = ivec2(floor(gl_FragCoord.xy * full / outSize));
    float depth = texelFetch(gDepth, src, 0).r;
    if (depth <= 0.0) {
        FragColor = vec4(1.0, 0.0, 0.0, 1.0); // sky: nothing to occlude
        return;
    }
    vec2 uv = (vec2(src) + 0.5) / full;
    vec3 fragPos = viewPosition(uv, depth);
    vec3 normal = safeNormalize((view * vec4(texelFetch(gNormal, src, 0).xyz, 0.0)).xyz, vec3(0.0, 0.0, 1.0));
    vec3 randomVec = texelFetch(texNoise, ivec2(gl_FragCoord.xy) & ivec2(3), 0).xyz;
    mat3 TBN = ssaoTbn(normal, randomVec);
    float occlusion = 0.0;
    for (int i = 0; i < kernelSize; ++i) {
        vec3 samplePos = fragPos + TBN * samples[i] * radius;
        vec4 offset = projection * vec4(samplePos, 1.0);
        vec2 suv = vec2(offset.x / offset.w * 0.5 + 0.5, 0.5 - offset.y / offset.w * 0.5);
        if (any(lessThan(suv, vec2(0.0))) || any(greaterThanEqual(suv, vec2(1.0)))) {
            continue; // off screen: no information, count as unoccluded
        }
        float sampleDepth = -linearDepth(max(texelFetch(gDepth, ivec2(suv * full), 0).r, 1e-7));
        float rangeCheck = smoothstep(0.0, 1.0, radius / max(abs(fragPos.z - sampleDepth), 1e-6));
        occlusion += (sampleDepth >= samplePos.z + bias ? 1.0 : 0.0) * rangeCheck;
    }
    float ao = clamp(1.0 - occlusion / float(kernelSize), 0.0, 1.0);
    FragColor = vec4(ao, -fragPos.z, 0.0, 1.0);
}
