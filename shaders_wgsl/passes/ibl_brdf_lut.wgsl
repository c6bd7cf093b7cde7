// Split-sum BRDF LUT (Karis 2013): for n.v (x) and roughness (y) at texel
// centres, the scale A and bias B of F0 in the GGX specular integral, with
// Smith-Schlick G and k = r^2 / 2 for IBL, SAMPLES Hammersley points (the
// original's baseline: 1024). Mirrored by wgpu_cars/qa/reference/ibl.py.
// Bindings (wgpu_cars/passes/ibl.py): st_lut.

#include "common/math.wgsl"
#include "common/brdf.wgsl"

override SAMPLES: u32 = 1024u;

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3u) {
    let size = textureDimensions(st_lut);
    if (gid.x >= size.x || gid.y >= size.y) {
        return;
    }
    let n_dot_v = (f32(gid.x) + 0.5) / f32(size.x);
    let roughness = (f32(gid.y) + 0.5) / f32(size.y);
    let v = vec3f(sqrt(1.0 - n_dot_v * n_dot_v), 0.0, n_dot_v);
    let n = vec3f(0.0, 0.0, 1.0);
    let k = k_ibl(roughness);
    var a = 0.0;
    var b = 0.0;
    for (var i = 0u; i < SAMPLES; i++) {
        let h = importance_sample_GGX(hammersley(i, SAMPLES), n, roughness);
        let v_dot_h = clamp(dot(v, h), 0.0, 1.0);
        let l = 2.0 * v_dot_h * h - v;
        let n_dot_l = clamp(l.z, 0.0, 1.0);
        let n_dot_h = clamp(h.z, 0.0, 1.0);
        if (n_dot_l > 0.0) {
            let g_vis = G_Smith(n_dot_v, n_dot_l, k) * v_dot_h / max(n_dot_h * n_dot_v, 1e-8);
            let fc = pow(1.0 - v_dot_h, 5.0);
            a += (1.0 - fc) * g_vis;
            b += fc * g_vis;
        }
    }
    textureStore(st_lut, gid.xy, vec4f(a / f32(SAMPLES), b / f32(SAMPLES), 0.0, 1.0));
}
