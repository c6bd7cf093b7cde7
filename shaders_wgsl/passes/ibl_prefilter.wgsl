// Prefiltered specular cubemap, one mip level per dispatch: GGX-importance-
// sampled radiance for the level's roughness (Karis 2013, "Real Shading in
// Unreal Engine 4", with the split-sum n = v = r assumption).
// Weights: with v = n the sampled integrand f (n.l) / pdf(l) is F G1(n.v) G1(n.l),
// so apart from the Fresnel term (which the LUT carries) the exact weight of a
// sample is G1(n.l), Schlick-GGX with the LUT's k = r^2 / 2, not Karis'
// empirical n.l: the level is then the exact lobe average at normal incidence.
// Filtered importance sampling (Colbert and Krivanek 2007): the source mip is
// chosen from the sample's pdf, which keeps small bright sources (the sun)
// from turning into fireflies at low sample counts.
// Bindings (wgpu_cars/passes/ibl.py): u_ibl, t_env, smp_linear, st_out.

#include "common/math.wgsl"
#include "common/brdf.wgsl"
#include "common/envmap.wgsl"

override SAMPLES: u32 = 256u;

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3u) {
    let size = textureDimensions(st_out).x;
    if (gid.x >= size || gid.y >= size) {
        return;
    }
    let face = gid.z + u32(u_ibl.params.z);
    let n = cube_direction(face, (vec2f(gid.xy) + 0.5) / f32(size));
    // the shading clamps roughness to MIN_ROUGHNESS too; at exactly 0 the GGX pdf would be 0 / 0
    let roughness = clamp_roughness(u_ibl.params.w);
    let alpha = roughness * roughness;
    let env_size = u_ibl.params.x;
    let texel_omega = 4.0 * PI / (6.0 * env_size * env_size);
    // never read finer than this level's own texels: at roughness 0 the level is
    // then the box-filtered environment, not an aliased point sampling of it
    let base_lod = max(log2(env_size / f32(size)), 0.0);
    let k = k_ibl(roughness);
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
            let lod = clamp(max(0.5 * log2(1.0 / (f32(SAMPLES) * max(pdf, 1e-8) * texel_omega)) + 1.0, base_lod), 0.0, u_ibl.params.y);
            let w = G1_SchlickGGX(n_dot_l, k);
            sum += textureSampleLevel(t_env, smp_linear, l, lod).rgb * w;
            weight += w;
        }
    }
    textureStore(st_out, gid.xy, gid.z, vec4f(sanitize_hdr(sum / max(weight, 1e-8)), 1.0));
}
