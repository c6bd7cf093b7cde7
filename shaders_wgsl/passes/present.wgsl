// Present: copy the renderer's LDR frame to the window's swapchain texture and
// composite the HUD over it. The frame (rgba8unorm) is already display-encoded
// by the tone mapper, so on a non-sRGB swapchain this is an exact copy. Where a
// surface offers only -srgb (or float, linear) formats, DECODE_SRGB undoes the
// encoding the hardware applies on write, so the window shows the renderer's
// values either way. The frame is read with textureLoad (no filtering): equal
// sizes copy texel for texel; a frame of another size (one frame during a
// resize) is scaled nearest-neighbour. t_hud is premultiplied RGBA.

#include "common/fullscreen.wgsl"

// IEC 61966-2-1 sRGB decoding, the inverse of encode_srgb in common/tonemap.wgsl.
fn decode_srgb(c: vec3f) -> vec3f {
    let x = clamp(c, vec3f(0.0), vec3f(1.0));
    let lo = x / 12.92;
    let hi = pow((x + 0.055) / 1.055, vec3f(2.4));
    return select(hi, lo, x <= vec3f(0.04045));
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let pixel = floor(in.position.xy);
    let src = vec2f(textureDimensions(t_frame));
    let texel = clamp(floor((pixel + 0.5) * src / u_present.target_size), vec2f(0.0), src - 1.0);
    var c = textureLoad(t_frame, vec2i(texel), 0).rgb;
    let q = pixel - u_present.hud_pos;
    if (all(q >= vec2f(0.0)) && all(q < u_present.hud_size)) {
        let h = textureLoad(t_hud, vec2i(q), 0);
        c = h.rgb + c * (1.0 - h.a);  // "over" with premultiplied alpha, in display space like any UI
    }
#if DECODE_SRGB
    c = decode_srgb(c);
#endif
    return vec4f(c, 1.0);
}
