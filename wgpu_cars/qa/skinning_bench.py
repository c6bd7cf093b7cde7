"""``wgpu-cars bench --skinning``: what skins and morph targets cost, per vertex and per joint, and what they cost unused.

Scenes made here (no file): a vertical grid of ``side x side`` vertices skinned to a chain of ``joints`` joints
along it (each vertex on its two nearest joints, 4 influences, or 8 with ``eight``), posed by an animation that
bends every joint (so ``Scene.at`` samples and poses it each frame), optionally with ``targets`` morph targets;
against the same grid as a static mesh with the same transform. Each pair is timed in alternated rounds
(A B A B ...; the machine is shared, so the rounds are interleaved and the medians kept), and reports:

* per vertex: the G-buffer pass's GPU time (timestamp queries where the adapter has them), skinned (4 and 8
  influences, and with morph targets) and static, at the rest pose (identity joint matrices: the same pixels, so
  the difference is the vertex stage's), the grid small in the image, and the difference per vertex;
* per joint: a new pose every frame: the CPU time of ``Scene.at`` and the frame's wall time (pose + prepare +
  upload + record + submit + wait) against the static grid's, over the joint count;
* unused: a static scene (the built-in one) rendered with the deformation stage as it is against with it
  bypassed (its per-frame checks replaced by nothing), alternated: the frame-time difference, and the
  pipelines each way (the same set: no deformed program is made for a static scene).
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from .. import renderer as renderer_module
from ..app.common import load
from ..gpu.pipelines import CACHE
from ..renderer import Renderer
from ..scene import Camera, Light, Material, Model, Scene
from ..scene.animation import Animation, Channel, MorphTargets, Rig, RigPart, Sampler, Skin, SkinVertices, trs_matrices
from ..scene.mesh import MeshData
from ..scene.model import SubMesh

FAST = {"ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False, "shadows.enabled": False}


def grid_mesh(side: int, height: float) -> MeshData:
    """A vertical grid (XY, facing +Z) of side x side vertices, 1 wide and ``height`` tall."""
    u = np.linspace(0.0, 1.0, side)
    v = np.linspace(0.0, height, side)
    xx, yy = np.meshgrid(u, v)
    pos = np.stack([xx.ravel(), yy.ravel(), np.zeros(side * side)], axis=1)
    r, c = np.meshgrid(np.arange(side - 1), np.arange(side - 1), indexing="ij")
    a = (r * side + c).ravel()
    tri = np.concatenate([np.stack([a, a + 1, a + side + 1], 1), np.stack([a, a + side + 1, a + side], 1)])
    uv = np.stack([xx.ravel(), yy.ravel() / height], axis=1)
    return MeshData.build(pos, tri, np.tile([0.0, 0.0, 1.0], (len(pos), 1)), uv, uv_origin="top")


def chain_model(side: int, joints: int, eight: bool = False, targets: int = 0, seed: int = 1) -> tuple[Model, Model]:
    """(the skinned grid, the same grid static): ``joints`` joints 1 apart along +Y, each vertex on its two nearest
    joints; an animation over 1 s turns every joint by 20 degrees about Z; ``targets`` morph targets of random deltas."""
    mesh = grid_mesh(side, float(joints))
    n = joints + 1  # the joints, then the mesh node
    parents = np.array([-1] + list(range(joints - 1)) + [-1], np.int64)
    t = np.zeros((n, 3))
    t[1:joints, 1] = 1.0
    q = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    s = np.ones((n, 3))
    local = trs_matrices(t, q, s)
    world = np.repeat(np.eye(4)[None], n, axis=0)
    for i in range(n):
        world[i] = local[i] if parents[i] < 0 else world[parents[i]] @ local[i]
    y = mesh.positions[:, 1].astype(np.float64)
    j0 = np.clip(np.floor(y), 0, joints - 1).astype(np.int64)
    j1 = np.clip(j0 + 1, 0, joints - 1)
    w1 = np.clip(y - j0, 0.0, 1.0) * (j1 != j0)
    k = 8 if eight else 4
    jj = np.zeros((len(y), k), np.uint16)
    ww = np.zeros((len(y), k), np.float32)
    jj[:, 0], jj[:, 1 if not eight else 4] = j0, j1
    ww[:, 0], ww[:, 1 if not eight else 4] = 1.0 - w1, w1
    morph = None
    weights = {}
    if targets:
        rng = np.random.default_rng(seed)
        morph = MorphTargets(positions=(rng.uniform(-1, 1, (targets, len(y), 3)) * 1e-3).astype(np.float32),
                             normals=(rng.uniform(-1, 1, (targets, len(y), 3)) * 0.1).astype(np.float32), computed_tangents=True)
        weights[joints] = np.full(targets, 0.5 / targets)
    skin = Skin("chain", np.arange(joints), np.linalg.inv(world[:joints]), 0)
    turn = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, np.sin(np.radians(10.0)), np.cos(np.radians(10.0))]])
    anim = Animation("bend", [Channel(i, "rotation", Sampler([0.0, 1.0], turn)) for i in range(joints)])
    part = RigPart(joints, [0], [mesh], True, 0, [SkinVertices(jj, ww)], [morph])
    rig = Rig([f"j{i}" for i in range(joints)] + ["grid"], parents, np.arange(n), t, q, s, local, np.zeros(n, bool), weights,
              [anim], [skin], [part])
    mat = Material(base_color=(0.7, 0.7, 0.7, 1.0))
    skinned = Model(name=f"chain{joints}", submeshes=[SubMesh("grid", mesh, 0)], materials=[mat])
    skinned.rig = rig
    static = Model.single(f"static{side}", mesh, mat)
    return skinned, static


def _scene(model, joints: int, far: float = 1.0) -> Scene:
    """The grid seen from the front; ``far`` > 1 moves the camera back so it covers a small part of the image (fragments
    cost little; every vertex is still shaded)."""
    d = (joints * 1.6 + 2.0) * far
    cam = Camera(position=(0.5, joints * 0.5, d), target=(0.5, joints * 0.5, 0.0), fov_y=50.0, near=0.1, far=d + joints * 4.0 + 20.0)
    sc = Scene(camera=cam, lights=[Light("directional", intensity=2.0, direction=(-0.3, -1.0, -0.4))])
    sc.add("grid", model)
    return sc


def _frame(r: Renderer, scene: Scene, time_s: float | None) -> dict:
    t0 = time.perf_counter()
    posed = scene.at(time_s) if time_s is not None else scene
    t1 = time.perf_counter()
    r.render_texture(posed)
    r.timer.wait_idle()
    t2 = time.perf_counter()
    p = r.last_stats["passes"]
    return {"pose_ms": (t1 - t0) * 1e3, "frame_ms": (t2 - t0) * 1e3, "gbuffer_ms": p["gbuffer"]["ms"],
            "prepare_ms": r.last_stats["cpu_prepare_ms"]}


def _alternate(pairs: dict, rounds: int, frames: int, moving: bool = True) -> dict:
    """{name: (renderer, scene, time)} timed in ``rounds`` interleaved rounds of ``frames`` frames each: per name the
    median of every measure over all its frames (after one warm-up frame each). ``moving``: a new pose every frame
    (else the pose at the time given: at 0 s every joint matrix is the identity, so the image is the static mesh's)."""
    out = {k: [] for k in pairs}
    for r, sc, t in pairs.values():
        _frame(r, sc, t)
    for i in range(rounds):
        for k, (r, sc, t) in pairs.items():
            for f in range(frames):
                tt = None if t is None else (t + 0.37 * (i * frames + f)) % 1.0 if moving else t
                out[k].append(_frame(r, sc, tt))
    return {k: {m: round(statistics.median(x[m] for x in v), 3) for m in v[0]} for k, v in out.items()}


def run(size=(320, 180), sides=(64, 256), joint_counts=(2, 64, 1024), targets: int = 8, rounds: int = 3, frames: int = 3,
        log=print, gpu=None) -> dict:
    report: dict = {"size": list(size), "rounds": rounds, "frames_per_round": frames, "per_vertex": [], "per_joint": [], "unused": {}}
    r_skin = Renderer(size, FAST, gpu=gpu, cache_dir=False)
    r_static = Renderer(size, FAST, gpu=r_skin.gpu, cache_dir=False)
    report["timing"] = "gpu-timestamps" if r_skin.timer.gpu else "cpu-per-pass"
    for side in sides:
        joints = 8
        skinned, static = chain_model(side, joints)
        skinned8, _ = chain_model(side, joints, eight=True)
        morphed, _ = chain_model(side, joints, targets=targets)
        # the same shape (the rest pose: identity joint matrices, morph weights that move each vertex by under 1 mm) and the
        # same pixels: the difference is the vertex stage's
        pairs = {"static": (r_static, _scene(static, joints, 4.0), None), "skin4": (r_skin, _scene(skinned, joints, 4.0), 0.0),
                 "skin8": (r_skin, _scene(skinned8, joints, 4.0), 0.0),
                 f"skin4+morph{targets}": (r_skin, _scene(morphed, joints, 4.0), 0.0)}
        res = _alternate(pairs, rounds, frames, moving=False)
        v = side * side
        row = {"vertices": v, "joints": joints, **{f"{k}_{m}": x[m] for k, x in res.items() for m in ("gbuffer_ms", "frame_ms")}}
        for k in list(res)[1:]:
            row[f"{k}_gbuffer_ns_per_vertex"] = round((res[k]["gbuffer_ms"] - res["static"]["gbuffer_ms"]) * 1e6 / v, 2)
        report["per_vertex"].append(row)
        log(f"{v:>8,} vertices: G-buffer static {res['static']['gbuffer_ms']:.2f} ms, skin4 {res['skin4']['gbuffer_ms']:.2f}, "
            f"skin8 {res['skin8']['gbuffer_ms']:.2f}, skin4+morph{targets} {res[f'skin4+morph{targets}']['gbuffer_ms']:.2f} ms "
            f"({row['skin4_gbuffer_ns_per_vertex']:+.2f} / {row['skin8_gbuffer_ns_per_vertex']:+.2f} / "
            f"{row[f'skin4+morph{targets}_gbuffer_ns_per_vertex']:+.2f} ns a vertex)")
    side = 64
    for joints in joint_counts:
        skinned, static = chain_model(side, joints)
        res = _alternate({"static": (r_static, _scene(static, joints), None), "skin4": (r_skin, _scene(skinned, joints), 0.0)},
                         rounds, frames)
        sk, st = res["skin4"], res["static"]
        row = {"joints": joints, "vertices": side * side, "pose_ms": sk["pose_ms"], "prepare_ms": sk["prepare_ms"],
               "static_prepare_ms": st["prepare_ms"], "frame_ms": sk["frame_ms"], "static_frame_ms": st["frame_ms"],
               "gbuffer_ms": sk["gbuffer_ms"], "static_gbuffer_ms": st["gbuffer_ms"]}
        row["cpu_ms"] = round(row["pose_ms"] + row["prepare_ms"], 3)  # Scene.at, then prepare + upload (the joint matrices)
        report["per_joint"].append(row)
        log(f"{joints:>6} joints ({side * side:,} vertices, a new pose every frame): Scene.at {row['pose_ms']:.2f} ms, prepare + "
            f"upload {row['prepare_ms']:.2f} ms (static {row['static_prepare_ms']:.2f}), G-buffer {row['gbuffer_ms']:.2f} ms "
            f"(static {row['static_gbuffer_ms']:.2f})")
    pj = report["per_joint"]
    for lo, hi in zip(pj, pj[1:]):  # the marginal CPU cost of a joint: the slope between two joint counts
        hi["cpu_us_per_joint_from_previous"] = round((hi["cpu_ms"] - lo["cpu_ms"]) * 1e3 / (hi["joints"] - lo["joints"]), 2)
    report["unused"] = unused_cost(size, rounds, frames, gpu=r_skin.gpu, log=log)
    return report


def unused_cost(size, rounds: int, frames: int, gpu=None, log=print) -> dict:
    """The built-in static scene: the pipelines its first frame makes from an empty cache (none deformed), the CPU time of
    what the deformation stage does per static frame (``rest_scene`` and the upload's check, timed alone over many calls),
    and the frame time with the stage as it is against the same renderer with the stage bypassed (no rest pose, no
    deformation upload: what the renderer did before skins were drawn), in A B B A rounds."""
    scene = load(None)
    r = Renderer(size, {"ssao.enabled": False, "bloom.mode": "off"}, gpu=gpu, cache_dir=False)
    CACHE.clear()
    r.render_texture(scene)
    made = [k[1] for k in CACHE._pipelines]
    deformed = [p for p in made if dict(getattr(p, "flags", ())).get("DEFORMED") is True]
    frame = r.last_frame
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        renderer_module.rest_scene(scene)
        r.deforms.upload(frame)
    stage_us = (time.perf_counter() - t0) * 1e6 / n

    class _Bypassed:
        def upload(self, frame):
            return None

    real_rest, real_stage = renderer_module.rest_scene, r.deforms
    times = {"with_stage": [], "bypassed": []}
    try:
        for i in range(rounds):
            for name in (("with_stage", "bypassed") if i % 2 == 0 else ("bypassed", "with_stage")):
                on = name == "with_stage"
                renderer_module.rest_scene = real_rest if on else (lambda s: s)
                r.deforms = real_stage if on else _Bypassed()
                for _f in range(frames):
                    t0 = time.perf_counter()
                    r.render_texture(scene)
                    r.timer.wait_idle()
                    times[name].append((time.perf_counter() - t0) * 1e3)
    finally:
        renderer_module.rest_scene, r.deforms = real_rest, real_stage
    out = {"scene": "built-in", "objects": len(scene.objects), "stage_cpu_us_per_frame": round(stage_us, 2),
           "with_stage_ms": round(statistics.median(times["with_stage"]), 2), "bypassed_ms": round(statistics.median(times["bypassed"]), 2),
           "pipelines_first_frame": len(made), "deformed_pipelines": len(deformed), "deforms_this_frame": frame.deforms is not None}
    out["difference_ms"] = round(out["with_stage_ms"] - out["bypassed_ms"], 2)
    log(f"unused (built-in scene, {len(scene.objects)} objects, {size[0]}x{size[1]}): the stage's CPU work {stage_us:.1f} us a frame; "
        f"{out['with_stage_ms']} ms a frame with it, {out['bypassed_ms']} ms bypassed ({out['difference_ms']:+} ms, A B B A); "
        f"{out['pipelines_first_frame']} pipelines, {out['deformed_pipelines']} deformed")
    return out


def format_report(report: dict) -> str:
    lines = [f"skinning, {report['size'][0]}x{report['size'][1]}, {report['timing']}, medians of {report['rounds']} alternated rounds "
             f"x {report['frames_per_round']} frames"]
    for row in report["per_vertex"]:
        lines.append(f"  {row['vertices']:>8,} vertices, {row['joints']} joints: G-buffer static {row['static_gbuffer_ms']:.2f} ms, "
                     + ", ".join(f"{k} {row[f'{k}_gbuffer_ms']:.2f} ms ({row[f'{k}_gbuffer_ns_per_vertex']:+.2f} ns/vertex)"
                                 for k in ("skin4", "skin8") + tuple(x[:-len("_gbuffer_ms")] for x in row
                                                                     if x.startswith("skin4+morph") and x.endswith("_gbuffer_ms"))))
    for row in report["per_joint"]:
        slope = row.get("cpu_us_per_joint_from_previous")
        lines.append(f"  {row['joints']:>6} joints, a new pose every frame: Scene.at {row['pose_ms']:.2f} ms + prepare/upload "
                     f"{row['prepare_ms']:.2f} ms (static {row['static_prepare_ms']:.2f})"
                     + (f": {slope} us a joint more than the row above" if slope is not None else "")
                     + f"; G-buffer {row['gbuffer_ms']:.2f} ms (static {row['static_gbuffer_ms']:.2f})")
    u = report["unused"]
    lines.append(f"  unused ({u['objects']} objects): the stage's CPU work {u['stage_cpu_us_per_frame']} us a frame; frame "
                 f"{u['with_stage_ms']} ms with it vs {u['bypassed_ms']} ms bypassed ({u['difference_ms']:+} ms); its first frame makes "
                 f"{u['pipelines_first_frame']} pipelines, {u['deformed_pipelines']} of them deformed")
    return "\n".join(lines)
