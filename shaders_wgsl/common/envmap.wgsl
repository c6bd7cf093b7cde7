// Environment lookups. Equirectangular convention (matches
// wgpu_cars/scene/environment.py): u = atan2(d.z, d.x) / 2pi + 0.5,
// v = acos(d.y) / pi, v = 0 at the zenith (image row 0).

fn equirect_uv(d: vec3f) -> vec2f {
    return vec2f(atan2(d.z, d.x) * (0.5 * INV_PI) + 0.5, acos(clamp(d.y, -1.0, 1.0)) * INV_PI);
}

// Rotate a world direction into the environment's frame (rotation about +Y).
fn env_rotate(d: vec3f, cos_sin: vec2f) -> vec3f {
    return vec3f(cos_sin.x * d.x + cos_sin.y * d.z, d.y, -cos_sin.y * d.x + cos_sin.x * d.z);
}

// Direction through texel `st` in [0,1]^2 of cube face `face`, with the
// Vulkan/WebGPU face conventions (+X, -X, +Y, -Y, +Z, -Z).
fn cube_direction(face: u32, st: vec2f) -> vec3f {
    let s = st.x * 2.0 - 1.0;
    let t = st.y * 2.0 - 1.0;
    var d: vec3f;
    switch face {
        case 0u: { d = vec3f(1.0, -t, -s); }
        case 1u: { d = vec3f(-1.0, -t, s); }
        case 2u: { d = vec3f(s, 1.0, t); }
        case 3u: { d = vec3f(s, -1.0, -t); }
        case 4u: { d = vec3f(s, -t, 1.0); }
        default: { d = vec3f(-s, -t, -1.0); }
    }
    return normalize(d);
}
