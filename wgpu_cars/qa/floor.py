"""The cost model of this device: unit costs measured once, and each pass's floor from what it does.

``wgpu-cars bench --floor`` (a roofline for a software rasteriser, DESIGN.md section 8):

1. **Unit costs** (:func:`measure_units`), each a microbenchmark in the spirit of ``tools/null_pass.py``,
   timed with the same GPU timestamps as ``--stats``, in interleaved rounds (medians):

   * a render pass's fixed cost, and per pixel the clear and store of each target format (``clear``),
     and a colour attachment kept (``keep``: load_op load, as the sky and the bloom upsamples have);
   * per fragment, a constant shader into one target of each format (``fragment``), each further render
     target (``target``), additive or premultiplied blending (``blend``), a depth test that passes,
     one that rejects (per pixel of the draw's rectangle) and a depth write;
   * per tap (8 taps in one shader, minus the constant shader): ``textureLoad`` of a 4-, 8- and 16-byte
     texel and of depth, bilinear (2D, 4 and 8 bytes), trilinear (2D mipmapped rgba8, implicit
     derivatives), cube bilinear and trilinear, depth comparison nearest and linear;
   * triangles of a closed mesh through the G-buffer program itself (the vertex layout of
     ``gpu/vertex.py``): the slope of the pass's time over two sphere tessellations of one screen size;
   * a compute dispatch: its fixed cost and the cost per invocation.

2. **What each pass does** (:class:`Probe`): one real frame is recorded through a probing pass
   context (``Renderer.context_class``): every wgpu pass a graph pass begins (its attachments, formats,
   sizes, load ops), every draw's program (so its WGSL, constants, targets, blending and depth state),
   the textures its bind groups hold, its triangles (index count x instances) and its fragments,
   counted exactly with an occlusion query around the draw. The taps per fragment are counted from the
   program's own WGSL (:mod:`wgpu_cars.qa.taps`), with the loop counts the pass's settings and frame give
   (:func:`runtime_counts`).

3. **The floor** of a pass is the sum of its unit costs: what it cannot do without on this device if
   every other instruction (arithmetic, branches, lanes masked off at triangle edges) were free. Next to
   it ``--stats``' median measured ms and their ratio: a ratio near 1 leaves nothing to take but the
   work itself; a large one is arithmetic or waste, which a structural change can attack.

Nothing here is tuned by hand: change a shader's taps, a target's format or a pass's size, and the
floor follows. :func:`packing` measures what a packed G-buffer would save (a microbenchmark of the
target sets and of the lighting pass's loads), without changing the G-buffer.
"""

from __future__ import annotations

import math
import statistics
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field

import numpy as np
import wgpu

from ..frame.data import PassContext, Sampler
from ..gpu.pipelines import CACHE
from . import taps as TC

U = wgpu.TextureUsage
K_TAPS = 8  # taps per microbenchmark shader
TAP_FORMAT = "rgba16float"  # the tap and depth microbenchmarks' target (the HDR format)
CLEAR_FORMATS = ("rgba16float", "rgba8unorm", "rgba8unorm-srgb", "rg16float", "rgba32uint", "depth32float")
COLOR_FORMATS = CLEAR_FORMATS[:-1]
FIXED_SIZE = (16, 16)  # the pass whose time is its fixed cost

# -- the microbenchmarks' WGSL ------------------------------------------------------------------------

_VS = """
struct VOut { @builtin(position) position: vec4f, };
@vertex fn vs(@builtin(vertex_index) i: u32) -> VOut {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    var o: VOut;
    o.position = vec4f(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, Z, 1.0);
    return o;
}
"""


def _out_type(fmt: str) -> tuple[str, str]:
    return ("vec4u", "vec4u(1u, 2u, 3u, 4u)") if fmt.endswith("uint") else ("vec4f", "vec4f(0.25, 0.5, 0.75, 1.0)")


def _const_fs(formats) -> str:
    fields = []
    sets = []
    for i, f in enumerate(formats):
        t, v = _out_type(f)
        fields.append(f"@location({i}) c{i}: {t},")
        sets.append(f"o.c{i} = {v};")
    return ("struct FOut { " + " ".join(fields) + " };\n@fragment fn fs(@builtin(position) p: vec4f) -> FOut {\n var o: FOut;\n "
            + " ".join(sets) + "\n return o;\n}\n")


# one tap per kind: a WGSL expression of `p` (the pixel), `i` (the tap) and `size` (the source's size); the declarations
_TAP_KINDS = {
    "load 8B": ("texture_2d<f32>", None, "textureLoad(t, clamp(vec2i(p.xy) + vec2i(i % 3 - 1, i / 3 - 1), vec2i(0), size - 1), 0)"),
    "load 4B": ("texture_2d<f32>", None, "textureLoad(t, clamp(vec2i(p.xy) + vec2i(i % 3 - 1, i / 3 - 1), vec2i(0), size - 1), 0)"),
    "load 16B": ("texture_2d<u32>", None,
                 "vec4f(textureLoad(t, clamp(vec2i(p.xy) + vec2i(i % 3 - 1, i / 3 - 1), vec2i(0), size - 1), 0))"),
    "load depth": ("texture_depth_2d", None,
                   "vec4f(textureLoad(t, clamp(vec2i(p.xy) + vec2i(i % 3 - 1, i / 3 - 1), vec2i(0), size - 1), 0))"),
    "bilinear 8B": ("texture_2d<f32>", "sampler",
                    "textureSampleLevel(t, s, (p.xy + vec2f(f32(i % 3) - 0.5, f32(i / 3) - 0.5)) / vec2f(size), 0.0)"),
    "bilinear 4B": ("texture_2d<f32>", "sampler",
                    "textureSampleLevel(t, s, (p.xy + vec2f(f32(i % 3) - 0.5, f32(i / 3) - 0.5)) / vec2f(size), 0.0)"),
    "gather 4B": ("texture_2d<f32>", "sampler", "textureGather(0, t, s, (p.xy + vec2f(f32(i % 3), f32(i / 3))) / vec2f(size))"),
    "trilinear": ("texture_2d<f32>", "sampler", "textureSample(t, s, p.xy / 400.0 + vec2f(f32(i), f32(i * 7)) * 0.003)"),
    "trilinear lod": ("texture_2d<f32>", "sampler",
                      "textureSampleLevel(t, s, p.xy / 400.0 + vec2f(f32(i), f32(i * 7)) * 0.003, 1.2 + 0.3 * sin(p.x * 0.01 + f32(i)))"),
    "cube bilinear": ("texture_cube<f32>", "sampler",
                      "textureSampleLevel(t, s, normalize(vec3f(p.xy / 640.0 - 1.0 + f32(i) * 0.002, 1.0)), 0.0)"),
    "cube trilinear": ("texture_cube<f32>", "sampler",
                       "textureSampleLevel(t, s, normalize(vec3f(p.xy / 640.0 - 1.0 + f32(i) * 0.002, 1.0)), "
                       "2.5 + 1.5 * sin(p.x * 0.01 + f32(i)))"),
    "compare nearest": ("texture_depth_2d_array", "sampler_comparison",
                        "vec4f(textureSampleCompareLevel(t, s, p.xy / 1024.0 + vec2f(f32(i % 3), f32(i / 3)) / 2048.0, 0, 0.5))"),
    "compare linear": ("texture_depth_2d_array", "sampler_comparison",
                       "vec4f(textureSampleCompareLevel(t, s, p.xy / 1024.0 + vec2f(f32(i % 3), f32(i / 3)) / 2048.0, 0, 0.5))"),
}


