// The glTF material extensions' lobes, shared by the deferred lighting pass and the transparent forward pass
// through common/shading.wgsl. Mirrored in numpy by wgpu_cars/qa/reference/brdf.py (the test oracle).
// Requires common/brdf.wgsl, common/layer_input.wgsl and common/shading.wgsl (Surface, g_layers, base_brdf).
// Included only by the variants with a layer (LAYERED); each part is compiled only under its own flag
// (SPECULAR_COLOR, SHEEN, CLEARCOAT), so a frame whose materials use none of them compiles none of this.
//
// Layering (the extensions' own formulas, top to bottom):
//   specular   f = F90 x f(F0 / F90) + (1 - F90) x its diffuse alone: the BRDF with Schlick's F = F0 + (F90 - F0) m
//              (KHR_materials_specular), from the one without an F90, exact for both lighting models
//   sheen      f = base x (1 - max(sheen colour) E_sheen(n.v)) + sheen colour x D_charlie V_charlie (n.l)
//              (KHR_materials_sheen's albedo scaling in its simplified form: the view's E only, as three.js and
//              the extension's text allow, so one factor scales every light, the ambient and the emission)
//   clear coat f = below x (1 - c F_c(n_c.v)) + c F_c(n_c.v) D_GGX V (n_c.l), F_c Schlick with F0 = 0.04
//              (KHR_materials_clearcoat's fresnel_coat: the Fresnel of the coat normal and the view, so the
//              layers below lose exactly what the coat reflects at that view)

// The sheen roughness floor: below it the Charlie lobe's exponent 1 / r^2 passes 200 and E's fit is not measured
// (three.js and Filament clamp the same way)
const MIN_SHEEN_ROUGHNESS: f32 = 0.07;
// F0 of the clear coat: ((1 - 1.5) / (1 + 1.5))^2, KHR_materials_clearcoat's ior 1.5
const CLEARCOAT_F0: f32 = 0.04;

fn max3(c: vec3f) -> f32 {
    return max(c.x, max(c.y, c.z));
}

// Schlick's Fresnel of one channel (the coat's, KHR_materials_clearcoat's fresnel_coat)
fn F_Schlick1(cos_theta: f32, f0: f32) -> f32 {
    let m = clamp(1.0 - cos_theta, 0.0, 1.0);
    let m2 = m * m;
    return f0 + (1.0 - f0) * (m2 * m2 * m);
}

// -- sheen (KHR_materials_sheen) -------------------------------------------------------------------------

// Conty Estevez and Kulla 2017, "Production Friendly Microfacet Sheen BRDF": the "Charlie" distribution,
// alpha = r^2, D = (2 + 1/alpha) sin(theta_h)^(1/alpha) / (2 pi) (the extension's listing)
fn D_Charlie(n_dot_h: f32, roughness: f32) -> f32 {
    let inv_a = 1.0 / (roughness * roughness);
    let sin2 = max(1.0 - n_dot_h * n_dot_h, 0.0);
    return (2.0 + inv_a) * pow(sin2, 0.5 * inv_a) * (0.5 * INV_PI);
}

// the same paper's fitted exponent of the Charlie shadowing, lambda = exp(l(cos theta)) (the extension's listing)
fn sheen_l(x: f32, alpha: f32) -> f32 {
    let w = (1.0 - alpha) * (1.0 - alpha);
    let a = mix(21.5473, 25.3245, w);
    let b = mix(3.82987, 3.32435, w);
    let c = mix(0.19823, 0.16801, w);
    let d = mix(-1.97760, -1.27393, w);
    let e = mix(-4.32054, -4.85967, w);
    return a / (1.0 + b * pow(x, c)) + d * x + e;
}

fn sheen_lambda(cos_theta: f32, alpha: f32) -> f32 {
    let x = abs(cos_theta);
    if (x < 0.5) {
        return exp(sheen_l(x, alpha));
    }
    return exp(2.0 * sheen_l(0.5, alpha) - sheen_l(1.0 - x, alpha));
}

// V = G / (4 n.v n.l), G = 1 / (1 + lambda(n.v) + lambda(n.l)); times n.l here, so n.l cancels and grazing
// light stays finite: returns V (n.l)
fn V_Charlie_nl(n_dot_v: f32, n_dot_l: f32, alpha: f32) -> f32 {
    return 1.0 / ((1.0 + sheen_lambda(n_dot_v, alpha) + sheen_lambda(n_dot_l, alpha)) * (4.0 * n_dot_v));
}

