// The one BRDF library. Every pass that shades includes this file; no other
// file defines these functions. Mirrored in numpy by wgpu_cars/qa/reference/brdf.py
// (the test oracle), with the same clamps.
//
// Roughness is perceptual roughness r in [MIN_ROUGHNESS, 1]; alpha = r^2, as
// in LearnOpenGL and the original renderer.

// Below this, alpha^2 underflows the GGX peak in fp32 and highlights alias.
// Filament uses the same floor (MIN_PERCEPTUAL_ROUGHNESS).
const MIN_ROUGHNESS: f32 = 0.045;
// n.v is clamped away from 0 so grazing views keep a finite BRDF (Filament).
const MIN_N_DOT_V: f32 = 1e-4;

fn clamp_roughness(r: f32) -> f32 {
    return clamp(finite_or(r, 1.0), MIN_ROUGHNESS, 1.0);
}

// Walter et al. 2007, "Microfacet Models for Refraction through Rough Surfaces" (GGX / Trowbridge-Reitz NDF)
fn D_GGX(n_dot_h: f32, alpha: f32) -> f32 {
    let a2 = alpha * alpha;
    let d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Walter et al. 2007 GGX NDF with 1 - (n.h)^2 passed in as |n x h|^2 (Lagrange's identity), as Filament's
// D_GGX. The (n.h)^2 (alpha^2 - 1) + 1 form cancels near n.h = 1: in fp32 the sum keeps only ~6e-8 of
// absolute precision, which at roughness 0.05 (alpha^2 = 6e-6) is 1% of the denominator at the highlight.
fn D_GGX_lagrange(n_dot_h: f32, one_minus_n_dot_h2: f32, alpha2: f32) -> f32 {
    let d = n_dot_h * n_dot_h * alpha2 + one_minus_n_dot_h2;
    return alpha2 / (PI * d * d);
}

// Karis 2013, "Real Shading in Unreal Engine 4": Schlick-GGX k for analytic lights, k = (r + 1)^2 / 8
fn k_direct(roughness: f32) -> f32 {
    let r1 = roughness + 1.0;
    return r1 * r1 * 0.125;
}

// Karis 2013, "Real Shading in Unreal Engine 4": Schlick-GGX k for image-based lighting, k = r^2 / 2
fn k_ibl(roughness: f32) -> f32 {
    return roughness * roughness * 0.5;
}

// Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering" (Smith-Schlick G1)
fn G1_SchlickGGX(n_dot_x: f32, k: f32) -> f32 {
    return n_dot_x / (n_dot_x * (1.0 - k) + k);
}

// Smith 1967 separable masking-shadowing with Schlick-GGX G1 (LearnOpenGL's GeometrySmith)
fn G_Smith(n_dot_v: f32, n_dot_l: f32, k: f32) -> f32 {
    return G1_SchlickGGX(n_dot_v, k) * G1_SchlickGGX(n_dot_l, k);
}

// G_Smith / (4 n.v n.l) with the n.v n.l factors cancelled algebraically:
// 1 / (4 (n.v (1-k) + k) (n.l (1-k) + k)). Same value wherever the textbook
// form is defined, and finite at n.v = 0 or n.l = 0, so the 4 n.v n.l
// denominator needs no epsilon. (Cancellation as in Hammon 2017, GDC.)
fn V_SmithSchlick(n_dot_v: f32, n_dot_l: f32, k: f32) -> f32 {
    return 0.25 / ((n_dot_v * (1.0 - k) + k) * (n_dot_l * (1.0 - k) + k));
}

// Schlick 1994, "An Inexpensive BRDF Model for Physically-based Rendering" (Fresnel)
fn F_Schlick(cos_theta: f32, f0: vec3f) -> vec3f {
    let m = clamp(1.0 - cos_theta, 0.0, 1.0);
    let m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

// Lagarde 2011, "Adopting a Physically Based Shading Model" (Schlick Fresnel with roughness, for ambient kS)
fn F_SchlickRoughness(cos_theta: f32, f0: vec3f, roughness: f32) -> vec3f {
    let m = clamp(1.0 - cos_theta, 0.0, 1.0);
    let m2 = m * m;
    return f0 + (max(vec3f(1.0 - roughness), f0) - f0) * (m2 * m2 * m);
}

// Lambert 1760 diffuse, c / pi
fn Fd_Lambert(albedo: vec3f) -> vec3f {
    return albedo * INV_PI;
}

// The specular level of a surface that names none: F0 = 0.08 x 0.5 = 0.04 (LearnOpenGL's dielectric)
const DEFAULT_SPECULAR: f32 = 0.5;

// Specular reflectance at normal incidence: 0.08 x the specular level (KHR_materials_specular, an
// MTL file's Ks; 4% at the default 0.5) for dielectrics, albedo for metals (LearnOpenGL PBR; the
// level as Filament's and glTF's)
fn f0_from(albedo: vec3f, metallic: f32, specular: f32) -> vec3f {
    return mix(vec3f(0.08 * clamp(specular, 0.0, 1.0)), albedo, metallic);
}

// Per-pixel terms that do not depend on the light, computed once before the
// light loop (the loop then costs about 3 ms per light at 720p on lavapipe).
struct BrdfSurface {
    n: vec3f,
    v: vec3f,
    n_dot_v: f32,
    diffuse: vec3f, // albedo (1 - metallic) / pi
    f0: vec3f,
    alpha2: f32, // GGX alpha^2 = roughness^4
    k: f32, // Schlick-GGX k for analytic lights
    shininess: f32, // Blinn-Phong exponent
};

fn brdf_surface(n: vec3f, v: vec3f, albedo: vec3f, roughness_in: f32, metallic: f32, specular: f32) -> BrdfSurface {
    let roughness = clamp_roughness(roughness_in);
    let alpha = roughness * roughness;
    var s: BrdfSurface;
    s.n = n;
    s.v = v;
    s.n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    s.diffuse = albedo * (1.0 - metallic) * INV_PI;
    s.f0 = f0_from(albedo, metallic, specular);
    s.alpha2 = alpha * alpha;
    s.k = k_direct(roughness);
    s.shininess = clamp(2.0 / s.alpha2 - 2.0, 1.0, 8192.0);
    return s;
}

// Cook and Torrance 1982, "A Reflectance Model for Computer Graphics", as LearnOpenGL/PBR/Lighting:
// returns f_r * (n.l) = (kD c / pi + D F G / (4 n.v n.l)) n.l with kD = (1 - F)(1 - metallic).
// Multiply by the incoming radiance.
fn eval_cook_torrance(s: BrdfSurface, l: vec3f) -> vec3f {
    let n_dot_l = clamp(dot(s.n, l), 0.0, 1.0);
    if (n_dot_l <= 0.0) {
        return vec3f(0.0);
    }
    let h = safe_normalize(s.v + l, s.n);
    let n_dot_h = clamp(dot(s.n, h), 0.0, 1.0);
    let h_dot_v = clamp(dot(h, s.v), 0.0, 1.0);
    let F = F_Schlick(h_dot_v, s.f0);
    // |n x h|^2 = 1 - (n.h)^2 only above the horizon: for h below it (back-facing v) n.h is clamped
    // to 0, and 1 - 0^2 = 1 keeps D at D(0) (at h = -n, |n x h|^2 = 0 would make D infinite)
    let n_x_h = cross(s.n, h);
    let one_minus_n_dot_h2 = select(1.0, dot(n_x_h, n_x_h), n_dot_h > 0.0);
    let D = D_GGX_lagrange(n_dot_h, one_minus_n_dot_h2, s.alpha2);
    let Vis = V_SmithSchlick(s.n_dot_v, n_dot_l, s.k);
    return ((vec3f(1.0) - F) * s.diffuse + D * Vis * F) * n_dot_l;
}

// Blinn 1977, "Models of Light Reflection for Computer Synthesized Pictures", energy-normalised
// with (s + 8) / (8 pi) (Akenine-Moller et al., Real-Time Rendering); shininess from roughness by
// s = 2 / alpha^2 - 2 (Walter et al. 2007); specular colour F0, diffuse albedo (1 - metallic) / pi.
// Returns f_r * (n.l).
fn eval_blinn_phong(s: BrdfSurface, l: vec3f) -> vec3f {
    let n_dot_l = clamp(dot(s.n, l), 0.0, 1.0);
    if (n_dot_l <= 0.0) {
        return vec3f(0.0);
    }
    let h = safe_normalize(s.v + l, s.n);
    let n_dot_h = clamp(dot(s.n, h), 0.0, 1.0);
    let spec = s.f0 * ((s.shininess + 8.0) * (0.125 * INV_PI)) * pow(n_dot_h, s.shininess);
    return (s.diffuse + spec) * n_dot_l;
}

fn brdf_cook_torrance(n: vec3f, v: vec3f, l: vec3f, albedo: vec3f, roughness: f32, metallic: f32) -> vec3f {
    return eval_cook_torrance(brdf_surface(n, v, albedo, roughness, metallic, DEFAULT_SPECULAR), l);
}

fn brdf_blinn_phong(n: vec3f, v: vec3f, l: vec3f, albedo: vec3f, roughness: f32, metallic: f32) -> vec3f {
    return eval_blinn_phong(brdf_surface(n, v, albedo, roughness, metallic, DEFAULT_SPECULAR), l);
}

// Karis 2013 (after Colbert and Krivanek 2007): a GGX-distributed half vector around n for sample xi.
fn importance_sample_GGX(xi: vec2f, n: vec3f, roughness: f32) -> vec3f {
    let a = roughness * roughness;
    let phi = TWO_PI * xi.x;
    let cos_theta = sqrt((1.0 - xi.y) / (1.0 + (a * a - 1.0) * xi.y));
    let sin_theta = sqrt(max(1.0 - cos_theta * cos_theta, 0.0));
    let h = vec3f(cos(phi) * sin_theta, sin(phi) * sin_theta, cos_theta);
    let up = select(vec3f(1.0, 0.0, 0.0), vec3f(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    let tx = normalize(cross(up, n));
    let ty = cross(n, tx);
    return normalize(tx * h.x + ty * h.y + n * h.z);
}

// Hammersley point i of count (Van der Corput radical inverse in base 2).
fn hammersley(i: u32, count: u32) -> vec2f {
    return vec2f(f32(i) / f32(count), f32(reverseBits(i)) * 2.3283064365386963e-10);
}
