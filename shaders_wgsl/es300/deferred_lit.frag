#version 300 es
// The original's deferred_lit.frag: every visible pixel shaded once from the
// G-buffer, Blinn-Phong or Cook-Torrance PBR, ambient (constant or split-sum
// IBL) times SSAO, emission added, and the bright-pass second target.
// GLSL ES 3.00 reference for passes/lighting.wgsl with common/brdf.wgsl,
// lights.wgsl, camera.wgsl, ibl.wgsl, envmap.wgsl and the directional part of
// shadow.wgsl: the same clamps, the cancelled V_SmithSchlick, the Lagrange
// (Filament) form of D_GGX.
//
// Differences in structure, not in maths: every light is looped over, in
// index order (the WGSL walks the directional and shadowed lights, then the
// set bits of its screen tile's light mask, culled conservatively on the GPU
// by passes/light_tiles.wgsl: a culled light contributes exactly 0 here, and
// the order, hence the float sum, is the same); feature variants are
// uniforms here, #if flags and override constants there. Point and spot shadows are
// not part of this file: they need cube-map arrays, which ES 3.00 lacks (the
// original had only the directional shadow map).
precision highp float;
precision highp int;
precision highp sampler2D;
precision highp samplerCube;
precision highp sampler2DArrayShadow;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;
layout(location = 1) out vec4 BrightColor;

uniform sampler2D gDepth; // reversed-Z depth, read as a float texture
uniform sampler2D gNormal;
uniform sampler2D gAlbedo;
uniform sampler2D gARM;
uniform sampler2D gEmissive;
uniform sampler2D ssao; // R: AO, G: view depth
uniform samplerCube irradianceMap;
uniform samplerCube prefilterMap;
uniform sampler2D brdfLUT;
uniform sampler2DArrayShadow shadowMap; // cascades; linear comparison (a bilinear 2x2 PCF per tap)
uniform sampler2DArrayShadow shadowMapHard; // the same cascades, nearest comparison

struct Light {
    vec4 positionRange; // camera-relative position, 1 / range (0: directional)
    vec4 directionKind; // unit direction the light travels, kind (0 directional, 1 point, 2 spot)
    vec4 colorShadow; // rgb = colour x intensity, w = shadow slot (-1: none)
    vec4 spot; // cos(outer), 1 / (cos(inner) - cos(outer))
};
const int MAX_LIGHTS = 32;
uniform Light lights[MAX_LIGHTS];
uniform int lightCount;
uniform int directionalCount;

uniform mat4 invViewProj; // camera-relative world <- clip
uniform mat4 view; // rotation only
uniform vec4 viewport; // width, height, 1 / width, 1 / height
uniform vec3 ambient; // constant ambient radiance when there is no IBL
uniform int lightingModel; // 0 Cook-Torrance PBR, 1 Blinn-Phong
uniform bool useEmissive;
uniform bool useSSAO;
uniform bool halfResAO; // SSAO at half resolution: joint bilateral upsampling
uniform bool useIBL;
uniform bool multiscatter;
uniform vec4 iblParams; // cos, sin of the environment rotation, intensity, prefilter max mip
uniform float bloomThreshold;
uniform bool useShadows; // the directional cascades, light 0
uniform int shadowFilter; // 0 hard, 1 3x3 PCF, 2 16-tap rotated Poisson (the original's)
uniform mat4 cascadeMatrices[4]; // camera-relative world -> cascade clip
uniform vec4 cascadeInfo[4]; // texel (world), depth range (world), split end (view distance), 0
uniform vec4 shadowParams; // bias (texels), normal bias (texels), Poisson radius (texels), cascade blend
uniform int cascadeCount;
uniform float shadowMapSize;

const float PI = 3.14159265358979;
const float TWO_PI = 6.28318530717959;
const float INV_PI = 0.31830988618379;
const float HALF_MAX = 65504.0;
const float MIN_ROUGHNESS = 0.045;
const float MIN_N_DOT_V = 1e-4;
const float MIN_LIGHT_DIST2 = 1e-4;

// -- common/math.wgsl ---------------------------------------------------------
bool isFinite(float x) {
    return (floatBitsToUint(x) & 0x7f800000u) != 0x7f800000u;
}

