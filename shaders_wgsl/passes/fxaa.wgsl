// FXAA (Lottes 2009, "FXAA", NVIDIA white paper; the 3.11 "quality" edge search)
// on the display-encoded image, where luma differences match what is seen.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

const EDGE_THRESHOLD_MIN: f32 = 0.0312;
const EDGE_THRESHOLD_MAX: f32 = 0.125;
const SUBPIXEL_QUALITY: f32 = 0.75;
const ITERATIONS: i32 = 12;

fn luma_at(uv: vec2f) -> f32 {
    return dot(textureSampleLevel(t_ldr, smp_linear, uv, 0.0).rgb, vec3f(0.299, 0.587, 0.114));
}

fn step_quality(i: i32) -> f32 {
    if (i < 5) { return 1.0; }
    if (i == 5) { return 1.5; }
    if (i < 10) { return 2.0; }
    if (i == 10) { return 4.0; }
    return 8.0;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let inv = 1.0 / vec2f(textureDimensions(t_ldr));
    let uv = in.position.xy * inv;
    let center = textureSampleLevel(t_ldr, smp_linear, uv, 0.0);
    let lm = dot(center.rgb, vec3f(0.299, 0.587, 0.114));
    let ld = luma_at(uv + vec2f(0.0, inv.y));
    let lu = luma_at(uv - vec2f(0.0, inv.y));
    let ll = luma_at(uv - vec2f(inv.x, 0.0));
    let lr = luma_at(uv + vec2f(inv.x, 0.0));
    let lmin = min(lm, min(min(ld, lu), min(ll, lr)));
    let lmax = max(lm, max(max(ld, lu), max(ll, lr)));
    let range = lmax - lmin;
    if (range < max(EDGE_THRESHOLD_MIN, lmax * EDGE_THRESHOLD_MAX)) {
        return center;
    }
    let ldl = luma_at(uv + vec2f(-inv.x, inv.y));
    let lur = luma_at(uv + vec2f(inv.x, -inv.y));
    let lul = luma_at(uv - inv);
    let ldr = luma_at(uv + inv);
    let l_du = ld + lu;
    let l_lr = ll + lr;
    let l_left = ldl + lul;
    let l_down = ldl + ldr;
    let l_right = lur + ldr;
    let l_up = lur + lul;
    let edge_h = abs(-2.0 * ll + l_left) + abs(-2.0 * lm + l_du) * 2.0 + abs(-2.0 * lr + l_right);
    let edge_v = abs(-2.0 * lu + l_up) + abs(-2.0 * lm + l_lr) * 2.0 + abs(-2.0 * ld + l_down);
    let horizontal = edge_h >= edge_v;
    let luma1 = select(ll, ld, horizontal);
    let luma2 = select(lr, lu, horizontal);
    let g1 = luma1 - lm;
    let g2 = luma2 - lm;
    let steep1 = abs(g1) >= abs(g2);
    let g_scaled = 0.25 * max(abs(g1), abs(g2));
    var step_len = select(inv.x, inv.y, horizontal);
    var local_avg = 0.5 * (luma2 + lm);
    if (steep1) {
        step_len = -step_len;
        local_avg = 0.5 * (luma1 + lm);
    }
    var cur = uv;
    if (horizontal) { cur.y += step_len * 0.5; } else { cur.x += step_len * 0.5; }
    let offset = select(vec2f(0.0, inv.y), vec2f(inv.x, 0.0), horizontal);
    var uv1 = cur - offset;
    var uv2 = cur + offset;
    var end1 = luma_at(uv1) - local_avg;
    var end2 = luma_at(uv2) - local_avg;
    var done1 = abs(end1) >= g_scaled;
    var done2 = abs(end2) >= g_scaled;
    if (!done1) { uv1 -= offset; }
    if (!done2) { uv2 += offset; }
    for (var i = 2; i < ITERATIONS && !(done1 && done2); i++) {
        if (!done1) {
            end1 = luma_at(uv1) - local_avg;
            done1 = abs(end1) >= g_scaled;
            if (!done1) { uv1 -= offset * step_quality(i); }
        }
        if (!done2) {
            end2 = luma_at(uv2) - local_avg;
            done2 = abs(end2) >= g_scaled;
            if (!done2) { uv2 += offset * step_quality(i); }
        }
    }
    let d1 = select(uv.y - uv1.y, uv.x - uv1.x, horizontal);
    let d2 = select(uv2.y - uv.y, uv2.x - uv.x, horizontal);
    let dir1 = d1 < d2;
    let d_final = min(d1, d2);
    let thickness = d1 + d2;
    let pixel_offset = -d_final / max(thickness, 1e-8) + 0.5;
    let center_smaller = lm < local_avg;
    let correct = (select(end2, end1, dir1) < 0.0) != center_smaller;
    var final_offset = select(0.0, pixel_offset, correct);
    let l_avg = (1.0 / 12.0) * (2.0 * (l_du + l_lr) + l_left + l_right);
    let s1 = clamp(abs(l_avg - lm) / range, 0.0, 1.0);
    let s2 = (-2.0 * s1 + 3.0) * s1 * s1;
    final_offset = max(final_offset, s2 * s2 * SUBPIXEL_QUALITY);
    var fuv = uv;
    if (horizontal) { fuv.y += final_offset * step_len; } else { fuv.x += final_offset * step_len; }
    return vec4f(textureSampleLevel(t_ldr, smp_linear, fuv, 0.0).rgb, 1.0);
}
