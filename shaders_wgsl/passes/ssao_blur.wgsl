// SSAO blur. BOX is the original's 4x4 average (offsets -2..1), as four bilinear
// taps, each on the boundary of a 2x2 block, so the filter averages it with
// equal weights (4 samples instead of 16 loads). Otherwise a 4x4 bilateral
// filter: each tap is weighted by view-depth similarity and normal agreement,
// so occlusion does not bleed across silhouettes. The normals are
// world-space: their dot products are the same as in view space.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"

#if BOX
@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let size = vec2f(textureDimensions(t_ssao_raw));
    let px = vec2i(in.position.xy);
    let center = textureLoad(t_ssao_raw, px, 0);
    // texel i spans [i, i + 1]: p - 1 and p + 1 are the boundaries of the blocks {p-2, p-1} and {p, p+1};
    // the clamp-to-edge sampler repeats the edge texel as the original's clamped indices do
    let lo = (vec2f(px) - 1.0) / size;
    let hi = (vec2f(px) + 1.0) / size;
    let sum = textureSampleLevel(t_ssao_raw, smp_linear, lo, 0.0).r + textureSampleLevel(t_ssao_raw, smp_linear, vec2f(hi.x, lo.y), 0.0).r
            + textureSampleLevel(t_ssao_raw, smp_linear, vec2f(lo.x, hi.y), 0.0).r + textureSampleLevel(t_ssao_raw, smp_linear, hi, 0.0).r;
    return vec4f(sum * 0.25, center.g, 0.0, 1.0);
}
#else
fn normal_at(p: vec2i, scale: vec2f) -> vec3f {
    return textureLoad(t_gb_normal, vec2i(vec2f(p) * scale), 0).xyz;
}

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let size = vec2i(textureDimensions(t_ssao_raw));
    let px = vec2i(in.position.xy);
    let center = textureLoad(t_ssao_raw, px, 0);
    let scale = vec2f(textureDimensions(t_gb_normal)) / vec2f(size);
    var sum = 0.0;
    var wsum = 0.0;
    let n0 = normal_at(px, scale);
    for (var y = -2; y < 2; y++) {
        for (var x = -2; x < 2; x++) {
            let q = clamp(px + vec2i(x, y), vec2i(0), size - 1);
            let s = textureLoad(t_ssao_raw, q, 0);
            // depth: relative difference against 10% of the centre's depth; normals: cosine^8
            let dz = abs(s.g - center.g) / max(center.g * 0.1, 1e-4);
            let nd = max(dot(n0, normal_at(q, scale)), 0.0);
            let nd2 = nd * nd;
            let nd4 = nd2 * nd2;
            let w = exp(-dz * dz) * nd4 * nd4 + 1e-6;
            sum += s.r * w;
            wsum += w;
        }
    }
    return vec4f(sum / wsum, center.g, 0.0, 1.0);
}
#endif
