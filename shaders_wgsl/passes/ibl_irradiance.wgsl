// Irradiance cubemap (diffuse convolution), one invocation per output texel:
// E(n) / pi = (1/pi) integral L(w) (n.w) dw.
//
// Two ways to integrate, by QUADRATURE:
// * S > 0: deterministic quadrature over every texel of the environment's
//   S x S mip (box-filtered, so a small bright window keeps its power),
//   weighted by n.w and the texel's solid angle. No sampling noise, and no
//   window hit or missed: under a room lit by small windows, filtered
//   importance sampling with 512 samples was off by -15 % to +71 % per texel
//   (measured), the quadrature over a 16^2 mip by under 1 %.
// * 0: SAMPLES cosine-weighted Hammersley directions (pdf = cos / pi, so the
//   estimator is the plain mean of L), with filtered importance sampling
//   (Colbert and Krivanek 2007, GPU Gems 3 ch. 20): each sample reads the mip
//   whose texel solid angle matches the sample's.
// A uniform environment of radiance L gives exactly L either way.
// Bindings (wgpu_cars/passes/ibl.py): u_ibl, t_env, smp_linear, st_out.

#include "common/math.wgsl"
#include "common/brdf.wgsl"
#include "common/envmap.wgsl"

override SAMPLES: u32 = 512u;
override QUADRATURE: u32 = 0u; // face size of the environment mip integrated texel by texel; 0: importance sampling

fn irradiance_sampled(n: vec3f) -> vec3f {
    let up = select(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    let tx = normalize(cross(up, n));
    let ty = cross(n, tx);
    let env_size = u_ibl.env_size; // face size of mip 0
    let texel_omega = 4.0 * PI / (6.0 * env_size * env_size);
    var sum = vec3f(0.0);
    for (var i = 0u; i < SAMPLES; i++) {
        let xi = hammersley(i, SAMPLES);
        let phi = TWO_PI * xi.x;
        let cos_t = sqrt(1.0 - xi.y);
        let sin_t = sqrt(xi.y);
        let l = tx * (cos(phi) * sin_t) + ty * (sin(phi) * sin_t) + n * cos_t;
        let pdf = max(cos_t, 1e-4) * INV_PI;
        let lod = clamp(0.5 * log2(1.0 / (f32(SAMPLES) * pdf * texel_omega)) + 1.0, 0.0, u_ibl.env_max_mip);
        sum += textureSampleLevel(t_env, smp_linear, l, lod).rgb;
    }
    return sum / f32(SAMPLES);
}

fn irradiance_quadrature(n: vec3f) -> vec3f {
    let src = min(QUADRATURE, u32(u_ibl.env_size));
    let lod = clamp(log2(u_ibl.env_size / f32(src)), 0.0, u_ibl.env_max_mip);
    let inv = 1.0 / f32(src);
    var sum = vec3f(0.0);
    var weight = 0.0;
    for (var face = 0u; face < 6u; face++) {
        for (var y = 0u; y < src; y++) {
            for (var x = 0u; x < src; x++) {
                let st = (vec2f(f32(x), f32(y)) + 0.5) * inv;
                let c = st * 2.0 - 1.0;
                let q = 1.0 + dot(c, c);
                // a texel's solid angle is (2/S)^2 / (1 + s^2 + t^2)^(3/2) to O(1/S^2); the sum of all
                // of them over the sphere normalises the estimate (a uniform environment gives exactly L)
                let omega = 1.0 / (q * sqrt(q));
                weight += omega;
                let l = cube_direction(face, st);
                let n_dot_l = dot(n, l);
                if (n_dot_l > 0.0) {
                    sum += textureSampleLevel(t_env, smp_linear, l, lod).rgb * (n_dot_l * omega);
                }
            }
        }
    }
    // (1/pi) sum L cos omega with sum omega = 4 pi: 4 sum(L cos omega) / sum(omega)
    return sum * (4.0 / weight);
}

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3u) {
    let size = textureDimensions(st_out).x;
    if (gid.x >= size || gid.y >= size) {
        return;
    }
    let face = gid.z + u_ibl.first_face;
    let n = cube_direction(face, (vec2f(gid.xy) + 0.5) / f32(size));
    var c: vec3f;
    if (QUADRATURE > 0u) {
        c = irradiance_quadrature(n);
    } else {
        c = irradiance_sampled(n);
    }
    textureStore(st_out, gid.xy, gid.z, vec4f(sanitize_hdr(c), 1.0));
}
