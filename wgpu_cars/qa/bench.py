"""``wgpu-cars bench``: run time against error, per knob, with the presets on the Pareto plot.

For a scene (the built-in one by default):

1. A **reference** image is rendered once with every knob at its most accurate
   value and 2x supersampling (:data:`REFERENCE`).
2. Each **configuration** (the defaults, each preset, and with ``--sweep`` each
   quality knob varied on its own from the defaults) is timed over ``--frames``
   frames after warm-up; the median wall-clock frame time (record, submit and
   wait for the GPU; no readback) and the median per-pass GPU times are kept.
3. Its **error** against the reference: mean FLIP on the tone-mapped image
   (``flip-evaluator``), linear-HDR RMSE, and the 99th percentile of the FLIP
   map. For the SSAO, shadow and IBL knobs also the error of that pass's own
   output against the reference's (AO buffer, sun visibility, ambient-only HDR).
4. **Presets**: with ``--sweep``, every preset candidate (``presets.BUNDLES`` x
   render scale) is measured too; candidates and presets are timed in three
   rounds (the fastest median is kept), and per tier the point of the Pareto
   front closest to the tier's targets is reported (:func:`choose_presets`).
5. **Savings** measured in the same run, A B A B: the scene with its costly
   features off against the full scene; 10,000 cones with 90 % out of view
   against only the visible 1,000; a static second frame skipping the shadow pass.
6. **Pass accuracy**: the BRDF LUT against numpy, IBL spheres against a Monte
   Carlo ground truth (``reference/groundtruth.py``), the IBL band table (ratio
   to the truth per material, roughness and N.V band under a room lit by small
   windows and under the sky, :mod:`wgpu_cars.qa.ibl_accuracy`), and position
   precision far from the origin.

Output: a table on stdout, ``--json`` with everything, ``--plot`` a Pareto plot
(matplotlib, the ``bench`` extra). ``--quick`` is a small run (640x360, few
frames, a reduced sweep) for CI smoke use; it is not a timed test.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import limits, output, progress
from ..app.common import load, parse_size
from ..app.engines import WorkerSpec, make_engine
from ..errors import SettingsError, WgpuCarsError
from ..gpu.device import get_gpu
from ..passes.ibl import IBLCache
from ..presets import BUNDLES, CANDIDATE_SCALES, TARGETS, candidate
from ..renderer import Renderer
from ..scene import Camera, Material, Model, Scene, transform
from ..scene import primitives as P
from ..scene.builtin import cone_model, default_environment
from ..settings import PRESETS
from . import floor, ibl_accuracy, material_bench, peer, skinning_bench, startup
from .reference import groundtruth as GT
from .reference.ibl import brdf_lut
from .reference.tonemap import tonemap_pass

# every knob at its most accurate value; with render_scale 2 (supersampling)
REFERENCE = {
    "render_scale": 2.0,
    "aa": "none",
    "textures.anisotropy": 16,
    "ssao.samples": 64,
    "ssao.resolution": "full",
    "ssao.blur": "bilateral",
    "shadows.map_size": 4096,
    "shadows.filter": "pcf",
    "shadows.cube_size": 2048,
    "shadows.spot_size": 2048,
    "ibl.prefilter_samples": 1024,
    "ibl.prefilter_size": 256,
    "ibl.irradiance_samples": 24576,  # a quadrature over the environment's 64^2 mip (passes/ibl.py irradiance_quadrature)
    "ibl.lut_samples": 4096,
    "environment.cube_size": 1024,
    "bloom.mode": "mips",
    "culling.lod": False,  # every triangle of every model
}


# the per-pass error buffers and the knobs that decide each
PASS_KNOBS = {"ao": ("ssao.",), "shadow": ("shadows.",), "ambient": ("ibl.", "environment.")}


def candidates(quick: bool) -> list[tuple[str, dict]]:
    """(label, overrides) of the preset candidates: every bundle at every render scale."""
    scales = (0.5, 1.0) if quick else CANDIDATE_SCALES
    bundles = ("lean", "full") if quick else tuple(BUNDLES)
    return [(f"{b}@{rs}", candidate(b, rs)) for rs in scales for b in bundles]


def target_score(frame_ms: float, flip: float, tier: str) -> float:
    """How far a point is from a tier's goals: the larger of its time and its error over their targets (<= 1: both met)."""
    t_ms, t_flip = TARGETS[tier]
    return max(frame_ms / t_ms, flip / t_flip)


def choose_presets(results: list[dict]) -> dict:
    """Per tier, the measured point on the Pareto front with the smallest :func:`target_score`.

    Only points that are complete presets (the candidates and the presets
    themselves) are eligible; the per-knob sweep rows still shape the front.
    """
    pts = [(r["frame_ms"], r["flip"]) for r in results]
    front = set(pareto(pts))
    complete = [i for i, r in enumerate(results) if r["knob"] in ("candidate", "preset")]
    eligible = [i for i in complete if i in front] or complete
    out = {}
    if not eligible:
        return out
    for tier in TARGETS:
        best = min(eligible, key=lambda i: target_score(*pts[i], tier))
        r = results[best]
        out[tier] = {"name": r["name"], "overrides": r["overrides"], "frame_ms": r["frame_ms"], "flip": r["flip"],
                     "score": round(target_score(*pts[best], tier), 3), "targets": TARGETS[tier],
                     "meets_targets": r["frame_ms"] <= TARGETS[tier][0] and r["flip"] <= TARGETS[tier][1]}
    return out


def sweep(quick: bool) -> list[tuple[str, object, dict]]:
    """(knob, value, overrides) for each knob varied on its own from the defaults."""
    out = []
    ssao_samples = (4, 16, 64) if quick else (4, 8, 16, 32, 64)
    for n in ssao_samples:
        for res in (("half",) if quick else ("full", "half")):
            for blur in (("bilateral",) if quick else ("box", "bilateral")):
                out.append(("ssao", f"{n}/{res}/{blur}", {"ssao.samples": n, "ssao.resolution": res, "ssao.blur": blur}))
    out.append(("ssao", "off", {"ssao.enabled": False}))
    sizes = (1024, 2048) if quick else (512, 1024, 2048, 4096)
    for size in sizes:
        for filt in (("hard", "poisson") if quick else ("hard", "pcf", "poisson")):
            for cascades in ((1,) if quick else (1, 2, 4)):
                out.append(("shadows", f"{size}/{filt}/c{cascades}",
                            {"shadows.map_size": size, "shadows.filter": filt, "shadows.cascades": cascades}))
    out.append(("shadows", "off", {"shadows.enabled": False}))
    for n in ((32, 256) if quick else (32, 64, 128, 256, 512, 1024)):
        out.append(("ibl.prefilter_samples", n, {"ibl.prefilter_samples": n}))
    for sz in ((64, 128) if quick else (32, 64, 128, 256)):
        out.append(("ibl.prefilter_size", sz, {"ibl.prefilter_size": sz}))
    for n in ((64, 1024) if quick else (64, 256, 1024, 4096)):
        out.append(("ibl.lut_samples", n, {"ibl.lut_samples": n}))
    # the specular IBL past the split sum: per-pixel filtered importance sampling (docs/accuracy.md, "IBL past the split sum")
    for n in ((16,) if quick else (8, 16, 32, 64)):
        out.append(("ibl.mode", f"fis/{n}", {"ibl.mode": "fis", "ibl.samples": n}))
    out.append(("ibl", "off", {"ibl.enabled": False}))
    for it in ((2, 10) if quick else (2, 4, 6, 10)):
        out.append(("bloom", f"gaussian/{it}", {"bloom.mode": "gaussian", "bloom.iterations": it}))
    if not quick:
        out.append(("bloom", "gaussian/10/half", {"bloom.mode": "gaussian", "bloom.iterations": 10, "bloom.resolution": "half"}))
    for lv in ((4, 6) if quick else (3, 4, 5, 6, 7)):
        out.append(("bloom", f"mips/{lv}", {"bloom.mode": "mips", "bloom.levels": lv}))
    out.append(("bloom", "off", {"bloom.mode": "off"}))
    for rs in ((0.5, 1.0) if quick else (0.5, 0.625, 0.75, 0.875, 1.0, 1.5, 2.0)):
        for aa in ("none", "fxaa"):
            out.append(("render_scale/aa", f"{rs}/{aa}", {"render_scale": rs, "aa": aa}))
    return out


