"""IBL accuracy per N.V band: spheres rendered with image-based lighting only, against a Monte Carlo truth.

What is measured (issue 15): two rows of five spheres, gold (metal) and red
plastic (dielectric), roughness 0.1, 0.3, 0.5, 0.8 and 1.0, lit only by a
distant environment: the synthetic interior (:func:`wgpu_cars.scene.interior.
interior_room`, a dim room with small windows of luminance 20-50) or the
built-in procedural sky. The renderer runs with single scattering
(``ibl.multiscatter=false``), no SSAO, bloom, shadows, lights or specular AA,
and otherwise its settings (defaults unless told). The environment is turned
about +Y through ``views`` angles (``environment.rotation``), so each sphere
sees the room from several sides.

For every sphere pixel the G-buffer gives the normal, roughness, metallic and
base colour that the lighting pass shades with, and the pixel-centre ray gives
v; :func:`wgpu_cars.qa.reference.groundtruth.reflected_radiance` integrates the
reflected radiance of that very surface with Schlick-GGX Smith k = r^2 / 2 (the
split sum's own G: ``smith="schlick_ibl"``), single scattering. So the
difference is the error of the IBL approximations alone (split sum,
prefiltering, LUT, cube resolutions), not of the shape or the material.

Figures per sphere:

* ``bands``: sum of our luminance over sum of the truth's, for pixels with
  N.V in [0, 0.2), [0.2, 0.4), .. [0.8, 1]; ``mean``: the same over the
  sphere (the mean-radiance ratio);
* ``flip``: mean FLIP (LDR) over the sphere's pixels, both images tone-mapped
  with the exposure operator 1 - exp(-e L) and sRGB-encoded, black
  background, e = ln 2 / (median truth luminance over all spheres);
* ``noise``: the truth's relative standard error of each band's sum.

Pixels whose G-buffer normal faces away from the eye (n.v <= 0, a handful at
silhouettes) are left out of the statistics.

The truth costs seconds to minutes; it is cached under the user cache
directory (``wgpu-cars/groundtruth``), keyed by a hash of all its inputs.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import cache as disk
from ..gpu.textures import save_png
from ..renderer import Renderer
from ..scene import Camera, Material, Model, Scene
from ..scene import primitives as P
from ..scene.builtin import default_environment
from ..scene.color import srgb_to_linear
from ..scene.environment import Environment
from ..scene.interior import interior_room
from ..scene.scene import transform
from .reference import brdf as R
from .reference import groundtruth as GT
from .reference import ibl as RI
from .reference import tonemap as RT

ROUGHNESS = (0.1, 0.3, 0.5, 0.8, 1.0)
MATERIALS = (("gold", (1.0, 0.78, 0.34), 1.0), ("red plastic", (0.8, 0.1, 0.08), 0.0))
BANDS = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
BAND_NAMES = tuple(f"{a:.1f}-{b:.1f}" for a, b in zip(BANDS, BANDS[1:]))
TARGETS = {"mean": 0.03, "band": 0.10, "flip": 0.05}  # |ratio - 1| of each sphere's mean, of each band; mean FLIP
ENVIRONMENTS = ("interior", "sky")
# IBL only, single scattering; every other setting as given (the defaults unless told)
BASE = {"render_scale": 1.0, "aa": "none", "ssao.enabled": False, "bloom.mode": "off", "shadows.enabled": False,
        "lighting.specular_aa": False, "ibl.multiscatter": False}
TRUTH_VERSION = 3  # bump when reflected_radiance changes what it computes or how it samples
RADIUS = 0.45
CELL = 1.1  # world units between sphere centres


def environment(name: str):
    """The named measurement environment: ``interior`` (1024 x 512, seed 7) or ``sky`` (the default sky, 512 wide)."""
    if name == "interior":
        return interior_room(1024, seed=7)
    if name == "sky":
        return default_environment(512)
    raise ValueError(f"unknown environment {name!r}; valid: {', '.join(ENVIRONMENTS)}")


@dataclass
class Spheres:
    scene: object
    size: tuple
    centres: np.ndarray  # (10, 3)
    names: list
    albedo: np.ndarray  # (10, 3) linear
    roughness: np.ndarray
    metallic: np.ndarray


def sphere_scene(env, sphere_px: int) -> Spheres:
    """Ten spheres in two rows (gold, red plastic) by roughness, each about ``sphere_px`` pixels across."""
    mesh = P.sphere(RADIUS, 192, 96)
    sc = Scene(name="ibl-bands")
    sc.lights = []
    sc.environment = env
    centres, names, albedo, rough, metal = [], [], [], [], []
    for j, (label, col, m) in enumerate(MATERIALS):
        for i, r in enumerate(ROUGHNESS):
            c = ((i - (len(ROUGHNESS) - 1) / 2) * CELL, (0.5 - j) * CELL, 0.0)
            name = f"{label} r={r:g}"
            sc.add(name, Model.single(name, mesh, Material(name=name, base_color=(*col, 1.0), roughness=r, metallic=m)), transform(c))
            centres.append(c)
            names.append(name)
            albedo.append(col)
            rough.append(r)
            metal.append(m)
    dist = 12.0
    cell_px = max(4, round(sphere_px * CELL / (2 * RADIUS)))
    size = (cell_px * len(ROUGHNESS), cell_px * len(MATERIALS))
    fov_y = math.degrees(2 * math.atan(CELL * len(MATERIALS) / 2 / dist))
    sc.camera = Camera(position=(0.0, 0.0, dist), target=(0.0, 0.0, 0.0), fov_y=fov_y, near=1.0, far=40.0)
    return Spheres(sc, size, np.array(centres), names, np.array(albedo), np.array(rough), np.array(metal))


def pixel_rays(cam, size) -> np.ndarray:
    """(H, W, 3) unit directions of the rays through the pixel centres."""
    w, h = size
    inv = np.linalg.inv(cam.projection(w / h) @ cam.rotation())
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, np.full(xs.shape, 0.5), np.ones(xs.shape)], -1) @ inv.T
    d = ndc[..., :3] / ndc[..., 3:4]
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass
class Frame:
    """One render: our HDR and the G-buffer surface at the sphere pixels."""

    hdr: np.ndarray  # (H, W, 3)
    mask: np.ndarray  # (H, W) sphere pixels
    which: np.ndarray  # (H, W) sphere index, -1 elsewhere
    n: np.ndarray  # (P, 3) at mask pixels, row-major order
    v: np.ndarray
    albedo: np.ndarray
    roughness: np.ndarray
    metallic: np.ndarray


def render(sp: Spheres, settings: dict, rotation: float, gpu=None, cache_dir=False, renderer=None) -> Frame:
    """One view (``renderer``: this one, whose settings then stand for ``settings``; its resources stay readable)."""
    sp.scene.settings = {"environment.rotation": float(rotation)}
    r = renderer or Renderer(size=sp.size, settings={**settings, **BASE}, gpu=gpu, cache_dir=cache_dir)
    r.keep_resources = True
    hdr = r.render_hdr(sp.scene)[..., :3].astype(np.float64)
    depth = r.read_resource("depth")[..., 0]
    nrm = r.read_resource("gb_normal")[..., :3].astype(np.float64)
    alb = srgb_to_linear(r.read_resource("gb_albedo")[..., :3].astype(np.float64) / 255.0)
    arm = r.read_resource("gb_arm").astype(np.float64) / 255.0
    rays = pixel_rays(sp.scene.camera, sp.size)
    eye = np.asarray(sp.scene.camera.eye, np.float64)
    # which sphere a covered pixel shows: the exact sphere (slightly inflated) its ray meets first
    best = np.full(depth.shape, np.inf)
    which = np.full(depth.shape, -1)
    for k, c in enumerate(sp.centres):
        oc = eye - c
        b = rays @ oc
        disc = b * b - (oc @ oc - (RADIUS * 1.05) ** 2)
        t = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0.0)), np.inf)
        hit = (t > 0) & (t < best)
        best[hit] = t[hit]
        which[hit] = k
    mask = (depth > 0) & (which >= 0)
    which = np.where(mask, which, -1)
    n = nrm[mask]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return Frame(hdr, mask, which, n, -rays[mask], alb[mask], arm[mask][:, 1], arm[mask][:, 2])


def truth_cache_dir() -> Path:
    """Beside the IBL cache: ``wgpu-cars/groundtruth`` under the user cache directory."""
    return disk.default_cache_dir().parent / "groundtruth"


def truth(env, rotation: float, f: Frame, samples: int, seed: int, cache: Path | None | bool = None):
    """Ground truth (P, 3) and its standard error at the frame's sphere pixels, cached by its inputs.

    Entries are ``wgpu_cars.cache`` entries (format record, checksums, atomic writes): a bad one is recomputed.
    """
    h = hashlib.sha256(f"v{TRUTH_VERSION}:{env.content_hash}:{rotation}:{samples}:{seed}:schlick_ibl".encode())
    for a in (f.n, f.v, f.albedo, f.roughness, f.metallic):
        h.update(np.ascontiguousarray(a, np.float64).tobytes())
    path = None if cache is False else (Path(cache) if cache else truth_cache_dir()) / f"{h.hexdigest()[:32]}.npz"
    if path is not None:
        hit = disk.load_entry(path, {"L": (f.n.shape, "float64"), "se": (f.n.shape, "float64")})
        if hit is not None:
            return hit["L"], hit["se"], True
    sampler = GT.EnvironmentSampler(env.image, rotation_deg=rotation)
    L, se = GT.reflected_radiance(sampler, f.n, f.v, f.albedo, f.roughness, f.metallic, samples=samples, seed=seed, smith="schlick_ibl")
    if path is not None:
        disk.save_entry(path, {"L": L, "se": se})
    return L, se, False


def ideal_split_sum(env, rotation: float, f: Frame, width: int = 512) -> np.ndarray:
    """Our shading with exact maps: (P, 3) at the frame's sphere pixels, in numpy.

    The same split sum as ``common/ibl.wgsl`` (lookup direction, F0 A + B,
    diffuse term), but every map value integrated exactly over the
    environment's texels (box-filtered to ``width``) at the pixel's own
    direction and roughness, and A, B with 4096 samples at the pixel's own n.v:
    no cube resolution, mip interpolation, sampling or LUT error. Its
    difference from the truth is the split sum's own error with this lookup.
    """
    h0, w0 = env.image.shape[:2]
    k = max(1, w0 // width)
    img = env.image.astype(np.float64).reshape(h0 // k, k, w0 // k, k, 3).mean((1, 3))
    small = Environment("equirect", "ideal", image=img.astype(np.float32))
    c, s = math.cos(math.radians(rotation)), math.sin(math.radians(rotation))

    def rot(d):  # common/envmap.wgsl env_rotate
        return np.stack([c * d[:, 0] + s * d[:, 2], d[:, 1], -s * d[:, 0] + c * d[:, 2]], 1)

    nv = np.clip(np.sum(f.n * f.v, 1), R.MIN_N_DOT_V, 1.0)
    out = np.zeros_like(f.n)
    irr = RI.irradiance_brute_force(small, rot(f.n))
    for r in np.unique(f.roughness):
        sel = f.roughness == r
        rr = float(R.clamp_roughness(r))
        ab = RI.split_sum_ab(nv[sel], rr)
        f0 = R.f0_from(f.albedo[sel], f.metallic[sel])
        f0_a = (f0 @ GT.LUMA) * ab[:, 0]
        refl = 2 * nv[sel, None] * f.n[sel] - f.v[sel]
        t = RI.dominant_t(nv[sel], rr * rr, f0_a, ab[:, 1])[:, None]
        d = (1 - t) * refl + t * f.n[sel]
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        pre = RI.prefilter_brute_force(small, rot(d), rr)
        kd = (1 - f0) * RI.diffuse_fresnel(nv[sel])[:, None] * (1 - f.metallic[sel])[:, None]
        out[sel] = kd * f.albedo[sel] * irr[sel] + (f0 * ab[:, :1] + ab[:, 1:]) * pre
    return out


def _tone(img: np.ndarray, exposure: float) -> np.ndarray:
    return np.ascontiguousarray(RT.encode_srgb(RT.tonemap_exposure(np.maximum(img, 0.0) * exposure)).astype(np.float32))


def _frames_and_truth(env, sp, settings, views, samples, seed, gpu, cache, ibl_cache_dir):
    frames, truths, t_seconds, cached = [], [], 0.0, True
    for k in range(views):
        rot = 360.0 * k / views
        f = render(sp, settings, rot, gpu=gpu, cache_dir=ibl_cache_dir)
        t1 = time.perf_counter()
        L, se, hit = truth(env, rot, f, samples, seed + k, cache)
        t_seconds += time.perf_counter() - t1
        cached &= hit
        frames.append(f)
        truths.append((L, se))
    return frames, truths, t_seconds, cached


def band_stats(sp: Spheres, frames: list, tests: list, truths: list, env_name: str = "", images: Path | None = None) -> dict:
    """Per-sphere band ratios, worst band and FLIP of ``tests`` (P, 3 per frame) against ``truths`` ((L, se) per frame)."""
    import flip_evaluator as fe  # noqa: PLC0415  optional: flip_evaluator (the bench extra)

    luma = GT.LUMA
    all_truth = np.concatenate([L @ luma for L, _ in truths])
    exposure = math.log(2.0) / max(float(np.median(all_truth)), 1e-12)
    per = {name: {"ours": [], "truth": [], "var": [], "nv": [], "flip": []} for name in sp.names}
    flip_all = []
    for k, (f, ours, (L, se)) in enumerate(zip(frames, tests, truths)):
        truth_img = np.zeros_like(f.hdr)
        truth_img[f.mask] = L
        ours_img = np.zeros_like(f.hdr)
        ours_img[f.mask] = ours
        a, b = _tone(truth_img, exposure), _tone(ours_img, exposure)
        fmap, _, _ = fe.evaluate(a, b, "LDR", inputsRGB=True, applyMagma=False)
        fmap = np.asarray(fmap).reshape(f.mask.shape)
        flip_all.append(fmap[f.mask])
        if images is not None:
            images = Path(images)
            one = np.ones(a.shape[:2] + (1,), np.float32)
            save_png(images / f"{env_name}-view{k}-ours.png", np.concatenate([b, one], -1))
            save_png(images / f"{env_name}-view{k}-truth.png", np.concatenate([a, one], -1))
            save_png(images / f"{env_name}-view{k}-flip.png", np.concatenate([np.repeat(np.clip(fmap, 0, 1)[..., None], 3, -1), one], -1))
        which = f.which[f.mask]
        nv = np.sum(f.n * f.v, axis=1)
        for s, name in enumerate(sp.names):
            sel = (which == s) & (nv > 0)
            p = per[name]
            p["ours"].append(ours[sel] @ luma)
            p["truth"].append(L[sel] @ luma)
            p["var"].append((se[sel] @ luma) ** 2)
            p["nv"].append(nv[sel])
            p["flip"].append(fmap[f.mask][which == s])
    rows = []
    for s, name in enumerate(sp.names):
        p = {k: np.concatenate(v) for k, v in per[name].items()}
        band = np.clip(np.digitize(p["nv"], BANDS[1:-1]), 0, len(BANDS) - 2)
        bands, noise, counts = [], [], []
        for i in range(len(BANDS) - 1):
            sel = band == i
            t = p["truth"][sel].sum()
            bands.append(float(p["ours"][sel].sum() / t) if sel.any() and t > 0 else math.nan)
            noise.append(float(math.sqrt(p["var"][sel].sum()) / t) if sel.any() and t > 0 else math.nan)
            counts.append(int(sel.sum()))
        mean = float(p["ours"].sum() / p["truth"].sum())
        worst = max(range(len(bands)), key=lambda i: -1 if math.isnan(bands[i]) else abs(bands[i] - 1))
        rows.append({"sphere": name, "material": MATERIALS[s // len(ROUGHNESS)][0], "roughness": ROUGHNESS[s % len(ROUGHNESS)],
                     "mean": round(mean, 4), "bands": [round(b, 4) for b in bands], "worst_band": BAND_NAMES[worst],
                     "worst": round(bands[worst], 4), "flip": round(float(p["flip"].mean()), 4), "noise": [round(x, 4) for x in noise],
                     "pixels": counts})
    return {"exposure": round(exposure, 4), "rows": rows, "flip_mean": round(float(np.concatenate(flip_all).mean()), 4)}


def measure(env_name: str = "interior", settings: dict | None = None, sphere_px: int = 48, views: int = 4, samples: int = 512,
            seed: int = 1, gpu=None, cache: Path | None | bool = None, ibl_cache_dir=False, images: Path | None = None, env=None) -> dict:
    """The band table of one environment and one set of renderer settings (see the module docstring).

    ``images``: a folder for PNGs of ours, the truth and the FLIP map, per view.
    ``env``: an :class:`Environment` instead of the named one (``env_name`` then only labels it).
    """
    env = env if env is not None else environment(env_name)
    sp = sphere_scene(env, sphere_px)
    settings = dict(settings or {})
    t0 = time.perf_counter()
    frames, truths, t_seconds, cached = _frames_and_truth(env, sp, settings, views, samples, seed, gpu, cache, ibl_cache_dir)
    out = {"environment": env_name, "source": env.source, "settings": {**settings, **BASE}, "sphere_px": sphere_px, "size": list(sp.size),
           "views": views, "samples_per_strategy": samples, "truth_seconds": round(t_seconds, 1), "truth_cached": cached}
    out.update(band_stats(sp, frames, [f.hdr[f.mask] for f in frames], truths, env_name, images))
    out["seconds"] = round(time.perf_counter() - t0, 1)
    out["targets"] = check_targets(out)
    return out


def ideal(env_name: str = "interior", sphere_px: int = 32, views: int = 4, samples: int = 512, seed: int = 1, gpu=None,
          cache: Path | None | bool = None, env=None, width: int = 512) -> dict:
    """The band table of :func:`ideal_split_sum` (exact maps) against the truth: the split sum's inherent error."""
    env = env if env is not None else environment(env_name)
    sp = sphere_scene(env, sphere_px)
    frames, truths, _, _ = _frames_and_truth(env, sp, {}, views, samples, seed, gpu, cache, False)
    tests = [ideal_split_sum(env, 360.0 * k / views, f, width) for k, f in enumerate(frames)]
    out = {"environment": env_name, "source": env.source + f" [ideal split sum, exact maps from a {width}-wide environment]",
           "settings": {}, "sphere_px": sphere_px, "size": list(sp.size), "views": views, "samples_per_strategy": samples}
    out.update(band_stats(sp, frames, tests, truths))
    out["targets"] = check_targets(out)
    return out


