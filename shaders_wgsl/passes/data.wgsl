// The data pass (wgpu_cars/passes/data.py): per-pixel data that needs per-instance data, for the render
// data outputs (docs/data.md): the instance id, the object-space position, the motion to the previous
// and the next frame, and for the "first" layer (blended surfaces included) the depth and the normal.
// It draws the G-buffer's geometry through the G-buffer's own vertex path (surface_vertex, the same
// instance matrices), into its own depth, so each pixel shows the surface the G-buffer shows; masked and
// dithered materials discard as the G-buffer does. Runs only when one of its outputs is asked for.
//
// Generated: `struct DataIn` (the per-draw stream: the id and the instance's index into s_clip) and
// `struct DataOut` (the targets of this render pass, at their locations), by passes/data.py.

#include "common/math.wgsl"
#include "common/vertex.wgsl"
#include "common/map_uv.wgsl"
#include "common/material.wgsl"

// as the G-buffer's: 0 opaque, 1 mask, 2 dither
override ALPHA_MODE: u32 = 0u;
// a blended material (layer "first"): every fragment with coverage > 0 is a surface
override BLENDED: bool = false;
// sample the material at all (masks and dithers need its coverage, the first layer its normal)
override MATERIAL: bool = false;

struct DataVsOut {
    @builtin(position) position: vec4f,
    @location(0) normal: vec3f,
    @location(1) tangent: vec3f,
    @location(2) uv: vec2f,
    @location(3) handedness: f32,
#if VERTEX_EXTRAS
    @location(4) color: vec4f,
    @location(5) uv1: vec2f,
#endif
    @location(6) @interpolate(flat) ident: u32,
    @location(7) object_pos: vec3f,
#if MOTION_ANY
    @location(8) clip_cur: vec4f,
    @location(9) clip_prev: vec4f,
    @location(10) clip_next: vec4f,
#endif
};

#if DEFORMED
#include "common/deform.wgsl"
#endif

@vertex
fn vs_main(in_v: VertexIn, d: DataIn, @builtin(vertex_index) vertex_index: u32) -> DataVsOut {
#if DEFORMED
    // skins and morph targets, as the G-buffer draws them: the morphed position, the instance matrix times the skin
    let v = deformed_surface(in_v, vertex_index);
#else
    let v = in_v;
#endif
    let s = surface_vertex(v);
    var o: DataVsOut;
    o.position = s.position;
    o.normal = s.normal;
    o.tangent = s.tangent;
    o.uv = s.uv;
    o.handedness = s.handedness;
#if VERTEX_EXTRAS
    o.color = s.color;
    o.uv1 = s.uv1;
#endif
    o.ident = d.ident.x;
    o.object_pos = v.position;
#if MOTION_ANY
    // object space -> clip space of this, the previous and the next frame: each composed on the CPU in float64
    // (a skinned vertex: through this frame's skin matrix in all three; its deformation's own motion is not counted)
    var p = vec4f(v.position, 1.0);
#if DEFORMED
    p = vertex_skin(in_v) * p;
#endif
    let base = d.ident.y * 3u;
    o.clip_cur = s_clip[base] * p;
    o.clip_prev = s_clip[base + 1u] * p;
    o.clip_next = s_clip[base + 2u] * p;
#endif
    return o;
}

#if MOTION_ANY
// framebuffer pixel coordinates (x right, y down, pixel centres at +0.5) of a clip-space position
fn clip_to_pixel(c: vec4f) -> vec2f {
    let ndc = c.xy / c.w;
    return vec2f(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5) * u_frame.viewport;
}

// pixels from this frame's position to the other frame's; 0 where the point is behind the other camera
fn motion_to(cur: vec4f, other: vec4f) -> vec2f {
    if (other.w <= u_frame.near * 1e-3) {
        return vec2f(0.0);
    }
    let m = clip_to_pixel(other) - clip_to_pixel(cur);
    return vec2f(finite_or(m.x, 0.0), finite_or(m.y, 0.0));
}
#endif

@fragment
fn fs_main(in: DataVsOut, @builtin(front_facing) front: bool) -> DataOut {
    var out: DataOut;
    var n = vec3f(0.0);
    if (MATERIAL) {
        var s: SurfaceVsOut;
        s.position = in.position;
        s.normal = in.normal;
        s.tangent = in.tangent;
        s.uv = in.uv;
        s.handedness = in.handedness;
#if VERTEX_EXTRAS
        s.color = in.color;
        s.uv1 = in.uv1;
#endif
        let m = sample_material(s, front);
        n = m.n;
        if (ALPHA_MODE == ALPHA_MODE_MASK && coverage(m) < u_material.alpha_cutoff) {
            discard;
        }
        if (ALPHA_MODE == ALPHA_MODE_DITHER && coverage(m) < bayer4(vec2u(in.position.xy))) {
            discard;
        }
        if (BLENDED && !(finite_or(coverage(m), 0.0) > 0.0)) {
            discard;
        }
    }
#if INSTANCE
    out.instance = in.ident;
#endif
#if COORDS
    out.coords = vec4f(in.object_pos, 1.0);
#endif
#if MOTION
    out.motion = motion_to(in.clip_cur, in.clip_prev);
#endif
#if MOTION_NEXT
    out.motion_next = motion_to(in.clip_cur, in.clip_next);
#endif
#if NORMAL
    out.normal = vec4f(n, 1.0);
#endif
    return out;
}