@dataclass
class Result:
    name: str
    knob: str
    value: str
    overrides: dict
    frame_ms: float  # median wall clock per frame
    gpu_ms: float  # median sum of per-pass GPU times
    pass_ms: dict
    flip: float = math.nan
    flip_p99: float = math.nan
    hdr_rmse: float = math.nan
    pass_error: dict = field(default_factory=dict)
    truth: dict = field(default_factory=dict)  # bench --truth: the errors against the path-traced truth (truth_errors)
    frame_ms_rounds: list = field(default_factory=list)  # presets and candidates: each timing round's median


def _ldr01(img: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(img[..., :3].astype(np.float32) / 255.0)


def flip_error(ref: np.ndarray, test: np.ndarray, srgb: bool = True) -> tuple[float, float]:
    """Mean FLIP and the 99th percentile of the FLIP map (LDR, display-encoded inputs in [0, 1])."""
    import flip_evaluator as fe  # noqa: PLC0415  optional: flip_evaluator (the bench extra)

    fmap, mean, _ = fe.evaluate(np.ascontiguousarray(ref, np.float32), np.ascontiguousarray(test, np.float32), "LDR",
                                inputsRGB=srgb, applyMagma=False)
    return float(mean), float(np.percentile(fmap, 99))


NV_BANDS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0001)
LUMA = np.array([0.2126, 0.7152, 0.0722])


def truth_errors(t, hdr: np.ndarray, s) -> dict:
    """A raster HDR frame (before bloom) against the truth's ``direct`` integral (what the raster claims) and its
    ``full`` one: FLIP of both tone-mapped alike (the settings' operator, exposure and encoding, no bloom), the
    per-pixel relative error of the HDR luminance (mean and p99; denominators floored at 1 % of the mean)."""
    out = {}
    ldr = tonemap_pass(hdr, s.tonemap.operator, s.output.encoding, s.tonemap.exposure).astype(np.float32)
    lum = hdr[..., :3] @ LUMA
    for what, key in (("direct", ""), ("full", "_full")):
        ref = t.rgb(what)
        out["flip" + key], out["flip_p99" + key] = flip_error(
            tonemap_pass(ref, s.tonemap.operator, s.output.encoding, s.tonemap.exposure).astype(np.float32), ldr, srgb=False)
        rl = ref @ LUMA
        rel = np.abs(lum - rl) / np.maximum(rl, 0.01 * max(float(rl.mean()), 1e-12))
        out["hdr_rel_mean" + key] = float(rel.mean())
        out["hdr_rel_p99" + key] = float(np.percentile(rel, 99))
    return out


def truth_pass_errors(t, bufs: dict) -> dict:
    """The raster's per-pass buffers (Bench.pass_buffers) against the truth's terms, on the pixels the truth sees
    whole surfaces in: SSAO against ray-traced ambient visibility within ssao.radius (mean signed and RMSE); the
    sun's shadow factor against shadow rays (RMSE, where the truth's surface faces the sun); the ambient-only HDR
    against the truth's environment-only term, as the ratio of means per N.V band."""
    out = {}
    hit = t.hit > 0.999
    for key, chan in (("ao", "ao"), ("shadow", "sun")):
        if key not in bufs:
            continue
        a = bufs[key]
        if a.shape[:2] != hit.shape:
            a = _resample(a, hit.shape)
        mask = hit & (t.channel("sun_lit") > 0.999) if key == "shadow" else hit
        if mask.sum() == 0:
            continue
        d = a[mask] - t.channel(chan)[mask]
        out[f"{key}_bias"] = float(d.mean())
        out[f"{key}_rmse"] = float(np.sqrt(np.mean(d * d)))
    if "ambient" in bufs:
        a = bufs["ambient"][..., :3] @ LUMA
        ref = t.rgb("ambient") @ LUMA
        nv = t.channel("nv")
        bands = {}
        for lo, hi in zip(NV_BANDS[:-1], NV_BANDS[1:]):
            m = hit & (nv >= lo) & (nv < hi)
            if m.sum() >= 20:
                bands[f"{lo:.1f}-{min(hi, 1.0):.1f}"] = {"ratio": float(a[m].mean() / max(ref[m].mean(), 1e-12)), "pixels": int(m.sum())}
        out["ambient_bands"] = bands
    return out


def time_frames(renderer, scene, frames: int, warmup: int = 2, **kw) -> tuple[float, float, dict]:
    walls, gpus, per = [], [], {}
    for i in range(warmup + frames):
        t0 = time.perf_counter()
        renderer.render_texture(scene, **kw)
        renderer.timer.wait_idle()
        dt = (time.perf_counter() - t0) * 1e3
        if i >= warmup:
            walls.append(dt)
            gpus.append(renderer.last_stats["frame_gpu_ms"])
            for k, v in renderer.last_stats["passes"].items():
                if v["ran"]:
                    per.setdefault(k, []).append(v["ms"])
    return statistics.median(walls), statistics.median(gpus), {k: round(statistics.median(v), 2) for k, v in per.items()}


def _resample(a: np.ndarray, shape) -> np.ndarray:
    """Nearest-neighbour resample of (H, W) to shape: compares buffers of different resolutions."""
    ys = (np.arange(shape[0]) * a.shape[0]) // shape[0]
    xs = (np.arange(shape[1]) * a.shape[1]) // shape[1]
    return a[ys][:, xs]