def convergence(env_name: str = "interior", sphere_px: int = 48, views: int = 4, samples: int = 512, seed: int = 1, gpu=None,
                cache: Path | None | bool = None, env=None) -> dict:
    """The truth against itself: ``samples`` per strategy against twice as many (other seeds), in the band table's terms.

    Its band ratios say how far the truth is converged; its FLIP is the floor
    under the FLIP of any renderer measured against this truth (its noise).
    """
    env = env if env is not None else environment(env_name)
    sp = sphere_scene(env, sphere_px)
    frames, coarse, _, _ = _frames_and_truth(env, sp, {}, views, samples, seed, gpu, cache, False)
    _, fine, _, _ = _frames_and_truth(env, sp, {}, views, 2 * samples, seed + 1000, gpu, cache, False)
    out = {"environment": env_name, "source": env.source + f" [truth {samples} vs {2 * samples} samples]", "settings": {},
           "sphere_px": sphere_px, "size": list(sp.size), "views": views, "samples_per_strategy": samples}
    out.update(band_stats(sp, frames, [L for L, _ in coarse], fine))
    out["targets"] = check_targets(out)
    return out


def check_targets(res: dict) -> dict:
    """Which of issue 15's targets the measurement meets, with the offending spheres and bands."""
    mean_bad = [(r["sphere"], r["mean"]) for r in res["rows"] if abs(r["mean"] - 1) > TARGETS["mean"]]
    band_bad = [(r["sphere"], BAND_NAMES[i], b) for r in res["rows"] for i, b in enumerate(r["bands"])
                if not math.isnan(b) and abs(b - 1) > TARGETS["band"]]
    flip_bad = [(r["sphere"], r["flip"]) for r in res["rows"] if r["flip"] > TARGETS["flip"]]
    return {"mean_within_3pct": not mean_bad, "bands_within_10pct": not band_bad, "flip_mean_le_0.05": res["flip_mean"] <= TARGETS["flip"],
            "spheres_flip_le_0.05": not flip_bad, "mean_off": mean_bad, "bands_off": band_bad, "flip_off": flip_bad}


