// The original's bloom blur: separable 9-tap Gaussian (LearnOpenGL weights),
// horizontal and vertical passes alternating, ping-pong. One pass per draw;
// HORIZONTAL picks the direction.
// Taps are u_blur.spacing source texels apart (the render scale), so the blur
// has the same size in output pixels at any render scale.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

override HORIZONTAL: bool = true;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    var w = array<f32, 5>(0.227027, 0.1945946, 0.1216216, 0.054054, 0.016216);
    let texel = u_blur.spacing / vec2f(textureDimensions(t_src));
    let dir = select(vec2f(0.0, texel.y), vec2f(texel.x, 0.0), HORIZONTAL);
    var c = sanitize_hdr(textureSampleLevel(t_src, smp_linear, in.uv, 0.0).rgb) * w[0];
    for (var i = 1; i < 5; i++) {
        let o = dir * f32(i);
        c += sanitize_hdr(textureSampleLevel(t_src, smp_linear, in.uv + o, 0.0).rgb) * w[i];
        c += sanitize_hdr(textureSampleLevel(t_src, smp_linear, in.uv - o, 0.0).rgb) * w[i];
    }
    return vec4f(c, 1.0);
}
