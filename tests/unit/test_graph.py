"""Frame graph: ordering, culling with reasons, missing inputs, aliasing. No GPU."""

import pytest

from wgpu_cars.frame.graph import FrameGraph, GraphError, PassBuilder, TextureDesc
from wgpu_cars.frame.resources import ResourceId as I

RGBA = TextureDesc("rgba16float")
LDR = TextureDesc("rgba8unorm")


def deferred_graph(**enabled):
    g = FrameGraph()
    g.import_resource(I("geometry"), True)
    g.import_resource(I("env"), None, "no environment")
    for r, d in (("depth", TextureDesc("depth32float")), ("gb", RGBA), ("ao", TextureDesc("r8unorm")), ("hdr", RGBA), ("bloom", RGBA),
                 ("ldr", LDR), ("dbg", LDR)):
        g.declare(I(r), d)
    # declared out of order on purpose: the graph must sort them
    g.add_pass("tonemap", reads=(I("hdr"),), optional=(I("bloom"),), writes=(I("ldr"),))
    g.add_pass("bloom", reads=(I("hdr"),), writes=(I("bloom"),), enabled=enabled.get("bloom", True), reason="bloom.mode=off")
    g.add_pass("gbuffer", reads=(I("geometry"),), writes=(I("depth"), I("gb")))
    g.add_pass("ssao", reads=(I("depth"), I("gb")), writes=(I("ao"),), enabled=enabled.get("ssao", True), reason="ssao.enabled=false")
    g.add_pass("lighting", reads=(I("depth"), I("gb")), optional=(I("ao"), I("env")), writes=(I("hdr"),))
    g.add_pass("debug", reads=(I("gb"),), writes=(I("dbg"),))
    return g


def names(compiled):
    return [p.name for p in compiled.order]


def test_topological_order_and_unread_outputs_culled():
    g = deferred_graph()
    g.output(I("ldr"))
    c = g.compile()
    order = names(c)
    assert order.index("gbuffer") < order.index("ssao") < order.index("lighting") < order.index("bloom") < order.index("tonemap")
    assert "debug" not in order
    assert c.culled["debug"].startswith("outputs not read")


def test_disabled_pass_is_culled_with_its_reason_and_optional_input_absent():
    g = deferred_graph(ssao=False, bloom=False)
    g.output(I("ldr"))
    c = g.compile()
    assert c.culled["ssao"] == "ssao.enabled=false"
    assert c.culled["bloom"] == "bloom.mode=off"
    assert "ao" not in c.available and "bloom" not in c.available
    assert "ao" not in c.slots  # no target allocated for a culled pass
    assert names(c) == ["gbuffer", "lighting", "tonemap"]


def test_missing_scene_input_culls_pass_and_reports_why():
    g = FrameGraph()
    g.import_resource(I("geometry"), True)
    g.import_resource(I("env_cube"), None, "scene has no environment")
    g.declare(I("hdr"), RGBA)
    g.declare(I("ldr"), LDR)
    g.add_pass("lighting", reads=(I("geometry"),), writes=(I("hdr"),))
    g.add_pass("skybox", reads=(I("env_cube"),), writes=(I("hdr"),))
    g.add_pass("tonemap", reads=(I("hdr"),), writes=(I("ldr"),))
    g.output(I("ldr"))
    c = g.compile()
    assert c.culled["skybox"] == "missing input env_cube: scene has no environment"
    assert names(c) == ["lighting", "tonemap"]


def test_missing_input_propagates_through_chain():
    g = FrameGraph()
    g.import_resource(I("env"), None, "no environment")
    g.declare(I("a"), RGBA)
    g.declare(I("b"), RGBA)
    g.declare(I("out"), LDR)
    g.add_pass("p1", reads=(I("env"),), writes=(I("a"),))
    g.add_pass("p2", reads=(I("a"),), writes=(I("b"),))
    g.add_pass("final", optional=(I("b"),), writes=(I("out"),))
    g.output(I("out"))
    c = g.compile()
    assert "missing input env" in c.culled["p1"]
    assert "missing input a" in c.culled["p2"] and "p1 was culled" in c.culled["p2"]
    assert names(c) == ["final"]


def test_output_that_cannot_be_produced_is_a_clear_error():
    g = FrameGraph()
    g.import_resource(I("env"), None, "no environment")
    g.declare(I("out"), LDR)
    g.add_pass("sky", reads=(I("env"),), writes=(I("out"),))
    g.output(I("out"))
    with pytest.raises(GraphError, match="output 'out' cannot be produced.*no environment"):
        g.compile()


def test_unknown_resource_and_cycle_are_errors():
    g = FrameGraph()
    g.declare(I("a"), RGBA)
    g.add_pass("p", reads=(I("nope"),), writes=(I("a"),))
    g.output(I("a"))
    with pytest.raises(GraphError, match="reads 'nope', which no pass writes and the scene does not import"):
        g.compile()
    g = FrameGraph()
    g.declare(I("a"), RGBA)
    g.declare(I("b"), RGBA)
    g.add_pass("p", reads=(I("b"),), writes=(I("a"),))
    g.add_pass("q", reads=(I("a"),), writes=(I("b"),))
    g.output(I("a"))
    with pytest.raises(GraphError, match="cycle"):
        g.compile()