def format_table(res: dict) -> str:
    """The band table as text (ratios ours / truth; * marks a figure outside its target)."""
    def mark(x, tol):
        return f"{x:6.3f}{'*' if abs(x - 1) > tol else ' '}"

    head = (f"IBL against the single-scattering truth, {res['environment']} ({res['source']}): {res['views']} views, spheres "
            f"~{res['sphere_px']} px, {res['samples_per_strategy']} samples x 3 strategies per pixel, exposure {res['exposure']:g}")
    cols = "  ".join(f"{b:>7}" for b in BAND_NAMES)
    lines = [head, f"  {'sphere':<18} {'mean':>7}  {cols}   worst band       FLIP   truth noise (max band)"]
    for r in res["rows"]:
        bands = "  ".join(mark(b, TARGETS["band"]) if not math.isnan(b) else "    -  " for b in r["bands"])
        noise = max(x for x in r["noise"] if not math.isnan(x))
        lines.append(f"  {r['sphere']:<18} {mark(r['mean'], TARGETS['mean'])}  {bands}   {r['worst_band']} {r['worst']:6.3f}"
                     f"   {r['flip']:.4f}{'*' if r['flip'] > TARGETS['flip'] else ' '}  {noise:.4f}")
    t = res["targets"]
    lines.append(f"  mean FLIP {res['flip_mean']:.4f};  targets: means within 3 % {'met' if t['mean_within_3pct'] else 'NOT met'}, "
                 f"bands within 10 % {'met' if t['bands_within_10pct'] else 'NOT met'}, mean FLIP <= 0.05 "
                 f"{'met' if t['flip_mean_le_0.05'] else 'NOT met'} (every sphere: {'yes' if t['spheres_flip_le_0.05'] else 'no'})")
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m wgpu_cars.qa.ibl_accuracy``: print the band tables (the measurement command of docs/accuracy.md)."""
    p = argparse.ArgumentParser(prog="python -m wgpu_cars.qa.ibl_accuracy", description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=ENVIRONMENTS + ("both",), default="both")
    p.add_argument("--sphere-px", type=int, default=48)
    p.add_argument("--views", type=int, default=4)
    p.add_argument("--samples", type=int, default=512)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="renderer settings (the defaults otherwise)")
    p.add_argument("--images", metavar="DIR", help="write ours / truth / FLIP PNGs per view")
    p.add_argument("--json", metavar="OUT")
    p.add_argument("--no-cache", action="store_true", help="recompute the truth (no ground-truth disk cache)")
    p.add_argument("--convergence", action="store_true", help="also: the truth at --samples against twice as many (its noise floor)")
    p.add_argument("--ideal", action="store_true", help="also: the split sum with exact maps, in numpy (its inherent error)")
    a = p.parse_args(argv)
    settings = {}
    for kv in a.set:
        k, _, v = kv.partition("=")
        settings[k] = v
    out = []
    for name in (ENVIRONMENTS if a.env == "both" else (a.env,)):
        res = measure(name, settings, a.sphere_px, a.views, a.samples, a.seed, cache=False if a.no_cache else None,
                      images=Path(a.images) if a.images else None)
        print(format_table(res), flush=True)
        print(f"  ({res['seconds']} s; truth {res['truth_seconds']} s{', cached' if res['truth_cached'] else ''})\n", flush=True)
        out.append(res)
        if a.ideal:
            res = ideal(name, a.sphere_px, a.views, a.samples, a.seed, cache=False if a.no_cache else None)
            print(format_table(res) + "\n", flush=True)
            out.append(res)
        if a.convergence:
            conv = convergence(name, a.sphere_px, a.views, a.samples, a.seed, cache=False if a.no_cache else None)
            print(format_table(conv) + "\n", flush=True)
            out.append(conv)
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
