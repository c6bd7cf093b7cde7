// A lit mesh's vertex stage and its material at a fragment, shared by the G-buffer
// (passes/gbuffer.wgsl) and the transparent forward pass (passes/transparent.wgsl).
// Requires u_frame, the material group (u_material, t_<slot>, smp_<slot>: each map has its
// own sampler, from its glTF sampler), VertexIn and common/map_uv.wgsl; flags VERTEX_EXTRAS (the model's second
// vertex stream: colour and uv1) and EMISSIVE. The glTF extensions' layers: LAYERED (any of CLEARCOAT, SHEEN,
// SPECULAR_COLOR: MaterialSample.layers, common/layer_input.wgsl), TRANSMISSION (the transparent pass's
// transmissive draws) and one TEX_<SLOT> flag per extension map (group 3, wgpu_cars/materials.py ext_group).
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
#if TRANSMISSION
    @location(6) model_scale: f32, // the instance's scale (cube root of |det|): KHR_materials_volume's thickness is in model units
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
#if TRANSMISSION
    o.model_scale = pow(abs(dot(m[0].xyz, cross(m[1].xyz, m[2].xyz))), 1.0 / 3.0);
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
#if LAYERED
    layers: LayerInput, // the glTF extensions' layers (common/layer_input.wgsl)
#endif
#if TRANSMISSION
    transmission: f32, // KHR_materials_transmission: factor x map (R)
    thickness: f32, // KHR_materials_volume: model units, factor x map (the file's G, as the loaders extract it)
#endif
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

#if LAYERED
    var cc_kernel = 0.0; // the coat's roughness is widened by the same kernel (sample_layers)
#endif
    if (SPECULAR_AA) {
        // Tokuyoshi and Kaplanyan 2019, "Improved Geometric Specular Antialiasing":
        // widen alpha^2 by the screen-space variance of the normal.
        let du = dpdx(n);
        let dv = dpdy(n);
        let variance = SPECULAR_AA_VARIANCE * (dot(du, du) + dot(dv, dv));
        let kernel = min(2.0 * variance, SPECULAR_AA_THRESHOLD);
        let a = roughness * roughness;
        roughness = sqrt(sqrt(clamp(a * a + kernel, 0.0, 1.0)));
#if LAYERED
        cc_kernel = kernel;
#endif
    }
    o.base = base;
    o.n = n;
    o.ao = clamp(ao, 0.0, 1.0);
    o.roughness = roughness;
    o.metallic = metallic;
    o.specular = clamp(finite_or(specular, 0.5), 0.0, 1.0);
#if LAYERED
    o.layers = sample_layers(in, ng, t, b, cc_kernel);
#endif
#if TRANSMISSION
    var transmission = u_material.transmission;
    var thickness = u_material.thickness;
#if TEX_TRANSMISSION
    transmission *= textureSample(t_transmission, smp_transmission, ext_uv(u_material.uv_transmission, in)).r;
#endif
#if TEX_THICKNESS
    thickness *= textureSample(t_thickness, smp_thickness, ext_uv(u_material.uv_thickness, in)).r;
#endif
    o.transmission = clamp(finite_or(transmission, 0.0), 0.0, 1.0);
    o.thickness = max(finite_or(thickness, 0.0), 0.0);
#endif
    return o;
}

// Where an extension map samples: its own UV set and matrix (MAP_SHARED_UV covers the base maps only)
fn ext_uv(t: MapUV, in: SurfaceVsOut) -> vec2f {
#if VERTEX_EXTRAS
    return transform_uv(t, uv_set(t, in.uv, in.uv1));
#else
    return transform_uv(t, in.uv);
#endif
}

#if LAYERED
// The layers' inputs at this fragment: each extension's factors times its maps (KHR_materials_clearcoat,
// _sheen, _specular); ng, t, b: the face-corrected tangent frame of sample_material; kernel: its specular-AA
// widening of alpha^2, applied to the coat's roughness too.
fn sample_layers(in: SurfaceVsOut, ng: vec3f, t: vec3f, b: vec3f, kernel: f32) -> LayerInput {
    var o = neutral_layers(ng);
    var tint = u_material.specular_color;
    var weight = u_material.specular_weight;
#if TEX_SPECULAR_COLOR
    tint *= textureSample(t_specular_color, smp_specular_color, ext_uv(u_material.uv_specular_color, in)).rgb;
#endif
#if TEX_SPECULAR_WEIGHT
    weight *= textureSample(t_specular_weight, smp_specular_weight, ext_uv(u_material.uv_specular_weight, in)).r;
#endif
    o.specular_tint = max(tint, vec3f(0.0));
    o.specular_weight = clamp(finite_or(weight, 1.0), 0.0, 1.0);
    var cc = u_material.clearcoat;
    var cc_rough = u_material.clearcoat_roughness;
#if TEX_CLEARCOAT
    cc *= textureSample(t_clearcoat, smp_clearcoat, ext_uv(u_material.uv_clearcoat, in)).r;
#endif
#if TEX_CLEARCOAT_ROUGHNESS
    cc_rough *= textureSample(t_clearcoat_roughness, smp_clearcoat_roughness, ext_uv(u_material.uv_clearcoat_roughness, in)).r;
#endif
#if TEX_CLEARCOAT_NORMAL
    var tn = textureSample(t_clearcoat_normal, smp_clearcoat_normal, ext_uv(u_material.uv_clearcoat_normal, in)).xyz * 2.0 - 1.0;
    tn = vec3f(tn.xy * u_material.clearcoat_normal_scale, tn.z);
    o.clearcoat_n = safe_normalize(t * tn.x + b * tn.y + ng * tn.z, ng);
#endif
    o.clearcoat = clamp(finite_or(cc, 0.0), 0.0, 1.0);
    let a = clamp(finite_or(cc_rough, 0.0), 0.0, 1.0);
    o.clearcoat_roughness = sqrt(sqrt(clamp(a * a * a * a + kernel, 0.0, 1.0)));
    var sheen = u_material.sheen_color;
    var sheen_rough = u_material.sheen_roughness;
#if TEX_SHEEN_COLOR
    sheen *= textureSample(t_sheen_color, smp_sheen_color, ext_uv(u_material.uv_sheen_color, in)).rgb;
#endif
#if TEX_SHEEN_ROUGHNESS
    sheen_rough *= textureSample(t_sheen_roughness, smp_sheen_roughness, ext_uv(u_material.uv_sheen_roughness, in)).r;
#endif
    o.sheen_color = clamp(sheen, vec3f(0.0), vec3f(1.0));
    o.sheen_roughness = clamp(finite_or(sheen_rough, 0.0), 0.0, 1.0);
    return o;
}
#endif

// Coverage: base colour alpha (factor x map x vertex colour) x opacity (glTF alpha, MTL d).
fn coverage(m: MaterialSample) -> f32 {
    return m.base.a * u_material.opacity;
}
