// Shadow-map lookups for the lighting pass. Visibility: 1 = lit, 0 = shadowed.
// Requires u_shadow and, by variant, t_shadow_dir / t_shadow_point /
// t_shadow_spot, smp_shadow (linear comparison: each tap is a bilinear 2x2
// PCF on hardware) and smp_shadow_hard (nearest comparison).

override SHADOW_FILTER: u32 = SHADOW_FILTER_POISSON;
// More than one directional cascade. A pipeline constant, not the runtime
// count alone: lavapipe pays for the never-taken blend with the next cascade
// (a second filtered lookup) unless the code folds away (lighting 72 -> 62 ms at 720p).
override CASCADED: bool = true;

// The original's 16-point Poisson disk (LearnOpenGL / opengl-tutorial.org).
fn poisson_disk() -> array<vec2f, 16> {
    return array<vec2f, 16>(
        vec2f(-0.94201624, -0.39906216), vec2f(0.94558609, -0.76890725), vec2f(-0.094184101, -0.92938870), vec2f(0.34495938, 0.29387760),
        vec2f(-0.91588581, 0.45771432), vec2f(-0.81544232, -0.87912464), vec2f(-0.38277543, 0.27676845), vec2f(0.97484398, 0.75648379),
        vec2f(0.44323325, -0.97511554), vec2f(0.53742981, -0.47373420), vec2f(-0.26496911, -0.41893023), vec2f(0.79197514, 0.19090188),
        vec2f(-0.24188840, 0.99706507), vec2f(-0.81409955, 0.91437590), vec2f(0.19984126, 0.78641367), vec2f(0.14383161, -0.14100790));
}

// How far (in texels) the 2D filters reach from the lookup point. Wider taps
// see more of a sloped receiver's own depth, so the offset below grows with it.
fn filter_reach() -> f32 {
    if (SHADOW_FILTER == SHADOW_FILTER_PCF) {
        return 1.0; // four bilinear comparison taps over 3x3 texels
    }
    if (SHADOW_FILTER == SHADOW_FILTER_POISSON) {
        return u_shadow.poisson_radius;
    }
    return 0.0;
}

// Receiver offset along the normal, growing with the angle to the light
// (normal-offset bias, Holbert 2011): sin(theta) = sqrt(1 - (n.l)^2), in
// texels: the setting plus the filter's reach.
fn normal_offset(n: vec3f, l: vec3f, texel: f32, reach: f32) -> vec3f {
    let n_dot_l = clamp(dot(n, l), 0.0, 1.0);
    return n * ((u_shadow.normal_bias + reach) * texel * sqrt(1.0 - n_dot_l * n_dot_l));
}

#if DIR_SHADOWS
fn filter_2d_array(t: texture_depth_2d_array, uv: vec2f, layer: u32, z: f32, texel_uv: vec2f, px: vec2f) -> f32 {
    if (SHADOW_FILTER == SHADOW_FILTER_HARD) {
        return textureSampleCompareLevel(t, smp_shadow_hard, uv, layer, z);
    }
    var sum = 0.0;
    if (SHADOW_FILTER == SHADOW_FILTER_PCF) {
        // 3x3 PCF as four bilinear comparison taps half a texel off centre: together
        // they cover the 3x3 texels around the lookup with tent weights (1 2 1)^2 / 16,
        // for four texture reads instead of nine
        let h = 0.5 * texel_uv;
        sum += textureSampleCompareLevel(t, smp_shadow, uv + vec2f(-h.x, -h.y), layer, z);
        sum += textureSampleCompareLevel(t, smp_shadow, uv + vec2f(h.x, -h.y), layer, z);
        sum += textureSampleCompareLevel(t, smp_shadow, uv + vec2f(-h.x, h.y), layer, z);
        sum += textureSampleCompareLevel(t, smp_shadow, uv + vec2f(h.x, h.y), layer, z);
        return sum * 0.25;
    }
    // the original: 16 Poisson taps rotated per pixel by a random angle, radius in
    // texels, each a single (nearest) comparison as the original's GL_NEAREST map
    // gave; the per-pixel rotation dithers the penumbra. (Bilinear comparison taps
    // are free on hardware but cost 20 ms more at 720p on lavapipe.)
    var disk = poisson_disk();
    let angle = rand2(px) * TWO_PI;
    let c = cos(angle);
    let s = sin(angle);
    let radius = texel_uv * u_shadow.poisson_radius;
    for (var i = 0; i < 16; i++) {
        let o = vec2f(c * disk[i].x - s * disk[i].y, s * disk[i].x + c * disk[i].y);
        sum += textureSampleCompareLevel(t, smp_shadow_hard, uv + o * radius, layer, z);
    }
    return sum / 16.0;
}

