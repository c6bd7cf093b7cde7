// A lit mesh's vertex stage and its material at a fragment, shared by the G-buffer
// (passes/gbuffer.wgsl) and the transparent forward pass (passes/transparent.wgsl).
// Requires u_frame, the material group (u_material, t_<slot>, smp_<slot>: each map has its
// own sampler, from its glTF sampler), VertexIn and common/map_uv.wgsl; flags VERTEX_EXTRAS (the model's second
// vertex stream: colour and uv1) and EMISSIVE.
//
// Material permutations are pipeline constants, not runtime branches: on
// lavapipe an untaken branch around a texture tap still costs most of the tap
// (measured: 58 ms with runtime flags vs 31 ms folded, 1280x720). MAPS holds
// the MAP bits for the maps a material has (wgpu_cars/gpu/uploads.py).
override MAPS: u32 = 0u;
// Tokuyoshi-Kaplanyan defaults as Filament's: screen-space variance and the clamp on the kernel
override SPECULAR_AA: bool = true;
override SPECULAR_AA_VARIANCE: f32 = 0.15;
override SPECULAR_AA_THRESHOLD: f32 = 0.2;

struct SurfaceVsOut {
    @builtin(position) position: vec4f,
    @location(0) normal: vec3f,
    @location(1) tangent: vec3f,
    @location(2) uv: vec2f,
    @location(3) handedness: f32,
#if VERTEX_EXTRAS
    @location(4) color: vec4f, // linear RGBA vertex colour (glTF COLOR_0)
    @location(5) uv1: vec2f, // the second UV set (glTF TEXCOORD_1)
#endif
};

fn surface_vertex(v: VertexIn) -> SurfaceVsOut {
    let m = instance_matrix(v);
    let world = m * vec4f(v.position, 1.0);
    let nm = normal_matrix(m);
    // the original's TBN: normal by the inverse transpose, Gram-Schmidt for T
    let n = safe_normalize(nm * v.normal, vec3f(0.0, 1.0, 0.0));
    var t = (m * vec4f(v.tangent, 0.0)).xyz;
    t = safe_normalize(t - dot(t, n) * n, vec3f(1.0, 0.0, 0.0));
    let det_sign = select(1.0, -1.0, dot(m[0].xyz, cross(m[1].xyz, m[2].xyz)) < 0.0);
    let uv_sign = select(1.0, -1.0, dot(cross(v.normal, v.tangent), v.bitangent) < 0.0);
    var o: SurfaceVsOut;
    o.position = u_frame.view_proj * world;
    o.normal = n;
    o.tangent = t;
    o.uv = v.uv;
    o.handedness = uv_sign * det_sign;
#if VERTEX_EXTRAS
    o.color = v.color;
    o.uv1 = v.uv1;
#endif
    return o;
}

// Where one map samples: its UV set through its matrix (common/map_uv.wgsl). With MAP_SHARED_UV every
// map has the same mapping, held in uv_base_color: the same expression for every tap, so one texture
// coordinate (and one set of implicit derivatives) serves them all.
fn map_uv(t: MapUV, in: SurfaceVsOut) -> vec2f {
    if ((MAPS & MAP_SHARED_UV) != 0u) {
        return shared_uv(in);
    }
#if VERTEX_EXTRAS
    return transform_uv(t, uv_set(t, in.uv, in.uv1));
#else
    return transform_uv(t, in.uv); // no second UV set on this model: texcoord 1 falls back to the first
#endif
}

fn shared_uv(in: SurfaceVsOut) -> vec2f {
#if VERTEX_EXTRAS
    return transform_uv(u_material.uv_base_color, uv_set(u_material.uv_base_color, in.uv, in.uv1));
#else
    return transform_uv(u_material.uv_base_color, in.uv);
#endif
}

struct MaterialSample {
    base: vec4f, // base colour x map x vertex colour; .a is the coverage before opacity
    n: vec3f, // shading normal, flipped on back faces
    ao: f32,
    roughness: f32, // widened by specular AA
    metallic: f32,
    specular: f32, // specular level: F0 of the dielectric part = 0.08 x this
    emissive: vec3f,
};

