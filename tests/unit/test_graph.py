"""Frame graph: ordering, culling with reasons, missing inputs, aliasing. No GPU."""

import pytest

from wgpu_cars.frame.graph import FrameGraph, GraphError, TextureDesc

RGBA = TextureDesc("rgba16float")
LDR = TextureDesc("rgba8unorm")


def deferred_graph(**enabled):
    g = FrameGraph()
    g.import_resource("geometry", True)
    for r, d in (("depth", TextureDesc("depth32float")), ("gb", RGBA), ("ao", TextureDesc("r8unorm")), ("hdr", RGBA), ("bloom", RGBA),
                 ("ldr", LDR), ("dbg", LDR)):
        g.declare(r, d)
    # declared out of order on purpose: the graph must sort them
    g.add_pass("tonemap", reads=("hdr",), optional=("bloom",), writes=("ldr",))
    g.add_pass("bloom", reads=("hdr",), writes=("bloom",), enabled=enabled.get("bloom", True), reason="bloom.mode=off")
    g.add_pass("gbuffer", reads=("geometry",), writes=("depth", "gb"))
    g.add_pass("ssao", reads=("depth", "gb"), writes=("ao",), enabled=enabled.get("ssao", True), reason="ssao.enabled=false")
    g.add_pass("lighting", reads=("depth", "gb"), optional=("ao", "env"), writes=("hdr",))
    g.add_pass("debug", reads=("gb",), writes=("dbg",))
    return g


def names(compiled):
    return [p.name for p in compiled.order]


def test_topological_order_and_unread_outputs_culled():
    g = deferred_graph()
    g.output("ldr")
    c = g.compile()
    order = names(c)
    assert order.index("gbuffer") < order.index("ssao") < order.index("lighting") < order.index("bloom") < order.index("tonemap")
    assert "debug" not in order
    assert c.culled["debug"].startswith("outputs not read")


def test_disabled_pass_is_culled_with_its_reason_and_optional_input_absent():
    g = deferred_graph(ssao=False, bloom=False)
    g.output("ldr")
    c = g.compile()
    assert c.culled["ssao"] == "ssao.enabled=false"
    assert c.culled["bloom"] == "bloom.mode=off"
    assert "ao" not in c.available and "bloom" not in c.available
    assert "ao" not in c.slots  # no target allocated for a culled pass
    assert names(c) == ["gbuffer", "lighting", "tonemap"]


def test_missing_scene_input_culls_pass_and_reports_why():
    g = FrameGraph()
    g.import_resource("geometry", True)
    g.import_resource("env_cube", None, "scene has no environment")
    g.declare("hdr", RGBA)
    g.declare("ldr", LDR)
    g.add_pass("lighting", reads=("geometry",), writes=("hdr",))
    g.add_pass("skybox", reads=("env_cube",), writes=("hdr",))
    g.add_pass("tonemap", reads=("hdr",), writes=("ldr",))
    g.output("ldr")
    c = g.compile()
    assert c.culled["skybox"] == "missing input env_cube: scene has no environment"
    assert names(c) == ["lighting", "tonemap"]


def test_missing_input_propagates_through_chain():
    g = FrameGraph()
    g.import_resource("env", None, "no environment")
    g.declare("a", RGBA)
    g.declare("b", RGBA)
    g.declare("out", LDR)
    g.add_pass("p1", reads=("env",), writes=("a",))
    g.add_pass("p2", reads=("a",), writes=("b",))
    g.add_pass("final", optional=("b",), writes=("out",))
    g.output("out")
    c = g.compile()
    assert "missing input env" in c.culled["p1"]
    assert "missing input a" in c.culled["p2"] and "p1 was culled" in c.culled["p2"]
    assert names(c) == ["final"]


def test_output_that_cannot_be_produced_is_a_clear_error():
    g = FrameGraph()
    g.import_resource("env", None, "no environment")
    g.declare("out", LDR)
    g.add_pass("sky", reads=("env",), writes=("out",))
    g.output("out")
    with pytest.raises(GraphError, match="output 'out' cannot be produced.*no environment"):
        g.compile()


def test_unknown_resource_and_cycle_are_errors():
    g = FrameGraph()
    g.declare("a", RGBA)
    g.add_pass("p", reads=("nope",), writes=("a",))
    g.output("a")
    with pytest.raises(GraphError, match="unknown resource 'nope'"):
        g.compile()
    g = FrameGraph()
    g.declare("a", RGBA)
    g.declare("b", RGBA)
    g.add_pass("p", reads=("b",), writes=("a",))
    g.add_pass("q", reads=("a",), writes=("b",))
    g.output("a")
    with pytest.raises(GraphError, match="cycle"):
        g.compile()


def test_multiple_writers_keep_declaration_order():
    g = FrameGraph()
    g.import_resource("x", True)
    g.declare("hdr", RGBA)
    g.declare("ldr", LDR)
    g.add_pass("lighting", reads=("x",), writes=("hdr",))
    g.add_pass("skybox", reads=("x",), writes=("hdr",))
    g.add_pass("tonemap", reads=("hdr",), writes=("ldr",))
    g.output("ldr")
    assert names(g.compile()) == ["lighting", "skybox", "tonemap"]


def test_aliasing_shares_targets_with_disjoint_lifetimes_only():
    g = FrameGraph()
    g.import_resource("x", True)
    for r in ("a", "b", "c", "d"):
        g.declare(r, RGBA)
    g.add_pass("p1", reads=("x",), writes=("a",))
    g.add_pass("p2", reads=("a",), writes=("b",))
    g.add_pass("p3", reads=("b",), writes=("c",))  # a is dead here: c may take a's texture
    g.add_pass("p4", reads=("c",), writes=("d",))
    g.output("d")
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
    g.declare("a", RGBA)
    g.add_pass("p", writes=("a",))
    with pytest.raises(GraphError, match="added twice"):
        g.add_pass("p", writes=("a",))


def test_knows_declared_imported_and_missing():
    g = FrameGraph()
    g.declare("a", RGBA)
    g.import_resource("b", object())
    g.import_resource("c", None, "absent")
    assert g.knows("a") and g.knows("b") and g.knows("c") and not g.knows("d")
