// One triangle that covers the viewport. uv (0,0) is the top-left corner,
// matching texture row 0. z = 0 is the far plane with reversed Z, so passes
// that bind the G-buffer depth read-only can mask sky or geometry pixels with
// the depth test alone.

struct FullscreenOut {
    @builtin(position) position: vec4f,
    @location(0) uv: vec2f,
};

@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> FullscreenOut {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    var o: FullscreenOut;
    o.position = vec4f(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, 0.0, 1.0);
    o.uv = p;
    return o;
}
