// Camera helpers over the Frame uniform (u_frame, group 0).
// Positions are camera-relative world positions: world minus the camera
// position, computed in float64 on the CPU. Shading therefore has the same
// precision 10 km from the origin as at the origin.

fn ndc_from_uv(uv: vec2f) -> vec2f {
    return vec2f(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
}

// Camera-relative world position from a reversed-Z depth sample.
fn rel_position(uv: vec2f, depth: f32) -> vec3f {
    let h = u_frame.inv_view_proj * vec4f(ndc_from_uv(uv), depth, 1.0);
    return h.xyz / h.w;
}

// View-space position (camera at the origin, looking down -z).
fn view_position(uv: vec2f, depth: f32) -> vec3f {
    let h = u_frame.inv_proj * vec4f(ndc_from_uv(uv), depth, 1.0);
    return h.xyz / h.w;
}

// Distance along the view axis for a reversed-Z depth: n f / (d (f - n) + n).
fn linear_depth(depth: f32) -> f32 {
    let n = u_frame.near;
    let f = u_frame.far;
    return n * f / (depth * (f - n) + n);
}

// World-space direction through a pixel (for the sky and debug views).
fn view_ray(uv: vec2f) -> vec3f {
    let far_point = rel_position(uv, 0.0);
    return safe_normalize(far_point, vec3f(0.0, 0.0, -1.0));
}

fn pixel_uv(px: vec2f) -> vec2f {
    return px * u_frame.inv_viewport;
}
