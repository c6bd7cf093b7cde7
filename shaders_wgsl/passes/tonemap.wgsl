// Tone mapping and display encoding: linear HDR in, display-encoded rgba8 out.
// The one place where display encoding happens (the target is rgba8unorm,
// not an sRGB format, so nothing encodes twice).

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/tonemap.wgsl"

override OPERATOR: u32 = TONEMAP_ACES;
override ENCODING: u32 = ENCODING_SRGB;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    var c = sanitize_hdr(textureLoad(t_hdr, vec2i(in.position.xy), 0).rgb);
#if BLOOM
    // the original adds the blurred bright image to the HDR colour before tone mapping
    c += sanitize_hdr(textureSampleLevel(t_bloom, smp_linear, in.uv, 0.0).rgb) * u_tonemap.bloom_strength;
#endif
    let mapped = tonemap(OPERATOR, c * u_tonemap.exposure);
    return vec4f(encode_display(ENCODING, mapped), 1.0);
}
