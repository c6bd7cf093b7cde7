#version 300 es
// Resampling from the render resolution to the output resolution (the
// original rendered at window size only). GLSL ES 3.00 reference for
// passes/resolve.wgsl:
//   mode 0, tent: downsample by any factor s >= 1, a separable tent of radius
//     s source pixels, normalised by its weights (s = 2: [1 3 3 1] / 8);
//   mode 1, Catmull-Rom: upsample with the bicubic Catmull-Rom spline in five
//     bilinear taps (Pettineo, "Bicubic Filtering in Fewer Taps", 2016: per
//     axis the middle two weights folded into one bilinear fetch, the four
//     corner fetches of the 3x3 dropped, normalised by the remaining weights);
//   mode 2, half: exactly 2x down, the same [1 3 3 1] / 8 filter as four
//     bilinear fetches 0.75 source texels off the centre.
precision highp float;
precision highp int;
precision highp sampler2D;

in vec2 TexCoords;
layout(location = 0) out vec4 FragColor;

uniform sampler2D source; // linear filtering, clamp to edge
uniform int mode;
uniform vec2 scale; // source pixels per output pixel
uniform bool display; // an 8-bit display image: clamp to [0, 1]; else HDR: sanitise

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

float tent(float d, float r) {
    return max(0.0, 1.0 - abs(d) / r);
}

// the four Catmull-Rom weights for a sample at fraction f past the texel centre left of it
void catmullRom(float f, out float w0, out float w1, out float w2, out float w3) {
    float f2 = f * f;
    float f3 = f2 * f;
    w0 = -0.5 * f3 + f2 - 0.5 * f;
    w1 = 1.5 * f3 - 2.5 * f2 + 1.0;
    w2 = -1.5 * f3 + 2.0 * f2 + 0.5 * f;
    w3 = 0.5 * f3 - 0.5 * f2;
}

void main() {
    ivec2 srcSize = textureSize(source, 0);
    vec2 size = vec2(srcSize);
    vec2 center = gl_FragCoord.xy * scale; // this output pixel's centre in source pixels
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    if (mode == 2) {
        vec2 uv = center / size;
        vec2 o = 0.75 / size;
        acc = textureLod(source, uv + vec2(-o.x, -o.y), 0.0) + textureLod(source, uv + vec2(o.x, -o.y), 0.0)
            + textureLod(source, uv + vec2(-o.x, o.y), 0.0) + textureLod(source, uv + vec2(o.x, o.y), 0.0);
        wsum = 4.0;
    } else if (mode == 0) {
        vec2 r = max(scale, vec2(1.0));
        ivec2 lo = ivec2(floor(center - r));
        ivec2 hi = ivec2(ceil(center + r));
        for (int y = lo.y; y <= hi.y; ++y) {
            float wy = tent(float(y) + 0.5 - center.y, r.y);
            for (int x = lo.x; x <= hi.x; ++x) {
                float w = tent(float(x) + 0.5 - center.x, r.x) * wy;
                if (w > 0.0) {
                    acc += texelFetch(source, clamp(ivec2(x, y), ivec2(0), srcSize - 1), 0) * w;
                    wsum += w;
                }
            }
        }
    } else {
        vec2 tc = floor(center - 0.5) + 0.5;
        vec2 f = center - tc;
        vec2 w0, w1, w2, w3;
        catmullRom(f.x, w0.x, w1.x, w2.x, w3.x);
        catmullRom(f.y, w0.y, w1.y, w2.y, w3.y);
        vec2 w12 = w1 + w2;
        vec2 t0 = (tc - 1.0) / size;
        vec2 t12 = (tc + w2 / w12) / size;
        vec2 t3 = (tc + 2.0) / size;
        // the cross of the 3x3 folded taps: top, left, centre, right, bottom
        acc += textureLod(source, vec2(t12.x, t0.y), 0.0) * (w12.x * w0.y);
        acc += textureLod(source, vec2(t0.x, t12.y), 0.0) * (w0.x * w12.y);
        acc += textureLod(source, vec2(t12.x, t12.y), 0.0) * (w12.x * w12.y);
        acc += textureLod(source, vec2(t3.x, t12.y), 0.0) * (w3.x * w12.y);
        acc += textureLod(source, vec2(t12.x, t3.y), 0.0) * (w12.x * w3.y);
        wsum = w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    }
    vec4 o = acc / max(wsum, 1e-6);
    FragColor = display ? clamp(o, vec4(0.0), vec4(1.0)) : vec4(sanitizeHdr(o.rgb), 1.0);
}
