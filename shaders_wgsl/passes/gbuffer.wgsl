// G-buffer pass: the original's geometry pass. Writes normal, albedo, ARM
// (AO, roughness, metallic) and, when any visible material emits, emissive.
// Position is not stored: the lighting pass reconstructs it from depth
// (reversed-Z depth32float), which keeps full precision at any distance from
// the origin where an fp16 position target would not.
//

#include "common/math.wgsl"
#include "common/vertex.wgsl"

// Tokuyoshi-Kaplanyan defaults as Filament's: screen-space variance and the clamp on the kernel
override SPECULAR_AA: bool = true;

// Material permutations are pipeline constants, not runtime branches: on
// lavapipe an untaken branch around a texture tap still costs most of the tap
// (measured: 58 ms with runtime flags vs 31 ms folded, 1280x720). MAPS holds
// the bits below for the maps a material has (wgpu_cars/gpu/uploads.py);
// ALPHA_MODE is 0 opaque (no discard code at all), 1 mask, 2 dither.
override MAPS: u32 = 0u;
override ALPHA_MODE: u32 = 0u;
override SPECULAR_AA_VARIANCE: f32 = 0.15;
override SPECULAR_AA_THRESHOLD: f32 = 0.2;

struct VsOut {
    @builtin(position) position: vec4f,
    @location(0) normal: vec3f,
    @location(1) tangent: vec3f,
    @location(2) uv: vec2f,
    @location(3) handedness: f32,
};

@vertex
fn vs_main(v: VertexIn) -> VsOut {
    let m = instance_matrix(v);
    let world = m * vec4f(v.position, 1.0);
    let nm = normal_matrix(m);
    // the original's TBN: normal by the inverse transpose, Gram-Schmidt for T
    let n = safe_normalize(nm * v.normal, vec3f(0.0, 1.0, 0.0));
    var t = (m * vec4f(v.tangent, 0.0)).xyz;
    t = safe_normalize(t - dot(t, n) * n, vec3f(1.0, 0.0, 0.0));
    let det_sign = select(1.0, -1.0, dot(m[0].xyz, cross(m[1].xyz, m[2].xyz)) < 0.0);
    let uv_sign = select(1.0, -1.0, dot(cross(v.normal, v.tangent), v.bitangent) < 0.0);
    var o: VsOut;
    o.position = u_frame.view_proj * world;
    o.normal = n;
    o.tangent = t;
    o.uv = v.uv;
    o.handedness = uv_sign * det_sign;
    return o;
}

struct GBufferOut {
    @location(0) normal: vec4f,
    @location(1) albedo: vec4f,
    @location(2) arm: vec4f,
#if EMISSIVE
    @location(3) emissive: vec4f,
#endif
};

@fragment
fn fs_main(in: VsOut, @builtin(front_facing) front: bool) -> GBufferOut {
    let uv = in.uv * u_material.uv_scale + u_material.uv_offset;
    // Maps a material does not have are not sampled at all (the branches fold
    // away); every implicit-derivative tap comes before any discard.
    var base = u_material.base_color;
    if ((MAPS & MAP_BASE_COLOR) != 0u) {
        base *= textureSample(t_base_color, smp_material, uv);
    }
    var tn_raw = vec3f(0.5, 0.5, 1.0);
    if ((MAPS & MAP_NORMAL) != 0u) {
        tn_raw = textureSample(t_normal, smp_material, uv).xyz;
    }
    var arm_tex = vec3f(1.0); // AO, roughness, metallic
    if ((MAPS & MAP_PACKED_ARM) != 0u) {
        arm_tex = textureSample(t_ao, smp_material, uv).rgb;
    } else {
        if ((MAPS & MAP_AO) != 0u) {
            arm_tex.x = textureSample(t_ao, smp_material, uv).r;
        }
        if ((MAPS & MAP_ROUGHNESS) != 0u) {
            arm_tex.y = textureSample(t_roughness, smp_material, uv).r;
        }
        if ((MAPS & MAP_METALLIC) != 0u) {
            arm_tex.z = textureSample(t_metallic, smp_material, uv).r;
        }
    }
#if EMISSIVE
    var emissive_tex = vec3f(1.0);
    if ((MAPS & MAP_EMISSIVE) != 0u) {
        emissive_tex = textureSample(t_emissive, smp_material, uv).rgb;
    }
#endif

    // two-sided surfaces (front or no culling) shade back faces with the flipped normal
    let face = select(-1.0, 1.0, front);
    let ng = safe_normalize(in.normal, vec3f(0.0, 1.0, 0.0)) * face;
    var t = safe_normalize(in.tangent - dot(in.tangent, ng) * ng, vec3f(1.0, 0.0, 0.0));
    let b = cross(ng, t) * in.handedness * face;
    var n = ng;
    if ((MAPS & MAP_NORMAL) != 0u) {
        var tn = tn_raw * 2.0 - 1.0;
        tn = vec3f(tn.xy * u_material.normal_scale, tn.z);
        n = safe_normalize(t * tn.x + b * tn.y + ng * tn.z, ng);
    }

    let ao = arm_tex.x * u_material.ao;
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

    if (ALPHA_MODE == ALPHA_MODE_MASK && base.a < u_material.alpha_cutoff) {
        discard;
    }
    if (ALPHA_MODE == ALPHA_MODE_DITHER && u_material.opacity < bayer4(vec2u(in.position.xy))) {
        discard;
    }

    var o: GBufferOut;
    o.normal = vec4f(n, 1.0);
    o.albedo = vec4f(clamp(base.rgb, vec3f(0.0), vec3f(1.0)), 1.0);
    o.arm = vec4f(clamp(ao, 0.0, 1.0), roughness, metallic, 1.0);
#if EMISSIVE
    o.emissive = vec4f(sanitize_hdr(emissive_tex * u_material.emissive), 1.0);
#endif
    return o;
}
