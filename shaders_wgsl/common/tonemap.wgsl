// Tone-mapping operators and display encoding. Mirrored by
// wgpu_cars/qa/reference/tonemap.py; each operator is tested against it.

// The original's exposure operator: 1 - exp(-c * exposure) (LearnOpenGL, HDR)
fn tonemap_exposure(c: vec3f) -> vec3f {
    return vec3f(1.0) - exp(-c);
}

// Reinhard et al. 2002, "Photographic Tone Reproduction for Digital Images" (simple global operator)
fn tonemap_reinhard(c: vec3f) -> vec3f {
    return c / (vec3f(1.0) + c);
}

// Hill 2016, "ACES fitted" (BakingLab): sRGB -> ACES AP1-ish, RRT+ODT curve fit, back to sRGB
fn tonemap_aces(c: vec3f) -> vec3f {
    // v * mat3x3f(r0, r1, r2) is M v for the matrix with rows r0, r1, r2
    let input_m = mat3x3f(vec3f(0.59719, 0.35458, 0.04823), vec3f(0.07600, 0.90834, 0.01566), vec3f(0.02840, 0.13383, 0.83777));
    let output_m = mat3x3f(vec3f(1.60475, -0.53108, -0.07367), vec3f(-0.10208, 1.10813, -0.00605), vec3f(-0.00327, -0.07276, 1.07602));
    let v = c * input_m;
    let a = v * (v + 0.0245786) - 0.000090537;
    let b = v * (0.983729 * v + 0.4329510) + 0.238081;
    return clamp((a / b) * output_m, vec3f(0.0), vec3f(1.0));
}

// Sobotka 2023, AgX base (Blender 4.0), with the 6th-order contrast fit by bwrensch ("AgX minimal");
// returns linear values (the fit's 2.2 display curve undone) so encoding happens once, at the end.
fn tonemap_agx(c: vec3f) -> vec3f {
    let inset = mat3x3f(vec3f(0.842479062253094, 0.0423282422610123, 0.0423756549057051),
                        vec3f(0.0784335999999992, 0.878468636469772, 0.0784336),
                        vec3f(0.0792237451477643, 0.0791661274605434, 0.879142973793104));
    let outset = mat3x3f(vec3f(1.19687900512017, -0.0528968517574562, -0.0529716355144438),
                         vec3f(-0.0980208811401368, 1.15190312990417, -0.0980434501171241),
                         vec3f(-0.0990297440797205, -0.0989611768448433, 1.15107367264116));
    let min_ev = -12.47393;
    let max_ev = 4.026069;
    var v = inset * max(c, vec3f(1e-10));
    v = clamp(log2(max(v, vec3f(1e-10))), vec3f(min_ev), vec3f(max_ev));
    v = (v - min_ev) / (max_ev - min_ev);
    let x2 = v * v;
    let x4 = x2 * x2;
    v = 15.5 * x4 * x2 - 40.14 * x4 * v + 31.96 * x4 - 6.868 * x2 * v + 0.4298 * x2 + 0.1191 * v - 0.00232;
    v = clamp(outset * clamp(v, vec3f(0.0), vec3f(1.0)), vec3f(0.0), vec3f(1.0));
    return pow(v, vec3f(2.2));
}

// Khronos 2024, "PBR Neutral" tone mapper (reference implementation's constants)
fn tonemap_neutral(c_in: vec3f) -> vec3f {
    let start = 0.8 - 0.04;
    let desat = 0.15;
    var c = c_in;
    let x = min(c.r, min(c.g, c.b));
    let offset = select(0.04, x - 6.25 * x * x, x < 0.08);
    c = c - offset;
    let peak = max(c.r, max(c.g, c.b));
    if (peak < start) {
        return clamp(c, vec3f(0.0), vec3f(1.0));
    }
    let d = 1.0 - start;
    let new_peak = 1.0 - d * d / (peak + d - start);
    c = c * (new_peak / peak);
    let g = 1.0 - 1.0 / (desat * (peak - new_peak) + 1.0);
    return clamp(mix(c, vec3f(new_peak), g), vec3f(0.0), vec3f(1.0));
}

// op: TONEMAP_* (enum TONEMAP, declared in wgpu_cars/passes/tonemap.py)
fn tonemap(op: u32, c: vec3f) -> vec3f {
    switch op {
        case TONEMAP_EXPOSURE: { return tonemap_exposure(c); }
        case TONEMAP_REINHARD: { return tonemap_reinhard(c); }
        case TONEMAP_ACES: { return tonemap_aces(c); }
        case TONEMAP_AGX: { return tonemap_agx(c); }
        default: { return tonemap_neutral(c); }
    }
}

// IEC 61966-2-1 sRGB encoding.
fn encode_srgb(c: vec3f) -> vec3f {
    let x = clamp(c, vec3f(0.0), vec3f(1.0));
    let lo = x * 12.92;
    let hi = 1.055 * pow(x, vec3f(1.0 / 2.4)) - 0.055;
    return select(hi, lo, x <= vec3f(0.0031308));
}

// The original's display encoding: pow(c, 1/2.2).
fn encode_gamma22(c: vec3f) -> vec3f {
    return pow(clamp(c, vec3f(0.0), vec3f(1.0)), vec3f(1.0 / 2.2));
}

fn encode_display(mode: u32, c: vec3f) -> vec3f {
    if (mode == ENCODING_GAMMA22) {
        return encode_gamma22(c);
    }
    return encode_srgb(c);
}