float finiteOr(float x, float fallback) {
    return isFinite(x) ? x : fallback;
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

float luminance(vec3 c) {
    return dot(c, vec3(0.2126, 0.7152, 0.0722));
}

// the original's rand() (Khronos forum one-liner)
float rand(vec2 co) {
    return fract(sin(dot(co, vec2(12.9898, 78.233))) * 43758.5453);
}

// -- common/brdf.wgsl -----------------------------------------------------------
float clampRoughness(float r) {
    return clamp(finiteOr(r, 1.0), MIN_ROUGHNESS, 1.0);
}

// Walter et al. 2007 GGX NDF with 1 - (n.h)^2 passed in as |n x h|^2 (Filament's D_GGX form)
float D_GGX(float NdotH, float oneMinusNdotH2, float alpha2) {
    float d = NdotH * NdotH * alpha2 + oneMinusNdotH2;
    return alpha2 / (PI * d * d);
}

// Karis 2013: Schlick-GGX k for analytic lights, (r + 1)^2 / 8
float kDirect(float roughness) {
    float r1 = roughness + 1.0;
    return r1 * r1 * 0.125;
}

// Smith-Schlick G / (4 n.v n.l) with the n.v n.l factors cancelled (Hammon 2017)
float V_SmithSchlick(float NdotV, float NdotL, float k) {
    return 0.25 / ((NdotV * (1.0 - k) + k) * (NdotL * (1.0 - k) + k));
}

// Schlick 1994 Fresnel
vec3 fresnelSchlick(float cosTheta, vec3 F0) {
    float m = clamp(1.0 - cosTheta, 0.0, 1.0);
    float m2 = m * m;
    return F0 + (1.0 - F0) * (m2 * m2 * m);
}

// Lagarde 2011, Schlick Fresnel with roughness (ambient kS)
vec3 fresnelSchlickRoughness(float cosTheta, vec3 F0, float roughness) {
    float m = clamp(1.0 - cosTheta, 0.0, 1.0);
    float m2 = m * m;
    return F0 + (max(vec3(1.0 - roughness), F0) - F0) * (m2 * m2 * m);
}

struct BrdfSurface {
    vec3 n;
    vec3 v;
    float NdotV;
    vec3 diffuse; // albedo (1 - metallic) / pi
    vec3 F0;
    float alpha2; // roughness^4
    float k;
    float shininess; // Blinn-Phong exponent
};

BrdfSurface brdfSurface(vec3 n, vec3 v, vec3 albedo, float roughnessIn, float metallic) {
    float roughness = clampRoughness(roughnessIn);
    float alpha = roughness * roughness;
    BrdfSurface s;
    s.n = n;
    s.v = v;
    s.NdotV = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    s.diffuse = albedo * (1.0 - metallic) * INV_PI;
    s.F0 = mix(vec3(0.04), albedo, metallic);
    s.alpha2 = alpha * alpha;
    s.k = kDirect(roughness);
    s.shininess = clamp(2.0 / s.alpha2 - 2.0, 1.0, 8192.0);
    return s;
}

// Cook and Torrance 1982 as LearnOpenGL: (kD c / pi + D F G / (4 n.v n.l)) n.l, kD = (1 - F)(1 - metallic)
vec3 evalCookTorrance(BrdfSurface s, vec3 L) {
    float NdotL = clamp(dot(s.n, L), 0.0, 1.0);
    if (NdotL <= 0.0) {
        return vec3(0.0);
    }
    vec3 H = safeNormalize(s.v + L, s.n);
    float NdotH = clamp(dot(s.n, H), 0.0, 1.0);
    float HdotV = clamp(dot(H, s.v), 0.0, 1.0);
    vec3 F = fresnelSchlick(HdotV, s.F0);
    // |n x h|^2 = 1 - (n.h)^2 above the horizon only (D stays at D(0) for h below it)
    vec3 NxH = cross(s.n, H);
    float oneMinusNdotH2 = NdotH > 0.0 ? dot(NxH, NxH) : 1.0;
    float D = D_GGX(NdotH, oneMinusNdotH2, s.alpha2);
    float Vis = V_SmithSchlick(s.NdotV, NdotL, s.k);
    return ((vec3(1.0) - F) * s.diffuse + D * Vis * F) * NdotL;
}

// Blinn 1977, energy-normalised with (s + 8) / (8 pi); s = 2 / alpha^2 - 2 (Walter et al. 2007)
vec3 evalBlinnPhong(BrdfSurface s, vec3 L) {
    float NdotL = clamp(dot(s.n, L), 0.0, 1.0);
    if (NdotL <= 0.0) {
        return vec3(0.0);
    }
    vec3 H = safeNormalize(s.v + L, s.n);
    float NdotH = clamp(dot(s.n, H), 0.0, 1.0);
    vec3 spec = s.F0 * ((s.shininess + 8.0) * (0.125 * INV_PI)) * pow(NdotH, s.shininess);
    return (s.diffuse + spec) * NdotL;
}

vec3 surfaceBrdf(BrdfSurface b, vec3 L) {
    if (lightingModel == 1) {
        return evalBlinnPhong(b, L);
    }
    return evalCookTorrance(b, L);
}

// -- common/lights.wgsl -------------------------------------------------------------
// Karis 2013: inverse square with the window (saturate(1 - (d/r)^4))^2
float distanceAttenuation(float d2, float invRange) {
    float x = d2 * invRange * invRange;
    float w = clamp(1.0 - x * x, 0.0, 1.0);
    return (w * w) / max(d2, MIN_LIGHT_DIST2);
}

// Filament's smooth spot cone: t = saturate((cos a - cos outer) / (cos inner - cos outer)), t^2
float spotAttenuation(float cosAngle, float cosOuter, float invCosSpan) {
    float t = clamp((cosAngle - cosOuter) * invCosSpan, 0.0, 1.0);
    return t * t;
}

vec3 lightContribution(int i, vec3 p, BrdfSurface b) {
    vec4 posRange = lights[i].positionRange;
    if (posRange.w == 0.0) {
        return surfaceBrdf(b, -lights[i].directionKind.xyz) * lights[i].colorShadow.rgb;
    }
    vec3 toLight = posRange.xyz - p;
    float d2 = dot(toLight, toLight);
    float atten = distanceAttenuation(d2, posRange.w);
    if (atten <= 0.0) {
        return vec3(0.0);
    }
    vec3 L = toLight * inversesqrt(max(d2, 1e-30));
    vec4 dirKind = lights[i].directionKind;
    if (dirKind.w == 2.0) {
        atten *= spotAttenuation(dot(-L, dirKind.xyz), lights[i].spot.x, lights[i].spot.y);
        if (atten <= 0.0) {
            return vec3(0.0);
        }
    }
    return surfaceBrdf(b, L) * (lights[i].colorShadow.rgb * atten);
}

// -- common/shadow.wgsl, directional cascades ------------------------------------
const vec2 poissonDisk[16] = vec2[](
    vec2(-0.94201624, -0.39906216), vec2(0.94558609, -0.76890725), vec2(-0.094184101, -0.92938870), vec2(0.34495938, 0.29387760),
    vec2(-0.91588581, 0.45771432), vec2(-0.81544232, -0.87912464), vec2(-0.38277543, 0.27676845), vec2(0.97484398, 0.75648379),
    vec2(0.44323325, -0.97511554), vec2(0.53742981, -0.47373420), vec2(-0.26496911, -0.41893023), vec2(0.79197514, 0.19090188),
    vec2(-0.24188840, 0.99706507), vec2(-0.81409955, 0.91437590), vec2(0.19984126, 0.78641367), vec2(0.14383161, -0.14100790));

float filterReach() {
    if (shadowFilter == 1) {
        return 1.0; // four bilinear taps over 3x3 texels
    }
    if (shadowFilter == 2) {
        return shadowParams.z;
    }
    return 0.0;
}

// normal-offset bias (Holbert 2011), in texels: the setting plus the filter's reach
vec3 normalOffset(vec3 n, vec3 L, float texel, float reach) {
    float NdotL = clamp(dot(n, L), 0.0, 1.0);
    return n * ((shadowParams.y + reach) * texel * sqrt(1.0 - NdotL * NdotL));
}

// one comparison at mip 0 (textureGrad with zero gradients: ES 3.00 has no textureLod for array shadows)
float compareTap(bool hard, vec2 uv, float layer, float z) {
    if (hard) {
        return textureGrad(shadowMapHard, vec4(uv, layer, z), vec2(0.0), vec2(0.0));
    }
    return textureGrad(shadowMap, vec4(uv, layer, z), vec2(0.0), vec2(0.0));
}

float filter2DArray(vec2 uv, int layer, float z, vec2 texelUV, vec2 px) {
    float fl = float(layer);
    if (shadowFilter == 0) {
        return compareTap(true, uv, fl, z);
    }
    float sum = 0.0;
    if (shadowFilter == 1) {
        // 3x3 PCF as four bilinear comparison taps half a texel off centre (tent weights over 3x3 texels)
        vec2 h = 0.5 * texelUV;
        sum += compareTap(false, uv + vec2(-h.x, -h.y), fl, z);
        sum += compareTap(false, uv + vec2(h.x, -h.y), fl, z);
        sum += compareTap(false, uv + vec2(-h.x, h.y), fl, z);
        sum += compareTap(false, uv + vec2(h.x, h.y), fl, z);
        return sum * 0.25;
    }
    // the original: 16 Poisson taps rotated per pixel by a random angle, radius in texels,
    // each a nearest comparison (the original's GL_NEAREST shadow map)
    float angle = rand(px) * TWO_PI;
    float c = cos(angle);
    float s = sin(angle);
    vec2 radius = texelUV * shadowParams.z;
    for (int i = 0; i < 16; ++i) {
        vec2 o = vec2(c * poissonDisk[i].x - s * poissonDisk[i].y, s * poissonDisk[i].x + c * poissonDisk[i].y);
        sum += compareTap(true, uv + o * radius, fl, z);
    }
    return sum / 16.0;
}

float dirShadowCascade(int ci, vec3 p, vec3 n, vec3 L, vec2 px) {
    vec4 info = cascadeInfo[ci];
    vec4 c = cascadeMatrices[ci] * vec4(p + normalOffset(n, L, info.x, filterReach()), 1.0);
    vec2 uv = vec2(c.x * 0.5 + 0.5, 0.5 - c.y * 0.5);
    float z = c.z - shadowParams.x * info.x / info.y; // constant bias, in texels
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(1.0))) || z >= 1.0) {
        return 1.0; // outside the map
    }
    return filter2DArray(uv, ci, max(z, 0.0), vec2(1.0 / shadowMapSize), px);
}

