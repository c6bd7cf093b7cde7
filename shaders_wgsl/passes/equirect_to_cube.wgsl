// Equirectangular HDR -> cubemap, one invocation per face texel (compute); smp_equirect
// repeats in u and clamps in v (passes/environment.py).

#include "common/math.wgsl"
#include "common/envmap.wgsl"

@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3u) {
    let size = textureDimensions(st_cube).x;
    if (gid.x >= size || gid.y >= size) {
        return;
    }
    let st = (vec2f(gid.xy) + 0.5) / f32(size);
    let d = cube_direction(gid.z, st);
    let c = textureSampleLevel(t_equirect, smp_equirect, equirect_uv(d), 0.0).rgb;
    textureStore(st_cube, gid.xy, gid.z, vec4f(sanitize_hdr(c), 1.0));
}
