// G-buffer packing shared by the G-buffer pass (writes) and the lighting pass (reads); see
// wgpu_cars/passes/gbuffer.py for the targets. Two otherwise unused channels carry the rest:
//   gb_arm.a     the specular level (F0 of the dielectric part = 0.08 x level), in steps of 1/254
//                so that the default 0.5 is stored exactly (127/254) and F0 stays 0.04 to the bit;
//   gb_normal.w  1 lit, 0 unlit (KHR_materials_unlit, MTL illum 0: the albedo is the radiance).

fn encode_specular_level(level: f32) -> f32 {
    return clamp(level, 0.0, 1.0) * (254.0 / 255.0);
}

fn decode_specular_level(stored: f32) -> f32 {
    return round(stored * 255.0) / 254.0;
}

fn encode_lit(unlit: bool) -> f32 {
    return select(1.0, 0.0, unlit);
}

fn is_unlit(stored: f32) -> bool {
    return stored < 0.5;
}
