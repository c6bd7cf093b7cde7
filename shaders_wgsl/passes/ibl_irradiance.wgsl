// Irradiance cubemap (diffuse convolution), one invocation per output texel:
// E(n) / pi = (1/pi) integral L(w) cos(theta) dw, estimated with SAMPLES
// cosine-weighted Hammersley directions (pdf = cos / pi, so the estimator is
// the plain mean of L). Filtered importance sampling (Colbert and Krivanek
// 2007, GPU Gems 3 ch. 20): each sample reads the environment's mip whose
// texel solid angle matches the sample's, so a small bright sun is averaged
// instead of hit or missed. A uniform environment of radiance L gives exactly L.
// Bindings (wgpu_cars/passes/ibl.py): u_ibl, t_env, smp_linear, st_out.

#include "common/math.wgsl"
#include "common/brdf.wgsl"
#include "common/envmap.wgsl"

override SAMPLES: u32 = 512u;

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3u) {
    let size = textureDimensions(st_out).x;
    if (gid.x >= size || gid.y >= size) {
        return;
    }
    let face = gid.z + u32(u_ibl.params.z);
    let n = cube_direction(face, (vec2f(gid.xy) + 0.5) / f32(size));
    let up = select(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    let tx = normalize(cross(up, n));
    let ty = cross(n, tx);
    let env_size = u_ibl.params.x; // face size of mip 0
    let texel_omega = 4.0 * PI / (6.0 * env_size * env_size);
    var sum = vec3f(0.0);
    for (var i = 0u; i < SAMPLES; i++) {
        let xi = hammersley(i, SAMPLES);
        let phi = TWO_PI * xi.x;
        let cos_t = sqrt(1.0 - xi.y);
        let sin_t = sqrt(xi.y);
        let l = tx * (cos(phi) * sin_t) + ty * (sin(phi) * sin_t) + n * cos_t;
        let pdf = max(cos_t, 1e-4) * INV_PI;
        let lod = clamp(0.5 * log2(1.0 / (f32(SAMPLES) * pdf * texel_omega)) + 1.0, 0.0, u_ibl.params.y);
        sum += textureSampleLevel(t_env, smp_linear, l, lod).rgb;
    }
    textureStore(st_out, gid.xy, gid.z, vec4f(sanitize_hdr(sum / f32(SAMPLES)), 1.0));
}
