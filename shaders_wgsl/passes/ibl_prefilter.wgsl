// Prefiltered specular cubemap, one mip level per dispatch: GGX-filtered
// radiance for the level's roughness under the split-sum n = v = r
// assumption (Karis 2013, "Real Shading in Unreal Engine 4").
//
// Weights. With v = n, the sampled specular integrand f (n.l) / pdf(l) is
// F G / (n.v) = F G1(n.v) G1(n.l): apart from the Fresnel term (which the
// BRDF LUT carries), the exact weight of a direction l is G1(n.l), Schlick-GGX
// with k = r^2 / 2 as in the LUT, not Karis' empirical n.l. So the level holds
// the exact normalised lobe average at normal incidence.
//
// Two ways to integrate, chosen per level by QUADRATURE:
// * 0: GGX importance sampling, SAMPLES Hammersley half vectors, with
//   filtered importance sampling (Colbert and Krivanek 2007): each sample
//   reads the environment mip whose texel solid angle matches its own. Right
//   for narrow lobes, where a few hundred samples cover the lobe.
// * S > 0: deterministic quadrature over every texel of the environment's
//   S x S mip (box-filtered, so every window's power is in it), weighted by
//   D(h) G1(n.l) and the texel's solid angle. For wide lobes, where a few
//   hundred samples hit a small bright window only a handful of times and
//   filtered importance sampling has to blur it over tens of degrees (per-texel
//   errors of -20 % to +100 % under a room lit by small windows, measured).
// No clamping either way: a bright source keeps all of its energy.
// Bindings (wgpu_cars/passes/ibl.py): u_ibl, t_env, smp_linear, st_out.

#include "common/math.wgsl"
#include "common/brdf.wgsl"
#include "common/envmap.wgsl"

override SAMPLES: u32 = 256u;
override QUADRATURE: u32 = 0u; // face size of the environment mip integrated texel by texel; 0: importance sampling

fn prefilter_sampled(n: vec3f, roughness: f32, size: u32) -> vec3f {
    let alpha = roughness * roughness;
    let k = k_ibl(roughness);
    let env_size = u_ibl.env_size;
    let texel_omega = 4.0 * PI / (6.0 * env_size * env_size);
    // never read finer than this level's own texels: at roughness 0 the level is
    // then the box-filtered environment, not an aliased point sampling of it
    let base_lod = max(log2(env_size / f32(size)), 0.0);
    var sum = vec3f(0.0);
    var weight = 0.0;
    for (var i = 0u; i < SAMPLES; i++) {
        let h = importance_sample_GGX(hammersley(i, SAMPLES), n, roughness);
        let n_dot_h = clamp(dot(n, h), 0.0, 1.0);
        let l = 2.0 * n_dot_h * h - n; // reflect(-v, h) with v = n
        let n_dot_l = dot(n, l);
        if (n_dot_l > 0.0) {
            // pdf(l) = D(h) (n.h) / (4 v.h) = D / 4 when v = n
            let pdf = D_GGX(n_dot_h, alpha) * 0.25;
            let lod = clamp(max(0.5 * log2(1.0 / (f32(SAMPLES) * max(pdf, 1e-8) * texel_omega)) + 1.0, base_lod), 0.0, u_ibl.env_max_mip);
            let w = G1_SchlickGGX(n_dot_l, k);
            sum += textureSampleLevel(t_env, smp_linear, l, lod).rgb * w;
            weight += w;
        }
    }
    return sum / max(weight, 1e-8);
}

fn prefilter_quadrature(n: vec3f, roughness: f32) -> vec3f {
    let alpha = roughness * roughness;
    let k = k_ibl(roughness);
    let src = min(QUADRATURE, u32(u_ibl.env_size));
    let lod = clamp(log2(u_ibl.env_size / f32(src)), 0.0, u_ibl.env_max_mip);
    let inv = 1.0 / f32(src);
    var sum = vec3f(0.0);
    var weight = 0.0;
    for (var face = 0u; face < 6u; face++) {
        for (var y = 0u; y < src; y++) {
            for (var x = 0u; x < src; x++) {
                let st = (vec2f(f32(x), f32(y)) + 0.5) * inv;
                let l = cube_direction(face, st);
                let n_dot_l = dot(n, l);
                if (n_dot_l > 0.0) {
                    // solid angle of the texel: (2/S)^2 / (1 + s^2 + t^2)^(3/2), the constant dropped
                    // (the sum is normalised); exact to O(1/S^2) of its own size
                    let c = st * 2.0 - 1.0;
                    let q = 1.0 + dot(c, c);
                    let omega = 1.0 / (q * sqrt(q));
                    let h = normalize(n + l);
                    let w = D_GGX(dot(n, h), alpha) * G1_SchlickGGX(n_dot_l, k) * omega;
                    // the texel centre at the mip's own level: exactly that texel's value
                    sum += textureSampleLevel(t_env, smp_linear, l, lod).rgb * w;
                    weight += w;
                }
            }
        }
    }
    return sum / max(weight, 1e-30);
}

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3u) {
    let size = textureDimensions(st_out).x;
    if (gid.x >= size || gid.y >= size) {
        return;
    }
    let face = gid.z + u_ibl.first_face;
    let n = cube_direction(face, (vec2f(gid.xy) + 0.5) / f32(size));
    // the shading clamps roughness to MIN_ROUGHNESS too; at exactly 0 the GGX pdf would be 0 / 0
    let roughness = clamp_roughness(u_ibl.roughness);
    var c: vec3f;
    if (QUADRATURE > 0u) {
        c = prefilter_quadrature(n, roughness);
    } else {
        c = prefilter_sampled(n, roughness, size);
    }
    textureStore(st_out, gid.xy, gid.z, vec4f(sanitize_hdr(c), 1.0));
}
