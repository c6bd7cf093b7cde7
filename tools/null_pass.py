"""What a full-screen pass costs by existing: do-nothing passes at 1280x720, timed on this adapter.

    .venv/bin/python tools/null_pass.py [--size 1280x720] [--frames 15]

Each kind of pass is a full-screen triangle into its own target, recorded K times in one encoder
(K = 1 and K = 8) and submitted with a wait; the cost of one pass is the slope (t8 - t1) / 7, so the
fixed cost of a submit and its wait drops out. Kinds: a constant write to rgba16float (the HDR target's
format) and to rgba8unorm (the display image's), and one texel load of a rgba16float input. Rounds
alternate the kinds; medians are printed. On lavapipe this is the floor under every full-screen pass.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import wgpu

from wgpu_cars.gpu.device import get_gpu

VS = """
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let p = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(p * 2.0 - 1.0, 0.0, 1.0);
}
"""
FS_CONST = "@fragment fn fs() -> @location(0) vec4f { return vec4f(0.25, 0.5, 0.75, 1.0); }"
FS_LOAD = """
@group(0) @binding(0) var t_src: texture_2d<f32>;
@fragment fn fs(@builtin(position) p: vec4f) -> @location(0) vec4f { return textureLoad(t_src, vec2i(p.xy), 0) + 0.25; }
"""


def pipeline(device, fs: str, fmt: str):
    m = device.create_shader_module(code=VS + fs)
    return device.create_render_pipeline(layout="auto", vertex={"module": m, "entry_point": "vs"},
                                         fragment={"module": m, "entry_point": "fs", "targets": [{"format": fmt}]},
                                         primitive={"topology": "triangle-list"})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--frames", type=int, default=15)
    a = ap.parse_args()
    w, h = (int(x) for x in a.size.split("x"))
    gpu = get_gpu()
    dev = gpu.device
    usage = wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.TEXTURE_BINDING
    src = dev.create_texture(size=(w, h, 1), format="rgba16float", usage=usage | wgpu.TextureUsage.COPY_DST)
    dev.queue.write_texture({"texture": src}, np.full((h, w, 4), 0.5, np.float16), {"bytes_per_row": w * 8, "rows_per_image": h}, (w, h, 1))
    kinds = {}
    for name, fs, fmt in (("constant, rgba16float", FS_CONST, "rgba16float"), ("constant, rgba8unorm", FS_CONST, "rgba8unorm"),
                          ("one texel load, rgba16float", FS_LOAD, "rgba16float")):
        pipe = pipeline(dev, fs, fmt)
        bg = dev.create_bind_group(layout=pipe.get_bind_group_layout(0), entries=[{"binding": 0, "resource": src.create_view()}]) \
            if fs is FS_LOAD else None
        targets = [dev.create_texture(size=(w, h, 1), format=fmt, usage=usage) for _ in range(8)]
        kinds[name] = (pipe, bg, targets)
    # a tiny buffer read back after each submit is the wait (on_submitted_work_done_sync raises on some backends)
    probe = dev.create_buffer(size=256, usage=wgpu.BufferUsage.COPY_SRC | wgpu.BufferUsage.COPY_DST)

    def run(kind, k: int) -> float:
        pipe, bg, targets = kinds[kind]
        t = time.perf_counter()
        enc = dev.create_command_encoder()
        for i in range(k):
            rp = enc.begin_render_pass(color_attachments=[{"view": targets[i].create_view(), "load_op": "clear", "store_op": "store",
                                                           "clear_value": (0, 0, 0, 0)}])
            rp.set_pipeline(pipe)
            if bg is not None:
                rp.set_bind_group(0, bg)
            rp.draw(3)
            rp.end()
        dev.queue.submit([enc.finish()])
        dev.queue.read_buffer(probe)
        return (time.perf_counter() - t) * 1000.0

    for kind in kinds:  # warm-up: first use compiles the shader variants
        run(kind, 8)
    slopes = {k: [] for k in kinds}
    singles = {k: [] for k in kinds}
    for _ in range(a.frames):
        for kind in kinds:
            t1 = run(kind, 1)
            t8 = run(kind, 8)
            singles[kind].append(t1)
            slopes[kind].append((t8 - t1) / 7.0)
    info = gpu.adapter.info
    print(f"{info.get('device')} ({info.get('backend_type')}), {w}x{h}, median of {a.frames} rounds")
    for kind in kinds:
        print(f"  {kind:<30} {statistics.median(slopes[kind]):6.2f} ms per pass    (one pass + submit + wait: "
              f"{statistics.median(singles[kind]):6.2f} ms)")


if __name__ == "__main__":
    main()
