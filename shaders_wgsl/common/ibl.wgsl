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

#if IBL_FIS
// ibl.mode = fis: the specular integral estimated per pixel instead of the split sum's one lookup (numpy
// mirror: wgpu_cars/qa/reference/fis.py, whose docstring derives every term). IBL_SAMPLES directions from the
// GGX distribution of visible normals (Heitz 2018, "Sampling the GGX Distribution of Visible Normals", JCGT
// 7(4)); each reads the prefiltered cube at the level whose filter lobe has FIS_SPREAD times the solid angle
// the sample stands for (filtered importance sampling, Colbert and Krivanek 2007, GPU Gems 3 ch. 20) and is
// weighted by f (n.l) / pdf = F(v.h) G(v, l) / G1(v): the material model's Schlick-GGX G (k = r^2 / 2) of
// this very sample over the exact Smith G1 that the sampling follows. So the lobe's stretch at grazing
// angles and its cut by the horizon are integrated, not assumed. The Hammersley set is shifted per pixel.
override IBL_SAMPLES: u32 = 16u;
override FIS_SPREAD: f32; // passes/shading.py FIS_SPREAD (no default here, so it cannot drift)

// Interleaved gradient noise (Jimenez 2014, "Next Generation Post Processing in Call of Duty: Advanced
// Warfare") of (x, y) and of (y, x) at the pixel: the toroidal shift of this pixel's sequence (Cranley and
// Patterson 1976), so every pixel's estimate is unbiased and neighbours' errors do not line up.
fn fis_shift(fpx: vec2f) -> vec2f {
    let p = floor(fpx) + 0.5;
    let k = vec2f(0.06711056, 0.00583715);
    return fract(52.9829189 * fract(vec2f(dot(p, k), dot(p.yx, k))));
}

