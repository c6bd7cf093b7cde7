// What a material gives the glTF extension layers at one point (common/layers.wgsl shades them): sampled from
// its maps (common/material.wgsl) or read back from the G-buffer's layer targets (passes/lighting.wgsl).
// Included only by the variants that have a layer (LAYERED); the neutral values leave a surface as it is.

struct LayerInput {
    specular_tint: vec3f, // KHR_materials_specular: F0 of the dielectric part = min(0.08 x level x tint, 1) x weight
    specular_weight: f32, // specularFactor: F90 of the dielectric part
    clearcoat: f32, // KHR_materials_clearcoat factor
    clearcoat_roughness: f32,
    clearcoat_n: vec3f, // the coat's normal (the geometric one unless the coat has its own normal map)
    sheen_color: vec3f, // KHR_materials_sheen
    sheen_roughness: f32,
};

fn neutral_layers(ng: vec3f) -> LayerInput {
    var o: LayerInput;
    o.specular_tint = vec3f(1.0);
    o.specular_weight = 1.0;
    o.clearcoat = 0.0;
    o.clearcoat_roughness = 0.0;
    o.clearcoat_n = ng;
    o.sheen_color = vec3f(0.0);
    o.sheen_roughness = 0.0;
    return o;
}

// Octahedral unit-vector encoding (Meyer et al. 2010, "On Floating-Point Normal Vectors"): the coat's normal in
// two fp16 channels of gb_clearcoat
fn oct_encode(n: vec3f) -> vec2f {
    let p = n.xy / max(abs(n.x) + abs(n.y) + abs(n.z), 1e-30);
    let s = select(vec2f(-1.0), vec2f(1.0), p >= vec2f(0.0));
    return select((1.0 - abs(p.yx)) * s, p, n.z >= 0.0);
}

fn oct_decode(e: vec2f) -> vec3f {
    var n = vec3f(e, 1.0 - abs(e.x) - abs(e.y));
    let t = clamp(-n.z, 0.0, 1.0);
    let s = select(vec2f(t), vec2f(-t), n.xy >= vec2f(0.0));
    n = vec3f(n.xy + s, n.z);
    return safe_normalize(n, vec3f(0.0, 0.0, 1.0));
}
