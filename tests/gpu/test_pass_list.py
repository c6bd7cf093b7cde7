"""The frame is an ordered list of passes: a new pass is one class plus one line in the list.

The pass below is written as a user would write one (its own module in practice): it declares what
it reads and creates, says why it is off, and records. Inserted into the list, it runs and changes the
image exactly as its shader says; switched off, it costs nothing and says why.
"""

from __future__ import annotations

import numpy as np
import pytest

from wgpu_cars.frame import resources as R
from wgpu_cars.frame.data import GIVEN
from wgpu_cars.frame.graph import GraphError, TextureDesc
from wgpu_cars.gpu import bindings as B
from wgpu_cars.gpu.pipelines import RenderProgram
from wgpu_cars.passes.base import Pass, draw_fullscreen
from wgpu_cars.renderer import PASSES, Renderer
from wgpu_cars.scene import Camera, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.builtin import cars_scene

LDR_INVERTED = R.ResourceId("ldr_inverted")  # its own resource (a pass in the tree adds it to frame/resources.py)
# one declaration per binding: its source is the display image the pass reads, given at the draw
INVERT_GROUP = B.BindGroupSpec("invert", [B.texture("t_ldr", sample="unfilterable-float", source=GIVEN)])


class InvertPass(Pass):
    """A trivial post pass: 1 - colour, on whatever display image the passes before it left."""

    name = "invert"

    def setup(self, b, f):
        if f.settings.post.filter == "sharpen":  # any reason will do: this one is "off" under a setting
            b.off("post.filter=sharpen")
        src = b.read(f.board.ldr)
        b.create(LDR_INVERTED, TextureDesc(R.LDR_FORMAT))
        if b.reason is None:
            f.board.ldr = LDR_INVERTED
        return src

    @classmethod
    def variants(cls):
        return [program()]

    def record(self, ctx):
        draw_fullscreen(ctx, program(), ctx.view(LDR_INVERTED), bind_group=ctx.bind(INVERT_GROUP, t_ldr=ctx.texture(ctx.data)))


def program():
    # the post shader's inverse filter (passes/post.wgsl FILTER 2), reused as a stand-alone pass
    return RenderProgram.create("passes/post.wgsl", [None, INVERT_GROUP], constants={"FILTER": 2},
                                targets=[R.LDR_FORMAT], vs_entry="vs_fullscreen")


class AOViewPass(InvertPass):
    """The same pass, with an optional input whose name is misspelled ("ssoa" for the SSAO target)."""

    name = "ao_view"

    def setup(self, b, f):
        b.read(R.ResourceId("ssoa"), optional=True)
        return super().setup(b, f)


def scene():
    sc = Scene()
    sc.add("ball", Model.single("ball", P.sphere(0.5, 24, 12), Material(base_color=(0.8, 0.3, 0.1, 1.0))))
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0))
    return sc


def test_a_new_pass_is_one_line_in_the_list(gpu):
    tonemap = PASSES.index(next(p for p in PASSES if p.name == "tonemap"))
    with_invert = PASSES[: tonemap + 1] + (InvertPass,) + PASSES[tonemap + 1:]  # the one line
    sc = scene()
    plain = Renderer((48, 32), gpu=gpu, cache_dir=False).render(sc)
    r = Renderer((48, 32), gpu=gpu, cache_dir=False, passes=with_invert)
    inverted = r.render(sc)
    assert r.last_stats["passes"]["invert"]["ran"]
    order = [p.name for p in r.last_graph.order]
    assert order.index("tonemap") < order.index("invert")
    assert np.array_equal(inverted[..., :3], 255 - plain[..., :3])
    # off under a setting: it does not run, allocates nothing, and the image is the plain one
    r2 = Renderer((48, 32), gpu=gpu, cache_dir=False, passes=with_invert, settings={"post.filter": "sharpen"})
    sharp = r2.render(sc)
    assert r2.last_stats["passes"]["invert"] == {"ran": False, "reason": "post.filter=sharpen"}
    assert "ldr_inverted" not in r2.last_graph.slots
    assert not np.array_equal(sharp[..., :3], 255 - plain[..., :3])


def test_the_default_list_reads_as_the_frame_runs(gpu):
    r = Renderer((32, 18), gpu=gpu, cache_dir=False, settings={"post.filter": "grayscale", "aa": "fxaa", "render_scale": 0.5})
    r.render(cars_scene())
    ran = [p.name for p in r.last_graph.order]
    listed = [p.name for p in PASSES if p.name in ran]
    assert ran == listed  # the graph's order is the list's order here: no pass depends on a later one
    assert {"shadow_dir", "gbuffer", "ssao", "lighting", "skybox", "bloom", "tonemap", "post_filter", "resolve", "fxaa"} <= set(ran)


def test_a_misspelled_optional_read_stops_the_frame_with_its_name(gpu):
    """An optional input nobody can write is an error when the graph is built, not a feature silently off."""
    tonemap = PASSES.index(next(p for p in PASSES if p.name == "tonemap"))
    r = Renderer((32, 18), gpu=gpu, cache_dir=False, passes=PASSES[: tonemap + 1] + (AOViewPass,) + PASSES[tonemap + 1:])
    with pytest.raises(GraphError, match=r"pass 'ao_view' reads \(optional\) 'ssoa', which no pass writes and the scene does not import"):
        r.render(scene())
