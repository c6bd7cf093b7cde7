#version 300 es
// The original's screen-quad filters (grayscale, inverse, sharpen) on the
// display-encoded image. GLSL ES 3.00 reference for passes/post.wgsl:
// texel fetches clamped to the image, the output clamped to [0, 1].
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D screenTexture;
uniform int filterMode; // 1 grayscale, 2 inverse, 3 sharpen; anything else copies

vec3 fetchClamped(ivec2 px) {
    ivec2 size = textureSize(screenTexture, 0);
    return texelFetch(screenTexture, clamp(px, ivec2(0), size - 1), 0).rgb;
}

void main() {
    ivec2 px = ivec2(gl_FragCoord.xy);
    vec3 c = fetchClamped(px);
    vec3 o = c;
    if (filterMode == 1) {
        // LearnOpenGL's weighted grayscale
        o = vec3(dot(c, vec3(0.2126, 0.7152, 0.0722)));
    } else if (filterMode == 2) {
        o = vec3(1.0) - c;
    } else if (filterMode == 3) {
        // LearnOpenGL's sharpen kernel [-1 -1 -1; -1 9 -1; -1 -1 -1], one texel apart
        vec3 sum = 9.0 * c;
        for (int y = -1; y <= 1; ++y) {
            for (int x = -1; x <= 1; ++x) {
                if (x != 0 || y != 0) {
                    sum -= fetchClamped(px + ivec2(x, y));
                }
            }
        }
        o = sum;
    }
    FragColor = vec4(clamp(o, vec3(0.0), vec3(1.0)), 1.0);
}
