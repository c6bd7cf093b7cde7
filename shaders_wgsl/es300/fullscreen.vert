#version 300 es
// GLSL ES 3.00 reference for common/fullscreen.wgsl: one triangle that covers
// the viewport, from gl_VertexID alone (the original drew a two-triangle quad
// from a vertex buffer; the covered pixels and their TexCoords are the same).
// As in the WGSL, TexCoords (0, 0) is the top-left corner, texture row 0:
// the reference set runs through SPIR-V on WebGPU, whose clip space has +y
// at the top row of the target.

out vec2 TexCoords;

void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    TexCoords = p;
    // z = 0: the far plane with reversed Z, so depth-tested passes can mask sky or geometry
    gl_Position = vec4(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, 0.0, 1.0);
}