// E_sheen(mu, r): the directional albedo of D_Charlie V_Charlie, fitted to its quadrature
// (tools/fit_sheen_albedo.py; max |error| 0.009 over mu in [0.02, 1], r in [0.07, 1]):
// E = exp(A + B mu / r + C sqrt(mu)) + D, with A, B, C, D quartics in sqrt(r)
fn sheen_albedo(n_dot_v: f32, roughness: f32) -> f32 {
    let x = sqrt(roughness);
    let a = (((-9.653466445 * x + 18.00134987) * x - 4.481206532) * x - 6.529702228) * x + 2.912479904;
    let b = (((6.856024163 * x - 18.89277037) * x + 18.19671675) * x - 5.769530584) * x - 0.6879229702;
    let c = (((11.02094941 * x - 35.90745961) * x + 41.54207111) * x - 19.84065153) * x + 2.180520539;
    let d = (((1.290292431 * x - 2.774873989) * x + 1.644635159) * x - 0.3736038591) * x + 0.02747796551;
    let mu = clamp(n_dot_v, 0.0, 1.0);
    return clamp(exp(a + b * mu / roughness + c * sqrt(mu)) + d, 0.0, 2.5);
}

// f_sheen (n.l) towards l, before the colour: D_Charlie V_Charlie (n.l)
fn eval_sheen_lobe(n: vec3f, v: vec3f, l: vec3f, n_dot_v: f32, roughness: f32) -> f32 {
    let n_dot_l = clamp(dot(n, l), 0.0, 1.0);
    if (n_dot_l <= 0.0) {
        return 0.0;
    }
    let h = safe_normalize(v + l, n);
    return D_Charlie(clamp(dot(n, h), 0.0, 1.0), roughness) * V_Charlie_nl(n_dot_v, n_dot_l, roughness * roughness);
}

// -- clear coat (KHR_materials_clearcoat) ------------------------------------------------------------------

// f_coat (n_c.l) towards l, before the weight c F_c: the base's GGX specular term (D_GGX, Smith-Schlick) on the
// coat's normal and roughness, without a Fresnel of its own (the layering's F_c is it)
fn eval_clearcoat_lobe(nc: vec3f, v: vec3f, l: vec3f, nc_dot_v: f32, alpha2: f32, k: f32) -> f32 {
    let nc_dot_l = clamp(dot(nc, l), 0.0, 1.0);
    if (nc_dot_l <= 0.0) {
        return 0.0;
    }
    let h = safe_normalize(v + l, nc);
    let nc_dot_h = clamp(dot(nc, h), 0.0, 1.0);
    let nxh = cross(nc, h);
    let one_minus = select(1.0, dot(nxh, nxh), nc_dot_h > 0.0);
    return D_GGX_lagrange(nc_dot_h, one_minus, alpha2) * V_SmithSchlick(nc_dot_v, nc_dot_l, k) * nc_dot_l;
}

// -- the layers at one point --------------------------------------------------------------------------------

// What the layers need per pixel, computed once before the light loop (common/shading.wgsl keeps it in g_layers)
struct LayerSurface {
    f0: vec3f, // F0 / F90 of the surface: what the base BRDF is evaluated with (BrdfSurface.f0 is set to it)
    f90: f32,
    sheen_color: vec3f,
    sheen_roughness: f32,
    sheen_scale: f32, // 1 - max(sheen colour) E_sheen(n.v): what the sheen leaves the layers below
    cc_n: vec3f,
    cc_n_dot_v: f32,
    cc_alpha2: f32,
    cc_k: f32,
    cc_roughness: f32,
    cc_weight: f32, // clearcoat x F_coat(n_c.v): what the coat takes; the layers below keep 1 - this
};

fn layer_surface(b: BrdfSurface, s: Surface) -> LayerSurface {
    let li = s.layers;
    var o: LayerSurface;
    o.f0 = b.f0;
    o.f90 = 1.0;
#if SPECULAR_COLOR
    // the dielectric part's F0 tinted and both its ends scaled by the strength; metals keep theirs (F0 = albedo, F90 = 1)
    let w = clamp(li.specular_weight, 0.0, 1.0);
    let f0_d = min(vec3f(0.08 * clamp(s.specular, 0.0, 1.0)) * max(li.specular_tint, vec3f(0.0)), vec3f(1.0)) * w;
    let f0 = mix(f0_d, s.albedo, s.metallic);
    o.f90 = mix(w, 1.0, s.metallic);
    o.f0 = f0 / max(o.f90, 1e-6);
#endif
    o.sheen_color = vec3f(0.0);
    o.sheen_roughness = 1.0;
    o.sheen_scale = 1.0;
#if SHEEN
    o.sheen_color = clamp(li.sheen_color, vec3f(0.0), vec3f(1.0));
    o.sheen_roughness = clamp(li.sheen_roughness, MIN_SHEEN_ROUGHNESS, 1.0);
    o.sheen_scale = max(1.0 - max3(o.sheen_color) * sheen_albedo(b.n_dot_v, o.sheen_roughness), 0.0);
#endif
    o.cc_n = b.n;
    o.cc_n_dot_v = b.n_dot_v;
    o.cc_alpha2 = 1.0;
    o.cc_k = 0.5;
    o.cc_roughness = 1.0;
    o.cc_weight = 0.0;
#if CLEARCOAT
    o.cc_n = li.clearcoat_n;
    o.cc_n_dot_v = clamp(dot(li.clearcoat_n, b.v), MIN_N_DOT_V, 1.0);
    let rc = clamp_roughness(li.clearcoat_roughness);
    let ac = rc * rc;
    o.cc_alpha2 = ac * ac;
    o.cc_k = k_direct(rc);
    o.cc_roughness = rc;
    o.cc_weight = clamp(li.clearcoat, 0.0, 1.0) * F_Schlick1(o.cc_n_dot_v, CLEARCOAT_F0);
#endif
    return o;
}

