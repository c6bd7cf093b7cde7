"""SSAO: the original's hemisphere-kernel occlusion, then a box or bilateral blur.

Half resolution is what makes SSAO affordable on a software rasteriser (64
taps at full 1280x720 cost about 250 ms on lavapipe, a quarter of that at
half). The lighting pass upsamples half-resolution AO with a depth-aware
(joint bilateral) filter so edges stay sharp. AO multiplies only the ambient
term.
"""

from __future__ import annotations

import numpy as np

from ..frame import resources as R
from ..frame.data import Owned, Sampler, Uniform
from ..frame.graph import TextureDesc
from ..gpu import bindings as B
from ..gpu import textures as T
from ..gpu.pipelines import RenderProgram
from ..gpu.uniforms import Struct
from ..limits import SSAO_MAX_SAMPLES
from .base import FRAME_GROUP, Pass, draw_fullscreen

MAX_SAMPLES = SSAO_MAX_SAMPLES
SSAO_FORMAT = "rg16float"  # R: AO (1 = open), G: view depth (for the bilateral filters)

SSAO = Struct("SSAOParams", [
    ("kernel", f"array<vec4f, {MAX_SAMPLES}>"),
    ("radius", "f32"),  # world units
    ("bias", "f32"),  # world units
    ("out_size", "vec2f"),  # the AO target, pixels
    ("full_size", "vec2f"),  # the depth it reads, pixels
])


def _params(ctx) -> bytes:
    s = ctx.frame.settings.ssao
    out, depth = ctx.texture(R.SSAO_RAW), ctx.texture(R.DEPTH)
    return SSAO.pack(kernel=ctx.owner.kernel(s.samples), radius=s.radius, bias=s.bias, out_size=(out.width, out.height),
                     full_size=(depth.width, depth.height))


SSAO_GROUP = B.BindGroupSpec("ssao", [B.uniform("u_ssao", SSAO, B.FS, source=Uniform(_params)),
                                      B.texture("t_depth", sample="depth", source=R.DEPTH),
                                      B.texture("t_gb_normal", sample="unfilterable-float", source=R.GB_NORMAL),
                                      B.texture("t_noise", sample="unfilterable-float", source=Owned(lambda ctx: ctx.owner.noise))])
BLUR_GROUP = B.BindGroupSpec("ssao_blur", [B.texture("t_ssao_raw", sample="unfilterable-float", source=R.SSAO_RAW),
                                           B.texture("t_gb_normal", sample="unfilterable-float", source=R.GB_NORMAL)])
# the box blur reads 2x2 texels per bilinear tap: four taps for the 4x4 box, no normals
BOX_GROUP = B.BindGroupSpec("ssao_blur_box", [B.texture("t_ssao_raw", source=R.SSAO_RAW),
                                               B.sampler("smp_linear", source=Sampler("linear"))])
def target(resolution: str) -> TextureDesc:
    return TextureDesc(SSAO_FORMAT, scale=0.5 if resolution == "half" else 1.0)


def make_kernel(n: int, seed: int = 0) -> np.ndarray:
    """The original's kernel: points in the +z hemisphere, scaled by lerp(0.1, 1, (i/n)^2) toward the centre."""
    rng = np.random.default_rng(seed)
    k = np.empty((n, 4), np.float32)
    for i in range(n):
        v = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(0, 1)])
        v /= max(np.linalg.norm(v), 1e-9)
        v *= rng.uniform(0, 1)
        t = i / n
        v *= 0.1 + (1.0 - 0.1) * t * t
        k[i] = (*v, 0.0)
    return k


def make_noise(seed: int = 1) -> np.ndarray:
    """The original's 4x4 rotation noise: random (x, y, 0) vectors in [-1, 1]^2."""
    rng = np.random.default_rng(seed)
    n = np.zeros((4, 4, 4), np.float32)
    n[:, :, 0:2] = rng.uniform(-1, 1, (4, 4, 2))
    return n


def ssao_program(samples: int) -> RenderProgram:
    return RenderProgram.create("passes/ssao.wgsl", [FRAME_GROUP, SSAO_GROUP], constants={"SAMPLES": samples},
                                targets=[SSAO_FORMAT], vs_entry="vs_fullscreen")


def blur_program(box: bool) -> RenderProgram:
    return RenderProgram.create("passes/ssao_blur.wgsl", [None, BOX_GROUP if box else BLUR_GROUP], flags={"BOX": box},
                                targets=[SSAO_FORMAT], vs_entry="vs_fullscreen")


class SSAOPass(Pass):
    """The occlusion itself; owns the kernels (one per sample count) and the 4x4 rotation noise."""

    name = "ssao"
    sections = ("ssao",)

    def __init__(self):
        self._noise_data = make_noise()
        self.noise = None  # the 4x4 texture, made in the upload stage
        self._kernels: dict = {}

    def set_noise(self, noise: np.ndarray) -> None:
        """Replace the 4x4 rotation noise (tests and the stress suite use this for degenerate cases)."""
        noise = np.asarray(noise, np.float32).reshape(4, 4, -1)
        if noise.shape[2] < 4:
            noise = np.concatenate([noise, np.zeros((4, 4, 4 - noise.shape[2]), np.float32)], axis=2)
        self._noise_data, self.noise = noise, None

    def kernel(self, n: int) -> np.ndarray:
        if n not in self._kernels:
            k = np.zeros((MAX_SAMPLES, 4), np.float32)
            k[:n] = make_kernel(n)
            self._kernels[n] = k
        return self._kernels[n]

    def setup(self, b, f):
        s = f.settings.ssao
        if not s.enabled:
            b.off("ssao.enabled=false")
        b.read(R.DEPTH)
        b.read(R.GB_NORMAL)
        b.create(R.SSAO_RAW, target(s.resolution))

    @classmethod
    def variants(cls):
        return [ssao_program(n) for n in (4, 8, 16, 32, 64)]

    def upload(self, f, data):
        if self.noise is None:
            self.noise = T.upload(f.device, self._noise_data, "rgba16float", mips=False, label="ssao_noise")

    def record(self, ctx):
        draw_fullscreen(ctx, ssao_program(ctx.frame.settings.ssao.samples), ctx.view(R.SSAO_RAW), with_frame=True, clear=(1, 0, 0, 1))


class SSAOBlurPass(Pass):
    name = "ssao_blur"
    sections = ("ssao",)

    def setup(self, b, f):
        s = f.settings.ssao
        if not s.enabled:
            b.off("ssao.enabled=false")
        b.read(R.SSAO_RAW)
        b.read(R.GB_NORMAL)
        b.create(R.SSAO, target(s.resolution))

    @classmethod
    def variants(cls):
        return [blur_program(b) for b in (False, True)]

    def record(self, ctx):
        draw_fullscreen(ctx, blur_program(ctx.frame.settings.ssao.blur == "box"), ctx.view(R.SSAO), clear=(1, 0, 0, 1))
