#version 300 es
// Shadow-map fragment stage (passes/shadow_depth.wgsl fs_main): alpha-tested
// casters discard like the G-buffer; point and spot maps (linearDepth) store
// the distance to the light over its range, so lookups compare distances.
// Directional cascades without alpha test need no fragment stage at all.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec3 RelPos;
in vec2 TexCoords;

uniform bool linearDepth;
uniform bool alphaTest;
uniform vec4 light; // camera-relative light position, 1 / range
uniform sampler2D diffuseMap;
uniform vec4 baseColorFactor;
uniform vec4 uvTransform;
uniform int alphaMode; // 1 mask, 2 dither
uniform float alphaCutoff;
uniform float opacity;

const float bayer[16] = float[](0.0, 8.0, 2.0, 10.0, 12.0, 4.0, 14.0, 6.0, 3.0, 11.0, 1.0, 9.0, 15.0, 7.0, 13.0, 5.0);

float bayer4(uvec2 px) {
    return (bayer[(px.y & 3u) * 4u + (px.x & 3u)] + 0.5) / 16.0;
}

void main() {
    if (alphaTest) {
        vec2 uv = TexCoords * uvTransform.xy + uvTransform.zw;
        float alpha = texture(diffuseMap, uv).a * baseColorFactor.a;
        if (alphaMode == 1 && alpha < alphaCutoff) {
            discard;
        }
        if (alphaMode == 2 && opacity < bayer4(uvec2(gl_FragCoord.xy))) {
            discard;
        }
    }
    gl_FragDepth = linearDepth ? clamp(length(RelPos - light.xyz) * light.w, 0.0, 1.0) : gl_FragCoord.z;
}
