// Where a material map samples (the G-buffer, the transparent pass and the shadow passes' alpha test).
// Requires the MapUV struct (wgpu_cars/gpu/uploads.py): a 2x3 matrix, the material-wide scale and
// offset then the map's KHR_texture_transform, and the UV set it reads (texcoord 0 or 1).

// The diagonal part first, in the form the material-wide uv * scale + offset always had, then the
// rotation terms (exactly 0 without one), so scenes without per-map transforms sample exactly as before.
fn transform_uv(t: MapUV, uv: vec2f) -> vec2f {
    return uv * vec2f(t.row0.x, t.row1.y) + vec2f(t.row0.z, t.row1.z) + uv.yx * vec2f(t.row0.y, t.row1.x);
}

// The UV set a map reads: uv0, or uv1 for texcoord 1.
fn uv_set(t: MapUV, uv0: vec2f, uv1: vec2f) -> vec2f {
    return select(uv0, uv1, t.texcoord == 1u);
}