// cascade by view distance, blended over the last shadowParams.w of each slice
float dirShadow(vec3 p, vec3 n, vec3 L, float viewDist, vec2 px) {
    int ci = 0;
    while (ci + 1 < cascadeCount && viewDist > cascadeInfo[ci].z) {
        ci++;
    }
    float vis = dirShadowCascade(ci, p, n, L, px);
    if (ci + 1 < cascadeCount) {
        float end = cascadeInfo[ci].z;
        float start = ci > 0 ? cascadeInfo[max(ci, 1) - 1].z : 0.0;
        float band = max((end - start) * shadowParams.w, 1e-4);
        float t = (viewDist - (end - band)) / band;
        if (t > 0.0) {
            vis = mix(vis, dirShadowCascade(ci + 1, p, n, L, px), clamp(t, 0.0, 1.0));
        }
    }
    return vis;
}

// -- lighting.wgsl: SSAO upsampling, ambient -----------------------------------------
float screenAO(vec2 px, float viewDepth) {
    if (!halfResAO) {
        return texelFetch(ssao, ivec2(px), 0).r;
    }
    ivec2 size = textureSize(ssao, 0);
    vec2 p = px * vec2(size) / viewport.xy - 0.5;
    ivec2 base = ivec2(floor(p));
    vec2 f = p - floor(p);
    float sum = 0.0;
    float wsum = 0.0;
    float nearest = 1.0;
    float nearestDz = 1e30;
    for (int j = 0; j < 2; ++j) {
        for (int i = 0; i < 2; ++i) {
            ivec2 q = clamp(base + ivec2(i, j), ivec2(0), size - 1);
            vec2 s = texelFetch(ssao, q, 0).rg;
            float wb = (i == 1 ? f.x : 1.0 - f.x) * (j == 1 ? f.y : 1.0 - f.y);
            float dz = abs(s.g - viewDepth) / max(viewDepth * 0.05, 1e-4);
            float w = wb * exp(-dz * dz);
            sum += s.r * w;
            wsum += w;
            if (abs(s.g - viewDepth) < nearestDz) {
                nearestDz = abs(s.g - viewDepth);
                nearest = s.r;
            }
        }
    }
    return wsum > 1e-3 ? sum / wsum : nearest;
}