// The material at this fragment. Maps a material does not have are not sampled at
// all (the branches fold away); every implicit-derivative tap (and the specular-AA
// derivatives) comes here, before the caller's discards.
fn sample_material(in: SurfaceVsOut, front: bool) -> MaterialSample {
    var base = u_material.base_color;
    if ((MAPS & MAP_BASE_COLOR) != 0u) {
        base *= textureSample(t_base_color, smp_base_color, map_uv(u_material.uv_base_color, in));
    }
#if VERTEX_EXTRAS
    base *= in.color;
#endif
    var tn_raw = vec3f(0.5, 0.5, 1.0);
    if ((MAPS & MAP_NORMAL) != 0u) {
        tn_raw = textureSample(t_normal, smp_normal, map_uv(u_material.uv_normal, in)).xyz;
    }
    var arm_tex = vec3f(1.0); // AO, roughness, metallic
    if ((MAPS & MAP_PACKED_ARM) != 0u) {
        arm_tex = textureSample(t_ao, smp_ao, map_uv(u_material.uv_ao, in)).rgb;
    } else {
        if ((MAPS & MAP_AO) != 0u) {
            arm_tex.x = textureSample(t_ao, smp_ao, map_uv(u_material.uv_ao, in)).r;
        }
        if ((MAPS & MAP_ROUGHNESS) != 0u) {
            arm_tex.y = textureSample(t_roughness, smp_roughness, map_uv(u_material.uv_roughness, in)).r;
        }
        if ((MAPS & MAP_METALLIC) != 0u) {
            arm_tex.z = textureSample(t_metallic, smp_metallic, map_uv(u_material.uv_metallic, in)).r;
        }
    }
    var specular = u_material.specular;
    if ((MAPS & MAP_SPECULAR) != 0u) {
        specular *= textureSample(t_specular, smp_specular, map_uv(u_material.uv_specular, in)).r;
    }
    var o: MaterialSample;
#if EMISSIVE
    var emissive_tex = vec3f(1.0);
    if ((MAPS & MAP_EMISSIVE) != 0u) {
        emissive_tex = textureSample(t_emissive, smp_emissive, map_uv(u_material.uv_emissive, in)).rgb;
    }
    o.emissive = sanitize_hdr(emissive_tex * u_material.emissive);
#endif

    // two-sided surfaces (double-sided materials, front or no culling) shade back faces with the flipped normal
    let face = select(-1.0, 1.0, front);
    let ng = safe_normalize(in.normal, vec3f(0.0, 1.0, 0.0)) * face;
    var t = safe_normalize(in.tangent - dot(in.tangent, ng) * ng, vec3f(1.0, 0.0, 0.0));
    let b = cross(ng, t) * in.handedness * face;
    var n = ng;
    if ((MAPS & MAP_NORMAL) != 0u) {
        var tn = tn_raw * 2.0 - 1.0;
        tn = vec3f(tn.xy * u_material.normal_scale, tn.z); // glTF normalTexture.scale
        n = safe_normalize(t * tn.x + b * tn.y + ng * tn.z, ng);
    }

    // glTF occlusionTexture.strength s: ao = 1 + s (map - 1), written as map s + (1 - s) (exactly the map at s = 1)
    let s = u_material.occlusion_strength;
    let ao = (arm_tex.x * s + (1.0 - s)) * u_material.ao;
    var roughness = clamp(arm_tex.y * u_material.roughness, 0.0, 1.0);
    let metallic = clamp(arm_tex.z * u_material.metallic, 0.0, 1.0);

    if (SPECULAR_AA) {
        // Tokuyoshi and Kaplanyan 2019, "Improved Geometric Specular Antialiasing":
        // widen alpha^2 by the screen-space variance of the normal.
        let du = dpdx(n);
        let dv = dpdy(n);
        let variance = SPECULAR_AA_VARIANCE * (dot(du, du) + dot(dv, dv));
        let kernel = min(2.0 * variance, SPECULAR_AA_THRESHOLD);
        let a = roughness * roughness;
        roughness = sqrt(sqrt(clamp(a * a + kernel, 0.0, 1.0)));
    }
    o.base = base;
    o.n = n;
    o.ao = clamp(ao, 0.0, 1.0);
    o.roughness = roughness;
    o.metallic = metallic;
    o.specular = clamp(finite_or(specular, 0.5), 0.0, 1.0);
    return o;
}

// Coverage: base colour alpha (factor x map x vertex colour) x opacity (glTF alpha, MTL d).
fn coverage(m: MaterialSample) -> f32 {
    return m.base.a * u_material.opacity;
}
