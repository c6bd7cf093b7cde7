#version 300 es
// The original's geometry-pass vertex shader: the TBN in the vertex stage,
// normal by the inverse transpose, Gram-Schmidt for the tangent. GLSL ES 3.00
// reference for passes/gbuffer.wgsl vs_main and common/vertex.wgsl.
//
// The instance matrix arrives as four vec4 columns (locations 5-8, the
// original's layout): the original declared `in mat4 aInstanceMatrix`, which
// glslang accepts but naga does not (entry-point inputs must be scalars or
// vectors), so the columns are assembled here.

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aTexCoords;
layout(location = 3) in vec3 aTangent;
layout(location = 4) in vec3 aBitangent;
layout(location = 5) in vec4 aInstance0;
layout(location = 6) in vec4 aInstance1;
layout(location = 7) in vec4 aInstance2;
layout(location = 8) in vec4 aInstance3;

uniform mat4 viewProj; // camera-relative world -> clip (reversed Z)
uniform mat4 model;
uniform bool useInstancing;

out vec3 Normal;
out vec3 Tangent;
out vec2 TexCoords;
out float Handedness;

vec3 safeNormalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    if (l2 > 1e-24 && (floatBitsToUint(l2) & 0x7f800000u) != 0x7f800000u) {
        return v * inversesqrt(l2);
    }
    return fallback;
}

// The inverse transpose of the upper 3x3 up to 1/det: the cofactor matrix, with the sign of the determinant kept
mat3 normalMatrix(mat4 m) {
    vec3 a = m[0].xyz;
    vec3 b = m[1].xyz;
    vec3 c = m[2].xyz;
    mat3 cof = mat3(cross(b, c), cross(c, a), cross(a, b));
    float det = dot(a, cof[0]);
    return cof * (det < 0.0 ? -1.0 : 1.0);
}

void main() {
    mat4 finalModel = useInstancing ? mat4(aInstance0, aInstance1, aInstance2, aInstance3) : model;
    vec4 worldPos = finalModel * vec4(aPos, 1.0);
    vec3 N = safeNormalize(normalMatrix(finalModel) * aNormal, vec3(0.0, 1.0, 0.0));
    vec3 T = (finalModel * vec4(aTangent, 0.0)).xyz;
    T = safeNormalize(T - dot(T, N) * N, vec3(1.0, 0.0, 0.0));
    float detSign = dot(finalModel[0].xyz, cross(finalModel[1].xyz, finalModel[2].xyz)) < 0.0 ? -1.0 : 1.0;
    float uvSign = dot(cross(aNormal, aTangent), aBitangent) < 0.0 ? -1.0 : 1.0;
    Normal = N;
    Tangent = T;
    TexCoords = aTexCoords;
    Handedness = uvSign * detSign;
    gl_Position = viewProj * worldPos;
}
