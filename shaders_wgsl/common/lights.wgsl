// Light attenuation, shared by the lighting pass and the numpy mirror
// (wgpu_cars/qa/reference/brdf.py).

// Inverse square needs a floor on d^2: 1 cm, as Filament (physically a light has a size).
const MIN_LIGHT_DIST2: f32 = 1e-4;

// Karis 2013, "Real Shading in Unreal Engine 4": inverse square with the window
// (saturate(1 - (d/r)^4))^2, which reaches exactly 0 at the range r.
fn distance_attenuation(d2: f32, inv_range: f32) -> f32 {
    let x = d2 * inv_range * inv_range;
    let w = clamp(1.0 - x * x, 0.0, 1.0);
    return (w * w) / max(d2, MIN_LIGHT_DIST2);
}

// Smooth spot cone (Filament, "Physically Based Rendering in Filament", punctual lights):
// t = saturate((cos a - cos outer) / (cos inner - cos outer)), falloff t^2; exactly 0 outside the outer cone.
fn spot_attenuation(cos_angle: f32, cos_outer: f32, inv_cos_span: f32) -> f32 {
    let t = clamp((cos_angle - cos_outer) * inv_cos_span, 0.0, 1.0);
    return t * t;
}