// What the layers leave the base's emission: the sheen's and the coat's shares are taken from it (three.js)
fn layer_emission_scale(g: LayerSurface) -> f32 {
    return g.sheen_scale * (1.0 - g.cc_weight);
}

// f_r (n.l) of the layered surface towards l (common/shading.wgsl surface_brdf)
fn layered_brdf(g: LayerSurface, b: BrdfSurface, l: vec3f) -> vec3f {
    var c = base_brdf(b, l);
#if SPECULAR_COLOR
    c = c * g.f90 + (1.0 - g.f90) * b.diffuse * clamp(dot(b.n, l), 0.0, 1.0);
#endif
#if SHEEN
    c = c * g.sheen_scale + g.sheen_color * eval_sheen_lobe(b.n, b.v, l, b.n_dot_v, g.sheen_roughness);
#endif
#if CLEARCOAT
    c = c * (1.0 - g.cc_weight) + vec3f(g.cc_weight * eval_clearcoat_lobe(g.cc_n, b.v, l, g.cc_n_dot_v, g.cc_alpha2, g.cc_k));
#endif
    return c;
}

#if IBL
// The prefiltered environment along d at a roughness (the lookup common/ibl.wgsl makes for the base lobe,
// without its dominant direction: the coat is smooth and the sheen's lobe is not GGX's)
fn ibl_radiance(d: vec3f, roughness: f32) -> vec3f {
    let lod = pow(roughness, IBL_LOD_EXPONENT) * u_ibl_shade.max_lod;
    return textureSampleLevel(t_prefilter, smp_ibl, env_rotate(d, u_ibl_shade.rotation), lod).rgb * u_ibl_shade.intensity;
}
#endif

// The ambient term of the layered surface, from the base's (``base``: its ambient with F0 / F90, before AO).
// With the environment: the F90 split as for lights (the diffuse alone under the irradiance), the sheen's
// albedo E_sheen times the environment prefiltered at its roughness about the reflection (Filament), the coat's
// directional albedo A + B of the split-sum LUT (F0 = 1: its lobe without a Fresnel) times the environment about
// its own reflection. Under the constant ambient the coat reflects it whole (its albedo taken as 1).
fn layered_ambient(g: LayerSurface, base: vec3f, n: vec3f, v: vec3f, s: Surface) -> vec3f {
    var a = base;
#if IBL
#if SPECULAR_COLOR
    let irradiance = textureSampleLevel(t_irradiance, smp_ibl, env_rotate(n, u_ibl_shade.rotation), 0.0).rgb * u_ibl_shade.intensity;
    a = a * g.f90 + (1.0 - g.f90) * s.albedo * (1.0 - s.metallic) * irradiance;
#endif
#if SHEEN
    let n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    a = a * g.sheen_scale + g.sheen_color * sheen_albedo(n_dot_v, g.sheen_roughness) * ibl_radiance(reflect(-v, n), g.sheen_roughness);
#endif
#if CLEARCOAT
    let ab = textureSampleLevel(t_brdf_lut, smp_ibl, vec2f(g.cc_n_dot_v, g.cc_roughness), 0.0).rg;
    a = a * (1.0 - g.cc_weight) + g.cc_weight * (ab.x + ab.y) * ibl_radiance(reflect(-v, g.cc_n), g.cc_roughness);
#endif
#else
#if SHEEN
    let n_dot_v = clamp(dot(n, v), MIN_N_DOT_V, 1.0);
    a = a * g.sheen_scale + g.sheen_color * sheen_albedo(n_dot_v, g.sheen_roughness) * u_lighting.ambient;
#endif
#if CLEARCOAT
    a = a * (1.0 - g.cc_weight) + g.cc_weight * u_lighting.ambient;
#endif
#endif
    return a;
}

// The directional albedo of the base's specular lobe, F0 A + F90 B of the split-sum LUT with the environment,
// Schlick's F at n.v without (what a transmissive surface reflects of the light that would enter it)
fn specular_albedo(g: LayerSurface, n_dot_v: f32, roughness: f32) -> vec3f {
#if IBL
    let ab = textureSampleLevel(t_brdf_lut, smp_ibl, vec2f(n_dot_v, roughness), 0.0).rg;
    return g.f90 * (g.f0 * ab.x + ab.y);
#else
    let m = clamp(1.0 - n_dot_v, 0.0, 1.0);
    let m2 = m * m;
    return g.f90 * (g.f0 + (1.0 - g.f0) * (m2 * m2 * m));
#endif
}