class Bench:
    def __init__(self, scene, size, frames: int, quick: bool, gpu=None, log=print):
        self.Renderer = Renderer
        self.scene = scene
        self.size = size
        self.frames = frames
        self.quick = quick
        self.gpu = gpu
        self.log = log
        self.ref = None
        self.cache_dir = None  # the renderer's default IBL disk cache; False: none (tests)
        self.engine = None  # an engine (wgpu_cars.app.engines) for the error renders; None: all here
        self.bar = None  # a progress bar over the configurations (the CLI's)
        self.truth = None  # bench --truth: the path-traced truth (wgpu_cars.qa.truth.render.Truth), made by run()
        self.truth_spp = 0  # its samples per pixel; 0: no truth
        self.truth_bar = None  # a progress bar over the truth's passes (the CLI's)

    def renderer(self, overrides: dict):
        return self.Renderer(size=self.size, settings=overrides, gpu=self.gpu)

    # -- the reference and the per-pass buffers ----------------------------------------
    def reference(self) -> dict:
        t0 = time.perf_counter()
        r = self.renderer(REFERENCE)
        ref = {"ldr": _ldr01(r.render(self.scene)), "hdr": r.render_hdr(self.scene)[..., :3]}
        # per-pass reference buffers: the defaults with only that pass's knobs at their reference
        # values, so each pass's error is its own (the full reference's anisotropic texture
        # filtering alone would otherwise put a floor under the ambient term's error)
        for key, prefixes in PASS_KNOBS.items():
            ref.update(self.pass_buffers({k: v for k, v in REFERENCE.items() if k.startswith(prefixes)}, keys=(key,)))
        ref["seconds"] = time.perf_counter() - t0
        self.ref = ref
        return ref

    def pass_buffers(self, overrides: dict, keys=tuple(PASS_KNOBS)) -> dict:
        """The per-pass error buffers named in ``keys`` (AO, sun visibility, ambient-only HDR) at render scale 1."""
        r = self.renderer(dict(overrides, render_scale=1.0))
        r.keep_resources = True
        out = {}
        s = r.resolve_settings(self.scene).settings
        if "ao" in keys and s.ssao.enabled:
            r.render(self.scene, debug_view="ssao")
            out["ao"] = r.read_resource("ssao")[..., 0]
        if "shadow" in keys and s.shadows.enabled and self.scene.shadow_lights:
            out["shadow"] = r.render(self.scene, debug_view="shadow_factor")[..., 0].astype(np.float32) / 255.0
        if "ambient" in keys and s.ibl.enabled and self.scene.environment is not None:
            lights = self.scene.lights
            self.scene.lights = []
            try:
                r2 = self.renderer(dict(overrides, render_scale=1.0, **{"ssao.enabled": False}))
                out["ambient"] = r2.render_hdr(self.scene)[..., :3]
            finally:
                self.scene.lights = lights
        return out

    # -- one configuration ---------------------------------------------------------------
    def measure(self, name: str, knob: str, value, overrides: dict, per_pass: str | None = None, errors: dict | None = None) -> Result:
        """Time a configuration here; its errors are ``errors`` (measured by a worker) or measured now."""
        r = self.renderer(overrides)
        frame_ms, gpu_ms, per = time_frames(r, self.scene, self.frames)
        res = Result(name, knob, str(value), overrides, round(frame_ms, 2), round(gpu_ms, 2), per)
        e = errors if errors is not None else self.errors(overrides, per_pass, r)
        res.flip, res.flip_p99, res.hdr_rmse, res.pass_error = e["flip"], e["flip_p99"], e["hdr_rmse"], dict(e["pass_error"])
        res.truth = dict(e.get("truth", {}))
        self.tick()
        return res

    def errors(self, overrides: dict, per_pass: str | None = None, r=None) -> dict:
        """A configuration's errors against the reference, from its own renders; any worker can run this (SweepWorker)."""
        r = r or self.renderer(overrides)
        out = {"pass_error": {}}
        ldr = _ldr01(r.render(self.scene))
        out["flip"], out["flip_p99"] = flip_error(self.ref["ldr"], ldr)
        hdr = r.render_hdr(self.scene)[..., :3]
        out["hdr_rmse"] = float(np.sqrt(np.mean((hdr - self.ref["hdr"]) ** 2)))
        if self.truth is not None:
            s = r.resolve_settings(self.scene).settings
            out["truth"] = truth_errors(self.truth, hdr, s)
            if per_pass or overrides.get("preset") or not overrides:
                keys = {"ssao": ("ao",), "shadows": ("shadow",)}.get(per_pass, ("ambient",)) if per_pass else tuple(PASS_KNOBS)
                out["truth"].update(truth_pass_errors(self.truth, self.pass_buffers(overrides, keys=keys)))
        if per_pass:
            key = {"ssao": "ao", "shadows": "shadow"}.get(per_pass, "ambient")
            bufs = self.pass_buffers(overrides, keys=(key,))
            if key in bufs and key in self.ref:
                a, b = bufs[key], self.ref[key]
                if a.shape[:2] != b.shape[:2]:
                    a = _resample(a, b.shape[:2])
                out["pass_error"][key] = float(np.sqrt(np.mean((a - b) ** 2)))
        return out

    def configs(self, do_sweep: bool) -> list[tuple]:
        """``(name, knob, value, overrides, per_pass)`` of every configuration, in the order they are measured."""
        out = [("defaults", "defaults", "", {}, None)] + [(f"preset {p}", "preset", p, {"preset": p}, None) for p in PRESETS]
        if do_sweep:
            for knob, value, ov in sweep(self.quick):
                group = knob.split(".")[0].split("/")[0]
                out.append((f"{knob}={value}", knob, value, ov, group if group in ("ssao", "shadows", "ibl") else None))
            out += [(f"candidate {label}", "candidate", label, ov, None) for label, ov in candidates(self.quick)]
        return out

    def spread_errors(self, configs: list) -> dict:
        """The error renders of ``configs`` on ``self.engine``'s workers, before any timing: ``{name: errors}``.

        Only the error renders go to the workers (each a SweepWorker: the same :meth:`errors` code, given
        the scene and the reference once); the timing rounds stay in this process, on a machine the
        workers have left quiet.
        """
        spec = WorkerSpec("wgpu_cars.qa.bench:SweepWorker", {"size": tuple(self.size), "quick": self.quick})
        tasks = [{"name": c[0], "overrides": c[3], "per_pass": c[4]} for c in configs]
        out, failed = {}, []
        shared = {"scene": self.scene, "ref": self.ref, "truth": self.truth}
        for i, ok, value in self.engine.run(spec, tasks, shared, needs=lambda t: ("scene", "ref", "truth")):
            if ok:
                out[tasks[i]["name"]] = value
            else:
                failed.append(f"{tasks[i]['name']}: {value}")
            self.tick()
        if failed:
            raise WgpuCarsError(f"bench: {len(failed)} error render(s) failed on the workers; the first: {failed[0]}")
        return out

    def tick(self) -> None:
        if self.bar is not None:
            self.bar.update(1)

    def retime(self, results: list, rounds: int = 3) -> None:
        """Time these configurations ``rounds - 1`` more times, in order, and keep the fastest median.

        The presets are chosen among these points, so they get more rounds:
        on a shared machine a burst of outside load lasts seconds, longer than
        one configuration's frames, and it only ever adds time.
        """
        for rnd in range(2, rounds + 1):
            self.log(f"timing round {rnd} of {rounds} of the presets and candidates (the fastest median is kept)")
            for res in results:
                r = self.renderer(res.overrides)
                frame_ms, gpu_ms, per = time_frames(r, self.scene, self.frames)
                res.frame_ms_rounds = (res.frame_ms_rounds or [res.frame_ms]) + [round(frame_ms, 2)]
                if frame_ms < res.frame_ms:
                    res.frame_ms, res.gpu_ms, res.pass_ms = round(frame_ms, 2), round(gpu_ms, 2), per
                self.log(_row(res))
                self.tick()

    # -- what skipping saves -------------------------------------------------------------
    def paired(self, a, b) -> tuple[float, float]:
        """Median frame ms of two (renderer, scene) pairs, timed A B A B; the faster round of each."""
        ta, tb = [], []
        for _ in range(2):
            ta.append(time_frames(*a, self.frames)[0])
            tb.append(time_frames(*b, self.frames)[0])
        return min(ta), min(tb)

    def savings(self) -> dict:
        out = {}
        full = self.renderer({})
        lean = self.renderer({"shadows.enabled": False, "ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False})
        f_ms, l_ms = self.paired((full, self.scene), (lean, self.scene))
        out["features_off_over_full"] = {"full_ms": round(f_ms, 2), "lean_ms": round(l_ms, 2), "ratio": round(l_ms / f_ms, 3),
                                         "target": 0.40}
        # 10,000 cones, 90% of them outside the view, against only the 1,000 visible ones
        cone = cone_model()
        rng = np.random.default_rng(11)
        cam = Camera(position=(0.0, 12.0, 30.0), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.5, far=400.0)
        inside = [transform((x, 0, z), (0, rng.uniform(0, 360), 0)) for x, z in rng.uniform(-8, 8, (1000, 2))]
        outside = [transform((x, 0, z), (0, rng.uniform(0, 360), 0))
                   for x, z in np.c_[rng.uniform(-150, 150, 9000), rng.uniform(60, 200, 9000)]]

        def cones(mats):
            sc = Scene(name="cones", camera=cam, lights=self.scene.lights[:1], environment=self.scene.environment)
            sc.add("cones", cone, np.array(mats))
            return sc

        big, small = cones(inside + outside), cones(inside)
        rb, rsm = self.renderer({}), self.renderer({})
        b_ms, s_ms = self.paired((rb, big), (rsm, small))
        visible = rb.last_stats["culling"]["instances_drawn"]
        out["cones_10000_vs_visible_1000"] = {"all_ms": round(b_ms, 2), "visible_only_ms": round(s_ms, 2), "ratio": round(b_ms / s_ms, 3),
                                              "drawn": visible, "culled": rb.last_stats["culling"]["instances_culled"], "target": 1.3}
        # a static second frame with a shadowed light skips the shadow pass
        r = self.renderer({})
        r.render_texture(self.scene)
        first = r.last_stats["passes"].get("shadow_dir", {})
        r.render_texture(self.scene)
        second = r.last_stats["passes"].get("shadow_dir", {})
        out["static_second_frame"] = {"first": first, "second": second, "skipped": not second.get("ran", True)}
        return out

    # -- G-buffer position precision ---------------------------------------------------------
    def precision(self, offsets=(0.0, 1e2, 1e3, 1e4, 1e5)) -> list[dict]:
        """Position error of depth reconstruction against an fp16 position target, far from the origin.

        A wall 10 m in front of the camera; scene and camera moved by ``offset``
        along x. Ours: the shader's reconstruction (float32 camera-relative
        inverse view-projection times the reversed-Z depth read back) plus the
        float64 camera position. fp16: the original's rgba16f world-position
        target, simulated by rounding the exact positions to float16.
        """
        out = []
        w, h = 256, 144
        for off in offsets:
            sc = Scene(name="precision")
            sc.add("wall", Model.single("wall", P.plane((40, 40)), Material()), transform((off, 0.0, -10.0), (90, 0, 0)))
            cam = Camera(position=(off, 0.0, 0.0), target=(off, 0.0, -1.0), fov_y=60, near=0.1, far=100)
            r = self.Renderer(size=(w, h), settings={"ssao.enabled": False, "bloom.mode": "off"}, gpu=self.gpu)
            r.keep_resources = True
            r.render(sc, cam, debug_view="depth")
            depth = r.read_resource("depth")[..., 0]
            vp = (cam.projection(w / h) @ cam.rotation()).astype(np.float32)
            inv = np.linalg.inv(vp.astype(np.float64)).astype(np.float32)
            ys, xs = np.mgrid[0:h, 0:w]
            ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, depth, np.ones_like(depth)], -1).astype(np.float32)
            hp = ndc @ inv.T
            rel = (hp[..., :3] / hp[..., 3:4]).astype(np.float64)
            world = rel + cam.eye
            # exact: the ray through each pixel centre meets the wall z = -10
            d = (np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, np.full_like(depth, 0.5), np.ones_like(depth)], -1)
                 @ np.linalg.inv(cam.projection(w / h) @ cam.rotation()).T)
            d = d[..., :3] / d[..., 3:4]
            exact = cam.eye + d * (-10.0 / d[..., 2:3])
            m = depth > 0
            ours = np.abs(world - exact)[m].max()
            with np.errstate(over="ignore"):
                fp16 = np.abs(exact.astype(np.float16).astype(np.float64) - exact)[m]
            out.append({"offset_m": off, "depth_reconstruction_max_error_m": float(ours),
                        "fp16_position_max_error_m": float(fp16.max()) if np.all(np.isfinite(fp16)) else math.inf})
        return out

    # -- IBL against a Monte Carlo ground truth -------------------------------------------------
    def ibl_ground_truth(self, size=(640, 288), per_sphere: int = 120, samples: int = 1024, seed: int = 5, only=None) -> dict:
        """Spheres under the default sky, IBL only, against the Monte Carlo reflected-radiance integral.

        Two rows of five spheres (a gold metal and a red dielectric, roughness
        0.05 .. 1). For ``per_sphere`` random pixels of each, away from the
        silhouette, the exact ray-sphere hit gives n and v and
        :func:`wgpu_cars.qa.reference.groundtruth.reflected_radiance` the true
        radiance; the renderer's HDR at those pixels is compared with it, for
        the reference's IBL settings and for the defaults (single scattering,
        like the ground truth; and the defaults with multiple scattering on,
        which adds back energy the single-scattering integral does not have).
        ``only``: the names of the configurations to run (all by default).
        """
        env = default_environment(512)
        roughs = (0.05, 0.25, 0.5, 0.75, 1.0)
        kinds = (("metal", (1.0, 0.78, 0.34), 1.0), ("dielectric", (0.8, 0.12, 0.1), 0.0))
        radius = 0.45
        mesh = P.sphere(radius, 128, 64)
        sc = Scene(name="ibl-spheres")
        sc.lights = []
        sc.environment = env
        spheres = []
        for j, (label, albedo, metal) in enumerate(kinds):
            for i, r in enumerate(roughs):
                c = np.array([i - 2.0, 0.55 - 1.1 * j, 0.0])
                name = f"{label} r={r:g}"
                sc.add(name, Model.single(name, mesh, Material(name=name, base_color=(*albedo, 1.0), roughness=r, metallic=metal)),
                       transform(tuple(c)))
                spheres.append((name, c, np.array(albedo), r, metal))
        cam = Camera(position=(0.0, 0.8, 7.5), target=(0.0, 0.0, 0.0), fov_y=32.0, near=0.1, far=50.0)
        sc.camera = cam
        w, h = size
        # pixel-centre rays, as the rasteriser samples them
        inv = np.linalg.inv(cam.projection(w / h) @ cam.rotation())
        ys, xs = np.mgrid[0:h, 0:w]
        ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, np.full(xs.shape, 0.5), np.ones(xs.shape)], -1) @ inv.T
        dirs = ndc[..., :3] / ndc[..., 3:4]
        dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
        eye = np.asarray(cam.eye, np.float64)
        best_t = np.full((h, w), np.inf)
        which = np.full((h, w), -1)
        for k, (_, c, *_rest) in enumerate(spheres):
            oc = eye - c
            b = dirs @ oc
            disc = b * b - (oc @ oc - radius * radius)
            t = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
            hit = (t > 0) & (t < best_t)
            best_t[hit] = t[hit]
            which[hit] = k
        pts = eye + dirs * best_t[..., None]
        rng = np.random.default_rng(seed)
        sel_y, sel_x, sel_k = [], [], []
        for k, (_, c, *_rest) in enumerate(spheres):
            n = (pts - c) / radius
            nv = -np.sum(n * dirs, axis=-1)
            cand = np.argwhere((which == k) & (nv > 0.25))
            pick = cand[rng.choice(len(cand), min(per_sphere, len(cand)), replace=False)]
            sel_y += list(pick[:, 0])
            sel_x += list(pick[:, 1])
            sel_k += [k] * len(pick)
        sel_y, sel_x, sel_k = np.array(sel_y), np.array(sel_x), np.array(sel_k)
        centres = np.array([s[1] for s in spheres])[sel_k]
        n = (pts[sel_y, sel_x] - centres) / radius
        v = -dirs[sel_y, sel_x]
        albedo = np.array([s[2] for s in spheres])[sel_k]
        rough = np.array([s[3] for s in spheres], np.float64)[sel_k]
        metal = np.array([s[4] for s in spheres], np.float64)[sel_k]
        t0 = time.perf_counter()
        gt, se = GT.reflected_radiance(GT.EnvironmentSampler(env.image), n, v, albedo, rough, metal, samples=samples, seed=seed)
        gt_seconds = time.perf_counter() - t0
        base = {"render_scale": 1.0, "ssao.enabled": False, "bloom.mode": "off", "lighting.specular_aa": False}
        ref_ibl = {k: v for k, v in REFERENCE.items() if k.startswith(("ibl.", "environment."))}
        configs = [("reference IBL, single scattering", {**base, **ref_ibl, "ibl.multiscatter": False}),
                   ("default IBL, single scattering", {**base, "ibl.multiscatter": False}),
                   ("default IBL, multiple scattering", base)]
        configs = [c for c in configs if only is None or c[0] in only]
        luma = GT.LUMA
        g = gt @ luma
        # per-pixel figures are medians: the sun's reflection covers a few pixels whose radiance
        # (and Monte Carlo noise) is hundreds of times the rest, and would be all a mean reports
        out = {"points": int(len(sel_k)), "samples_per_strategy": samples, "ground_truth_seconds": round(gt_seconds, 1),
               "noise_rel_median": float(np.median((se @ luma) / np.maximum(g, 1e-12))), "configs": []}
        for label, ov in configs:
            r = self.Renderer(size=size, settings=ov, gpu=self.gpu, cache_dir=self.cache_dir)
            hdr = r.render_hdr(sc)[..., :3].astype(np.float64)[sel_y, sel_x]
            d = hdr @ luma - g
            signed = d / np.maximum(g, 1e-12)
            rel = np.abs(signed)
            # per sphere: the median signed relative error of its pixels
            per = {name: round(float(np.median(signed[sel_k == k])), 4) for k, (name, *_rest) in enumerate(spheres)}
            out["configs"].append({"name": label, "overrides": ov, "rel_rmse": float(np.sqrt(np.mean(d ** 2)) / np.mean(g)),
                                   "median_abs_rel": float(np.median(rel)), "p90_abs_rel": float(np.percentile(rel, 90)),
                                   "bias_by_sphere": per})
        return out

    # -- IBL per N.V band against the Monte Carlo truth (issue 15) ----------------------------------
    def ibl_bands(self) -> list[dict]:
        """:func:`wgpu_cars.qa.ibl_accuracy.measure` under the interior and the sky at the default settings.

        ``--quick``: small spheres, two views, 256 samples (about 10 s uncached);
        the truth is cached under the user cache directory either way (``self.cache_dir`` False: not).
        """
        kw = {"sphere_px": 24, "views": 2, "samples": 256} if self.quick else {"sphere_px": 48, "views": 4, "samples": 512}
        cache = False if self.cache_dir is False else None
        return [ibl_accuracy.measure(name, {}, gpu=self.gpu, cache=cache, **kw) for name in ibl_accuracy.ENVIRONMENTS]

    # -- BRDF LUT: samples against error -------------------------------------------------------
    def lut_table(self, size: int = 32, counts=(64, 256, 1024, 4096)) -> list[dict]:
        """GPU LUT error against a 16,384-sample numpy reference, and its compute time, per sample count."""
        ref = brdf_lut(size, 16384)
        cache = IBLCache((self.gpu or get_gpu()).device, cache_dir=False)
        nv = (np.arange(size) + 0.5) / size
        out = []
        for n in counts:
            cache.generate_brdf_lut(size, n)  # warm the pipeline
            t0 = time.perf_counter()
            lut = cache.generate_brdf_lut(size, n)
            ms = (time.perf_counter() - t0) * 1e3
            err = np.abs(lut - ref).max(axis=2)
            out.append({"samples": n, "max_err_nv_ge_0.05": float(err[:, nv >= 0.05].max()), "max_err": float(err.max()),
                        "mean_err": float(err.mean()), "ms_32x32": round(ms, 2)})
        return out

    # -- everything ----------------------------------------------------------------------
    def make_truth(self) -> dict:
        """bench --truth: the path-traced truth of the scene at the bench's size (the defaults' settings: the truth
        depends only on the settings that change the scene, not on the quality knobs), and its own noise."""
        from . import truth as T  # noqa: PLC0415  Mitsuba: only with --truth
        from .truth import backend  # noqa: PLC0415

        self.log(f"truth: {backend.describe()}, {self.truth_spp} spp at {self.size[0]}x{self.size[1]}")
        t = T.truth(self.scene, self.size, None, spp=self.truth_spp, progress=self.truth_bar)
        self.truth = t
        s = T.resolved_settings(self.scene)
        ldr = [tonemap_pass(t.rgb("direct", h), s.tonemap.operator, s.output.encoding, s.tonemap.exposure).astype(np.float32)
               for h in ("a", "b")]
        full = tonemap_pass(t.rgb("full"), s.tonemap.operator, s.output.encoding, s.tonemap.exposure).astype(np.float32)
        direct = tonemap_pass(t.rgb("direct"), s.tonemap.operator, s.output.encoding, s.tonemap.exposure).astype(np.float32)
        info = {"spp": t.spp, "seconds": round(t.seconds, 1), "cached": t.cached, "variant": t.variant, "digest": t.digest,
                "noise_flip_halves": flip_error(ldr[0], ldr[1], srgb=False)[0], "noise_direct": t.noise("direct"),
                "noise_full": t.noise("full"),
                "gi_flip": flip_error(full, direct, srgb=False)[0],
                "gi_fraction": float(np.mean(t.rgb("gi"))) / max(float(np.mean(t.rgb("full"))), 1e-12), "notes": t.notes}
        self.log(f"  {t.seconds:.1f} s{' (cached)' if t.cached else ''}; its noise: FLIP between the halves "
                 f"{info['noise_flip_halves']:.4f}, "
                 f"relative standard error {info['noise_direct']['rel_mean']:.4f} (direct); missing GI: FLIP {info['gi_flip']:.4f}, "
                 f"{100 * info['gi_fraction']:.1f} % of the radiance")
        return info

    def run(self, do_sweep: bool) -> dict:
        truth_info = self.make_truth() if self.truth_spp else None
        self.log(f"reference: {REFERENCE}")
        ref = self.reference()
        self.log(f"  rendered in {ref['seconds']:.1f} s")
        configs = self.configs(do_sweep)
        timed_again = sum(c[1] in ("preset", "candidate") for c in configs) * 2 if do_sweep else 0
        if self.bar is not None:
            self.bar.reset(total=len(configs) * (2 if self.engine is not None else 1) + timed_again)
        errors = self.spread_errors(configs) if self.engine is not None else {}
        results = []
        for name, knob, value, ov, per_pass in configs:
            results.append(self.measure(name, knob, value, ov, per_pass, errors.get(name)))
            if knob != "defaults":
                self.log(_row(results[-1]))
        if do_sweep:
            self.retime([r for r in results if r.knob in ("preset", "candidate")])
        rows = [asdict(r) for r in results]
        front = set(pareto([(r["frame_ms"], r["flip"]) for r in rows]))
        for i, r in enumerate(rows):
            r["on_front"] = i in front
        sav = self.savings()
        prec = self.precision()
        lut = self.lut_table()
        gt = self.ibl_ground_truth(samples=256 if self.quick else 1024, per_sphere=40 if self.quick else 120)
        bands = self.ibl_bands()
        if truth_info is not None:
            tfront = set(pareto([(r["frame_ms"], r["truth"].get("flip", math.nan)) for r in rows]))
            for i, r in enumerate(rows):
                r["on_truth_front"] = i in tfront
        return {"truth": truth_info, "brdf_lut": lut, "ibl_ground_truth": gt, "ibl_bands": bands,
                "size": list(self.size), "frames": self.frames, "reference": REFERENCE, "reference_seconds": round(ref["seconds"], 2),
                "results": rows, "savings": sav, "gbuffer_precision": prec,
                "chosen_presets": choose_presets(rows) if do_sweep else {}}


