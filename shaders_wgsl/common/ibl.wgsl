// Image-based ambient light: split-sum specular and irradiance diffuse.
// Requires u_ibl_shade, t_irradiance, t_prefilter, t_brdf_lut, smp_ibl.
// Measured against a Monte Carlo truth per N.V band: wgpu_cars/qa/ibl_accuracy.py.

override MULTISCATTER: bool = true;
// prefilter level m of M holds roughness (m / (M - 1))^e: read at lod = r^(1 / e) (M - 1); 1 / e is set per
// pipeline from passes/ibl.py LEVEL_EXPONENT, the one declaration (no default here, so it cannot drift)
override IBL_LOD_EXPONENT: f32;

// Where the prefiltered map is read: the reflection vector bent towards the
// normal, r' = normalize(mix(r, n, t)) (the specular dominant direction of
// Lagarde and de Rousiers 2014, "Moving Frostbite to PBR"; cf.
// Filament's getSpecularDominantDirection; our own fit). The prefiltered
// lobe is the lobe at normal incidence; away from it the true lobe leans
// towards n and is clipped by the horizon, more the rougher and the more
// grazing. t is fitted to this BRDF (GGX, Schlick-GGX k = r^2 / 2): for each
// (n.v, roughness) the t whose prefiltered lobe is closest in L2 to the true
// lobe (the error a single small bright source at a random place makes),
// t_A = alpha^(0.541 + 3.669 n.v - 4.446 n.v alpha), max error 0.044 in t
// (tools/fit_ibl_dominant.py).
// That is the lobe of the F0 (A) part of the split sum; the Fresnel-rise (B)
// part peaks towards the horizon and is best read at r itself (t = 0), so
// the two are blended by their share of the reflected energy.
fn ibl_dominant_direction(n: vec3f, r: vec3f, n_dot_v: f32, alpha: f32, f0_a: f32, b: f32) -> vec3f {
    let t_a = pow(alpha, 0.541 + 3.669 * n_dot_v - 4.446 * n_dot_v * alpha);
    let t = clamp(t_a * f0_a / max(f0_a + b, 1e-6), 0.0, 1.0);
    return normalize(mix(r, n, t));
}

// Cosine-weighted mean of (1 - (1 - v.h)^5) over the hemisphere is 1 - c(n.v):
// the diffuse lobe's share left by Schlick Fresnel, (1 - F0)(1 - c(n.v)), for
// the material model's (1 - F(v.h)) Lambert term. c(n.v) = 0.0277 (1 - n.v)^2.52
// fits the integral within 5e-4 (reference/ibl.py, tests/unit/test_ibl_terms.py).
fn ibl_diffuse_fresnel(n_dot_v: f32) -> f32 {
    return 1.0 - 0.0277 * pow(1.0 - n_dot_v, 2.52);
}

// Split-sum ambient term (Karis 2013): prefiltered radiance x (F0 A + B), the
// LUT's exact directional albedo of the specular lobe (a uniform environment
// gives exactly the truth; Fresnel-with-roughness kS in place of F0 made a
// dielectric up to 22 % too bright at grazing angles there). With
// MULTISCATTER, the energy lost by single-scattering GGX is added back
// (Fdez-Aguera 2019, "A Multiple-Scattering Microfacet Model for Real-Time
// Image-based Lighting"), so rough metals do not darken.
// Returns radiance before ambient occlusion.
fn ambient_ibl(n: vec3f, v: vec3f, albedo: vec3f, roughness: f32, metallic: f32, specular: f32) -> vec3f {
    return ambient_ibl_f0(n, v, albedo, roughness, metallic, f0_from(albedo, metallic, specular));
}

// The same with F0 given (a tinted one: KHR_materials_specular, common/shading.wgsl's layers).
fn ambient_ibl_f0(n: vec3f, v: vec3f, albedo: vec3f, roughness: f32, metallic: f32, f0: vec3f) -> vec3f {
    let n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    let rot = u_ibl_shade.rotation;
    let intensity = u_ibl_shade.intensity;
    let ab = textureSampleLevel(t_brdf_lut, smp_ibl, vec2f(n_dot_v, roughness), 0.0).rg;
    let f0_a = dot(f0, vec3f(0.2126, 0.7152, 0.0722)) * ab.x;
    let r = ibl_dominant_direction(n, reflect(-v, n), n_dot_v, roughness * roughness, f0_a, ab.y);
    let irradiance = textureSampleLevel(t_irradiance, smp_ibl, env_rotate(n, rot), 0.0).rgb * intensity;
    let lod = pow(roughness, IBL_LOD_EXPONENT) * u_ibl_shade.max_lod;
    let prefiltered = textureSampleLevel(t_prefilter, smp_ibl, env_rotate(r, rot), lod).rgb * intensity;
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
    // single scattering: the material model's diffuse, (1 - F(v.h)) (1 - metallic) albedo / pi, under the irradiance
    let kd = (1.0 - f0) * ibl_diffuse_fresnel(n_dot_v) * (1.0 - metallic);
    return kd * albedo * irradiance + fss_ess * prefiltered;
}
