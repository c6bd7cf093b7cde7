// The cost model's triangle microbenchmark (wgpu_cars/qa/floor.py): the G-buffer's own vertex stage
// (surface_vertex of common/material.wgsl, on the vertex layout of wgpu_cars/gpu/vertex.py) with a fragment
// stage that writes one value, so the time per triangle is the vertex work, primitive setup and
// rasterisation, without the material's shading.

#include "common/math.wgsl"
#include "common/vertex.wgsl"
#include "common/map_uv.wgsl"
#include "common/material.wgsl"

@vertex
fn vs_main(v: VertexIn) -> SurfaceVsOut {
    return surface_vertex(v);
}

@fragment
fn fs_main(in: SurfaceVsOut) -> @location(0) vec4f {
    return vec4f(in.normal, in.uv.x);
}
