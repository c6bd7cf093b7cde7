// Tiled light culling, one fragment per screen tile (the target is tiles_x by
// tiles_y texels, rgba32uint):
//   1. the tile's view-depth range from its TILE x TILE G-buffer depth texels;
//   2. every candidate point/spot light's range sphere against the tile's
//      frustum: four side planes through the eye, and the depth range;
//   3. the survivors as a 128-bit mask (bit j of word w is candidate
//      32 w + j). A mask, not a list, so the lighting pass adds lights in the
//      same order every frame: the image is bit-for-bit deterministic.
// A fragment pass rather than a compute pass with workgroup atomics and
// barriers: lavapipe runs those an order of magnitude slower (measured 21 ms
// at 1280x720 for the compute version; this one reads each depth texel once).
// Sky-only tiles get no lights (the lighting pass does not run there anyway).
// FRONT (the transparent pass's masks): the lights of the tile's frustum in front
// of its farthest opaque surface, from the near plane on, and to the far plane
// where the tile shows sky: a blended surface can be anywhere in that range.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"

override TILE: u32 = 16u;
override FRONT: bool = false;

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4u {
    let tile = vec2u(in.position.xy);
    let size = textureDimensions(t_depth);
    let p0 = tile * TILE;
    let p1 = min(p0 + TILE, size);
    var dmin = 2.0;
    var dmax = 0.0;
    var dall = 2.0; // FRONT: the farthest depth, sky (0) included
    for (var y = p0.y; y < p1.y; y++) {
        for (var x = p0.x; x < p1.x; x++) {
            let d = textureLoad(t_depth, vec2i(vec2u(x, y)), 0);
            if (FRONT) {
                dall = min(dall, d);
            } else if (d > 0.0) {
                dmin = min(dmin, d);
                dmax = max(dmax, d);
            }
        }
    }
    var mask = vec4u(0u);
    if (!FRONT && dmax <= 0.0) {
        return mask; // only sky
    }
    // reversed Z: the largest depth is the nearest point; linear_depth(0) is the far plane
    let znear = select(linear_depth(dmax), u_frame.near, FRONT);
    let zfar = select(linear_depth(dmin), linear_depth(dall), FRONT);
    // the tile's NDC bounds; plane normals point inwards (view space, camera at the origin, looking down -z)
    let x0 = f32(p0.x) / f32(size.x) * 2.0 - 1.0;
    let x1 = f32(p1.x) / f32(size.x) * 2.0 - 1.0;
    let y1 = 1.0 - f32(p0.y) / f32(size.y) * 2.0; // pixel rows grow downwards, NDC y upwards
    let y0 = 1.0 - f32(p1.y) / f32(size.y) * 2.0;
    let p00 = u_frame.proj[0][0];
    let p11 = u_frame.proj[1][1];
    let n0 = normalize(vec3f(p00, 0.0, x0));
    let n1 = normalize(vec3f(-p00, 0.0, -x1));
    let n2 = normalize(vec3f(0.0, p11, y0));
    let n3 = normalize(vec3f(0.0, -p11, -y1));
    let first = u_tiles.first;
    for (var i = 0u; i < u_tiles.candidates; i++) {
        let r = 1.0 / u_lights.lights[first + i].inv_range;
        let c = (u_frame.view * vec4f(u_lights.lights[first + i].position, 0.0)).xyz;
        let inside = (-c.z + r >= znear) && (-c.z - r <= zfar) && dot(n0, c) >= -r && dot(n1, c) >= -r && dot(n2, c) >= -r && dot(n3, c) >= -r;
        if (inside) {
            mask[i >> 5u] |= 1u << (i & 31u);
        }
    }
    return mask;
}