class SweepWorker:
    """A worker of ``bench --engine``: the error renders of one configuration (:meth:`Bench.errors`).

    It is given the scene and the reference once (``shared``); each task is ``{name, overrides, per_pass}``.
    """

    def __init__(self, size, quick: bool = False):
        self.size = tuple(size)
        self.quick = quick

    def run(self, task: dict, shared: dict) -> dict:
        b = Bench(shared["scene"], self.size, 0, self.quick, log=lambda s: None)
        b.ref = shared["ref"]
        b.truth = shared.get("truth")
        return b.errors(task["overrides"], task["per_pass"])


def _row(r: Result) -> str:
    pe = " ".join(f"{k}={v:.4f}" for k, v in r.pass_error.items())
    return (f"{r.name:<40} {r.frame_ms:8.1f} ms  gpu {r.gpu_ms:7.1f}  FLIP {r.flip:.4f}  p99 {r.flip_p99:.3f}  "
            f"HDR-RMSE {r.hdr_rmse:.4f}  {pe}")


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the points not dominated in (time, error), both minimised."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best = [], math.inf
    for i in order:
        if points[i][1] < best:
            front.append(i)
            best = points[i][1]
    return front


def plot(report: dict, path: str) -> Path:
    try:
        import matplotlib  # noqa: PLC0415  optional: matplotlib (the bench extra)

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415  optional: matplotlib (the bench extra)
    except ImportError:
        raise SystemExit("--plot needs matplotlib: pip install 'wgpu-cars[bench]'") from None
    res = report["results"]
    panels = [(lambda r: r["flip"], "mean FLIP against our reference", "against our reference")]
    if report.get("truth"):
        res = [r for r in res if r.get("truth")]
        panels.append((lambda r: r["truth"]["flip"], "mean FLIP against the path-traced truth (direct)", "against the truth"))
    fig, axes = plt.subplots(1, len(panels), figsize=(9 * len(panels), 6), dpi=110, squeeze=False)
    for ax, (y, ylabel, title) in zip(axes[0], panels):
        pts = [(r["frame_ms"], y(r)) for r in res]
        front = pareto(pts)
        groups = sorted({r["knob"].split(".")[0].split("/")[0] for r in res if r["knob"] not in ("preset", "candidate")})
        cand = [r for r in res if r["knob"] == "candidate"]
        if cand:
            ax.scatter([r["frame_ms"] for r in cand], [y(r) for r in cand], s=30, marker="D", facecolor="none", edgecolor="gray",
                       label="preset candidates (bundle x render scale)")
        for g in groups:
            sel = [r for r in res if r["knob"].split(".")[0].split("/")[0] == g]
            ax.scatter([r["frame_ms"] for r in sel], [y(r) for r in sel], s=18, alpha=0.7, label=g)
        fx = [pts[i][0] for i in front]
        fy = [pts[i][1] for i in front]
        ax.step(fx, fy, where="post", color="black", lw=1, alpha=0.6, label="Pareto front")
        for r in res:
            if r["knob"] == "preset":
                ax.scatter([r["frame_ms"]], [y(r)], marker="*", s=220, color="crimson", edgecolor="black", zorder=5)
                ax.annotate(r["value"], (r["frame_ms"], y(r)), textcoords="offset points", xytext=(6, 6), fontsize=10, weight="bold")
        for tier, (t_ms, t_flip) in (TARGETS.items() if tuple(report["size"]) == (1280, 720) else ()):  # the targets are for 720p
            ax.scatter([t_ms], [t_flip], marker="x", s=60, color="crimson", zorder=4)
            ax.annotate(f"{tier} target", (t_ms, t_flip), textcoords="offset points", xytext=(5, -12), fontsize=8, color="crimson")
        ax.set_xscale("log")
        ax.set_xlabel("frame time, ms (median, wall clock; log scale)")
        ax.set_ylabel(ylabel)
        ax.set_title(f"run time against error {title}, {report['size'][0]}x{report['size'][1]}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    with output.atomic_write(out) as f:
        fig.savefig(f, format=out.suffix.lower().lstrip(".") or "png")
    return out


def print_presets(report: dict) -> None:
    print("\npresets against the targets (frame ms, mean FLIP):")
    for r in report["results"]:
        if r["knob"] != "preset":
            continue
        tier = r["value"]
        goal = TARGETS.get(tier)
        status = "the original's choices" if goal is None else (
            f"target <= {goal[0]:g} ms, <= {goal[1]:g}: " + ("met" if r["frame_ms"] <= goal[0] and r["flip"] <= goal[1] else
                                                           f"not met (score {target_score(r['frame_ms'], r['flip'], tier):.2f})"))
        print(f"  {tier:<7} {r['frame_ms']:7.1f} ms  FLIP {r['flip']:.4f}  {'on' if r.get('on_front') else 'off'} the front;  {status}")
    chosen = report.get("chosen_presets") or {}
    if chosen:
        print("chosen from this run's front (smallest max(ms / target, FLIP / target)):")
        for tier, c in chosen.items():
            ov = c["overrides"]
            ov = PRESETS.get(ov["preset"], ov) if set(ov) == {"preset"} else ov
            same = PRESETS.get(tier) == ov
            print(f"  {tier:<7} {c['name']:<26} {c['frame_ms']:7.1f} ms  FLIP {c['flip']:.4f}  score {c['score']:.2f}"
                  f"  {'= settings.PRESETS' if same else '!= settings.PRESETS: ' + json.dumps(ov)}")


def print_truth(report: dict) -> None:
    ti = report["truth"]
    print(f"\nagainst the truth ({ti['variant']}, {ti['spp']} spp, {ti['seconds']} s{' cached' if ti['cached'] else ''}): "
          f"its noise FLIP {ti['noise_flip_halves']:.4f} between its two halves, relative standard error "
          f"{ti['noise_direct']['rel_mean']:.4f}; missing GI (full vs direct) FLIP {ti['gi_flip']:.4f}, "
          f"{100 * ti['gi_fraction']:.1f} % of the radiance")
    print(f"  {'configuration':<40} {'ms':>7}  {'FLIP':>6} {'p99':>5}  {'relHDR':>6} {'p99':>5}  {'FLIPfull':>8}  "
          f"{'AO bias/rmse':>13}  {'sun rmse':>8}  ambient/truth per N.V band")
    for r in report["results"]:
        t = r.get("truth") or {}
        if not t:
            continue
        ao = f"{t['ao_bias']:+.3f}/{t['ao_rmse']:.3f}" if "ao_bias" in t else ""
        sun = f"{t['shadow_rmse']:.3f}" if "shadow_rmse" in t else ""
        bands = " ".join(f"{k}:{v['ratio']:.3f}" for k, v in t.get("ambient_bands", {}).items())
        print(f"  {r['name']:<40} {r['frame_ms']:7.1f}  {t['flip']:.4f} {t['flip_p99']:.3f}  "
              f"{t['hdr_rel_mean']:.4f} {t['hdr_rel_p99']:.2f}  "
              f"{t['flip_full']:8.4f}  {ao:>13}  {sun:>8}  {bands}")


def cmd_bench(args) -> int:
    outs = [("--json", args.json, output.JSON), ("--plot", args.plot, output.PLOT)]
    output.check_outputs(outs, inputs=[args.scene])  # before any work
    if args.peer:
        return cmd_peer(args)
    if args.startup:
        return cmd_startup(args)
    if args.materials:
        return cmd_materials(args)
    if args.floor:
        return cmd_floor(args)
    if args.skinning:
        return cmd_skinning(args)
    scene = load(args.scene)
    paths = output.check_outputs(outs, inputs=[args.scene, *scene.input_files()])
    size = (640, 360) if args.quick and args.size is None else (args.size or (1280, 720))
    frames = args.frames or (3 if args.quick else 7)
    if not args.engine and (args.workers is not None or args.address):
        raise SettingsError("--workers and --address go with --engine local|ray (the error renders on workers)")
    engine = make_engine(args.engine, args.workers, args.address) if args.engine else None
    bar = progress.bar(None, "bench configurations", unit="config")
    b = Bench(scene, size, frames, args.quick, log=progress.printer(bar))
    b.engine, b.bar = engine, bar
    if args.truth:
        if args.truth_spp < 2 or args.truth_spp % 2:
            raise SettingsError(f"--truth-spp must be even and at least 2, got {args.truth_spp}")
        b.truth_spp = args.truth_spp
        b.truth_bar = progress.bar(None, "truth passes", unit="pass")
    if engine is not None:
        b.log(f"error renders on {engine.describe()}; timing here, one configuration at a time")
    try:
        report = b.run(args.sweep or args.quick)
    finally:
        bar.close()
        if b.truth_bar is not None:
            b.truth_bar.close()
        if engine is not None:
            engine.close()
    print_presets(report)
    if report.get("truth"):
        print_truth(report)
    print("\nsavings:")
    for k, v in report["savings"].items():
        print(f"  {k}: {v}")
    print("\nBRDF LUT (32x32) against a 16k-sample numpy reference")
    for row in report["brdf_lut"]:
        print(f"  {row['samples']:5d} samples: max |err| {row['max_err']:.4f} (n.v >= 0.05: {row['max_err_nv_ge_0.05']:.4f}), "
              f"mean {row['mean_err']:.5f}, {row['ms_32x32']} ms")
    gt = report["ibl_ground_truth"]
    print(f"\nIBL spheres against a Monte Carlo ground truth ({gt['points']} pixels, {gt['samples_per_strategy']} samples x 3 strategies;"
          f" its own noise: median {gt['noise_rel_median']:.4f} relative)")
    for c in gt["configs"]:
        worst = max(c["bias_by_sphere"].items(), key=lambda kv: abs(kv[1]))
        print(f"  {c['name']:<34} per pixel |rel err| median {c['median_abs_rel']:.4f}, p90 {c['p90_abs_rel']:.4f};"
              f"  worst sphere (median signed) {worst[0]} {worst[1]:+.3f}")
    for res in report.get("ibl_bands", ()):
        print("\n" + ibl_accuracy.format_table(res))
    print("\nG-buffer position error (m): depth reconstruction vs an fp16 position target")
    for p in report["gbuffer_precision"]:
        print(f"  offset {p['offset_m']:>9g} m: ours {p['depth_reconstruction_max_error_m']:.2e}   "
              f"fp16 {p['fp16_position_max_error_m']:.2e}")
    if "--json" in paths:
        print(f"wrote {output.write_json(paths['--json'], report)}")
    if "--plot" in paths:
        print(f"wrote {plot(report, paths['--plot'])}")
    return 0


def cmd_peer(args) -> int:
    """bench --peer [pygfx|pyrender|all]: the peer scene in wgpu-cars and the peer(s), alternated (wgpu_cars/qa/peer.py)."""
    peers = tuple(peer.PEERS) if args.peer == "all" else (args.peer,)
    report = peer.run(args.size or (1280, 720), frames=args.frames or 10, log=lambda s: print(s, flush=True), peers=peers)
    print(f"\npeer scene, {report['size'][0]}x{report['size'][1]}, median of {report['frames'] * report['rounds']} frames per side:")
    for c, r in report["configs"].items():
        vs = "   ".join(f"{p} {r[p + '_ms']:7.1f} ms   ratio {r['ratio_' + p]:.2f}" for p in peers if p + "_ms" in r)
        print(f"  {c:<12} wgpu-cars {r['wgpu_cars_ms']:7.1f} ms   {vs}")
    if args.json:
        print(f"wrote {output.write_json(args.json, report)}")
    return 0


def cmd_floor(args) -> int:
    """bench --floor: the unit costs of this device, then per pass of a frame its modelled floor next to its measured ms
    (wgpu_cars/qa/floor.py), for the defaults and ``high`` (or the ``--set`` settings)."""
    scene = load(args.scene)
    size = args.size or (1280, 720)
    configs = {"settings": list(args.set)} if args.set else None
    report = floor.run(scene, size, frames=args.frames or 7, rounds=args.rounds, configs=configs, log=lambda s: print(s, flush=True))
    print("\n" + floor.format_units(report["units"]))
    print("\nwhere the time above the floor is (measured - floor, ms):")
    for cfg, p, ms, fl, ratio in floor.ratio_summary(report)[:8]:
        print(f"  {cfg:<9} {p:<14} {ms:8.1f} - {fl:7.1f} = {ms - fl:7.1f}   ratio {ratio:.2f}")
    if args.json:
        print(f"wrote {output.write_json(args.json, report)}")
    return 0


def cmd_materials(args) -> int:
    """bench --materials: each glTF material extension's cost, used and unused (wgpu_cars/qa/material_bench.py)."""
    report = material_bench.run(args.size or ((640, 360) if args.quick else (960, 540)), frames=args.frames or (3 if args.quick else 5),
                                log=lambda s: print(s, flush=True))
    print("\n" + material_bench.format_table(report))
    if args.json:
        print(f"wrote {output.write_json(args.json, report)}")
    return 0


def cmd_startup(args) -> int:
    """bench --startup: cold starts of `wgpu-cars render` as new processes (wgpu_cars/qa/startup.py)."""
    report = startup.run(args.scene, args.size or (1280, 720), runs=args.frames or 5, log=lambda s: print(s, flush=True))
    print("\n" + startup.format_report(report))
    if args.json:
        print(f"wrote {output.write_json(args.json, report)}")
    return 0


def cmd_skinning(args) -> int:
    """bench --skinning: skins and morph targets per vertex and per joint, and unused (wgpu_cars/qa/skinning_bench.py)."""
    quick = args.quick
    report = skinning_bench.run(args.size or (320, 180), sides=(32, 96) if quick else (64, 256),
                                joint_counts=(2, 64) if quick else (2, 64, 1024), rounds=2 if quick else 3,
                                frames=args.frames or (2 if quick else 3), log=lambda s: print(s, flush=True))
    print("\n" + skinning_bench.format_report(report))
    if args.json:
        print(f"wrote {output.write_json(args.json, report)}")
    return 0


def add_arguments(p) -> None:
    p.add_argument("scene", nargs="?", help="scene .toml or model .obj; omitted: the built-in Cars scene")
    p.add_argument("--size", type=parse_size, default=None, help="WxH (default 1280x720; 640x360 with --quick)")
    p.add_argument("--frames", type=limits.MAX_FRAMES.arg("--frames"), default=None,
                   help="timed frames per configuration after 2 warm-up frames (at least 1)")
    p.add_argument("--sweep", action="store_true", help="vary each quality knob on its own")
    p.add_argument("--json", metavar="OUT", help="write the full report as JSON")
    p.add_argument("--plot", metavar="OUT.png", help="Pareto plot of frame time against FLIP (needs matplotlib)")
    p.add_argument("--quick", action="store_true", help="small and fast (640x360, 3 frames, reduced sweep): a CI smoke run")
    p.add_argument("--peer", nargs="?", const="pygfx", choices=("pygfx", "pyrender", "all"), default=None,
                   help="the peer scene against pygfx (default; the peer extra), pyrender (the pyrender extra) or both, alternated")
    p.add_argument("--floor", action="store_true",
                   help="the cost model: unit costs of this device, then per pass of a frame its floor next to its measured ms "
                        "(defaults and high; --set for others)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="--floor, --peer: settings of the measured frame instead of the defaults and high (repeatable)")
    p.add_argument("--rounds", type=int, default=5, help="--floor: interleaved rounds of the unit-cost microbenchmarks (default 5)")
    p.add_argument("--materials", action="store_true",
                   help="the glTF material extensions' costs: each used, and unused (in the scene, out of view), alternated with a base")
    p.add_argument("--startup", action="store_true",
                   help="cold starts: `wgpu-cars render` as new processes, command to PNG, with the phases (--frames: runs, default 5)")
    p.add_argument("--skinning", action="store_true",
                   help="skins and morph targets: G-buffer and frame cost per vertex and per joint against static meshes, and the "
                        "cost when unused (alternated rounds)")
    p.add_argument("--truth", action="store_true",
                   help="also measure every row and preset against a path-traced truth (Mitsuba 3, the truth extra; docs/truth.md)")
    p.add_argument("--truth-spp", type=int, default=64, help="--truth: samples per pixel of the truth, even (default 64)")
    p.add_argument("--engine", choices=("local", "ray"), default=None,
                   help="spread the error renders over workers (local processes, or Ray: the cluster extra); timing stays here")
    p.add_argument("--workers", type=limits.MAX_WORKERS.arg("--workers"), default=None, metavar="K",
                   help="--engine workers (default: GPUs, else CPU cores)")
    p.add_argument("--address", default=None, help="--engine ray: the cluster (default: start Ray on this machine)")
    p.set_defaults(func=cmd_bench)
