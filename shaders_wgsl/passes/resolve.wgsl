// Resampling from the render resolution to the output resolution.
//   MODE 0: downsample by any factor s >= 1 with a separable tent filter of
//           radius s source pixels (SSAA resolve; s = 2 is a [1 3 3 1]/8
//           quadratic B-spline over 4x4 source pixels).
//   MODE 1: upsample (s < 1) with Catmull-Rom bicubic, 16 taps.
// Bindings (wgpu_cars/passes/resolve.py): u_resolve, t_src.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

override MODE: u32 = 0u;

fn load_clamped(p: vec2i) -> vec4f {
    let size = vec2i(textureDimensions(t_src));
    return textureLoad(t_src, clamp(p, vec2i(0), size - 1), 0);
}

fn catmull_rom(x: f32) -> f32 {
    let a = abs(x);
    if (a < 1.0) {
        return 1.5 * a * a * a - 2.5 * a * a + 1.0;
    }
    if (a < 2.0) {
        return -0.5 * a * a * a + 2.5 * a * a - 4.0 * a + 2.0;
    }
    return 0.0;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let src_size = vec2f(textureDimensions(t_src));
    let scale = u_resolve.scale.xy; // source pixels per output pixel
    let center = in.position.xy * scale; // output pixel centre in source pixel units
    var acc = vec4f(0.0);
    var wsum = 0.0;
    if (MODE == 0u) {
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
        let base = floor(center - 0.5);
        let f = center - 0.5 - base;
        for (var j = -1; j <= 2; j++) {
            let wy = catmull_rom(f32(j) - f.y);
            for (var i = -1; i <= 2; i++) {
                let w = catmull_rom(f32(i) - f.x) * wy;
                acc += load_clamped(vec2i(base) + vec2i(i, j)) * w;
                wsum += w;
            }
        }
    }
    var o = acc / max(wsum, 1e-6);
    if (u_resolve.scale.z > 0.5) {
        o = clamp(o, vec4f(0.0), vec4f(1.0)); // LDR input: Catmull-Rom overshoot stays in range
    } else {
        o = vec4f(sanitize_hdr(o.rgb), 1.0);
    }
    return o;
}
