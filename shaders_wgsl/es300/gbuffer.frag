#version 300 es
// The original's geometry pass: normal, albedo, ARM (AO, roughness,
// metallic) and emissive into four targets (no position target: the lighting
// pass rebuilds positions from depth). GLSL ES 3.00 reference for
// passes/gbuffer.wgsl fs_main: the use*Map booleans are its MAPS bits, alphaMode
// its ALPHA_MODE, useSpecularAA its SPECULAR_AA.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec3 Normal;
in vec3 Tangent;
in vec2 TexCoords;
in float Handedness;

layout(location = 0) out vec4 gNormal;
layout(location = 1) out vec4 gAlbedo;
layout(location = 2) out vec4 gARM;
layout(location = 3) out vec4 gEmissive;

uniform sampler2D diffuseMap;
uniform sampler2D normalMap;
uniform sampler2D emissiveMap;
uniform sampler2D metallicMap;
uniform sampler2D roughnessMap;
uniform sampler2D aoMap; // with usePackedARM: R = AO, G = roughness, B = metallic

uniform bool useDiffuseMap;
uniform bool useNormalMap;
uniform bool useEmissiveMap;
uniform bool useMetallicMap;
uniform bool useRoughnessMap;
uniform bool useAOMap;
uniform bool usePackedARM;

uniform vec4 baseColorFactor; // linear RGBA
uniform vec3 emissiveFactor; // emissive colour x emissiveStrength
uniform float roughnessFactor;
uniform float metallicFactor;
uniform float aoFactor;
uniform float normalScale;
uniform vec4 uvTransform; // scale.xy, offset.xy
uniform int alphaMode; // 0 opaque, 1 mask, 2 dither
uniform float alphaCutoff;
uniform float opacity;
uniform bool useSpecularAA;
uniform float specularAAVariance; // Filament's defaults: 0.15
uniform float specularAAThreshold; // and 0.2

const float HALF_MAX = 65504.0;
const float bayer[16] = float[](0.0, 8.0, 2.0, 10.0, 12.0, 4.0, 14.0, 6.0, 3.0, 11.0, 1.0, 9.0, 15.0, 7.0, 13.0, 5.0);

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

vec3 safeNormalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    if (l2 > 1e-24 && isFinite(l2)) {
        return v * inversesqrt(l2);
    }
    return fallback;
}

// 4x4 ordered-dither threshold in (0, 1), for screen-door transparency
float bayer4(uvec2 px) {
    return (bayer[(px.y & 3u) * 4u + (px.x & 3u)] + 0.5) / 16.0;
}

void main() {
    vec2 uv = TexCoords * uvTransform.xy + uvTransform.zw;
    // every implicit-derivative tap comes before any discard
    vec4 base = baseColorFactor;
    if (useDiffuseMap) {
        base *= texture(diffuseMap, uv);
    }
    vec3 tnRaw = vec3(0.5, 0.5, 1.0);
    if (useNormalMap) {
        tnRaw = texture(normalMap, uv).xyz;
    }
    vec3 armTex = vec3(1.0);
    if (usePackedARM) {
        armTex = texture(aoMap, uv).rgb;
    } else {
        if (useAOMap) {
            armTex.x = texture(aoMap, uv).r;
        }
        if (useRoughnessMap) {
            armTex.y = texture(roughnessMap, uv).r;
        }
        if (useMetallicMap) {
            armTex.z = texture(metallicMap, uv).r;
        }
    }
    vec3 emissiveTex = vec3(1.0);
    if (useEmissiveMap) {
        emissiveTex = texture(emissiveMap, uv).rgb;
    }

    // two-sided surfaces shade back faces with the flipped normal
    float face = gl_FrontFacing ? 1.0 : -1.0;
    vec3 ng = safeNormalize(Normal, vec3(0.0, 1.0, 0.0)) * face;
    vec3 T = safeNormalize(Tangent - dot(Tangent, ng) * ng, vec3(1.0, 0.0, 0.0));
    vec3 B = cross(ng, T) * Handedness * face;
    vec3 N = ng;
    if (useNormalMap) {
        vec3 tn = tnRaw * 2.0 - 1.0;
        tn = vec3(tn.xy * normalScale, tn.z);
        N = safeNormalize(T * tn.x + B * tn.y + ng * tn.z, ng);
    }

    float ao = armTex.x * aoFactor;
    float roughness = clamp(armTex.y * roughnessFactor, 0.0, 1.0);
    float metallic = clamp(armTex.z * metallicFactor, 0.0, 1.0);

    if (useSpecularAA) {
        // Tokuyoshi and Kaplanyan 2019: widen alpha^2 by the screen-space variance of the normal
        vec3 du = dFdx(N);
        vec3 dv = dFdy(N);
        float variance = specularAAVariance * (dot(du, du) + dot(dv, dv));
        float kernel = min(2.0 * variance, specularAAThreshold);
        float a = roughness * roughness;
        roughness = sqrt(sqrt(clamp(a * a + kernel, 0.0, 1.0)));
    }

    if (alphaMode == 1 && base.a < alphaCutoff) {
        discard;
    }
    if (alphaMode == 2 && opacity < bayer4(uvec2(gl_FragCoord.xy))) {
        discard;
    }

    gNormal = vec4(N, 1.0);
    gAlbedo = vec4(clamp(base.rgb, vec3(0.0), vec3(1.0)), 1.0);
    gARM = vec4(clamp(ao, 0.0, 1.0), roughness, metallic, 1.0);
    gEmissive = vec4(sanitizeHdr(emissiveTex * emissiveFactor), 1.0);
}
