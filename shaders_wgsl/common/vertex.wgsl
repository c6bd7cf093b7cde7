// Helpers for mesh vertices. `struct VertexIn` (the vertex attributes at their locations, then the
// instance's camera-relative model matrix columns m0..m3) is generated from the one declaration in
// wgpu_cars/scene/mesh.py by wgpu_cars/gpu/vertex.py, into the header of every mesh-drawing program.
// Every draw is instanced; a single object is a batch of one.

fn instance_matrix(v: VertexIn) -> mat4x4f {
    return mat4x4f(v.m0, v.m1, v.m2, v.m3);
}

// Inverse transpose of the upper 3x3, up to the factor 1/det: the cofactor
// matrix, columns (b x c, c x a, a x b) for columns a, b, c. The sign of the
// determinant is kept so mirroring transforms keep outward normals; callers
// normalise, so the scale does not matter and a singular matrix cannot
// divide by zero.
fn normal_matrix(m: mat4x4f) -> mat3x3f {
    let a = m[0].xyz;
    let b = m[1].xyz;
    let c = m[2].xyz;
    let cof = mat3x3f(cross(b, c), cross(c, a), cross(a, b));
    let det = dot(a, cof[0]);
    return cof * select(1.0, -1.0, det < 0.0);
}
