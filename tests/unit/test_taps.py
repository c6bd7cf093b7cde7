"""The tap counter of the cost model (wgpu_cars/qa/taps.py): hand-written WGSL with known counts, then the passes'
own shaders against what their algorithms do by definition (one centre depth plus one per SSAO kernel sample, the
shadow filters' taps, the 13-tap bloom downsample)."""

import pytest

from wgpu_cars.passes import bloom, lighting, ssao
from wgpu_cars.passes.shading import Variant
from wgpu_cars.qa import taps as TC
from wgpu_cars.renderer import PASSES

SRC = """
const WIDE: u32 = 4u;
override MODE: u32 = 0u;
override FLAG: bool = true;
fn helper(t: texture_2d<f32>, uv: vec2f) -> vec4f {
    return textureSampleLevel(t, smp, uv, 0.0) + textureSampleLevel(t, smp, uv, 2.5 * uv.x);
}
fn early() -> f32 {
    if (MODE == 0u) {
        return textureLoad(t_a, vec2i(0), 0).r;
    }
    return textureLoad(t_b, vec2i(0), 0).r + textureLoad(t_b, vec2i(1), 0).r;
}
@fragment fn fs(@builtin(position) p: vec4f) -> @location(0) vec4f {
    var acc = helper(t_c, p.xy);
    for (var i = 0u; i < WIDE; i++) {
        acc += textureLoad(t_a, vec2i(i32(i), 0), 0);
    }
    for (var k = 0u; k < u_params.count; k++) {
        acc += textureSample(t_d, smp, p.xy);
    }
    if (acc.x > 0.5) {
        acc += textureLoad(t_a, vec2i(2), 0);
    } else {
        acc += textureLoad(t_b, vec2i(2), 0);
    }
    if (!FLAG) {
        acc += textureLoad(t_b, vec2i(3), 0);
    }
    acc.x += early();
    return acc;
}
"""


def _by(c: TC.Count) -> dict:
    out = {}
    for tap, n in c.taps.items():
        out[(tap.call, tap.texture, tap.level)] = out.get((tap.call, tap.texture, tap.level), 0) + n
    return out


def test_constants_fold_loops_multiply_and_runtime_branches_count_both_sides():
    c = TC.count(SRC, "fs", {}, {"u_params.count": 3})
    assert _by(c) == {
        ("sample_level", "t_c", "lod0"): 1, ("sample_level", "t_c", "lod"): 1,  # the texture parameter maps to the argument
        ("load", "t_a", "lod0"): 4 + 1 + 1,  # the folded loop, one side of the runtime if, early() with MODE 0
        ("sample", "t_d", "auto"): 3,  # the runtime loop's count
        ("load", "t_b", "lod0"): 1,  # the other side; FLAG folds its if away
    }
    assert c.notes == []


def test_a_folded_branch_that_returns_ends_the_function_and_the_other_constant_takes_the_rest():
    c = TC.count(SRC, "fs", {"MODE": 1, "FLAG": False}, {"u_params.count": 0})
    got = _by(c)
    assert got[("load", "t_b", "lod0")] == 1 + 1 + 2  # the else side, !FLAG, early()'s tail
    assert got[("load", "t_a", "lod0")] == 4 + 1
    assert ("sample", "t_d", "auto") not in got


def test_a_loop_with_taps_and_no_count_is_counted_once_with_a_note_and_an_unknown_entry_is_an_error():
    c = TC.count(SRC, "fs", {}, {})
    assert _by(c)[("sample", "t_d", "auto")] == 1 and "u_params.count" in c.notes[0]
    with pytest.raises(TC.TapCountError, match="entry point 'nope' not found"):
        TC.count(SRC, "nope")


def _taps(prog, runtime=None) -> dict:
    return _by(TC.count(prog.source().text, prog.fs_entry, dict(prog.constants), runtime or {}))


@pytest.mark.parametrize("samples", [4, 16, 64])
def test_ssao_reads_the_centre_depth_and_one_depth_per_kernel_sample(samples):
    got = _taps(ssao.ssao_program(samples))
    assert got[("load", "t_depth", "lod0")] == samples + 1
    assert got[("load", "t_gb_normal", "lod0")] == 1 and got[("load", "t_noise", "lod0")] == 1


@pytest.mark.parametrize("filt, n", [("hard", 1), ("pcf", 4), ("poisson", 16)])
def test_lighting_pays_the_shadow_filters_taps_and_the_gbuffer_and_ibl_reads(filt, n):
    v = Variant(emissive=True, dir_shadows=True, ssao=True, ibl=True)
    got = _taps(lighting.program("pbr", v, "lit", filt), {"u_lighting.shadowed_local_count": 0})
    assert sum(k for (call, tex, _), k in got.items() if tex == "t_shadow_dir") == n
    for t in ("t_depth", "t_gb_normal", "t_gb_albedo", "t_gb_arm", "t_gb_emissive", "t_tile_masks"):
        assert got[("load", t, "lod0")] == 1
    assert got[("gather", "t_ssao", "auto")] == 2 and ("load", "t_ssao", "lod0") not in got  # the 2x2 bilateral upsample: 2 gathers
    assert got[("sample_level", "t_prefilter", "lod")] == 1 and got[("sample_level", "t_brdf_lut", "lod0")] == 1


def test_bloom_downsample_13_taps_upsample_4():
    assert _taps(bloom.down_program(True)) == {("sample_level", "t_src", "lod0"): 13}
    assert _taps(bloom.up_program()) == {("sample_level", "t_src", "lod0"): 4}


def test_every_pass_is_counted_every_loop_with_taps_has_its_count():
    """Each pass's programs: one per distinct set of variant flags that is all off, one flag on, or all on (the
    sources differ by flags; constants only fold), with the loop counts floor.runtime_counts gives."""
    notes = set()
    runtime = {"p1.y - p0.y": 16, "p1.x - p0.x": 16, "u_lighting.shadowed_local_count": 1, "hi.y - lo.y": 3, "hi.x - lo.x": 3}
    for cls in PASSES:
        seen = set()
        for prog in cls.variants():
            on = sum(bool(v) for _, v in prog.flags)
            key = (prog.shader, prog.flags)
            if getattr(prog, "fs_entry", None) is None or key in seen or on not in (0, 1, len(prog.flags)):
                continue
            seen.add(key)
            c = TC.count(prog.source().text, prog.fs_entry, dict(prog.constants), runtime)
            notes.update(n.split("`")[1] for n in c.notes)
    assert notes <= {"for (var i = 2; i < ITERATIONS && !(done1 && done2); i++)"}  # FXAA's search: its count is the image's
