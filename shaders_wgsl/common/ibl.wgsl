// Image-based ambient light: split-sum specular and irradiance diffuse.
// Requires u_ibl_shade, t_irradiance, t_prefilter, t_brdf_lut, smp_ibl.

override MULTISCATTER: bool = true;

// Cosine-weighted mean of (1 - (1 - v.h)^5) over the hemisphere is 1 - c(n.v):
// the diffuse lobe's share left by Schlick Fresnel is (1 - F0)(1 - c(n.v)) for
// the material model's (1 - F(v.h)) Lambert term. c(n.v) = 0.0277 (1 - n.v)^2.52
// fits the integral within 5e-4 (reference/ibl.py, tests/unit/test_ibl_terms.py).
fn ibl_diffuse_fresnel(n_dot_v: f32) -> f32 {
    return 1.0 - 0.0277 * pow(1.0 - n_dot_v, 2.52);
}

// Split-sum ambient term (Karis 2013), prefiltered radiance x (F0 A + B). With MULTISCATTER, the energy lost by single-scattering
// GGX is added back (Fdez-Aguera 2019, "A Multiple-Scattering Microfacet
// Model for Real-Time Image-based Lighting"), so rough metals do not darken.
// Returns radiance before ambient occlusion.
fn ambient_ibl(n: vec3f, v: vec3f, albedo: vec3f, roughness: f32, metallic: f32) -> vec3f {
    let n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    let rot = u_ibl_shade.params.xy;
    let intensity = u_ibl_shade.params.z;
    let r = reflect(-v, n);
    let irradiance = textureSampleLevel(t_irradiance, smp_ibl, env_rotate(n, rot), 0.0).rgb * intensity;
    let prefiltered = textureSampleLevel(t_prefilter, smp_ibl, env_rotate(r, rot), roughness * u_ibl_shade.params.w).rgb * intensity;
    let ab = textureSampleLevel(t_brdf_lut, smp_ibl, vec2f(n_dot_v, roughness), 0.0).rg;
    let f0 = f0_from(albedo, metallic);
    // the LUT's exact directional albedo of the specular lobe, F0 A + B: a uniform environment gives
    // exactly the truth (Fresnel-with-roughness kS in place of F0 made a dielectric up to 22 % too
    // bright at grazing angles there, ibl_accuracy.py)
    let fss_ess = f0 * ab.x + ab.y;
    let diffuse_color = albedo * (1.0 - metallic);
    if (MULTISCATTER) {
        let ess = ab.x + ab.y;
        let ems = 1.0 - ess;
        let f_avg = f0 + (1.0 - f0) / 21.0;
        let fms = fss_ess * f_avg / (1.0 - ems * f_avg);
        let kd = diffuse_color * (1.0 - fss_ess - fms * ems);
        return fss_ess * prefiltered + (fms * ems + kd) * irradiance;
    }
    // single scattering: the material model's diffuse, (1 - F(v.h)) (1 - metallic) albedo / pi, under the
    // irradiance (1 - kS with Fresnel-with-roughness kS took half of it away at grazing angles)
    let kd = (1.0 - f0) * ibl_diffuse_fresnel(n_dot_v) * (1.0 - metallic);
    return kd * albedo * irradiance + fss_ess * prefiltered;
}
