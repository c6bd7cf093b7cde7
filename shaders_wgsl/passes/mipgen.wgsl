// Mip generation: each level is the 2x2 box average of the level above,
// taken with one bilinear tap at the centre of the four source texels.

#include "common/fullscreen.wgsl"

@fragment
fn fs_main(in: FullscreenOut) -> @location(0) vec4f {
    return textureSampleLevel(t_src, smp_linear, in.uv, 0.0);
}
