// Skins and morph targets in the vertex stage (wgpu_cars/gpu/deform.py): the deformed variant of a mesh
// program. Requires VertexIn (with the skin stream under SKINNED: joints0, weights0[, joints1, weights1])
// and group 3 (DEFORM_GROUP): u_deform (this draw's DeformParams), the object's joint matrices (model space:
// u_joints.m, a uniform block at this object's offset, or under JOINTS_STORAGE sb_joints from
// u_deform.joint_base, for skins of more joints than the block holds), sb_morph_weights (the frame's non-zero
// morph weights as (weight, target index bits)) and sb_morph (the model's deltas, target-major:
// [(t * N + v) * A + a] from u_deform.morph_base).
//
// The glTF order: morph targets first (A + sum w_t dA_t), then the skin (sum w_i M_i, M_i = joint world x
// inverse bind). The blended skin matrix is folded into the instance matrix (m0..m3 of the VertexIn this
// returns), so the caller's normal_matrix (the cofactor) and tangent transform apply to the product, as the
// reference (wgpu_cars/scene/animation.py deform) applies the inverse transpose of the blend.
// Flags: SKINNED, SKIN8 (8 influences), JOINTS_STORAGE, MORPHED, DEFORM_NORMALS (also normals and tangents:
// not in shadows).

#if SKINNED
fn joint(j: u32) -> mat4x4f {
#if JOINTS_STORAGE
    return sb_joints[u_deform.joint_base + j];
#else
    return u_joints.m[j];
#endif
}

fn skin_matrix(v: VertexIn) -> mat4x4f {
    if (u_deform.skinned == 0u) {
        return mat4x4f(vec4f(1.0, 0.0, 0.0, 0.0), vec4f(0.0, 1.0, 0.0, 0.0), vec4f(0.0, 0.0, 1.0, 0.0), vec4f(0.0, 0.0, 0.0, 1.0));
    }
    var m = joint(v.joints0.x) * v.weights0.x + joint(v.joints0.y) * v.weights0.y
          + joint(v.joints0.z) * v.weights0.z + joint(v.joints0.w) * v.weights0.w;
#if SKIN8
    m += joint(v.joints1.x) * v.weights1.x + joint(v.joints1.y) * v.weights1.y
       + joint(v.joints1.z) * v.weights1.z + joint(v.joints1.w) * v.weights1.w;
#endif
    return m;
}
#endif

#if MORPHED
// The sum over this object's non-zero weights of one attribute's delta (slot) at a local vertex.
fn morph_delta(local: u32, slot: u32) -> vec3f {
    var s = vec3f(0.0);
    if (slot == DEFORM_NONE) {
        return s;
    }
    let d = u_deform;
    for (var k = 0u; k < d.weight_count; k++) {
        let w = sb_morph_weights[d.weight_base + k];
        let t = bitcast<u32>(w.y);
        s += w.x * sb_morph[d.morph_base + (t * d.vertex_count + local) * d.stride + slot].xyz;
    }
    return s;
}

// A flat-normal primitive's corners are its own (3 per face, in order): the morphed face's normal from its corners.
fn morphed_face_normal(local: u32) -> vec3f {
    let c = local - local % 3u;
    let fb = u_deform.flat_base;
    let slot = u_deform.position_slot;
    let p0 = sb_morph[fb + c].xyz + morph_delta(c, slot);
    let p1 = sb_morph[fb + c + 1u].xyz + morph_delta(c + 1u, slot);
    let p2 = sb_morph[fb + c + 2u].xyz + morph_delta(c + 2u, slot);
    return cross(p1 - p0, p2 - p0);
}
#endif

// The vertex's skin matrix (the identity for a part that is only morphed).
fn vertex_skin(v: VertexIn) -> mat4x4f {
#if SKINNED
    return skin_matrix(v);
#else
    return mat4x4f(vec4f(1.0, 0.0, 0.0, 0.0), vec4f(0.0, 1.0, 0.0, 0.0), vec4f(0.0, 0.0, 1.0, 0.0), vec4f(0.0, 0.0, 0.0, 1.0));
#endif
}

// The vertex with its morphed position and the instance matrix times its skin matrix.
fn deformed_point(v: VertexIn, vertex_index: u32) -> VertexIn {
    var o = v;
#if MORPHED
    o.position = v.position + morph_delta(vertex_index - u_deform.vertex_base, u_deform.position_slot);
#endif
#if SKINNED
    let m = instance_matrix(v) * skin_matrix(v);
    o.m0 = m[0];
    o.m1 = m[1];
    o.m2 = m[2];
    o.m3 = m[3];
#endif
    return o;
}

#if DEFORM_NORMALS
// deformed_point, and the morphed normal and tangent; the bitangent keeps the UV mapping's handedness.
fn deformed_surface(v: VertexIn, vertex_index: u32) -> VertexIn {
    var o = deformed_point(v, vertex_index);
#if MORPHED
    let local = vertex_index - u_deform.vertex_base;
    if (u_deform.flat_base != DEFORM_NONE) {
        o.normal = safe_normalize(morphed_face_normal(local), v.normal);
    } else {
        o.normal = v.normal + morph_delta(local, u_deform.normal_slot);
    }
    o.tangent = v.tangent + morph_delta(local, u_deform.tangent_slot);
    let uv_sign = select(1.0, -1.0, dot(cross(v.normal, v.tangent), v.bitangent) < 0.0);
    o.bitangent = cross(o.normal, o.tangent) * uv_sign;
#endif
    return o;
}
#endif