vec3 envRotate(vec3 d, vec2 cs) {
    return vec3(cs.x * d.x + cs.y * d.z, d.y, -cs.y * d.x + cs.x * d.z);
}

// Split-sum IBL as common/ibl.wgsl (issue 15): specular prefiltered x (F0 A + B), read in a specular
// dominant direction (our fit, t = alpha^(0.541 + 3.669 n.v - 4.446 n.v alpha) for the F0 A share), at
// lod = r^(1 / 1.5) x max mip; diffuse (1 - F0)(1 - 0.0277 (1 - n.v)^2.52)(1 - metallic) albedo x irradiance;
// multiscatter: Fdez-Aguera 2019. The original's extra (1 - roughness) factor on the specular is not kept.
vec3 ambientIBL(vec3 n, vec3 v, vec3 albedo, float roughness, float metallic) {
    float NdotV = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    vec2 rot = iblParams.xy;
    float intensity = iblParams.z;
    vec2 ab = textureLod(brdfLUT, vec2(NdotV, roughness), 0.0).rg;
    vec3 F0 = mix(vec3(0.04), albedo, metallic);
    float alpha = roughness * roughness;
    float F0A = dot(F0, vec3(0.2126, 0.7152, 0.0722)) * ab.x;
    float tA = pow(alpha, 0.541 + 3.669 * NdotV - 4.446 * NdotV * alpha);
    float t = clamp(tA * F0A / max(F0A + ab.y, 1e-6), 0.0, 1.0);
    vec3 R = normalize(mix(reflect(-v, n), n, t));
    vec3 irradiance = textureLod(irradianceMap, envRotate(n, rot), 0.0).rgb * intensity;
    vec3 prefiltered = textureLod(prefilterMap, envRotate(R, rot), pow(roughness, 1.0 / 1.5) * iblParams.w).rgb * intensity;
    vec3 FssEss = F0 * ab.x + ab.y;
    vec3 diffuseColor = albedo * (1.0 - metallic);
    if (multiscatter) {
        float Ess = ab.x + ab.y;
        float Ems = 1.0 - Ess;
        vec3 Favg = F0 + (1.0 - F0) / 21.0;
        vec3 Fms = FssEss * Favg / (1.0 - Ems * Favg);
        vec3 kD = diffuseColor * (1.0 - FssEss - Fms * Ems);
        return FssEss * prefiltered + (Fms * Ems + kD) * irradiance;
    }
    vec3 kD = (1.0 - F0) * (1.0 - 0.0277 * pow(1.0 - NdotV, 2.52)) * (1.0 - metallic);
    return kD * albedo * irradiance + FssEss * prefiltered;
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    float depth = texelFetch(gDepth, px, 0).r;
    vec2 uv = gl_FragCoord.xy * viewport.zw;
    vec4 h = invViewProj * vec4(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0, depth, 1.0);
    vec3 fragPos = h.xyz / h.w; // camera-relative: the camera is at the origin
    vec3 N = safeNormalize(texelFetch(gNormal, px, 0).xyz, vec3(0.0, 1.0, 0.0));
    vec3 V = safeNormalize(-fragPos, N);
    vec3 albedo = clamp(texelFetch(gAlbedo, px, 0).rgb, vec3(0.0), vec3(1.0));
    vec4 arm = texelFetch(gARM, px, 0);
    float ao = clamp(finiteOr(arm.r, 1.0), 0.0, 1.0);
    float roughness = clampRoughness(arm.g);
    float metallic = clamp(finiteOr(arm.b, 0.0), 0.0, 1.0);

    BrdfSurface bs = brdfSurface(N, V, albedo, roughness, metallic);
    float viewDist = -(view * vec4(fragPos, 0.0)).z;
    vec3 Lo = vec3(0.0);
    for (int i = 0; i < lightCount; ++i) {
        Lo += lightContribution(i, fragPos, bs);
    }
    if (useShadows && directionalCount > 0 && lights[0].colorShadow.w >= 0.0) {
        vec3 sunL = -lights[0].directionKind.xyz;
        if (dot(N, sunL) > 0.0) {
            vec3 sun = lightContribution(0, fragPos, bs);
            Lo -= sun * (1.0 - dirShadow(fragPos, N, sunL, viewDist, gl_FragCoord.xy));
        }
    }

    vec3 ambientLight = useIBL ? ambientIBL(N, V, albedo, roughness, metallic) * ao : ambient * albedo * ao;
    if (useSSAO) {
        ambientLight *= screenAO(gl_FragCoord.xy, viewDist);
    }
    vec3 result = Lo + ambientLight;
    if (useEmissive) {
        result += texelFetch(gEmissive, px, 0).rgb; // emission: no light, no shadow
    }
    vec3 outColor = sanitizeHdr(result);
    FragColor = vec4(outColor, 1.0);
    BrightColor = luminance(outColor) > bloomThreshold ? vec4(outColor, 1.0) : vec4(0.0, 0.0, 0.0, 1.0);
}
