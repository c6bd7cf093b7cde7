// The original's screen-quad filters, on the display-encoded image.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

override FILTER: u32 = POST_FILTER_GRAYSCALE;

fn fetch(px: vec2i) -> vec3f {
    let size = vec2i(textureDimensions(t_ldr));
    return textureLoad(t_ldr, clamp(px, vec2i(0), size - 1), 0).rgb;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let px = vec2i(in.position.xy);
    let c = fetch(px);
    var o = c;
    if (FILTER == POST_FILTER_GRAYSCALE) {
        // LearnOpenGL's weighted grayscale
        o = vec3f(dot(c, vec3f(0.2126, 0.7152, 0.0722)));
    } else if (FILTER == POST_FILTER_INVERSE) {
        o = vec3f(1.0) - c;
    } else if (FILTER == POST_FILTER_SHARPEN) {
        // LearnOpenGL's sharpen kernel [-1 -1 -1; -1 9 -1; -1 -1 -1], one texel apart, edges clamped
        var sum = 9.0 * c;
        for (var y = -1; y <= 1; y++) {
            for (var x = -1; x <= 1; x++) {
                if (x != 0 || y != 0) {
                    sum -= fetch(px + vec2i(x, y));
                }
            }
        }
        o = sum;
    }
    return vec4f(clamp(o, vec3f(0.0), vec3f(1.0)), 1.0);
}
