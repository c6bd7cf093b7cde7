"""Mutation testing: do the tests catch realistic bugs? Plant one at a time and run the tests that should see it.

    .venv/bin/python tools/mutate.py [--jobs N] [--only NAME ...] [--full] [--markdown] [--timeout S]
    .venv/bin/python tools/mutate.py --list

Each mutant below is one deliberate, realistic one-line bug: a file, the exact original text (it must occur
exactly once in that file, or the tool stops: the list cannot rot silently when code moves; a unit test,
tests/unit/test_mutants.py, checks the same in ``make test``), its replacement, what the bug is, and the pytest
selection that should catch it. For each mutant the tree (the package, the shaders, the tests, the assets) is
copied into a temporary folder, the one replacement is applied there, and the selection runs against the copy
(PYTHONPATH and WGPU_CARS_SHADERS point at it, XDG_CACHE_HOME at an empty folder, ``-x``): a failing test kills
the mutant, a passing selection means it survived. A timeout or a crash (a collection error, a signal) also
kills it but is reported as such. First the unmutated copy runs the union of every selection's files once; if
that fails the run stops (a kill on a broken baseline means nothing).

``--full`` runs the whole suite on each survivor of its selection, to see whether any test at all catches it
(if one does, the selection is missing a file); the baseline is then the whole suite (``--deselect NODE`` leaves
out a known failure of the unmutated tree, in every run). The exit status is 1 when fewer than ``--target`` (90%)
of the mutants are killed, 2 on a configuration error (an original that is not there once, a failing baseline).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# what a copy of the tree holds: enough for every test (test_install builds the package: README, LICENSE;
# test_settings_doc reads docs/settings.md)
COPY = ("wgpu_cars", "shaders_wgsl", "tests", "assets", "tools", "docs", "pyproject.toml", "README.md", "LICENSE")
# this file's own unit test checks that every original text is in the tree: in a mutated copy one is not
SELF_TEST = "tests/unit/test_mutants.py"


class ListError(Exception):
    """The mutant list does not match the tree (or the tree fails without a mutant): a configuration error."""


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str  # relative to the repository root
    original: str  # must occur exactly once in file
    replacement: str
    bug: str  # the realistic mistake, in one line
    tests: tuple  # pytest arguments: test files (or node ids), optionally "-k", "EXPR"

    def files(self) -> list:
        out, skip = [], False
        for a in self.tests:
            if skip:
                skip = False
            elif a == "-k":
                skip = True
            elif not a.startswith("-"):
                out.append(a.split("::")[0])
        return out


G = "tests/gpu/"
U = "tests/unit/"
MUTANTS = [
    # -- BRDF, lights (shaders_wgsl/common) -----------------------------------------------------------------
    Mutant("f0_constant", "shaders_wgsl/common/brdf.wgsl",
           "vec3f(0.08 * clamp(specular, 0.0, 1.0))", "vec3f(0.04 * clamp(specular, 0.0, 1.0))",
           "dielectric F0 = 0.04 x the specular level (0.04 taken for the factor, not the result): 2% at the default",
           (G + "test_lighting.py",)),
    Mutant("fresnel_exponent", "shaders_wgsl/common/brdf.wgsl",
           "return f0 + (1.0 - f0) * (m2 * m2 * m);", "return f0 + (1.0 - f0) * (m2 * m2);",
           "Schlick Fresnel with (1 - cos)^4 instead of ^5",
           (G + "test_lighting.py",)),
    Mutant("roughness_clamp", "shaders_wgsl/common/brdf.wgsl",
           "return clamp(finite_or(r, 1.0), MIN_ROUGHNESS, 1.0);", "return clamp(finite_or(r, 1.0), 0.0, 1.0);",
           "the roughness floor dropped: a mirror-smooth surface's GGX peak divides by alpha^2 = 0",
           (G + "test_lighting.py",)),
    Mutant("ggx_pi", "shaders_wgsl/common/brdf.wgsl",
           "let d = n_dot_h * n_dot_h * alpha2 + one_minus_n_dot_h2;\n    return alpha2 / (PI * d * d);",
           "let d = n_dot_h * n_dot_h * alpha2 + one_minus_n_dot_h2;\n    return alpha2 / (d * d);",
           "GGX NDF without its 1/pi (highlights pi times too bright)",
           (G + "test_lighting.py",)),
    Mutant("attenuation_window", "shaders_wgsl/common/lights.wgsl",
           "let w = clamp(1.0 - x * x, 0.0, 1.0);", "let w = clamp(1.0 - x, 0.0, 1.0);",
           "range window saturate(1 - (d/r)^2)^2 instead of (d/r)^4: local lights fade too early",
           (G + "test_lighting.py",)),
    Mutant("spot_smoothing", "shaders_wgsl/common/lights.wgsl",
           "    return t * t;\n}", "    return t;\n}",
           "spot cone falloff linear in t instead of t^2",
           (G + "test_lighting.py",)),
    Mutant("multiscatter_favg", "shaders_wgsl/common/ibl.wgsl",
           "let f_avg = f0 + (1.0 - f0) / 21.0;", "let f_avg = f0 + (1.0 - f0) / 2.1;",
           "average Fresnel of the multiple-scattering term off by a factor 10 (a dropped digit)",
           (G + "test_ibl.py::test_white_furnace_with_multiscatter_keeps_energy",
            G + "test_es300_differential.py::test_lighting_ibl_matches")),
    Mutant("dominant_direction", "shaders_wgsl/common/ibl.wgsl",
           "let t_a = pow(alpha, 0.541 + 3.669 * n_dot_v - 4.446 * n_dot_v * alpha);",
           "let t_a = pow(alpha, 0.541 - 3.669 * n_dot_v - 4.446 * n_dot_v * alpha);",
           "a sign of the fitted specular dominant direction's exponent flipped (reflections bent to the normal)",
           (G + "test_ibl.py::test_split_sum_ibl_is_close_to_the_monte_carlo_ground_truth",)),
    # -- shadows ----------------------------------------------------------------------------------------------
    Mutant("normal_bias_sign", "shaders_wgsl/common/shadow.wgsl",
           "return n * ((u_shadow.normal_bias", "return -n * ((u_shadow.normal_bias",
           "normal-offset bias pushes the receiver into the surface instead of out (shadow acne)",
           (G + "test_shadows.py",)),
    Mutant("depth_bias_sign", "shaders_wgsl/common/shadow.wgsl",
           "let z = c.z - u_shadow.bias * texel", "let z = c.z + u_shadow.bias * texel",
           "constant depth bias with the wrong sign for this depth direction",
           (G + "test_shadows.py",)),
    Mutant("cascade_split", "wgpu_cars/frame/shadows.py",
           "s = lam * log + (1.0 - lam) * uni", "s = lam * uni + (1.0 - lam) * log",
           "practical split scheme with lambda weighting the uniform split instead of the logarithmic one",
           (U + "test_shadow_fit.py",)),
    # -- SSAO, bloom --------------------------------------------------------------------------------------------
    Mutant("ssao_kernel_scale", "wgpu_cars/passes/ssao.py",
           "v *= 0.1 + (1.0 - 0.1) * t * t", "v *= 0.1 + (1.0 - 0.1) * t",
           "SSAO kernel scaled by lerp(0.1, 1, i/n) instead of (i/n)^2: samples no longer cluster near the centre",
           (U + "test_ssao_kernel.py", G + "test_ssao.py")),
    Mutant("bloom_weights", "shaders_wgsl/passes/bloom_blur.wgsl",
           "array<f32, 5>(0.227027, 0.1945946, 0.1216216, 0.054054, 0.016216)",
           "array<f32, 5>(0.227027, 0.1945946, 0.1216216, 0.54054, 0.016216)",
           "a Gaussian weight mistyped (0.54054 for 0.054054): the blur no longer sums to 1",
           (G + "test_bloom.py",)),
    # -- environment, IBL ------------------------------------------------------------------------------------
    Mutant("equirect_u_mirror", "shaders_wgsl/common/envmap.wgsl",
           "return vec2f(atan2(d.z, d.x) * (0.5 * INV_PI)", "return vec2f(atan2(-d.z, d.x) * (0.5 * INV_PI)",
           "equirectangular u mirrored (environment and its lighting flipped left to right)",
           (G + "test_environment.py",)),
    Mutant("cube_face_px", "shaders_wgsl/common/envmap.wgsl",
           "case 0u: { d = vec3f(1.0, -t, -s); }", "case 0u: { d = vec3f(1.0, -t, s); }",
           "+X cube face mirrored horizontally (s sign of the Vulkan face table)",
           (G + "test_environment.py",)),
    # -- tone map, display -------------------------------------------------------------------------------------
    Mutant("srgb_exponent", "shaders_wgsl/common/tonemap.wgsl",
           "let hi = 1.055 * pow(x, vec3f(1.0 / 2.4)) - 0.055;", "let hi = 1.055 * pow(x, vec3f(1.0 / 2.2)) - 0.055;",
           "sRGB encoding with the gamma-2.2 exponent in the piecewise curve",
           (G + "test_tonemap_post.py",)),
    Mutant("srgb_threshold", "shaders_wgsl/common/tonemap.wgsl",
           "return select(hi, lo, x <= vec3f(0.0031308));", "return select(hi, lo, x <= vec3f(0.04045));",
           "sRGB encoding switches at the decoding threshold 0.04045 instead of 0.0031308",
           (G + "test_tonemap_post.py",)),
    Mutant("aces_constant", "shaders_wgsl/common/tonemap.wgsl",
           "let a = v * (v + 0.0245786) - 0.000090537;", "let a = v * (v + 0.0245786) + 0.000090537;",
           "ACES fitted RRT+ODT numerator constant with the wrong sign",
           (G + "test_tonemap_post.py",)),
    Mutant("ndc_flip", "shaders_wgsl/common/camera.wgsl",
           "return vec2f(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);", "return vec2f(uv.x * 2.0 - 1.0, uv.y * 2.0 - 1.0);",
           "screen uv to NDC without the y flip (positions reconstructed from depth upside down)",
           (G + "test_lighting.py", G + "test_ssao.py")),
    # -- geometry, G-buffer -----------------------------------------------------------------------------------------
    Mutant("instance_matrix_order", "shaders_wgsl/common/vertex.wgsl",
           "return mat4x4f(v.m0, v.m1, v.m2, v.m3);", "return transpose(mat4x4f(v.m0, v.m1, v.m2, v.m3));",
           "instance matrix columns read as rows (row-major vs column-major)",
           (G + "test_gbuffer.py",)),
    Mutant("tangent_handedness", "shaders_wgsl/common/material.wgsl",
           "o.handedness = uv_sign * det_sign;", "o.handedness = uv_sign;",
           "bitangent sign ignores a mirroring instance transform (normal maps inverted on mirrored copies)",
           (G + "test_gbuffer.py", G + "test_es300_differential.py::test_gbuffer_matches")),
    Mutant("tile_mask_bit", "shaders_wgsl/passes/light_tiles.wgsl",
           "mask[i >> 5u] |= 1u << (i & 31u);", "mask[i >> 5u] |= 1u << (i & 15u);",
           "tile mask bit index wraps at 16 (a 16-bit mask assumption): lights 16-31 of a word set the wrong bit",
           (G + "test_light_tiles.py",)),
    # -- CPU side: culling, lights, frame graph, settings ------------------------------------------------------------
    Mutant("frustum_near_plane", "wgpu_cars/scene/camera.py",
           "planes = np.array([r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2])",
           "planes = np.array([r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 + r2, r3 - r2])",
           "near plane of OpenGL's clip z in [-w, w] (Gribb-Hartmann for GL) with WebGPU's [0, w]",
           (U + "test_culling.py",)),
    Mutant("light_order", "wgpu_cars/frame/lights.py",
           "key=lambda l: not l.cast_shadows", "key=lambda l: l.cast_shadows",
           "directional lights sorted with the shadowed one last (the shadow map and the debug views read slot 0)",
           (G + "test_shadows.py", G + "test_lighting.py")),
    Mutant("alias_overlap", "wgpu_cars/frame/graph.py",
           "if alias and d == desc and slot_free_at[sid] < first:", "if alias and d == desc and slot_free_at[sid] <= first:",
           "frame graph reuses a texture in the pass that still reads it (lifetimes touching at one pass alias)",
           (U + "test_graph.py",)),
    Mutant("settings_layer_order", "wgpu_cars/settings.py",
           "    for name, vals in layers:\n        for k, v in vals.items():",
           "    for name, vals in reversed(layers):\n        for k, v in vals.items():",
           "settings layers merged in reverse: the scene file overrides the command line and the viewer",
           (U + "test_settings_layers.py", U + "test_settings.py")),
    # -- model readers -------------------------------------------------------------------------------------------
    Mutant("mtl_key_slot", "wgpu_cars/scene/mtl.py",
           '"map_ke": ("emissive", 0),', '"map_ke": ("base_color", 1),',
           "MTL map_Ke read into the base-colour slot (a copy of the map_Kd line above)",
           (U + "test_obj_mtl.py", U + "test_mtl_classic.py")),
    Mutant("obj_index", "wgpu_cars/scene/obj.py",
           "return i - 1  # checked against", "return i  # checked against",
           "OBJ's 1-based vertex indices used as 0-based",
           (U + "test_obj_mtl.py",)),
    Mutant("gltf_unorm", "wgpu_cars/scene/gltf.py",
           "return (a.astype(np.float64) / (2 ** bits - 1)).astype(np.float32)",
           "return (a.astype(np.float64) / (2 ** bits)).astype(np.float32)",
           "normalized unsigned glTF accessors divided by 2^b instead of 2^b - 1 (255 -> 0.996)",
           (U + "test_gltf.py",)),
    Mutant("gltf_byte_stride", "wgpu_cars/scene/gltf.py",
           "step = stride or elem", "step = elem",
           "glTF bufferView byteStride ignored (interleaved vertex attributes read as if packed)",
           (U + "test_gltf.py",)),
    Mutant("gltf_matrix_major", "wgpu_cars/scene/gltf.py",
           "return np.array(v, dtype=np.float64).reshape(4, 4).T  # column-major",
           "return np.array(v, dtype=np.float64).reshape(4, 4)  # column-major",
           "a glTF node's column-major matrix read as row-major (the translation lands in the bottom row)",
           (U + "test_gltf.py",)),
    Mutant("gltf_node_order", "wgpu_cars/scene/gltf.py",
           "world = parent if local is None else parent @ local", "world = parent if local is None else local @ parent",
           "glTF node transforms composed child-first (local @ parent instead of parent @ local)",
           (U + "test_gltf.py",)),
    Mutant("normal_map_srgb", "wgpu_cars/scene/material.py",
           'SRGB_SLOTS = frozenset({"base_color", "emissive", "sheen_color", "specular_color"})',
           'SRGB_SLOTS = frozenset({"base_color", "emissive", "sheen_color", "specular_color", "normal"})',
           "normal maps uploaded as sRGB colour textures (decoded to linear: every tilted normal bent)",
           (G + "test_gbuffer.py",)),
    Mutant("uv_rotation_sign", "wgpu_cars/scene/material.py",
           "return ((c * sx, s * sy, float(offset[0])), (-s * sx, c * sy, float(offset[1])))",
           "return ((c * sx, -s * sy, float(offset[0])), (s * sx, c * sy, float(offset[1])))",
           "KHR_texture_transform rotation applied the other way round (the extension's GLSL listing, v-up)",
           (U + "test_gltf.py", G + "test_gltf_features.py")),
]


def check(mutants, root: Path = ROOT) -> None:
    """Every original occurs exactly once in its file, names are unique, selections name existing files."""
    names = [m.name for m in mutants]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ListError(f"mutant names used twice: {', '.join(dup)}")
    for m in mutants:
        path = root / m.file
        if not path.is_file():
            raise ListError(f"mutant {m.name}: {m.file} does not exist")
        n = path.read_text().count(m.original)
        if n != 1:
            raise ListError(f"mutant {m.name}: its original text occurs {n} times in {m.file} (must be once): "
                             f"{m.original!r}; update tools/mutate.py")
        if m.replacement == m.original:
            raise ListError(f"mutant {m.name}: the replacement equals the original")
        for f in m.files():
            if not (root / f).exists():
                raise ListError(f"mutant {m.name}: selection {f} does not exist")


def copy_tree(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "_failures", "*.pyc", ".pytest_cache")
    for name in COPY:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        elif src.is_file():
            shutil.copy2(src, dest / name)


@dataclass
class Result:
    name: str
    status: str  # killed, survived, timeout, crash, error
    test: str  # the killing test, or what happened
    seconds: float
    full: str = ""  # with --full, the whole suite's verdict on a survivor
    tail: str = ""

    @property
    def killed(self) -> bool:
        return self.status in ("killed", "timeout", "crash") or self.full.startswith("killed")


_FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.MULTILINE)


def run_pytest(tree: Path, args, timeout: float, work: Path, deselect=(), first=True):
    """(status, test, seconds, output) for pytest ``args`` on the copy ``tree`` (``first``: stop at the first failure)."""
    cache = work / "xdg"
    cache.mkdir(exist_ok=True)
    env = dict(os.environ, PYTHONPATH=str(tree), WGPU_CARS_SHADERS=str(tree / "shaders_wgsl"), XDG_CACHE_HOME=str(cache),
               PYTHONDONTWRITEBYTECODE="1")
    env.pop("PYTEST_ADDOPTS", None)
    cmd = [sys.executable, "-m", "pytest", *(["-x"] if first else []), "-q", "-p", "no:cacheprovider", f"--ignore={SELF_TEST}",
           *(f"--deselect={d}" for d in deselect), *args]
    t0 = time.perf_counter()
    # its own process group, so a timeout ends the tests' own subprocesses (CLI runs, workers) too
    p = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        out, _ = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, _ = p.communicate()
        return "timeout", f"no result in {timeout:.0f} s", time.perf_counter() - t0, out or ""
    dt = time.perf_counter() - t0
    if p.returncode == 0:
        return "survived", "", dt, out
    hits = _FAILED.findall(out)
    if p.returncode == 1 and hits:
        kind, test = hits[0]
        return "killed", test if kind == "FAILED" else f"{test} (error)", dt, out
    if p.returncode == 5:
        return "error", "no tests collected", dt, out
    if p.returncode == 2 and ("error during collection" in out or "errors during collection" in out):
        return "crash", f"collection error: {hits[0][1] if hits else '?'}", dt, out
    return "crash", f"pytest exit status {p.returncode}" + (f" ({hits[0][1]})" if hits else ""), dt, out


def mutate(m: Mutant, a) -> Result:
    work = Path(tempfile.mkdtemp(prefix=f"mutant-{m.name}-"))
    try:
        tree = work / "tree"
        copy_tree(tree)
        path = tree / m.file
        text = path.read_text()
        if text.count(m.original) != 1:  # the copy is of the tree check() looked at, but the tree may change underneath
            return Result(m.name, "error", "original text not found once in the copy", 0.0)
        path.write_text(text.replace(m.original, m.replacement, 1))
        status, test, dt, out = run_pytest(tree, m.tests, a.timeout, work, a.deselect)
        r = Result(m.name, status, test, dt, tail=out[-3000:])
        if a.full and status == "survived":
            fstatus, ftest, fdt, fout = run_pytest(tree, [], a.full_timeout, work, a.deselect)
            r.seconds += fdt
            # "killed ...": a test outside the selection catches it (add it to the selection)
            r.full = {"survived": "survived", "killed": "killed", "timeout": "killed (timeout)",
                      "crash": "killed (crash)", "error": "error"}[fstatus] + (f": {ftest}" if ftest else "")
            r.tail = fout[-3000:]
        return r
    finally:
        if a.keep:
            print(f"  kept {work}", file=sys.stderr)
        else:
            shutil.rmtree(work, ignore_errors=True)


def baseline(mutants, a) -> float:
    """The unmutated copy on the union of the selections' files (a superset of each selection), or with ``--full``
    on the whole suite: must pass."""
    files = [] if a.full else sorted({f for m in mutants for f in m.files()})
    timeout = a.full_timeout if a.full else max(a.timeout, 900.0)
    work = Path(tempfile.mkdtemp(prefix="mutant-baseline-"))
    try:
        tree = work / "tree"
        copy_tree(tree)
        env = dict(os.environ, PYTHONPATH=str(tree))
        where = subprocess.run([sys.executable, "-c", "import wgpu_cars; print(wgpu_cars.__file__)"], cwd=work, env=env,
                               capture_output=True, text=True, check=False).stdout.strip()
        if not where.startswith(str(tree)):
            raise ListError(f"with PYTHONPATH={tree}, wgpu_cars is imported from {where or '?'}: the copies would not be tested")
        print(f"baseline: the unmutated tree on {f'{len(files)} test files' if files else 'the whole suite'} ...", flush=True)
        status, test, dt, out = run_pytest(tree, files, timeout, work, a.deselect, first=False)
        if status != "survived":
            print(out[-4000:], file=sys.stderr)
            failing = sorted({t for _, t in _FAILED.findall(out)})
            what = f"fails {len(failing)} tests" if failing else "does not pass"
            raise ListError(f"the unmutated tree {what} ({status}: {test}); fix that first "
                            f"(or, for a known failure, --deselect {failing[0] if failing else 'NODE'})")
        skipped = re.search(r"^\d+ passed\b.*?\b(\d+) skipped", out, re.MULTILINE)
        if skipped and not a.allow_skips:
            print(out[-4000:], file=sys.stderr)
            raise ListError(f"{skipped.group(1)} tests of the selections were skipped (a skipped test kills nothing); "
                             "install what the summary above names, or pass --allow-skips")
        print(f"baseline: passed in {dt:.0f} s", flush=True)
        return dt
    finally:
        shutil.rmtree(work, ignore_errors=True)


def result_word(r: Result) -> str:
    if r.status == "survived":
        if not r.full:
            return "SURVIVED"
        if r.full == "survived":
            return "SURVIVED (whole suite)"
        return r.full.split(":")[0].upper() if r.full.startswith("error") else r.full.split(":")[0] + " (whole suite)"
    return {"killed": "killed", "timeout": "killed (timeout)", "crash": "killed (crash)", "error": "ERROR"}[r.status]


def killer(r: Result) -> str:
    if r.status == "survived":
        return r.full.split(": ", 1)[1] if ": " in r.full else ""
    return r.test


def table(mutants, results, markdown: bool) -> str:
    by = {m.name: m for m in mutants}
    rows = [(r.name, by[r.name].file, by[r.name].bug, result_word(r), killer(r), f"{r.seconds:.0f}") for r in results]
    head = ("mutant", "file", "bug", "result", "killed by", "s")
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(c.replace("|", "\\|") if i != 4 else f"`{c}`" if c else "" for i, c in enumerate(row)) + " |"
                  for row in rows]
        return "\n".join(lines)
    lines = []
    for name, file, bug, res, kill, s in rows:
        lines.append(f"{name:24s} {res:18s} {s:>4s} s  {kill}")
        lines.append(f"{'':24s} {file}: {bug}")
    return "\n".join(lines)


def main(argv=None) -> int:
    try:
        return run(argv)
    except ListError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def run(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--list", action="store_true", help="list the mutants and their selections, run nothing")
    ap.add_argument("--only", action="append", default=[], metavar="NAME", help="run only this mutant (repeatable)")
    ap.add_argument("--jobs", type=int, default=1, help="mutants run at once (default 1)")
    ap.add_argument("--full", action="store_true", help="run the whole suite on each survivor of its selection")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--timeout", type=float, default=300.0, help="seconds per mutant's selection (default 300)")
    ap.add_argument("--full-timeout", type=float, default=1800.0, help="seconds per whole-suite run with --full (default 1800)")
    ap.add_argument("--no-baseline", action="store_true", help="skip the unmutated run (when it was just run)")
    ap.add_argument("--deselect", action="append", default=[], metavar="NODE",
                    help="leave out this test (a known failure of the unmutated tree) in every run (repeatable)")
    ap.add_argument("--allow-skips", action="store_true", help="go on when the baseline skips tests (no GPU, no glslang)")
    ap.add_argument("--keep", action="store_true", help="keep each mutant's temporary tree (its path is printed)")
    ap.add_argument("--target", type=float, default=0.9, help="kill rate below which the exit status is 1 (default 0.9)")
    a = ap.parse_args(argv)

    check(MUTANTS)
    mutants = MUTANTS
    if a.only:
        unknown = sorted(set(a.only) - {m.name for m in MUTANTS})
        if unknown:
            raise ListError(f"no mutant named {', '.join(unknown)} (--list shows them)")
        mutants = [m for m in MUTANTS if m.name in a.only]
    if a.list:
        for m in mutants:
            print(f"{m.name:24s} {m.file}\n{'':24s} {m.bug}\n{'':24s} pytest {' '.join(m.tests)}")
        print(f"{len(mutants)} mutants")
        return 0

    t0 = time.perf_counter()
    if not a.no_baseline:
        baseline(mutants, a)
    results = []

    def one(m):
        r = mutate(m, a)
        print(f"{m.name:24s} {result_word(r):18s} {r.seconds:5.0f} s  {killer(r)}", flush=True)
        if r.status == "error":
            print(r.tail, file=sys.stderr)
        return r

    with ThreadPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        results = list(pool.map(one, mutants))
    killed = sum(r.killed for r in results)
    rate = killed / len(results)
    print()
    print(table(mutants, results, a.markdown))
    print()
    n_timeout = sum(r.status == "timeout" for r in results)
    n_crash = sum(r.status == "crash" for r in results)
    print(f"kill rate: {killed}/{len(results)} = {rate:.0%} ({n_timeout} by timeout, {n_crash} by crash); "
          f"{time.perf_counter() - t0:.0f} s in all, --jobs {a.jobs}")
    survivors = [r.name for r in results if not r.killed]
    if survivors:
        print(f"survivors (each is a missing test): {', '.join(survivors)}")
    return 0 if rate >= a.target else 1


if __name__ == "__main__":
    sys.exit(main())