def _tap_fs(kind: str, k: int) -> str:
    tex_t, smp_t, expr = _TAP_KINDS[kind]
    decl = f"@group(0) @binding(0) var t: {tex_t};\n"
    if smp_t:
        decl += f"@group(0) @binding(1) var s: {smp_t};\n"
    body = "".join(f"    {{ let i = {i}; acc += {expr}; }}\n" for i in range(k))
    size = "vec2i(textureDimensions(t))" if not tex_t.startswith("texture_cube") else "vec2i(1)"
    return (decl + "@fragment fn fs(@builtin(position) p: vec4f) -> @location(0) vec4f {\n"
            f"    let size = {size};\n    var acc = vec4f(0.0);\n" + body + "    return acc * 0.125;\n}\n")


_CS = """
@group(0) @binding(0) var<storage, read_write> out: array<f32>;
@compute @workgroup_size(64) fn cs(@builtin(global_invocation_id) g: vec3u) {
    out[g.x] = f32(g.x) * 0.5;
}
"""

# the G-buffer's targets as they are, and one packing of them (measured by bench --floor, not used: another session is
# changing the G-buffer's targets; see _Bench._build_packing)
PACKING = {"now": ("rgba16float", "rgba8unorm-srgb", "rgba8unorm", "rgba16float"), "packed": ("rgba32uint", "rgba16float")}

# -- unit costs ---------------------------------------------------------------------------------------


@dataclass
class Units:
    """Unit costs of this device, in ms: per pass, per pixel, per fragment, per tap, per triangle, per dispatch."""

    size: tuple
    pass_fixed: float = 0.0
    clear: dict = field(default_factory=dict)  # format -> ms per pixel (clear + store)
    keep: float = 0.0  # ms per pixel of a colour attachment loaded and stored (rgba16float)
    fragment: dict = field(default_factory=dict)  # format -> ms per fragment of a constant shader into one target
    target: dict = field(default_factory=dict)  # format -> ms per fragment of one more render target
    blend: float = 0.0  # ms per fragment of blending (rgba16float)
    depth_test: float = 0.0  # per fragment that passes a depth test (read-only depth)
    depth_reject: float = 0.0  # per pixel of a full-screen draw that the depth test rejects
    depth_write: float = 0.0  # per fragment that writes depth
    tap: dict = field(default_factory=dict)  # tap kind -> ms per tap
    triangle: float = 0.0  # ms per triangle of a closed mesh: the G-buffer's vertex stage, setup, rasterisation
    triangle_gbuffer: float = 0.0  # the same through the G-buffer program (its material shader on tiny triangles' blocks)
    dispatch_fixed: float = 0.0
    invocation: float = 0.0  # ms per compute invocation
    packing: dict = field(default_factory=dict)  # "write now" / "write packed" / "read now" / "read packed": ms per pixel
    raw: dict = field(default_factory=dict)  # the microbenchmarks' medians, ms
    rounds: int = 0
    seconds: float = 0.0

    def to_dict(self) -> dict:
        out = {k: v for k, v in self.__dict__.items()}
        out["size"] = list(self.size)
        return out

    def per_pixel_ns(self) -> dict:
        """Unit costs scaled to ns per pixel (or per tap, per triangle), for tables."""
        ns = 1e6
        out = {"pass (fixed, ms)": self.pass_fixed}
        out.update({f"clear {f}": v * ns for f, v in self.clear.items()})
        out["keep rgba16float"] = self.keep * ns
        out.update({f"fragment {f}": v * ns for f, v in self.fragment.items()})
        out.update({f"+target {f}": v * ns for f, v in self.target.items()})
        out.update({"blend": self.blend * ns, "depth test": self.depth_test * ns, "depth reject": self.depth_reject * ns,
                    "depth write": self.depth_write * ns})
        out.update({f"tap {k}": v * ns for k, v in self.tap.items()})
        out["triangle"] = self.triangle * ns
        out["triangle, G-buffer program"] = self.triangle_gbuffer * ns
        out["dispatch (fixed, ms)"] = self.dispatch_fixed
        out["invocation"] = self.invocation * ns
        return out


