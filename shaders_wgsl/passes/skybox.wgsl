// Skybox: the environment behind the geometry. A full-screen triangle at
// z = 0 (the far plane with reversed Z) is depth-tested `greater-equal` (0 >= stored, so stored == 0) against the
// G-buffer depth, bound read-only: it lands only where no geometry was drawn,
// which is what the original's depth blit plus GL_LEQUAL achieved.

#include "common/math.wgsl"
#include "common/fullscreen.wgsl"
#include "common/camera.wgsl"
#include "common/envmap.wgsl"

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    let d = env_rotate(view_ray(in.uv), u_sky.rotation);
    let c = textureSampleLevel(t_env_cube, smp_linear, d, 0.0).rgb * u_sky.intensity;
    return vec4f(sanitize_hdr(c), 1.0);
}
