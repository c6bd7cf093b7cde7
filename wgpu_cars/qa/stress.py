"""``wgpu-cars stress``: randomised edge-case scenes, checked value by value.

Each case is generated from ``(seed, index)`` alone, so ``--seed S --case K``
reproduces case K exactly. A case picks one of the :data:`KINDS` (material
extremes, grazing and below-surface normal maps, degenerate triangles,
intensities from 1e-6 to 1e7 and lights inside geometry, extreme near/far,
the scene 1e5 from the origin, a camera looking straight up or down, SSAO
noise parallel to the normal, a 1x1 viewport, a very wide aspect ratio) plus
random settings, and renders it at a small size with the STRICT_HDR shader
variants (:func:`wgpu_cars.gpu.shaders.strict_hdr`): ``sanitize_hdr`` and
``safe_normalize`` let NaN, Inf and negative values through instead of
replacing them, so a fault anywhere in the chain reaches a target. The
production shaders are not changed and do not pay for it: the variant is
compiled only inside the stress run. A case fails on:

* **non-finite values in any float target of the frame**, every layer and
  mip: the G-buffer, SSAO, HDR, bloom, the shadow maps, the environment cube
  and the IBL maps (:func:`scan_resources`, counted per resource with the pass
  that wrote it). 8-bit targets (albedo, ARM, the display image) cannot hold
  NaN: the format turns it into 0 before anything can read it;
* negative values in a target that holds radiance;
* **direct light that differs from the numpy mirror**: the frame is rendered
  again as the ``lighting_direct`` debug view (the lighting pass's own output
  mode: direct light only, no ambient, IBL, AO or emission) with
  ``shadows.enabled=false`` (the mirror has no shadow maps), and up to
  :data:`DIRECT_SAMPLES` random geometry pixels are shaded again from that
  frame's G-buffer by :mod:`wgpu_cars.qa.reference.lighting` and compared:
  one fp16 storage step + 1e-3 relative + the fp16 floor 2^-24;
* **a pixel brighter than the lights present allow it**, per pixel: the sum over
  lights of their irradiance at that pixel times the largest value of that
  pixel's BRDF (:func:`wgpu_cars.qa.reference.lighting.radiance_bound`), plus
  its emission and the ambient or IBL term; sky pixels by the brightest
  environment texel. fp16 storage saturates at 65504;
* an exception, or an LDR image of the wrong shape.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field

import numpy as np
import wgpu

from .. import limits, output, progress
from ..gpu import shaders
from ..gpu import textures as T
from ..renderer import Renderer
from ..scene import Camera, Light, Material, Model, Scene, TextureRef
from ..scene import primitives as P
from ..scene.environment import procedural_sky
from ..scene.mesh import MeshData
from ..scene.scene import transform
from .reference import lighting as RL
from .testing import PassHarness, inv_view_proj, rel_positions

KINDS = (
    "materials", "grazing_normal_maps", "degenerate_triangles", "light_extremes", "near_far",
    "far_from_origin", "look_up_down", "ssao_parallel_noise", "tiny_viewport", "wide_aspect",
)
HALF_MAX = 65504.0
DIRECT_SAMPLES = 400  # geometry pixels per case compared with the direct-light mirror
BOUND_SLACK = 2e-3  # relative: fp32 shading and fp16 storage on top of the bound
# resources that hold radiance (or its integrals): a negative value there is a fault
RADIANCE = ("hdr", "bright", "bloom", "gb_emissive", "env_cube", "ibl_", "brdf_lut")


@dataclass
class Case:
    index: int
    kind: str
    scene: Scene
    size: tuple
    settings: dict
    noise: np.ndarray | None = None
    notes: dict = field(default_factory=dict)


def _rand_material(rng, extremes=True) -> Material:
    pick = (lambda lo, hi: float(rng.choice([lo, hi]))) if extremes else (lambda lo, hi: float(rng.uniform(lo, hi)))
    a = pick(0.0, 1.0)
    return Material(base_color=(a, pick(0.0, 1.0), a, 1.0), roughness=pick(0.0, 1.0), metallic=pick(0.0, 1.0),
                    ao=float(rng.choice([0.0, 1.0])), emissive=(float(rng.choice([0.0, 3.0])),) * 3)


def _base_scene(rng, kind) -> Scene:
    sc = Scene(name=f"stress-{kind}", ambient=tuple(rng.uniform(0, 0.1, 3)))
    sc.add("floor", Model.single("floor", P.plane((6, 6)), _rand_material(rng, False)))
    sc.add("ball", Model.single("ball", P.sphere(0.6, 24, 12), _rand_material(rng)), transform((0, 0.6, 0)))
    sc.add("box", Model.single("box", P.box((0.5, 0.8, 0.5)), _rand_material(rng)), transform((1.2, 0.4, -0.3), (0, 30, 0)))
    sc.lights = [Light("directional", intensity=float(rng.uniform(0.5, 5)), direction=tuple(rng.normal(size=3) * [1, 0, 1] + [0, -1, 0]),
                       cast_shadows=bool(rng.integers(0, 2)))]
    if rng.random() < 0.5:
        sc.environment = procedural_sky(64, sun_radiance=float(rng.choice([10.0, 600.0])))
    sc.camera = Camera(position=(2.5, 2.0, 3.5), target=(0, 0.4, 0), near=0.05, far=60.0)
    return sc


def _settings(rng) -> dict:
    return {
        "lighting.model": str(rng.choice(["pbr", "blinn_phong"])),
        "shadows.filter": str(rng.choice(["hard", "pcf", "poisson"])),
        "shadows.cascades": int(rng.choice([1, 2, 4])),
        "shadows.map_size": 256, "shadows.cube_size": 64, "shadows.spot_size": 128,
        "ssao.enabled": bool(rng.integers(0, 2)), "ssao.resolution": str(rng.choice(["full", "half"])),
        "ssao.blur": str(rng.choice(["box", "bilateral"])), "ssao.samples": int(rng.choice([4, 16])),
        "bloom.mode": str(rng.choice(["off", "gaussian", "mips"])), "bloom.iterations": 2,
        "tonemap.operator": str(rng.choice(["exposure", "reinhard", "aces", "agx", "neutral"])),
        "ibl.multiscatter": bool(rng.integers(0, 2)), "lighting.specular_aa": bool(rng.integers(0, 2)),
        # small IBL maps: the maths is the same, the precompute cheap
        "environment.cube_size": 32, "ibl.irradiance_size": 8, "ibl.prefilter_size": 16, "ibl.irradiance_samples": 64,
        "ibl.prefilter_samples": 32, "ibl.lut_size": 16, "ibl.lut_samples": 64,
        "culling.face": str(rng.choice(["back", "front", "none"])),
    }


def make_case(seed: int, index: int) -> Case:
    rng = np.random.default_rng([seed, index])
    kind = KINDS[index % len(KINDS)] if index < len(KINDS) else str(rng.choice(KINDS))
    sc = _base_scene(rng, kind)
    size = (48, 32)
    case = Case(index, kind, sc, size, _settings(rng))
    if kind == "materials":
        for o in sc.objects:
            o.model.materials[0] = _rand_material(rng)
    elif kind == "grazing_normal_maps":
        # tangent-space normals pointing below the surface (z < 0) and nearly tangent ones
        img = np.zeros((8, 8, 4), np.uint8)
        tn = rng.normal(size=(8, 8, 3))
        tn[..., 2] = rng.choice([-1.0, -0.2, 0.0, 0.02], size=(8, 8))
        tn /= np.linalg.norm(tn, axis=-1, keepdims=True) + 1e-9
        img[..., :3] = np.clip((tn * 0.5 + 0.5) * 255, 0, 255).astype(np.uint8)
        img[..., 3] = 255
        for o in sc.objects:
            m = o.model.materials[0]
            m.textures = {"normal": TextureRef(f"below-{index}", img)}
            m.normal_scale = float(rng.choice([1.0, 10.0]))
        sc.camera = Camera(position=(6.0, 0.02, 0.0), target=(0.0, 0.0, 0.0), near=0.01, far=60)  # grazing view of the floor
    elif kind == "degenerate_triangles":
        pos = rng.uniform(-1, 1, (30, 3))
        pos[3:6] = pos[3]  # zero area
        pos[6:9] = [[0, 0, 0], [1, 0, 0], [2, 0, 0]]  # collinear sliver
        pos[9:12] = [[0, 0, 0], [1e-9, 0, 0], [0, 1e-9, 0]]  # numerically tiny
        uv = rng.uniform(0, 1, (30, 2))
        uv[12:15] = 0.5  # degenerate UVs: zero-length tangents
        idx = np.arange(30).reshape(10, 3)
        sc.add("junk", Model.single("junk", MeshData.build(pos, idx, None, uv), _rand_material(rng)), transform((0, 1, 0)))
    elif kind == "light_extremes":
        for _ in range(4):
            inside = rng.random() < 0.5
            pos = (0.0, 0.6, 0.0) if inside else tuple(rng.uniform(-2, 2, 3) + [0, 1.5, 0])
            kind_l = str(rng.choice(["point", "spot"]))
            sc.lights.append(Light(kind_l, color=tuple(rng.uniform(0, 1, 3)), intensity=float(10 ** rng.uniform(-6, 7)), position=pos,
                                   direction=tuple(rng.normal(size=3) + [0, -1, 0]), range=float(rng.uniform(0.1, 10)),
                                   inner_angle=10, outer_angle=40, cast_shadows=bool(rng.integers(0, 2))))
        sc.lights[0].intensity = float(10 ** rng.uniform(-6, 7))
    elif kind == "near_far":
        near, far = (1e-4, 1e5) if rng.random() < 0.5 else (float(rng.uniform(1e-4, 1e-2)), float(rng.uniform(1e3, 1e5)))
        sc.camera = Camera(position=(2.5, 2.0, 3.5), target=(0, 0.4, 0), near=near, far=far)
    elif kind == "far_from_origin":
        off = np.asarray([1e5, float(rng.choice([0.0, 1e5])), -1e5])
        for o in sc.objects:
            t = o.transforms.copy()
            t[:, :3, 3] += off
            o.set_transforms(t)
        c = sc.camera
        sc.camera = Camera(position=tuple(np.asarray(c.position) + off), target=tuple(np.asarray(c.target) + off), near=c.near, far=c.far)
        for l in sc.lights:
            l.position = tuple(np.asarray(l.position) + off)
        case.notes["offset"] = off.tolist()
    elif kind == "look_up_down":
        up = rng.random() < 0.5
        sc.camera = Camera(position=(0.3, 1.5 if up else 4.0, 0.2), target=(0.3, 20.0 if up else 0.0, 0.2), near=0.05, far=100)
    elif kind == "ssao_parallel_noise":
        case.settings["ssao.enabled"] = True
        sc.camera = Camera(position=(0.0, 5.0, 0.0), target=(0.0, 0.0, 0.0), near=0.05, far=50)  # the floor faces the camera
        case.noise = np.tile([0.0, 0.0, float(rng.choice([1.0, -1.0])), 0.0], (4, 4, 1))  # parallel to the view-space normal
    elif kind == "tiny_viewport":
        case.size = (1, 1)
    elif kind == "wide_aspect":
        case.size = (int(rng.choice([400, 1000])), int(rng.choice([1, 2, 4])))
    return case


@dataclass
class Finding:
    index: int
    kind: str
    problems: list
    stats: dict


def check(hdr: np.ndarray, bound) -> tuple[list, dict]:
    """Non-finite, negative and too-bright values of an HDR image; ``bound`` is a number or one per pixel."""
    rgb = hdr[..., :3]
    problems = []
    nonfinite = int((~np.isfinite(rgb)).sum())
    if nonfinite:
        problems.append(f"{nonfinite} non-finite values")
    finite = np.where(np.isfinite(rgb), rgb, 0.0)
    neg = int((finite < 0).sum())
    if neg:
        problems.append(f"{neg} negative values (min {float(finite.min()):.3g})")
    b = np.broadcast_to(np.asarray(bound, np.float64), rgb.shape[:2])[..., None]
    limit = b * (1.0 + BOUND_SLACK) + RL.FP16_FLOOR
    over = (finite > limit) & ~((finite == HALF_MAX) & (b >= HALF_MAX * (1.0 - BOUND_SLACK)))  # saturated storage
    if over.any():
        y, x, c = np.unravel_index(np.argmax(np.where(over, finite / np.maximum(limit, 1e-30), 0.0)), over.shape)
        problems.append(f"{int(over.any(axis=-1).sum())} pixels above the bound of the lights present (worst: pixel ({x}, {y}) "
                        f"{float(finite[y, x, c]):.4g} > {float(b[y, x, 0]):.4g})")
    ratio = finite / np.maximum(b, 1e-30)
    return problems, {"max": float(finite.max()) if finite.size else 0.0, "max_over_bound": float(ratio.max()) if ratio.size else 0.0}


# -- every float target of the frame ----------------------------------------------------------


def writers(renderer) -> dict:
    """Resource -> the passes that wrote it this frame (imports: what made them at load time)."""
    out: dict = {}
    for node in renderer.last_graph.order:
        for r in node.writes:
            out.setdefault(r, []).append(node.name)
    for name in renderer.last_graph.imports:
        out.setdefault(name, ["environment cube" if name == "env_cube"
                              else "IBL precompute" if name.startswith(("ibl_", "brdf")) else "scene"])
    return out


def read_all(gpu, tex):
    """Every layer and mip of a texture: [(layer, mip, (H, W, C) array)].

    A texture without COPY_SRC (the BRDF LUT, uploaded once) is read through a shader's textureLoad instead.
    """
    if not tex.usage & wgpu.TextureUsage.COPY_SRC:
        return [(0, 0, _harness(gpu).loaded(tex))]
    layers = tex.size[2] if tex.dimension == "2d" else 1
    return [(layer, mip, T.read(gpu.device, tex, mip=mip, layer=layer)) for layer in range(layers) for mip in range(tex.mip_level_count)]


def scan_resources(renderer) -> dict:
    """``{resource: {"writers", "nonfinite", "negative"}}`` over every float target of the last frame (keep_resources)."""
    who = writers(renderer)
    order = {n.name: i for i, n in enumerate(renderer.last_graph.order)}
    first = lambda name: min((order.get(w, -1) for w in who.get(name, [])), default=-1)  # noqa: E731  (imports: load time, first)
    out = {}
    for name, tex in sorted(renderer.last_resources.items(), key=lambda kv: first(kv[0])):
        if not hasattr(tex, "format") or "float" not in tex.format:
            continue  # scene data, 8-bit and integer targets
        nonfinite = negative = 0
        for _, _, a in read_all(renderer.gpu, tex):
            nonfinite += int((~np.isfinite(a)).sum())
            if name.startswith(RADIANCE):
                negative += int((np.where(np.isfinite(a), a, 0.0) < 0).sum())
        out[name] = {"writers": who.get(name, ["?"]), "nonfinite": nonfinite, "negative": negative}
    return out


def scan_problems(scan: dict) -> list:
    """One line per faulty resource, in the order the frame made them (the first one names the source)."""
    out = []
    for name, v in scan.items():
        if v["nonfinite"]:
            out.append(f"{v['nonfinite']} non-finite values in {name} (written by {', '.join(v['writers'])})")
        if v["negative"]:
            out.append(f"{v['negative']} negative values in {name} (written by {', '.join(v['writers'])})")
    return out


# -- the G-buffer and the mirror ------------------------------------------------------------------

_HARNESS: dict = {}
_SRGB: dict = {}


def _harness(gpu) -> PassHarness:
    key = id(gpu.device)
    if key not in _HARNESS:
        _HARNESS[key] = PassHarness((16, 16), gpu=gpu)
    return _HARNESS[key]


def srgb_table(gpu) -> np.ndarray:
    """What a shader reads for each rgba8unorm-srgb code on this device (lavapipe's decode is not the formula)."""
    key = id(gpu.device)
    if key not in _SRGB:
        _SRGB[key] = _harness(gpu).srgb8_decode_table().astype(np.float64)
    return _SRGB[key]


def gbuffer(renderer, table) -> dict:
    """The last frame's G-buffer as the lighting pass reads it, and the camera-relative position of every pixel."""
    depth = renderer.read_resource("depth")[..., 0]
    cam = renderer.last_frame.camera
    g = {
        "depth": depth,
        "p": rel_positions(inv_view_proj(cam, renderer.last_frame.render_size), depth),
        "normal": renderer.read_resource("gb_normal")[..., :3].astype(np.float64),
        "albedo": table[renderer.read_resource("gb_albedo")[..., :3]],
        "arm": renderer.read_resource("gb_arm")[..., :3] / 255.0,
        "emissive": None,
    }
    if "gb_emissive" in renderer.last_resources:
        g["emissive"] = renderer.read_resource("gb_emissive")[..., :3].astype(np.float64)
    return g


def env_peak(scene, settings) -> float:
    """The brightest environment radiance the frame can see or be lit by (times ``environment.intensity``)."""
    e = scene.environment
    if e is None:
        return 0.0
    img = e.image if e.kind == "equirect" else np.stack(e.faces)
    return float(np.max(np.clip(img, 0.0, HALF_MAX))) * (1.0 + RL.FP16_ULP) * settings.environment.intensity


def pixel_bound(renderer, case: Case, g: dict) -> np.ndarray:
    """(H, W): the radiance bound of every pixel of the lit frame (see :func:`wgpu_cars.qa.reference.lighting.radiance_bound`)."""
    f = renderer.last_frame
    s = f.settings
    lights = RL.packed_lights(case.scene.lights, f.origin)
    ibl = "ibl_irradiance" in renderer.last_graph.available
    peak = env_peak(case.scene, s)
    bound = RL.radiance_bound(s.lighting.model, g["p"], g["normal"], g["albedo"], g["arm"], lights, g["emissive"],
                              ambient_peak=0.0 if ibl else float(max(f.ambient)), env_peak=peak if ibl else 0.0)
    sky = peak if case.scene.environment is not None else float(max(f.background))
    return np.where(g["depth"] > 0.0, bound, sky)


def direct_check(renderer, case: Case, table, rng) -> tuple[list, dict]:
    """Render the ``lighting_direct`` view without shadows; compare sampled pixels with the mirror."""
    renderer.render(case.scene, debug_view="lighting_direct", live={"shadows.enabled": False})
    got = renderer.read_resource("hdr")
    g = gbuffer(renderer, table)
    geo = np.flatnonzero(g["depth"].reshape(-1) > 0.0)
    if geo.size == 0:
        return [], {"direct_pixels": 0}
    pick = rng.choice(geo, size=min(DIRECT_SAMPLES, geo.size), replace=False)
    take = lambda a: a.reshape(-1, a.shape[-1])[pick]  # noqa: E731
    f = renderer.last_frame
    lights = RL.packed_lights(case.scene.lights, f.origin)
    with np.errstate(invalid="ignore", over="ignore"):
        ref, surf = RL.shade(f.settings.lighting.model, take(g["p"]), take(g["normal"]), take(g["albedo"]), take(g["arm"]), lights,
                             sanitize=False)
    gv = take(got)[:, :3].astype(np.float64)
    problems = []
    if not np.all(np.isfinite(ref)):
        problems.append(f"the direct-light mirror itself is not finite at {int((~np.isfinite(ref)).any(-1).sum())} pixels")
    err, tol = RL.direct_errors(gv, ref, f.settings.lighting.model, surf)
    bad = ~(err <= tol)  # NaN on either side is bad
    stats = {"direct_pixels": int(pick.size), "direct_err_over_tol": float(np.max(np.nan_to_num(err / tol, nan=np.inf)))}
    if bad.any():
        i, c = np.unravel_index(np.argmax(np.where(bad, np.nan_to_num(err / tol, nan=np.inf), 0.0)), bad.shape)
        w = f.render_size[0]
        problems.append(f"{int(bad.any(axis=-1).sum())} of {pick.size} pixels differ from the direct-light mirror (worst: pixel "
                        f"({pick[i] % w}, {pick[i] // w}) channel {c}: got {gv[i, c]:.6g}, mirror {ref[i, c]:.6g}, "
                        f"tolerance {tol[i, c]:.3g})")
    return problems, stats


def run_case(case: Case, gpu=None) -> Finding:
    with shaders.strict_hdr():
        r = Renderer(size=case.size, settings=case.settings, gpu=gpu, cache_dir=False)
        r.keep_resources = True  # every target its own texture: each is read back as its pass left it
        if case.noise is not None:
            r.passes["ssao"].set_noise(case.noise)
        ldr = r.render(case.scene)
        table = srgb_table(r.gpu)
        scan = scan_resources(r)
        problems = scan_problems(scan)
        g = gbuffer(r, table)
        hdr_problems, stats = check(r.read_resource("hdr"), pixel_bound(r, case, g))
        problems += [p for p in hdr_problems if "non-finite" not in p and "negative" not in p]  # the scan counted those
        if ldr.dtype != np.uint8 or ldr.shape[:2] != (case.size[1], case.size[0]):
            problems.append(f"LDR output has shape {ldr.shape} dtype {ldr.dtype}")
        direct, dstats = direct_check(r, case, table, np.random.default_rng([case.index, 99]))
        problems += direct
        stats.update(dstats)
    return Finding(case.index, case.kind, problems, stats)


def run(seed: int, cases: int, only: int | None = None, gpu=None, log=None, progress=None) -> dict:
    """``progress()`` is called after each case (the CLI's bar); ``log(line)`` for each failing case."""
    t0 = time.perf_counter()
    findings = []
    indices = [only] if only is not None else range(cases)
    for i in indices:
        case = make_case(seed, i)
        try:
            f = run_case(case, gpu)
        except Exception as exc:  # an exception is a finding too, with the case to reproduce it
            f = Finding(i, case.kind, [f"raised {type(exc).__name__}: {exc}"], {})
        findings.append(f)
        if log and f.problems:
            log(f"case {i} ({f.kind}): " + "; ".join(f.problems) + f"  -> reproduce: wgpu-cars stress --seed {seed} --case {i}")
        if progress is not None:
            progress()
    failed = [f for f in findings if f.problems]
    by_kind = {}
    for f in findings:
        by_kind.setdefault(f.kind, [0, 0])
        by_kind[f.kind][0] += 1
        by_kind[f.kind][1] += bool(f.problems)
    checked = sum(f.stats.get("direct_pixels", 0) for f in findings)
    return {"seed": seed, "cases": len(findings), "failures": len(failed), "seconds": round(time.perf_counter() - t0, 1),
            "direct_pixels_checked": checked,
            "by_kind": {k: {"cases": v[0], "failures": v[1]} for k, v in by_kind.items()},
            "failed": [{"case": f.index, "kind": f.kind, "problems": f.problems, "stats": f.stats} for f in failed]}


def cmd_stress(args) -> int:
    out_path = output.check_outputs([("--json", args.json, output.JSON)]).get("--json")
    bar = progress.bar(1 if args.case is not None else args.cases, "stress cases", unit="case")
    try:
        report = run(args.seed, args.cases, args.case, log=progress.printer(bar), progress=lambda: bar.update(1))
    finally:
        bar.close()
    for k, v in sorted(report["by_kind"].items()):
        print(f"  {k:<22} {v['cases']:5d} cases  {v['failures']:3d} failures")
    print(f"{report['cases']} cases, {report['failures']} failures, "
          f"{report['direct_pixels_checked']} pixels against the direct-light mirror, {report['seconds']} s (seed {report['seed']})")
    if out_path is not None:
        print(f"wrote {output.write_json(out_path, report)}")
    return 1 if report["failures"] else 0


def _seed(text: str) -> int:
    try:
        seed = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}") from None
    if not 0 <= seed < 2**63:
        raise argparse.ArgumentTypeError(f"expected a whole number in [0, 2^63), got {seed}")
    return seed


def add_arguments(p) -> None:
    p.add_argument("--cases", type=limits.MAX_CASES.arg("--cases"), default=100, help="how many cases (at least 1)")
    p.add_argument("--seed", type=_seed, default=0, help="a whole number >= 0")
    p.add_argument("--case", type=limits.MAX_CASES.arg("--case", lo=0), default=None, help="run only this case index (reproduce a failure)")
    p.add_argument("--json", metavar="OUT")
    p.set_defaults(func=cmd_stress)