def test_multiple_writers_keep_declaration_order():
    g = FrameGraph()
    g.import_resource(I("x"), True)
    g.declare(I("hdr"), RGBA)
    g.declare(I("ldr"), LDR)
    g.add_pass("lighting", reads=(I("x"),), writes=(I("hdr"),))
    g.add_pass("skybox", reads=(I("x"),), writes=(I("hdr"),))
    g.add_pass("tonemap", reads=(I("hdr"),), writes=(I("ldr"),))
    g.output(I("ldr"))
    assert names(g.compile()) == ["lighting", "skybox", "tonemap"]


def test_aliasing_shares_targets_with_disjoint_lifetimes_only():
    g = FrameGraph()
    g.import_resource(I("x"), True)
    for r in ("a", "b", "c", "d"):
        g.declare(I(r), RGBA)
    g.add_pass("p1", reads=(I("x"),), writes=(I("a"),))
    g.add_pass("p2", reads=(I("a"),), writes=(I("b"),))
    g.add_pass("p3", reads=(I("b"),), writes=(I("c"),))  # a is dead here: c may take a's texture
    g.add_pass("p4", reads=(I("c"),), writes=(I("d"),))
    g.output(I("d"))
    c = g.compile()
    assert c.slots["a"] == c.slots["c"]
    assert c.slots["a"] != c.slots["b"] and c.slots["b"] != c.slots["c"]
    assert len(c.slot_descs) == 2
    no_alias = g.compile(alias=False)
    assert len(set(no_alias.slots.values())) == 4


def test_pass_must_write_and_names_are_unique():
    g = FrameGraph()
    with pytest.raises(GraphError, match="writes nothing"):
        g.add_pass("p")
    g.declare(I("a"), RGBA)
    g.add_pass("p", writes=(I("a"),))
    with pytest.raises(GraphError, match="added twice"):
        g.add_pass("p", writes=(I("a"),))


def test_knows_declared_imported_and_missing():
    g = FrameGraph()
    g.declare(I("a"), RGBA)
    g.import_resource(I("b"), object())
    g.import_resource(I("c"), None, "absent")
    assert g.knows(I("a")) and g.knows(I("b")) and g.knows(I("c")) and not g.knows(I("d"))


# -- typed resources ---------------------------------------------------------------------------------------


def test_a_misspelled_optional_read_is_an_error_when_the_graph_is_built():
    """An optional read of a name that no pass can write and the scene does not import is a mistake, not a feature
    that is silently off (on the string-named graph before typed ids, this compiled and the read was just absent)."""
    g = deferred_graph()
    g.declare(I("ao_view"), LDR)
    g.add_pass("ao_debug", reads=(I("depth"),), optional=(I("oa"),), writes=(I("ao_view"),))  # "oa": the AO target misspelled
    g.output(I("ldr"))
    with pytest.raises(GraphError, match=r"pass 'ao_debug' reads \(optional\) 'oa', which no pass writes and the scene does not import"):
        g.compile()


def test_the_builder_takes_typed_ids_only():
    b = PassBuilder(FrameGraph(), "p")
    for call in (lambda: b.read("depth"), lambda: b.read("depth", optional=True), lambda: b.write("hdr"),
                 lambda: b.create("hdr", RGBA), lambda: b.fold("gb", "why")):
        with pytest.raises(TypeError, match="expected a ResourceId"):
            call()
    assert b.read(I("depth")) == I("depth") and b.reads == [I("depth")]


class _Writer:
    """A pass object for FrameGraph.add: writes ``out`` this frame, or folds it with a reason."""

    def __init__(self, name, out, fold=None):
        self.name, self.out, self.why = name, out, fold

    def setup(self, b, frame):
        b.read(I("x"))
        if self.why:
            b.fold(self.out, self.why)
            b.off(self.why)
        else:
            b.create(self.out, RGBA)


class _Reader:
    def __init__(self, name, src, optional, out):
        self.name, self.src, self.optional, self.out = name, src, optional, out

    def setup(self, b, frame):
        b.read(self.src, optional=self.optional)
        b.create(self.out, LDR)


def test_a_folded_resource_is_absent_for_optional_readers_and_culls_required_ones_with_its_reason():
    g = FrameGraph()
    g.import_resource(I("x"), True)
    g.add(_Writer("emit", I("glow"), fold="no emissive material in view"))
    g.add(_Reader("soft", I("glow"), True, I("a")))
    g.add(_Reader("hard", I("glow"), False, I("b")))
    g.output(I("a"))
    c = g.compile()
    assert names(c) == ["soft"] and I("glow") not in c.available
    assert c.culled["hard"] == "missing input glow: no emissive material in view"
    assert c.culled["emit"] == "no emissive material in view"
