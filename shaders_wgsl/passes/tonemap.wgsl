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
    let hdr = textureLoad(t_hdr, vec2i(in.position.xy), 0);
    var c = sanitize_hdr(hdr.rgb);
#if UNLIT
    let authored = c;
#endif
#if BLOOM
    // the original adds the blurred bright image to the HDR colour before tone mapping
    c += sanitize_hdr(textureSampleLevel(t_bloom, smp_linear, in.uv, 0.0).rgb) * u_tonemap.bloom_strength;
#endif
    let mapped = tonemap(OPERATOR, c * u_tonemap.exposure);
    var out = encode_display(ENCODING, mapped);
#if UNLIT
    // Unlit materials (KHR_materials_unlit, MTL illum 0) show their colour exactly as authored, display-encoded
    // only (the Khronos sample viewer: linearTosRGB(baseColor)): the lighting pass writes alpha 0 there, and a
    // blended surface over one adds its coverage. Compiled only for frames that draw an unlit material.
    out = mix(encode_display(ENCODING, clamp(authored, vec3f(0.0), vec3f(1.0))), out, clamp(finite_or(hdr.a, 1.0), 0.0, 1.0));
#endif
    return vec4f(out, 1.0);
}