fn dir_shadow_cascade(ci: u32, p: vec3f, n: vec3f, l: vec3f, px: vec2f) -> f32 {
    let texel = u_shadow.cascades[ci].texel;
    let c = u_shadow.dir_vp[ci] * vec4f(p + normal_offset(n, l, texel, filter_reach()), 1.0);
    let uv = vec2f(c.x * 0.5 + 0.5, 0.5 - c.y * 0.5);
    let z = c.z - u_shadow.bias * texel / u_shadow.cascades[ci].depth_range; // constant bias, in texels
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0)) || z >= 1.0) {
        return 1.0; // outside the map: nothing was rendered there that could cast
    }
    let texel_uv = vec2f(1.0 / f32(u_shadow.dir_map_size));
    return filter_2d_array(t_shadow_dir, uv, ci, max(z, 0.0), texel_uv, px);
}

// Cascade by view distance, blended over the last `blend` fraction of each slice.
fn dir_shadow(p: vec3f, n: vec3f, l: vec3f, view_dist: f32, px: vec2f) -> f32 {
    if (!CASCADED) {
        return dir_shadow_cascade(0u, p, n, l, px);
    }
    let count = u_shadow.cascade_count;
    var ci = 0u;
    while (ci + 1u < count && view_dist > u_shadow.cascades[ci].split_end) {
        ci++;
    }
    var vis = dir_shadow_cascade(ci, p, n, l, px);
    if (ci + 1u < count) {
        let end = u_shadow.cascades[ci].split_end;
        let start = select(0.0, u_shadow.cascades[max(ci, 1u) - 1u].split_end, ci > 0u);
        let band = max((end - start) * u_shadow.cascade_blend, 1e-4);
        let t = (view_dist - (end - band)) / band;
        if (t > 0.0) {
            vis = mix(vis, dir_shadow_cascade(ci + 1u, p, n, l, px), clamp(t, 0.0, 1.0));
        }
    }
    return vis;
}
#endif

#if POINT_SHADOWS
// Cube shadow: the map stores distance / range; one filtered comparison, plus
// (PCF and Poisson filters) four more taps one texel away across the face.
fn point_shadow(slot: u32, to_frag: vec3f, inv_range: f32, n: vec3f, l: vec3f, px: vec2f) -> f32 {
    let dist = length(to_frag);
    let texel = 2.0 * dist / f32(u_shadow.cube_size); // world size of a cube texel at this distance
    let reach = select(0.0, 1.0, SHADOW_FILTER != SHADOW_FILTER_HARD);
    let d = to_frag + normal_offset(n, l, texel, reach);
    let z = clamp(length(d) * inv_range - u_shadow.bias * texel * inv_range, 0.0, 1.0);
    var vis = textureSampleCompareLevel(t_shadow_point, smp_shadow, d, slot, z);
    if (SHADOW_FILTER != SHADOW_FILTER_HARD) {
        let up = select(vec3f(0.0, 1.0, 0.0), vec3f(1.0, 0.0, 0.0), abs(d.y) > 0.9 * length(d));
        let a = normalize(cross(d, up)) * texel;
        let b = normalize(cross(d, a)) * texel;
        vis += textureSampleCompareLevel(t_shadow_point, smp_shadow, d + a, slot, z);
        vis += textureSampleCompareLevel(t_shadow_point, smp_shadow, d - a, slot, z);
        vis += textureSampleCompareLevel(t_shadow_point, smp_shadow, d + b, slot, z);
        vis += textureSampleCompareLevel(t_shadow_point, smp_shadow, d - b, slot, z);
        vis *= 0.2;
    }
    return vis;
}
#endif

#if SPOT_SHADOWS
fn spot_shadow(slot: u32, p: vec3f, light_pos: vec3f, inv_range: f32, n: vec3f, l: vec3f, px: vec2f) -> f32 {
    let dist = length(p - light_pos);
    let texel = 2.0 * dist * u_shadow.spots[slot].tan_half_fov / f32(u_shadow.spot_size); // 2 d tan(half fov) / size
    let q = p + normal_offset(n, l, texel, select(0.0, 1.0, SHADOW_FILTER != SHADOW_FILTER_HARD));
    let c = u_shadow.spot_vp[slot] * vec4f(q, 1.0);
    if (c.w <= 0.0) {
        return 1.0;
    }
    let uv = vec2f(c.x / c.w * 0.5 + 0.5, 0.5 - c.y / c.w * 0.5);
    if (any(uv < vec2f(0.0)) || any(uv > vec2f(1.0))) {
        return 1.0;
    }
    let z = clamp(length(q - light_pos) * inv_range - u_shadow.bias * texel * inv_range, 0.0, 1.0);
    if (SHADOW_FILTER == SHADOW_FILTER_HARD) {
        return textureSampleCompareLevel(t_shadow_spot, smp_shadow_hard, uv, slot, z);
    }
    let h = 0.5 / f32(u_shadow.spot_size); // four bilinear comparison taps over 3x3 texels, as the sun's PCF
    var sum = textureSampleCompareLevel(t_shadow_spot, smp_shadow, uv + vec2f(-h, -h), slot, z);
    sum += textureSampleCompareLevel(t_shadow_spot, smp_shadow, uv + vec2f(h, -h), slot, z);
    sum += textureSampleCompareLevel(t_shadow_spot, smp_shadow, uv + vec2f(-h, h), slot, z);
    sum += textureSampleCompareLevel(t_shadow_spot, smp_shadow, uv + vec2f(h, h), slot, z);
    return sum * 0.25;
}
#endif
