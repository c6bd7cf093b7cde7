#version 300 es
// The geometry-pass vertex shader of a skinned and morphed mesh: GLSL ES 3.00 reference for the deformed variant of
// passes/gbuffer.wgsl vs_main (common/deform.wgsl), in the form WebGL 2 renderers use. ES 3.00 has no storage
// buffers, so the joint matrices are a uniform array and the morph deltas a float texture read with texelFetch at
// texel (t * N + v) * 3 + a (a: 0 position, 1 normal, 2 tangent), with every target's weight in a uniform array
// (the WGSL port keeps only the non-zero weights, with their target indices, in a storage buffer).
// The glTF order: morph targets first (A + sum w_t dA_t), then the skin (sum w_i M_i); the skin matrix is folded into
// the instance matrix, and the normal goes through the inverse transpose (the cofactor) of that product.
// Flat-normal morphed primitives (faces rebuilt from their corners) are not mirrored here.

layout(location = 0) in vec3 aPos;
layout(location = 1) in vec3 aNormal;
layout(location = 2) in vec2 aTexCoords;
layout(location = 3) in vec3 aTangent;
layout(location = 4) in vec3 aBitangent;
layout(location = 5) in vec4 aInstance0;
layout(location = 6) in vec4 aInstance1;
layout(location = 7) in vec4 aInstance2;
layout(location = 8) in vec4 aInstance3;
layout(location = 12) in uvec4 aJoints0; // JOINTS_0 (uint16x4)
layout(location = 13) in vec4 aWeights0; // WEIGHTS_0 (unorm16x4)
layout(location = 14) in uvec4 aJoints1; // JOINTS_1
layout(location = 15) in vec4 aWeights1; // WEIGHTS_1

const int MAX_JOINTS = 64;
const int MAX_TARGETS = 16;
const int MORPH_TEXTURE_WIDTH = 256;

uniform mat4 viewProj; // camera-relative world -> clip (reversed Z)
uniform bool useSkin;
uniform mat4 jointMatrices[MAX_JOINTS]; // joint world x inverse bind, model space
uniform int morphTargetCount; // 0: not morphed
uniform float morphWeights[MAX_TARGETS];
uniform int morphVertexCount; // N: vertices of the primitive
uniform int vertexBase; // the primitive's first vertex in the vertex buffer
uniform highp sampler2D morphDeltas;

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

mat3 normalMatrix(mat4 m) {
    vec3 a = m[0].xyz;
    vec3 b = m[1].xyz;
    vec3 c = m[2].xyz;
    mat3 cof = mat3(cross(b, c), cross(c, a), cross(a, b));
    float det = dot(a, cof[0]);
    return cof * (det < 0.0 ? -1.0 : 1.0);
}

vec3 morphDelta(int v, int slot) {
    vec3 s = vec3(0.0);
    for (int t = 0; t < MAX_TARGETS; t++) {
        if (t >= morphTargetCount) {
            break;
        }
        int i = (t * morphVertexCount + v) * 3 + slot;
        s += morphWeights[t] * texelFetch(morphDeltas, ivec2(i % MORPH_TEXTURE_WIDTH, i / MORPH_TEXTURE_WIDTH), 0).xyz;
    }
    return s;
}

mat4 skinMatrix() {
    if (!useSkin) {
        return mat4(1.0);
    }
    return aWeights0.x * jointMatrices[aJoints0.x] + aWeights0.y * jointMatrices[aJoints0.y]
         + aWeights0.z * jointMatrices[aJoints0.z] + aWeights0.w * jointMatrices[aJoints0.w]
         + aWeights1.x * jointMatrices[aJoints1.x] + aWeights1.y * jointMatrices[aJoints1.y]
         + aWeights1.z * jointMatrices[aJoints1.z] + aWeights1.w * jointMatrices[aJoints1.w];
}

void main() {
    int v = gl_VertexID - vertexBase;
    vec3 pos = aPos + morphDelta(v, 0);
    vec3 nrm = aNormal + morphDelta(v, 1);
    vec3 tan = aTangent + morphDelta(v, 2);
    mat4 finalModel = mat4(aInstance0, aInstance1, aInstance2, aInstance3) * skinMatrix();
    vec4 worldPos = finalModel * vec4(pos, 1.0);
    vec3 N = safeNormalize(normalMatrix(finalModel) * nrm, vec3(0.0, 1.0, 0.0));
    vec3 T = (finalModel * vec4(tan, 0.0)).xyz;
    T = safeNormalize(T - dot(T, N) * N, vec3(1.0, 0.0, 0.0));
    float detSign = dot(finalModel[0].xyz, cross(finalModel[1].xyz, finalModel[2].xyz)) < 0.0 ? -1.0 : 1.0;
    float uvSign = dot(cross(aNormal, aTangent), aBitangent) < 0.0 ? -1.0 : 1.0;
    Normal = N;
    Tangent = T;
    TexCoords = aTexCoords;
    Handedness = uvSign * detSign;
    gl_Position = viewProj * worldPos;
}
