// Resampling from the render resolution to the output resolution.
//   RESOLVE_TENT: downsample by any factor s >= 1 with a separable tent filter of
//           radius s source pixels (SSAA resolve; s = 2 is a [1 3 3 1]/8
//           quadratic B-spline over 4x4 source pixels).
//   RESOLVE_HALF: downsample by exactly 2: the same [1 3 3 1]/8 filter as four
//           bilinear taps 0.75 source texels off centre (4 fetches, not 16).
//   RESOLVE_CATMULL_ROM: upsample (s < 1) with Catmull-Rom bicubic in five bilinear taps
//           (Jimenez 2016 / Pettineo's "Bicubic filtering in fewer taps": the
//           separable weights folded into bilinear fetches, corners dropped).

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

override MODE: u32 = RESOLVE_TENT;

fn load_clamped(p: vec2i) -> vec4f {
    let size = vec2i(textureDimensions(t_src));
    return textureLoad(t_src, clamp(p, vec2i(0), size - 1), 0);
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let src_size = vec2f(textureDimensions(t_src));
    let scale = u_resolve.scale; // source pixels per output pixel
    let center = in.position.xy * scale; // output pixel centre in source pixel units
    var acc = vec4f(0.0);
    var wsum = 0.0;
    if (MODE == RESOLVE_HALF) {
        let o = 0.75 / src_size;
        let uv = in.position.xy / vec2f(textureDimensions(t_src)) * scale;
        acc = textureSampleLevel(t_src, smp_linear, uv + vec2f(-o.x, -o.y), 0.0) + textureSampleLevel(t_src, smp_linear, uv + vec2f(o.x, -o.y), 0.0)
            + textureSampleLevel(t_src, smp_linear, uv + vec2f(-o.x, o.y), 0.0) + textureSampleLevel(t_src, smp_linear, uv + vec2f(o.x, o.y), 0.0);
        wsum = 4.0;
    } else if (MODE == RESOLVE_TENT) {
        let r = max(scale, vec2f(1.0));
        let lo = vec2i(floor(center - r));
        let hi = vec2i(ceil(center + r));
        for (var y = lo.y; y <= hi.y; y++) {
            let wy = max(0.0, 1.0 - abs(f32(y) + 0.5 - center.y) / r.y);
            if (wy <= 0.0) { continue; }
            for (var x = lo.x; x <= hi.x; x++) {
                let wx = max(0.0, 1.0 - abs(f32(x) + 0.5 - center.x) / r.x);
                let w = wx * wy;
                if (w > 0.0) {
                    acc += load_clamped(vec2i(x, y)) * w;
                    wsum += w;
                }
            }
        }
    } else {
        // Catmull-Rom weights for the 4 texels around `center` on each axis
        let inv = 1.0 / src_size;
        let tc = floor(center - 0.5) + 0.5; // centre of the texel left of / above the sample point
        let f = center - tc;
        let w0 = f * (-0.5 + f * (1.0 - 0.5 * f));
        let w1 = 1.0 + f * f * (-2.5 + 1.5 * f);
        let w2 = f * (0.5 + f * (2.0 - 1.5 * f));
        let w3 = f * f * (-0.5 + 0.5 * f);
        let w12 = w1 + w2;
        let tc12 = (tc + w2 / w12) * inv;
        let tc0 = (tc - 1.0) * inv;
        let tc3 = (tc + 2.0) * inv;
        acc += textureSampleLevel(t_src, smp_linear, vec2f(tc12.x, tc0.y), 0.0) * (w12.x * w0.y);
        acc += textureSampleLevel(t_src, smp_linear, vec2f(tc0.x, tc12.y), 0.0) * (w0.x * w12.y);
        acc += textureSampleLevel(t_src, smp_linear, vec2f(tc12.x, tc12.y), 0.0) * (w12.x * w12.y);
        acc += textureSampleLevel(t_src, smp_linear, vec2f(tc3.x, tc12.y), 0.0) * (w3.x * w12.y);
        acc += textureSampleLevel(t_src, smp_linear, vec2f(tc12.x, tc3.y), 0.0) * (w12.x * w3.y);
        wsum = w12.x * w0.y + w0.x * w12.y + w12.x * w12.y + w3.x * w12.y + w12.x * w3.y;
    }
    var o = acc / max(wsum, 1e-6);
    if (u_resolve.display != 0u) {
        o = clamp(o, vec4f(0.0), vec4f(1.0)); // LDR input: Catmull-Rom overshoot stays in range
    } else {
        o = vec4f(sanitize_hdr(o.rgb), 1.0);
    }
    return o;
}