class _Bench:
    """The microbenchmarks: each kind records one timed render (or compute) pass; rounds interleave the kinds."""

    def __init__(self, device, size):
        self.dev = device
        self.size = tuple(size)
        w, h = self.size
        self.kinds: dict = {}
        self._modules: dict = {}
        self._targets: dict = {}
        self.depth0 = self._tex((w, h), "depth32float", U.RENDER_ATTACHMENT | U.TEXTURE_BINDING)
        self._clear_depth(self.depth0, 0.0)
        self.depth_half = self._tex((w, h), "depth32float", U.RENDER_ATTACHMENT | U.TEXTURE_BINDING)
        self._clear_depth(self.depth_half, 0.5)
        self._build()

    # -- resources
    def _tex(self, size, fmt, usage, mips=1, layers=1, label=""):
        return self.dev.create_texture(label=label or fmt, size=(size[0], size[1], layers), format=fmt, usage=usage, mip_level_count=mips)

    def _clear_depth(self, tex, value: float):
        enc = self.dev.create_command_encoder()
        rp = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
            "view": tex.create_view(), "depth_clear_value": value, "depth_load_op": "clear", "depth_store_op": "store"})
        rp.end()
        self.dev.queue.submit([enc.finish()])

    def target(self, fmt, size=None, slot=0):
        key = (fmt, size or self.size, slot)
        if key not in self._targets:
            self._targets[key] = self._tex(size or self.size, fmt, U.RENDER_ATTACHMENT | U.TEXTURE_BINDING)
        return self._targets[key]

    def module(self, code: str):
        if code not in self._modules:
            self._modules[code] = self.dev.create_shader_module(code=code)
        return self._modules[code]

    def pipeline(self, fs: str, formats, depth=None, blend=None, z: float = 0.5, layout="auto"):
        m = self.module(_VS.replace("Z", repr(z)) + fs)
        targets = [{"format": f, **({"blend": blend} if blend else {})} for f in formats]
        desc = {"layout": layout, "vertex": {"module": m, "entry_point": "vs"},
                "fragment": {"module": m, "entry_point": "fs", "targets": targets}, "primitive": {"topology": "triangle-list"}}
        if depth:
            desc["depth_stencil"] = depth
        return self.dev.create_render_pipeline(**desc)

    # -- the kinds
    def _build(self):
        w, h = self.size
        for fmt in CLEAR_FORMATS:
            self.kinds[f"clear {fmt}"] = self._pass_kind(fmt, None)
            self.kinds[f"clear {fmt} small"] = self._pass_kind(fmt, None, size=FIXED_SIZE)
        self.kinds["keep rgba16float"] = self._pass_kind("rgba16float", None, load=True)
        for fmt in COLOR_FORMATS:
            self.kinds[f"fragment {fmt}"] = self._pass_kind(fmt, self.pipeline(_const_fs([fmt]), [fmt]))
            if fmt != TAP_FORMAT:
                self.kinds[f"mrt {fmt}"] = self._pass_kind([TAP_FORMAT, fmt], self.pipeline(_const_fs([TAP_FORMAT, fmt]),
                                                                                           [TAP_FORMAT, fmt]))
        self.kinds["mrt rgba16float"] = self._pass_kind([TAP_FORMAT, TAP_FORMAT], self.pipeline(_const_fs([TAP_FORMAT] * 2),
                                                                                              [TAP_FORMAT] * 2), slots=(0, 1))
        add = {"color": {"operation": "add", "src_factor": "one", "dst_factor": "one-minus-src-alpha"},
               "alpha": {"operation": "add", "src_factor": "one", "dst_factor": "one-minus-src-alpha"}}
        self.kinds["blend"] = self._pass_kind(TAP_FORMAT, self.pipeline(_const_fs([TAP_FORMAT]), [TAP_FORMAT], blend=add))
        # depth: read-only depth 0.5 passes a triangle at z = 0.5 with greater-equal, and rejects it with less
        ro = {"format": "depth32float", "depth_write_enabled": False}
        self.kinds["depth test"] = self._pass_kind(TAP_FORMAT, self.pipeline(_const_fs([TAP_FORMAT]), [TAP_FORMAT],
                                                                             depth={**ro, "depth_compare": "greater-equal"}),
                                                   depth=("ro", self.depth_half))
        self.kinds["depth reject"] = self._pass_kind(TAP_FORMAT, self.pipeline(_const_fs([TAP_FORMAT]), [TAP_FORMAT],
                                                                               depth={**ro, "depth_compare": "less"}),
                                                     depth=("ro", self.depth_half))
        dw = self._tex((w, h), "depth32float", U.RENDER_ATTACHMENT)
        self.kinds["depth write"] = self._pass_kind(TAP_FORMAT, self.pipeline(
            _const_fs([TAP_FORMAT]), [TAP_FORMAT], depth={"format": "depth32float", "depth_write_enabled": True,
                                                          "depth_compare": "always"}), depth=("clear", dw))
        self._build_taps()
        self._build_packing()
        self._build_compute()

    def _source(self, kind: str):
        dev, (w, h) = self.dev, self.size
        if kind in ("load 8B", "bilinear 8B"):
            t = self._tex((w, h), "rgba16float", U.TEXTURE_BINDING | U.COPY_DST)
            dev.queue.write_texture({"texture": t}, np.full((h, w, 4), 0.5, np.float16), {"bytes_per_row": w * 8, "rows_per_image": h},
                                    (w, h, 1))
            return t.create_view()
        if kind in ("load 4B", "bilinear 4B", "gather 4B"):
            t = self._tex((w, h), "rgba8unorm", U.TEXTURE_BINDING | U.COPY_DST)
            dev.queue.write_texture({"texture": t}, np.full((h, w, 4), 128, np.uint8), {"bytes_per_row": w * 4, "rows_per_image": h},
                                    (w, h, 1))
            return t.create_view()
        if kind == "load 16B":
            t = self._tex((w, h), "rgba32uint", U.TEXTURE_BINDING | U.COPY_DST)
            dev.queue.write_texture({"texture": t}, np.ones((h, w, 4), np.uint32), {"bytes_per_row": w * 16, "rows_per_image": h},
                                    (w, h, 1))
            return t.create_view()
        if kind == "load depth":
            return self.depth_half.create_view()
        if kind in ("trilinear", "trilinear lod"):  # a material map: 1024^2 rgba8 sRGB, every mip
            n = 1024
            mips = 11
            t = self._tex((n, n), "rgba8unorm-srgb", U.TEXTURE_BINDING | U.COPY_DST, mips=mips)
            rng = np.random.default_rng(0)
            for m in range(mips):
                s = max(1, n >> m)
                dev.queue.write_texture({"texture": t, "mip_level": m}, rng.integers(0, 255, (s, s, 4), np.uint8),
                                        {"bytes_per_row": s * 4, "rows_per_image": s}, (s, s, 1))
            return t.create_view()
        if kind.startswith("cube"):  # the environment cube (512^2, one level) or the prefiltered cube (128^2, its mips)
            n, mips = (512, 1) if kind == "cube bilinear" else (128, 8)
            t = self._tex((n, n), "rgba16float", U.TEXTURE_BINDING | U.COPY_DST, mips=mips, layers=6)
            for m in range(mips):
                s = max(1, n >> m)
                dev.queue.write_texture({"texture": t, "mip_level": m}, np.full((6, s, s, 4), 0.5, np.float16),
                                        {"bytes_per_row": s * 8, "rows_per_image": s}, (s, s, 6))
            return t.create_view(dimension="cube")
        if kind.startswith("compare"):  # the sun's 2048^2 map
            t = self._tex((2048, 2048), "depth32float", U.RENDER_ATTACHMENT | U.TEXTURE_BINDING, layers=1)
            self._clear_depth(t, 0.6)
            return t.create_view(dimension="2d-array")
        raise KeyError(kind)

    def _sampler(self, kind: str):
        if kind.startswith("compare"):
            f = "linear" if kind.endswith("linear") else "nearest"
            return self.dev.create_sampler(mag_filter=f, min_filter=f, compare="less-equal")
        return self.dev.create_sampler(mag_filter="linear", min_filter="linear", mipmap_filter="linear")

    def _build_packing(self):
        """The G-buffer's targets as they are (normal rgba16float, albedo rgba8unorm-srgb, ARM rgba8unorm, emissive
        rgba16float) against one packing of them (an rgba32uint of an octahedral normal in 2 x 16 bits, albedo and ARM
        in 8 bits each with the specular level and the lit flag, plus the emissive rgba16float): writing them (a
        constant shader), and the lighting pass's reads of them (loads, and for the packing its unpacking)."""
        now, packed = PACKING["now"], PACKING["packed"]
        for name, fmts in (("now", now), ("packed", packed)):
            self.kinds[f"pack write {name}"] = self._pass_kind(list(fmts), self.pipeline(_const_fs(fmts), fmts),
                                                                 slots=tuple(range(10, 10 + len(fmts))))
        w, h = self.size
        srcs = {}
        for fmt in dict.fromkeys(now + packed):
            t = self._tex((w, h), fmt, U.TEXTURE_BINDING | U.RENDER_ATTACHMENT, label=f"pack {fmt}")
            srcs[fmt] = t.create_view()
        for name, fmts in (("now", now), ("packed", packed)):
            decl = "".join(f"@group(0) @binding({i}) var t{i}: {'texture_2d<u32>' if f.endswith('uint') else 'texture_2d<f32>'};\n"
                           for i, f in enumerate(fmts))
            if name == "now":
                body = "let px = vec2i(p.xy);\n    return " + " + ".join(f"textureLoad(t{i}, px, 0)" for i in range(len(fmts))) + ";"
            else:
                body = ("let px = vec2i(p.xy);\n    let g = textureLoad(t0, px, 0);\n"
                        "    let e = unpack2x16snorm(g.x);\n"
                        "    var n = vec3f(e, 1.0 - abs(e.x) - abs(e.y));\n"
                        "    let k = max(-n.z, 0.0);\n"
                        "    n = normalize(vec3f(n.xy + select(vec2f(k), vec2f(-k), n.xy >= vec2f(0.0)), n.z));\n"
                        "    let albedo = unpack4x8unorm(g.y);\n    let arm = unpack4x8unorm(g.z);\n"
                        "    return vec4f(n, albedo.w) + pow(albedo, vec4f(2.2)) + arm + textureLoad(t1, px, 0);")
            fs = decl + "@fragment fn fs(@builtin(position) p: vec4f) -> @location(0) vec4f {\n    " + body + "\n}\n"
            pipe = self.pipeline(fs, [TAP_FORMAT])
            bg = self.dev.create_bind_group(layout=pipe.get_bind_group_layout(0),
                                            entries=[{"binding": i, "resource": srcs[f]} for i, f in enumerate(fmts)])
            self.kinds[f"pack read {name}"] = self._pass_kind(TAP_FORMAT, pipe, bind_group=bg)

    def _build_taps(self):
        for kind in _TAP_KINDS:
            pipe = self.pipeline(_tap_fs(kind, K_TAPS), [TAP_FORMAT])
            entries = [{"binding": 0, "resource": self._source(kind)}]
            if _TAP_KINDS[kind][1]:
                entries.append({"binding": 1, "resource": self._sampler(kind)})
            bg = self.dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=entries)
            self.kinds[f"tap {kind}"] = self._pass_kind(TAP_FORMAT, pipe, bind_group=bg)

    def _build_compute(self):
        """A compute dispatch of one workgroup, and one invocation per pixel (lavapipe's compute timestamps do not
        bracket the work: compute is timed on the wall clock, K = 1 and 8 dispatches per submit, by :meth:`compute`)."""
        n = self.size[0] * self.size[1]
        self._cs_buf = self.dev.create_buffer(size=n * 4, usage=wgpu.BufferUsage.STORAGE)
        self._probe_buf = self.dev.create_buffer(size=256, usage=wgpu.BufferUsage.COPY_SRC | wgpu.BufferUsage.COPY_DST)
        m = self.module(_CS)
        self._cs = self.dev.create_compute_pipeline(layout="auto", compute={"module": m, "entry_point": "cs"})
        self._cs_bg = self.dev.create_bind_group(layout=self._cs.get_bind_group_layout(0), entries=[{"binding": 0, "resource": {
            "buffer": self._cs_buf, "offset": 0, "size": n * 4}}])

    def _dispatch(self, groups: int, k: int) -> float:
        t = time.perf_counter()
        enc = self.dev.create_command_encoder()
        for _ in range(k):
            cp = enc.begin_compute_pass()
            cp.set_pipeline(self._cs)
            cp.set_bind_group(0, self._cs_bg)
            cp.dispatch_workgroups(groups)
            cp.end()
        self.dev.queue.submit([enc.finish()])
        self.dev.queue.read_buffer(self._probe_buf)
        return (time.perf_counter() - t) * 1e3

    def compute(self, rounds: int) -> dict:
        """Median ms of one dispatch of 1 workgroup and of one invocation per pixel: the slope over 1 and 8 per submit."""
        full = self.size[0] * self.size[1] // 64
        out = defaultdict(list)
        for r in range(rounds + 1):
            for name, groups in (("dispatch 1", 1), ("dispatch full", full)):
                t1 = self._dispatch(groups, 1)
                t8 = self._dispatch(groups, 8)
                if r:
                    out[name].append(max(0.0, (t8 - t1) / 7.0))
        return {k: statistics.median(v) for k, v in out.items()}

    def _pass_kind(self, formats, pipe, size=None, load=False, depth=None, bind_group=None, slots=None):
        formats = [formats] if isinstance(formats, str) else list(formats)
        slots = slots or tuple(range(len(formats)))
        views = [self.target(f, size, s).create_view() for f, s in zip(formats, slots)]
        if formats == ["depth32float"]:
            def rec(enc, tw):
                rp = enc.begin_render_pass(color_attachments=[], depth_stencil_attachment={
                    "view": views[0], "depth_clear_value": 0.0, "depth_load_op": "clear", "depth_store_op": "store"}, timestamp_writes=tw)
                rp.end()
            return rec
        dview = None
        if depth is not None:
            mode, tex = depth
            dview = ({"view": tex.create_view(), "depth_read_only": True} if mode == "ro" else
                     {"view": tex.create_view(), "depth_clear_value": 0.0, "depth_load_op": "clear", "depth_store_op": "store"})

        def rec(enc, tw):
            atts = [{"view": v, "load_op": "load" if load else "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)} for v in views]
            kw = {"color_attachments": atts, "timestamp_writes": tw}
            if dview is not None:
                kw["depth_stencil_attachment"] = dview
            rp = enc.begin_render_pass(**kw)
            if pipe is not None:
                rp.set_pipeline(pipe)
                if bind_group is not None:
                    rp.set_bind_group(0, bind_group)
                rp.draw(3)
            rp.end()
        return rec

    def run(self, names, rounds: int, reps: int = 2, between=None) -> dict:
        """Median ms of each kind over ``rounds`` interleaved rounds of ``reps`` passes each; ``between(round)`` runs
        after each round (the frames measured against the floor, so both see the same load)."""
        n = len(names) * reps
        qs = self.dev.create_query_set(type="timestamp", count=2 * n)
        buf = self.dev.create_buffer(size=16 * n, usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)
        out = defaultdict(list)
        for r in range(rounds + 1):  # round 0 warms up (first use of each pipeline)
            order = list(names) if r % 2 == 0 else list(reversed(names))
            enc = self.dev.create_command_encoder()
            slots = []
            for i, name in enumerate(order):
                for k in range(reps):
                    j = i * reps + k
                    self.kinds[name](enc, {"query_set": qs, "beginning_of_pass_write_index": 2 * j, "end_of_pass_write_index": 2 * j + 1})
                    slots.append((name, j))
            enc.resolve_query_set(qs, 0, 2 * n, buf, 0)
            self.dev.queue.submit([enc.finish()])
            raw = np.frombuffer(self.dev.queue.read_buffer(buf), np.uint64).astype(np.float64)
            if r == 0:
                continue
            for name, j in slots:
                out[name].append(max(0.0, raw[2 * j + 1] - raw[2 * j]) / 1e6)
            for name, v in self.compute(1).items():
                out[name].append(v)
            for name, v in self.triangles.round().items():
                out[name].append(v)
            if between is not None:
                between(r)
        return {k: statistics.median(v) for k, v in out.items()}


def _sphere_buffers(dev, seg: int):
    from ..scene import primitives as P  # noqa: PLC0415

    mesh = P.sphere(1.0, seg, seg // 2)
    vb = dev.create_buffer_with_data(data=np.ascontiguousarray(mesh.interleaved(), np.float32).tobytes(), usage=wgpu.BufferUsage.VERTEX)
    ib = dev.create_buffer_with_data(data=np.ascontiguousarray(mesh.indices, np.uint32).tobytes(), usage=wgpu.BufferUsage.INDEX)
    return vb, ib, int(mesh.triangle_count), int(mesh.indices.size)


class _Triangles:
    """ms per triangle of a closed mesh (a sphere 240 px across at 1280x720, 2,304 and 65,536 triangles, the slope):
    through the G-buffer's vertex stage with a one-value fragment stage (passes/floor_vertex.wgsl: vertex work,
    setup, rasterisation), and through the G-buffer program itself (MAPS 0), whose slope adds the material shader
    run on the 4x4 blocks of triangles smaller than a block."""

    def __init__(self, gpu, size):
        from .. import materials  # noqa: PLC0415  (the renderer imports nothing of qa)
        from ..gpu import vertex  # noqa: PLC0415
        from ..gpu.pipelines import RenderProgram  # noqa: PLC0415
        from ..passes import gbuffer  # noqa: PLC0415
        from ..passes.base import FRAME, FRAME_GROUP  # noqa: PLC0415
        from ..scene import Camera  # noqa: PLC0415

        dev = self.dev = gpu.device
        w, h = size
        cam = Camera(position=(0.0, 0.0, 6.0), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.1, far=50.0)
        vp = cam.projection(w / h) @ cam.rotation()
        frame_buf = dev.create_buffer_with_data(data=FRAME.pack(view_proj=vp, view=cam.rotation(), proj=cam.projection(w / h),
                                                                viewport=(w, h), inv_viewport=(1 / w, 1 / h), near=0.1, far=50.0),
                                                usage=wgpu.BufferUsage.UNIFORM)
        inst = np.eye(4, dtype=np.float32)
        inst[:3, 3] = -np.asarray(cam.position, np.float32)
        inst_buf = dev.create_buffer_with_data(data=np.ascontiguousarray(inst.T).tobytes(), usage=wgpu.BufferUsage.VERTEX)
        one = dev.create_texture(size=(1, 1, 1), format="rgba8unorm", usage=U.TEXTURE_BINDING)
        smp = dev.create_sampler()
        mat = {"u_material": dev.create_buffer_with_data(data=materials.MATERIAL.zeros().tobytes(), usage=wgpu.BufferUsage.UNIFORM)}
        for b in materials.MATERIAL_GROUP.bindings[1:]:
            mat[b.name] = one.create_view() if b.kind == "texture" else smp
        mat_bg = materials.MATERIAL_GROUP.create(dev, mat)
        frame_bg = FRAME_GROUP.create(dev, {"u_frame": frame_buf})
        bare = RenderProgram.create("passes/floor_vertex.wgsl", [FRAME_GROUP, None, materials.MATERIAL_GROUP],
                                    flags={"EMISSIVE": False, "VERTEX_EXTRAS": False, **materials.layer_flags(0),
                                           **materials.ext_flags(0)}, constants={"MAPS": 0},
                                    targets=["rgba16float"], depth_format="depth32float", depth_write=True, depth_compare="greater",
                                    cull_mode="back", vertex_buffers=vertex.layouts(), prelude=vertex.wgsl())
        progs = {"triangle": bare, "triangle, G-buffer program": gbuffer.program(False, "back", True, 0, 0)}
        depth = dev.create_texture(size=(w, h, 1), format="depth32float", usage=U.RENDER_ATTACHMENT)
        targets = {f: dev.create_texture(size=(w, h, 1), format=f, usage=U.RENDER_ATTACHMENT)
                   for f in {f for p in progs.values() for f, _ in p.targets}}
        meshes = {seg: _sphere_buffers(dev, seg) for seg in (48, 256)}
        kinds = [(name, seg) for name in progs for seg in meshes]
        qs = dev.create_query_set(type="timestamp", count=2 * len(kinds))
        qb = dev.create_buffer(size=16 * len(kinds), usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)
        self.progs, self.meshes, self.kinds, self.qs, self.qb = progs, meshes, kinds, qs, qb
        self.depth, self.targets, self.frame_bg, self.mat_bg, self.inst_buf = depth, targets, frame_bg, mat_bg, inst_buf
        self.round()  # warm-up: first use of each pipeline

    def round(self) -> dict:
        """One timed pass of each (program, tessellation): ms of each, keyed ``(program, segments)`` as text."""
        dev = self.dev
        enc = dev.create_command_encoder()
        for j, (name, seg) in enumerate(self.kinds):
            prog = self.progs[name]
            vb, ib, _, n_idx = self.meshes[seg]
            colors = [{"view": self.targets[f].create_view(), "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}
                      for f, _ in prog.targets]
            rp = enc.begin_render_pass(color_attachments=colors, depth_stencil_attachment={
                "view": self.depth.create_view(), "depth_clear_value": 0.0, "depth_load_op": "clear", "depth_store_op": "store"},
                timestamp_writes={"query_set": self.qs, "beginning_of_pass_write_index": 2 * j, "end_of_pass_write_index": 2 * j + 1})
            rp.set_pipeline(prog.pipeline(dev))
            rp.set_bind_group(0, self.frame_bg)
            rp.set_bind_group(2, self.mat_bg)
            rp.set_vertex_buffer(0, vb)
            rp.set_vertex_buffer(1, self.inst_buf)
            rp.set_index_buffer(ib, "uint32")
            rp.draw_indexed(n_idx, 1)
            rp.end()
        enc.resolve_query_set(self.qs, 0, 2 * len(self.kinds), self.qb, 0)
        dev.queue.submit([enc.finish()])
        t = np.frombuffer(dev.queue.read_buffer(self.qb), np.uint64).astype(np.float64)
        return {f"{name} {seg}": max(0.0, t[2 * j + 1] - t[2 * j]) / 1e6 for j, (name, seg) in enumerate(self.kinds)}

    def slopes(self, raw: dict) -> tuple[float, float, dict]:
        """(ms per triangle of the bare vertex stage, of the G-buffer program, the figures) from round medians."""
        (s1, s2) = tuple(self.meshes)
        t1, t2 = self.meshes[s1][2], self.meshes[s2][2]
        out, info = {}, {"triangles": [t1, t2]}
        for name in self.progs:
            a, b = raw[f"{name} {s1}"], raw[f"{name} {s2}"]
            out[name] = max(0.0, (b - a) / (t2 - t1))
            info[name] = [round(a, 3), round(b, 3)]
        return out["triangle"], out["triangle, G-buffer program"], info


def measure_units(gpu, size=(1280, 720), rounds: int = 5, log=None, between=None) -> Units:
    """Measure every unit cost on ``gpu`` at ``size`` (medians of ``rounds`` interleaved rounds; ``between(round)`` runs
    after each round: see :meth:`_Bench.run`)."""
    t0 = time.perf_counter()
    b = _Bench(gpu.device, size)
    b.triangles = _Triangles(gpu, size)
    raw = b.run(list(b.kinds), rounds, between=between)
    px = size[0] * size[1]
    small = FIXED_SIZE[0] * FIXED_SIZE[1]
    u = Units(tuple(size), raw={k: round(v, 4) for k, v in raw.items()}, rounds=rounds)
    u.pass_fixed = statistics.median(raw[f"clear {f} small"] for f in CLEAR_FORMATS)
    for f in CLEAR_FORMATS:
        u.clear[f] = max(0.0, (raw[f"clear {f}"] - raw[f"clear {f} small"]) / (px - small))
    u.keep = max(0.0, (raw["keep rgba16float"] - u.pass_fixed) / px)
    for f in COLOR_FORMATS:
        u.fragment[f] = max(0.0, (raw[f"fragment {f}"] - raw[f"clear {f}"]) / px)
    base = raw[f"fragment {TAP_FORMAT}"]
    for f in COLOR_FORMATS:
        u.target[f] = max(0.0, (raw[f"mrt {f}"] - base - (raw[f"clear {f}"] - u.pass_fixed)) / px)
    u.blend = max(0.0, (raw["blend"] - base) / px)
    u.depth_test = max(0.0, (raw["depth test"] - base) / px)
    u.depth_reject = max(0.0, (raw["depth reject"] - raw[f"clear {TAP_FORMAT}"]) / px)
    u.depth_write = max(0.0, (raw["depth write"] - base - (raw["clear depth32float"] - u.pass_fixed)) / px)
    for kind in _TAP_KINDS:
        u.tap[kind] = max(0.0, (raw[f"tap {kind}"] - base) / (px * K_TAPS))
    for what in ("write now", "write packed", "read now", "read packed"):
        u.packing[what] = max(0.0, (raw[f"pack {what}"] - u.pass_fixed) / px)
    u.dispatch_fixed = raw["dispatch 1"]
    u.invocation = max(0.0, (raw["dispatch full"] - raw["dispatch 1"]) / px)
    u.triangle, u.triangle_gbuffer, info = b.triangles.slopes(raw)
    u.raw["triangles"] = info
    u.seconds = round(time.perf_counter() - t0, 1)
    if log:
        log(f"unit costs: {len(raw)} microbenchmarks x {rounds} rounds in {u.seconds:.1f} s")
    return u


# -- the probe: what each pass of one real frame does ---------------------------------------------------


@dataclass
class Draw:
    program: object  # the RenderProgram (None when the pipeline is not the cache's)
    groups: dict  # group index -> {binding name: (format, mips, dimension)}
    query: int
    triangles: int
    fullscreen: bool
    rect: int  # pixels of the viewport (a full-screen draw covers them all)
    fragments: int = 0


@dataclass
class WgpuPass:
    graph_pass: str
    colors: list  # (format, pixels, load)
    depth: tuple | None  # (format, pixels, read_only, clear)
    draws: list = field(default_factory=list)
    compute: list = field(default_factory=list)  # invocations per dispatch


class _ProbedRenderPass:
    def __init__(self, rp, probe, wp: WgpuPass, rect: int):
        self._rp = rp
        self._probe = probe
        self._wp = wp
        self._rect = rect
        self._program = None
        self._groups: dict = {}

    def set_pipeline(self, pipeline):
        self._rp.set_pipeline(pipeline)
        self._program = self._probe.program_of(pipeline)

    def set_bind_group(self, index, group, *args, **kw):
        self._rp.set_bind_group(index, group, *args, **kw)
        self._groups[index] = self._probe.groups.get(id(group), {})

    def _draw(self, fn, count: int, instances: int, args, kw, fullscreen: bool):
        q = self._probe.next_query()
        self._rp.begin_occlusion_query(q)
        fn(count, instances, *args, **kw)
        self._rp.end_occlusion_query()
        tris = (count // 3) * instances
        self._wp.draws.append(Draw(self._program, dict(self._groups), q, tris, fullscreen, self._rect))

    def draw(self, vertex_count, instance_count=1, *args, **kw):
        self._draw(self._rp.draw, vertex_count, instance_count, args, kw, fullscreen=vertex_count == 3 and instance_count == 1)

    def draw_indexed(self, index_count, instance_count=1, *args, **kw):
        self._draw(self._rp.draw_indexed, index_count, instance_count, args, kw, fullscreen=False)

    def __getattr__(self, name):
        return getattr(self._rp, name)


class _ProbedComputePass:
    def __init__(self, cp, wp: WgpuPass, probe):
        self._cp = cp
        self._wp = wp
        self._probe = probe
        self._size = 64

    def set_pipeline(self, pipeline):
        self._cp.set_pipeline(pipeline)
        prog = self._probe.program_of(pipeline)
        self._size = 64 if prog is None else 64

    def dispatch_workgroups(self, x, y=1, z=1):
        self._cp.dispatch_workgroups(x, y, z)
        self._wp.compute.append(x * y * z * self._size)

    def __getattr__(self, name):
        return getattr(self._cp, name)


def _tex_info(res) -> tuple | None:
    tex = getattr(res, "texture", res)
    fmt = getattr(tex, "format", None)
    if fmt is None:
        return None
    return (str(fmt), int(getattr(tex, "mip_level_count", 1)), str(getattr(tex, "dimension", "2d")))


def _extent(view) -> int:
    tex = view.texture
    return int(tex.width) * int(tex.height)


class Probe:
    """Records what each graph pass of one frame does; install with ``renderer.context_class = probe.context_class``."""

    def __init__(self, device, capacity: int = 4096):
        self.device = device
        self.capacity = capacity
        self.query_set = device.create_query_set(type="occlusion", count=capacity)
        self.passes: list[WgpuPass] = []
        self.groups: dict = {}  # id(bind group) -> {binding name: texture info}
        self._next = 0
        self._programs = {id(p): key[1] for key, p in CACHE.pipelines().items()}
        probe = self

        class ProbeContext(PassContext):
            def bind(self, spec, **given):
                group = super().bind(spec, **given)
                info = {}
                for b in spec.bindings:
                    if b.kind == "texture":
                        res = given.get(b.name) if b.name in given else self.resolve(b)
                        info[b.name] = _tex_info(res)
                    elif b.kind == "sampler" and isinstance(b.source, Sampler):
                        info[b.name] = ("sampler", b.source.name)
                probe.groups[id(group)] = info
                return group

            def begin_render_pass(self, label="", **kw):
                colors = [(str(a["view"].texture.format), _extent(a["view"]), a.get("load_op") == "load") for a in kw["color_attachments"]]
                d = kw.get("depth_stencil_attachment")
                depth = None
                if d is not None:
                    depth = (str(d["view"].texture.format), _extent(d["view"]), bool(d.get("depth_read_only")),
                             d.get("depth_load_op") == "clear")
                rect = (colors[0][1] if colors else depth[1])
                wp = WgpuPass(self.pass_name, colors, depth)
                probe.passes.append(wp)
                kw["occlusion_query_set"] = probe.query_set
                return _ProbedRenderPass(super().begin_render_pass(label, **kw), probe, wp, rect)

            def begin_compute_pass(self, label=""):
                wp = WgpuPass(self.pass_name, [], None)
                probe.passes.append(wp)
                return _ProbedComputePass(super().begin_compute_pass(label), wp, probe)

        self.context_class = ProbeContext

    def program_of(self, pipeline):
        prog = self._programs.get(id(pipeline))
        if prog is None:  # made since the probe started: look again
            self._programs = {id(p): key[1] for key, p in CACHE.pipelines().items()}
            prog = self._programs.get(id(pipeline))
        return prog

    def next_query(self) -> int:
        if self._next >= self.capacity:
            raise RuntimeError(f"the probe's {self.capacity} occlusion queries are used up: more draws than that in one frame")
        q = self._next
        self._next += 1
        return q

    def collect(self) -> None:
        """Read the occlusion queries: the fragments of every draw."""
        if not self._next:
            return
        buf = self.device.create_buffer(size=8 * self._next, usage=wgpu.BufferUsage.QUERY_RESOLVE | wgpu.BufferUsage.COPY_SRC)
        enc = self.device.create_command_encoder()
        enc.resolve_query_set(self.query_set, 0, self._next, buf, 0)
        self.device.queue.submit([enc.finish()])
        counts = np.frombuffer(self.device.queue.read_buffer(buf), np.uint64)
        for wp in self.passes:
            for d in wp.draws:
                d.fragments = int(counts[d.query])


# -- taps of a draw, and its floor ----------------------------------------------------------------------


def runtime_counts(frame) -> dict:
    """Loop counts a shader cannot fold, from the frame (its settings and lights): the light tiles' TILE x TILE depth
    loop, the shadowed local lights of the lighting and transparent passes, the resolve's tent footprint (its rows and
    columns: ceil(center + r) - floor(center - r) + 1 with r the source pixels per output pixel)."""
    tile = frame.settings.lighting.tile_size
    (rw, rh), (ow, oh) = frame.render_size, frame.output_size
    tent_x, tent_y = (2 * math.ceil(max(rw / ow, 1.0)) + 1, 2 * math.ceil(max(rh / oh, 1.0)) + 1)
    return {"p1.y - p0.y": tile, "p1.x - p0.x": tile, "u_lighting.shadowed_local_count": frame.lights.num_shadowed_local,
            "hi.y - lo.y": tent_y, "hi.x - lo.x": tent_x}


_SAMPLER_FILTER = {"linear": "linear", "nearest": "nearest", "shadow": "linear", "shadow_hard": "nearest"}


def tap_unit(tap: TC.Tap, textures: dict) -> str:
    """The unit cost (a key of Units.tap) of one tap, from the texture and sampler bound to it."""
    info = textures.get(tap.texture)
    fmt, mips, _ = info if isinstance(info, tuple) and len(info) == 3 else ("rgba8unorm", 2, "2d")  # a material map
    smp = textures.get(tap.sampler)
    filt = _SAMPLER_FILTER.get(smp[1], "linear") if isinstance(smp, tuple) and smp[0] == "sampler" else "linear"
    cube = tap.texture.startswith(("t_env", "t_irradiance", "t_prefilter", "t_shadow_point")) or (info and info[2] == "3d")
    if tap.call == "compare":
        return f"compare {filt}"
    if tap.call == "gather":
        return "gather 4B"
    width = {"rgba16float": "8B", "rg32float": "8B", "rgba32float": "16B", "rgba32uint": "16B"}.get(fmt, "4B")
    if tap.call == "load" or filt == "nearest":
        return "load depth" if fmt.startswith("depth") else f"load {width}"
    trilinear = mips > 1 and tap.level != "lod0"
    if cube:
        return "cube trilinear" if trilinear else "cube bilinear"
    if trilinear:
        return "trilinear" if tap.level == "auto" else "trilinear lod"
    return f"bilinear {'8B' if width != '4B' else '4B'}"


_COUNTS: dict = {}


def draw_taps(prog, runtime: dict) -> TC.Count:
    """Taps per fragment of a program's fragment entry (cached per program and loop counts)."""
    key = (prog, tuple(sorted(runtime.items())))
    if key not in _COUNTS:
        _COUNTS[key] = TC.count(prog.source().text, prog.fs_entry, dict(prog.constants), runtime)
    return _COUNTS[key]


@dataclass
class PassFloor:
    name: str
    floor_ms: float = 0.0
    parts: Counter = field(default_factory=Counter)  # what the floor is made of, ms
    fragments: int = 0
    triangles: int = 0
    taps: Counter = field(default_factory=Counter)  # tap unit -> taps in the pass
    wgpu_passes: int = 0
    notes: list = field(default_factory=list)


def floor_of(probe: Probe, units: Units, runtime: dict) -> dict:
    """{graph pass: PassFloor} from what the probe recorded and the unit costs."""
    out: dict = {}
    for wp in probe.passes:
        pf = out.setdefault(wp.graph_pass, PassFloor(wp.graph_pass))
        pf.wgpu_passes += 1
        pf.parts["pass"] += units.pass_fixed
        for fmt, px, load in wp.colors:
            pf.parts["clear/store"] += (units.keep if load else units.clear.get(fmt, units.clear["rgba16float"])) * px
        if wp.depth is not None:
            fmt, px, ro, clear = wp.depth
            if not ro:
                pf.parts["clear/store"] += units.clear["depth32float"] * px
        for n in wp.compute:
            pf.parts["dispatch"] += units.dispatch_fixed + units.invocation * n
        for d in wp.draws:
            frags = d.fragments
            pf.fragments += frags
            pf.triangles += d.triangles
            if not d.fullscreen:
                pf.parts["triangles"] += units.triangle * d.triangles
            prog = d.program
            if prog is None:
                pf.notes.append("a draw with a pipeline not from the cache: counted as a constant shader")
                pf.parts["fragments"] += units.fragment["rgba16float"] * frags
                continue
            fmts = [f for f, _ in prog.targets] or ["rgba16float"]
            pf.parts["fragments"] += units.fragment.get(fmts[0], units.fragment["rgba16float"]) * frags
            for f in fmts[1:]:
                pf.parts["targets"] += units.target.get(f, units.target["rgba16float"]) * frags
            blended = sum(1 for _, bl in prog.targets if bl is not None)
            pf.parts["blend"] += units.blend * frags * blended
            if prog.depth_format:
                if prog.depth_write:
                    pf.parts["depth"] += units.depth_write * frags
                elif prog.depth_compare != "always":
                    pf.parts["depth"] += units.depth_test * frags
                    if d.fullscreen:
                        pf.parts["depth"] += units.depth_reject * max(0, d.rect - frags)
            textures = {}
            for g in d.groups.values():
                textures.update(g)
            c = draw_taps(prog, runtime)
            for n in c.notes:
                if n not in pf.notes:
                    pf.notes.append(f"{prog.shader}: {n}")
            for tap, k in c.taps.items():
                unit = tap_unit(tap, textures)
                pf.taps[unit] += k * frags
                pf.parts["taps"] += units.tap[unit] * k * frags
    for pf in out.values():
        pf.floor_ms = float(sum(pf.parts.values()))
    return out


# -- a frame: measured against its floor -------------------------------------------------------------------


def probe_frame(renderer, scene) -> tuple[Probe, dict]:
    """One frame of ``renderer`` through a probe (after the frames before it: the probe sees the steady state)."""
    probe = Probe(renderer.device)
    old = renderer.context_class
    renderer.context_class = probe.context_class
    try:
        renderer.render(scene)
    finally:
        renderer.context_class = old
    probe.collect()
    return probe, runtime_counts(renderer.last_frame)


def measure_passes(renderer, scene, frames: int) -> tuple[dict, float]:
    """Median GPU ms per pass (``--stats``) and median wall-clock frame ms over ``frames`` frames."""
    per: dict = defaultdict(list)
    walls = []
    for _ in range(frames):
        t0 = time.perf_counter()
        renderer.render(scene)
        walls.append((time.perf_counter() - t0) * 1e3)
        for k, v in renderer.last_stats["passes"].items():
            if v.get("ran"):
                per[k].append(v["ms"])
    return {k: statistics.median(v) for k, v in per.items()}, statistics.median(walls)


CONFIGS = {"defaults": {}, "high": {"preset": "high"}}


def run(scene, size=(1280, 720), frames: int = 7, rounds: int = 5, configs: dict | None = None, gpu=None, log=print) -> dict:
    """Unit costs and the frames of each configuration, interleaved (a round of every microbenchmark, then a frame of each
    configuration, ``rounds`` times, then ``frames - rounds`` more frames), so both see the same load on a shared
    machine; then per configuration the probed frame's floor per pass next to the measured ms (medians)."""
    from ..gpu.device import get_gpu  # noqa: PLC0415
    from ..renderer import Renderer  # noqa: PLC0415

    gpu = gpu or get_gpu()
    configs = configs or CONFIGS
    renderers = {}
    for name, settings in configs.items():
        r = Renderer(size, settings=settings or None, gpu=gpu)
        r.render(scene)
        r.render(scene)  # warm-up: pipelines, shadow maps (persistent: culled while up to date)
        renderers[name] = r
    per = {name: defaultdict(list) for name in configs}
    walls = {name: [] for name in configs}

    def frame_of_each(_round=None):
        for name, r in renderers.items():
            t0 = time.perf_counter()
            r.render(scene)
            walls[name].append((time.perf_counter() - t0) * 1e3)
            for k, v in r.last_stats["passes"].items():
                if v.get("ran"):
                    per[name][k].append(v["ms"])

    units = measure_units(gpu, size, rounds, log=log, between=frame_of_each)
    for _ in range(max(0, frames - rounds)):
        frame_of_each()
    report = {"size": list(size), "frames": max(frames, rounds), "units": units.to_dict(), "configs": {}}
    for name, settings in configs.items():
        r = renderers[name]
        measured = {k: statistics.median(v) for k, v in per[name].items()}
        probe, runtime = probe_frame(r, scene)
        floors = floor_of(probe, units, runtime)
        rows = {}
        for p, ms in measured.items():
            f = floors.get(p, PassFloor(p))
            rows[p] = {"measured_ms": round(ms, 2), "floor_ms": round(f.floor_ms, 2),
                       "ratio": round(ms / f.floor_ms, 2) if f.floor_ms > 0 else None,
                       "parts_ms": {k: round(v, 2) for k, v in f.parts.most_common()},
                       "fragments": f.fragments, "triangles": f.triangles, "taps": {k: int(v) for k, v in f.taps.most_common()},
                       "wgpu_passes": f.wgpu_passes, "notes": f.notes}
        gb, lit = floors.get("gbuffer", PassFloor("gbuffer")), floors.get("lighting", PassFloor("lighting"))
        pk = units.packing
        packing = {"gbuffer_fragments": gb.fragments, "lighting_fragments": lit.fragments,
                   "write_saved_ms": round((pk["write now"] - pk["write packed"]) * gb.fragments, 2),
                   "read_saved_ms": round((pk["read now"] - pk["read packed"]) * lit.fragments, 2)}
        report["configs"][name] = {"settings": settings, "frame_wall_ms": round(statistics.median(walls[name]), 2), "passes": rows,
                                   "packing": packing,
                                   "sum_measured_ms": round(sum(r_["measured_ms"] for r_ in rows.values()), 2),
                                   "sum_floor_ms": round(sum(r_["floor_ms"] for r_ in rows.values()), 2),
                                   "covered_pixels": _covered(probe)}
        log(format_config(name, report["configs"][name]))
        log(format_packing(report["units"], report["configs"][name]))
    return report


def _covered(probe: Probe) -> dict:
    """Fragments the lighting pass shades and the sky's, from the probe (the G-buffer's coverage)."""
    out = {}
    for wp in probe.passes:
        if wp.graph_pass in ("lighting", "skybox") and wp.draws:
            out[wp.graph_pass] = wp.draws[0].fragments
    return out


def format_config(name: str, c: dict) -> str:
    lines = [f"{name} ({c['settings'] or 'the defaults'}): frame {c['frame_wall_ms']:.1f} ms wall; passes "
             f"{c['sum_measured_ms']:.1f} ms measured against a floor of {c['sum_floor_ms']:.1f} ms",
             f"  {'pass':<14} {'measured':>9} {'floor':>8} {'ratio':>6}  floor made of (ms)"]
    for p, r in sorted(c["passes"].items(), key=lambda kv: -kv[1]["measured_ms"]):
        parts = ", ".join(f"{k} {v:.1f}" for k, v in r["parts_ms"].items() if v >= 0.05)
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else "-"
        lines.append(f"  {p:<14} {r['measured_ms']:9.1f} {r['floor_ms']:8.1f} {ratio:>6}  {parts}")
        if r["notes"]:
            lines.append("  " + " " * 14 + "  note: " + "; ".join(r["notes"]))
    return "\n".join(lines)


def format_packing(u: dict, c: dict) -> str:
    """What packing the G-buffer would save (measured targets and reads, at this frame's fragments; not done here)."""
    pk, p = u["packing"], c["packing"]
    ns = {k: v * 1e6 for k, v in pk.items()}
    return (f"  G-buffer packing (measured, not applied: {', '.join(PACKING['now'])} -> {', '.join(PACKING['packed'])}): writes "
            f"{ns['write now']:.1f} -> {ns['write packed']:.1f} ns/px, the lighting pass's reads {ns['read now']:.1f} -> "
            f"{ns['read packed']:.1f} ns/px (with the unpacking); at this frame's {p['gbuffer_fragments']} G-buffer and "
            f"{p['lighting_fragments']} lit fragments: {p['write_saved_ms']:+.1f} ms in the G-buffer, {p['read_saved_ms']:+.1f} ms "
            "in the lighting pass (positive: saved)")


def format_units(u: dict) -> str:
    """The unit-cost table: ns per pixel, fragment, tap or triangle; ms for the fixed costs."""
    units = Units(tuple(u["size"]), **{k: v for k, v in u.items() if k != "size"})
    lines = [f"unit costs at {u['size'][0]}x{u['size'][1]} (medians of {u['rounds']} interleaved rounds):"]
    for k, v in units.per_pixel_ns().items():
        unit = "ms" if "ms" in k else "ns"
        lines.append(f"  {k:<28} {v:9.3f} {unit}" + ("  (per 1280x720 pass: "
                                                      f"{v * 0.9216:.2f} ms)" if unit == "ns" and "triangle" not in k else ""))
    return "\n".join(lines)


def format_report(report: dict) -> str:
    out = [format_units(report["units"])]
    for name, c in report["configs"].items():
        out.append("")
        out.append(format_config(name, c))
        out.append(format_packing(report["units"], c))
    return "\n".join(out)


def ratio_summary(report: dict) -> list:
    """(config, pass, measured, floor, ratio) sorted by the time above the floor (where to look first)."""
    rows = []
    for name, c in report["configs"].items():
        for p, r in c["passes"].items():
            if r["ratio"] is not None:
                rows.append((name, p, r["measured_ms"], r["floor_ms"], r["ratio"]))
    return sorted(rows, key=lambda t: -(t[2] - t[3]))


def _isfinite(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x)
