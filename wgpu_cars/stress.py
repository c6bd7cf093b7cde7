"""``wgpu-cars stress``: randomised edge-case scenes, checked in linear HDR.

Each case is generated from ``(seed, index)`` alone, so ``--seed S --case K``
reproduces case K exactly. A case picks one of the :data:`KINDS` (material
extremes, grazing and below-surface normal maps, degenerate triangles,
intensities from 1e-6 to 1e7 and lights inside geometry, extreme near/far,
the scene 1e5 from the origin, a camera looking straight up or down, SSAO
noise parallel to the normal, a 1x1 viewport, a very wide aspect ratio) plus
random settings, renders it at a small size, reads back the HDR buffer and
reports:

* any non-finite pixel;
* any negative radiance;
* any pixel brighter than physically possible for the lights present: the
  sum over lights of their largest irradiance (directional: its radiance;
  point/spot: radiance over the 1 cm distance floor) times the largest value
  the BRDF can take (GGX at the minimum roughness), plus emission, the
  brightest environment texel and the ambient. fp16 storage clamps at 65504.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import output
from .scene import Camera, Environment, Light, Material, Model, Scene, TextureRef
from .scene import primitives as P
from .scene.mesh import MeshData
from .scene.scene import transform

KINDS = (
    "materials", "grazing_normal_maps", "degenerate_triangles", "light_extremes", "near_far",
    "far_from_origin", "look_up_down", "ssao_parallel_noise", "tiny_viewport", "wide_aspect",
)
HALF_MAX = 65504.0
MIN_ROUGHNESS = 0.045
MIN_LIGHT_DIST2 = 1e-4


def brdf_max(model: str) -> float:
    """The largest f_r * n.l the lighting pass can produce (GGX at the minimum roughness, n.h = 1)."""
    a = MIN_ROUGHNESS ** 2
    d_max = 1.0 / (math.pi * a * a)
    k = (MIN_ROUGHNESS + 1.0) ** 2 / 8.0
    v_max = 0.25 / (k * k)
    ct = d_max * v_max + 1.0 / math.pi
    s = 8192.0
    bp = (s + 8.0) / (8.0 * math.pi) + 1.0 / math.pi
    return ct if model == "pbr" else bp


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
        from .scene.environment import procedural_sky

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


def physical_bound(case: Case) -> float:
    s = case.settings
    model = s.get("lighting.model", "pbr")
    fmax = brdf_max(model)
    total = 0.0
    for l in case.scene.lights:
        peak = float(np.max(l.radiance))
        total += peak * fmax if l.kind == "directional" else peak / MIN_LIGHT_DIST2 * fmax
    emit = max((max(m.emissive) * m.emissive_strength for o in case.scene.objects for m in o.model.materials), default=0.0)
    env = 0.0
    if case.scene.environment is not None:
        e = case.scene.environment
        env = float(np.max(e.image if e.kind == "equirect" else np.max(e.faces))) * 2.0  # sky + reflection (F + diffuse <= 2)
    ambient = float(max(case.scene.ambient)) * 2.0
    return total + emit + env + ambient


@dataclass
class Finding:
    index: int
    kind: str
    problems: list
    stats: dict


def check(hdr: np.ndarray, bound: float) -> tuple[list, dict]:
    rgb = hdr[..., :3]
    problems = []
    nonfinite = int((~np.isfinite(rgb)).sum())
    if nonfinite:
        problems.append(f"{nonfinite} non-finite values")
    finite = np.where(np.isfinite(rgb), rgb, 0.0)
    neg = int((finite < 0).sum())
    if neg:
        problems.append(f"{neg} negative values (min {float(finite.min()):.3g})")
    limit = min(bound * 1.05 + 1e-6, HALF_MAX)
    over = int((finite > limit).sum())
    if over:
        problems.append(f"{over} values above the physical bound {limit:.3g} (max {float(finite.max()):.3g})")
    return problems, {"max": float(finite.max()) if finite.size else 0.0, "bound": bound}


def run_case(case: Case, gpu=None) -> Finding:
    from .renderer import Renderer

    r = Renderer(size=case.size, settings=case.settings, gpu=gpu, cache_dir=False)
    if case.noise is not None:
        r.passes["ssao"].set_noise(case.noise)
    hdr = r.render_hdr(case.scene)
    ldr = r.render(case.scene)
    problems, stats = check(hdr, physical_bound(case))
    if ldr.dtype != np.uint8 or ldr.shape[:2] != (case.size[1], case.size[0]):
        problems.append(f"LDR output has shape {ldr.shape} dtype {ldr.dtype}")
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
    return {"seed": seed, "cases": len(findings), "failures": len(failed), "seconds": round(time.perf_counter() - t0, 1),
            "by_kind": {k: {"cases": v[0], "failures": v[1]} for k, v in by_kind.items()},
            "failed": [{"case": f.index, "kind": f.kind, "problems": f.problems, "stats": f.stats} for f in failed]}


def cmd_stress(args) -> int:
    out_path = output.check_outputs([("--json", args.json, output.JSON)]).get("--json")
    from . import progress

    bar = progress.bar(1 if args.case is not None else args.cases, "stress cases", unit="case")
    try:
        report = run(args.seed, args.cases, args.case, log=progress.printer(bar), progress=lambda: bar.update(1))
    finally:
        bar.close()
    for k, v in sorted(report["by_kind"].items()):
        print(f"  {k:<22} {v['cases']:5d} cases  {v['failures']:3d} failures")
    print(f"{report['cases']} cases, {report['failures']} failures, {report['seconds']} s (seed {report['seed']})")
    if out_path is not None:
        print(f"wrote {output.write_json(out_path, report)}")
    return 1 if report["failures"] else 0


def add_parser(sub) -> None:
    p = sub.add_parser("stress", help="render randomised edge cases and check the HDR buffer for NaN/Inf, negative or impossible values")
    p.add_argument("--cases", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--case", type=int, default=None, help="run only this case index (reproduce a failure)")
    p.add_argument("--json", metavar="OUT")
    p.set_defaults(func=cmd_stress)