// A tangent along v's projection on the surface (any tangent when v = n): v lies in the (t, n) plane.
fn fis_tangent(n: vec3f, v: vec3f) -> vec3f {
    let t = v - n * dot(n, v);
    let len = length(t);
    if (len > 1e-4) {
        return t / len;
    }
    let up = select(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    return normalize(cross(up, n));
}

// The exact Smith masking of GGX (Walter et al. 2007): the G1 that visible-normal sampling follows.
fn G1_smith_ggx(n_dot_x: f32, alpha2: f32) -> f32 {
    return 2.0 * n_dot_x / (n_dot_x + sqrt(alpha2 + (1.0 - alpha2) * n_dot_x * n_dot_x));
}

// The specular reflection F0 A L_A + B L_B, before the environment's intensity: A, B the LUT's exact halves of
// the directional albedo (ab), L_A and L_B the radiance averaged over the samples with the weights of each half
// (a self-normalised estimate: a uniform environment gives exactly the split sum's F0 A + B, whatever the sample
// count, and the noise of the weights themselves drops out).
fn fis_specular(n: vec3f, v: vec3f, roughness_in: f32, n_dot_v: f32, f0: vec3f, ab: vec2f, fpx: vec2f) -> vec3f {
    let rot = u_ibl_shade.rotation;
    let roughness = clamp_roughness(roughness_in);
    let alpha = roughness * roughness;
    let alpha2 = alpha * alpha;
    let k = k_ibl(roughness);
    let t = fis_tangent(n, v);
    let b = cross(n, t);
    // Heitz 2018 listing 1, the per-pixel part: the view in the hemisphere configuration
    let vh = normalize(vec3f(alpha * dot(v, t), alpha * dot(v, b), n_dot_v));
    let lensq = dot(vh.xy, vh.xy);
    let t1 = select(vec3f(1.0, 0.0, 0.0), vec3f(-vh.y, vh.x, 0.0) * inverseSqrt(max(lensq, 1e-30)), lensq > 0.0);
    let t2 = cross(vh, t1);
    let s = 0.5 * (1.0 + vh.z);
    let g1v = G1_smith_ggx(n_dot_v, alpha2);
    let gv_over_g1v = G1_SchlickGGX(n_dot_v, k) / g1v;
    // the solid angle a sample stands for, times FIS_SPREAD / (4 pi), is omega_k / D(h): pdf = G1(v) D / (4 n.v)
    let omega_k = FIS_SPREAD * n_dot_v / (f32(IBL_SAMPLES) * g1v * PI);
    let max_lod = u_ibl_shade.max_lod;
    let shift = fis_shift(fpx);
    var sum_a = vec3f(0.0);
    var sum_b = vec3f(0.0);
    var w_a = 0.0;
    var w_b = 0.0;
    for (var i = 0u; i < IBL_SAMPLES; i++) {
        let r = sqrt(fract((f32(i) + 0.5) / f32(IBL_SAMPLES) + shift.x));
        let phi = TWO_PI * fract(f32(reverseBits(i)) * 2.3283064365386963e-10 + shift.y);
        let p1 = r * cos(phi);
        let p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * r * sin(phi);
        let nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
        let hl = normalize(vec3f(alpha * nh.xy, max(nh.z, 0.0)));
        let h = hl.x * t + hl.y * b + hl.z * n;
        let v_dot_h = clamp(dot(v, h), 0.0, 1.0);
        let l = 2.0 * v_dot_h * h - v;
        let n_dot_l = dot(n, l);
        if (n_dot_l > 0.0) {
            // the level whose lobe, 4 pi r_f^4, covers FIS_SPREAD x the sample's solid angle x v.h (the reflected
            // lobe narrows across the plane of incidence by v.h: an isotropic filter follows its narrow side);
            // never wider than the surface's own lobe (the split sum's level)
            let omega = omega_k * max(v_dot_h, 1e-4) / max(D_GGX(clamp(hl.z, 0.0, 1.0), alpha), 1e-8);
            let r_f = clamp(sqrt(sqrt(omega)), 1e-4, roughness);
            let lod = pow(r_f, IBL_LOD_EXPONENT) * max_lod;
            let radiance = textureSampleLevel(t_prefilter, smp_ibl, env_rotate(l, rot), lod).rgb;
            let w = G1_SchlickGGX(min(n_dot_l, 1.0), k) * gv_over_g1v;
            let m = 1.0 - v_dot_h;
            let m2 = m * m;
            let fc = m2 * m2 * m;
            sum_a += (w * (1.0 - fc)) * radiance;
            sum_b += (w * fc) * radiance;
            w_a += w * (1.0 - fc);
            w_b += w * fc;
        }
    }
    // every sample below the horizon (only likely with a few samples at grazing angles): no light found
    return f0 * (ab.x / max(w_a, 1e-30)) * sum_a + (ab.y / max(w_b, 1e-30)) * sum_b;
}
#endif

// Split-sum ambient term (Karis 2013): prefiltered radiance x (F0 A + B), the
// LUT's exact directional albedo of the specular lobe (a uniform environment
// gives exactly the truth; Fresnel-with-roughness kS in place of F0 made a
// dielectric up to 22 % too bright at grazing angles there). With
// MULTISCATTER, the energy lost by single-scattering GGX is added back
// (Fdez-Aguera 2019, "A Multiple-Scattering Microfacet Model for Real-Time
// Image-based Lighting"), so rough metals do not darken.
// With IBL_FIS (ibl.mode = fis) the specular term fss_ess x prefiltered is fis_specular's estimate instead;
// the diffuse and the multiple-scattering terms stay the split sum's.
// fpx: the pixel (the rotation of the FIS sequence). Returns radiance before ambient occlusion.
fn ambient_ibl(n: vec3f, v: vec3f, albedo: vec3f, roughness: f32, metallic: f32, specular: f32, fpx: vec2f) -> vec3f {
    return ambient_ibl_f0(n, v, albedo, roughness, metallic, f0_from(albedo, metallic, specular), fpx);
}

// The same with F0 given (a tinted one: KHR_materials_specular, common/shading.wgsl's layers).
fn ambient_ibl_f0(n: vec3f, v: vec3f, albedo: vec3f, roughness: f32, metallic: f32, f0: vec3f, fpx: vec2f) -> vec3f {
    let n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    let rot = u_ibl_shade.rotation;
    let intensity = u_ibl_shade.intensity;
    let ab = textureSampleLevel(t_brdf_lut, smp_ibl, vec2f(n_dot_v, roughness), 0.0).rg;
    let irradiance = textureSampleLevel(t_irradiance, smp_ibl, env_rotate(n, rot), 0.0).rgb * intensity;
    let fss_ess = f0 * ab.x + ab.y;
#if IBL_FIS
    let spec = fis_specular(n, v, roughness, n_dot_v, f0, ab, fpx) * intensity;
#else
    let f0_a = dot(f0, vec3f(0.2126, 0.7152, 0.0722)) * ab.x;
    let r = ibl_dominant_direction(n, reflect(-v, n), n_dot_v, roughness * roughness, f0_a, ab.y);
    let lod = pow(roughness, IBL_LOD_EXPONENT) * u_ibl_shade.max_lod;
    let prefiltered = textureSampleLevel(t_prefilter, smp_ibl, env_rotate(r, rot), lod).rgb * intensity;
    let spec = fss_ess * prefiltered;
#endif
    let diffuse_color = albedo * (1.0 - metallic);
    if (MULTISCATTER) {
        let ess = ab.x + ab.y;
        let ems = 1.0 - ess;
        let f_avg = f0 + (1.0 - f0) / 21.0;
        let fms = fss_ess * f_avg / (1.0 - ems * f_avg);
        let kd = diffuse_color * (1.0 - fss_ess - fms * ems);
        return spec + (fms * ems + kd) * irradiance;
    }
    // single scattering: the material model's diffuse, (1 - F(v.h)) (1 - metallic) albedo / pi, under the irradiance
    let kd = (1.0 - f0) * ibl_diffuse_fresnel(n_dot_v) * (1.0 - metallic);
    return kd * albedo * irradiance + spec;
}
