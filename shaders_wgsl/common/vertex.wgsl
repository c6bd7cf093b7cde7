// The original's vertex layout: locations 0-4 per vertex, 5-8 the instance's
// model matrix columns (camera-relative: translation is world minus camera).
// Every draw is instanced; a single object is a batch of one.

struct VertexIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) tangent: vec3f,
    @location(4) bitangent: vec3f,
    @location(5) m0: vec4f,
    @location(6) m1: vec4f,
    @location(7) m2: vec4f,
    @location(8) m3: vec4f,
};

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
