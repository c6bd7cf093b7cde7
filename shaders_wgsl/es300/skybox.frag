#version 300 es
// Skybox: the environment behind the geometry. The original drew a cube with
// the view's translation removed and GL_LEQUAL; here, as in passes/skybox.wgsl,
// a full-screen triangle at z = 0 (reversed-Z far plane) passes the
// greater-equal depth test only where no geometry was drawn, and the view ray
// is rebuilt from the inverse view-projection (camera-relative, so it has no
// translation either).
precision highp float;
precision highp int;
precision highp samplerCube;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform samplerCube skybox;
uniform mat4 invViewProj; // camera-relative world <- clip
uniform vec2 rotation; // cos, sin of the environment's rotation about +Y
uniform float skyboxIntensity;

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

vec3 safeNormalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    if (l2 > 1e-24 && isFinite(l2)) {
        return v * inversesqrt(l2);
    }
    return fallback;
}

vec3 envRotate(vec3 d, vec2 cs) {
    return vec3(cs.x * d.x + cs.y * d.z, d.y, -cs.y * d.x + cs.x * d.z);
}

void main() {
    vec4 h = invViewProj * vec4(TexCoords.x * 2.0 - 1.0, 1.0 - TexCoords.y * 2.0, 0.0, 1.0);
    vec3 ray = safeNormalize(h.xyz / h.w, vec3(0.0, 0.0, -1.0));
    vec3 c = textureLod(skybox, envRotate(ray, rotation), 0.0).rgb * skyboxIntensity;
    FragColor = vec4(sanitizeHdr(c), 1.0);
}
