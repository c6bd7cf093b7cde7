#version 300 es
// The original's shadow-map vertex shader: casters into the light's clip
// space. GLSL ES 3.00 reference for passes/shadow_depth.wgsl vs_main; the
// instance matrix comes as four vec4 columns (see gbuffer.vert for why).

layout(location = 0) in vec3 aPos;
layout(location = 2) in vec2 aTexCoords;
layout(location = 5) in vec4 aInstance0;
layout(location = 6) in vec4 aInstance1;
layout(location = 7) in vec4 aInstance2;
layout(location = 8) in vec4 aInstance3;

uniform mat4 lightSpaceMatrix; // camera-relative world -> the light view's clip space

out vec3 RelPos;
out vec2 TexCoords;

void main() {
    vec4 worldPos = mat4(aInstance0, aInstance1, aInstance2, aInstance3) * vec4(aPos, 1.0);
    RelPos = worldPos.xyz;
    TexCoords = aTexCoords;
    gl_Position = lightSpaceMatrix * worldPos;
}
