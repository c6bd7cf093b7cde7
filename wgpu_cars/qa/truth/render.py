"""Render a :class:`~wgpu_cars.qa.truth.export.TruthScene` with Mitsuba, in passes, as two half-sample images.

:func:`render` is the entry point: it checks the disk cache (keyed by the exported scene's digest and the
sample budget), otherwise builds the Mitsuba scene (one triangle mesh holding every instance, the
per-vertex tangent frame, UV sets and colours as mesh attributes, a face attribute naming the
material), renders ``spp`` samples per pixel as ``2 x passes`` renders alternating between two halves
(a progress bar counts the passes), and returns a :class:`Truth`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ... import cache as disk
from ...errors import SettingsError
from .export import TruthScene

CHANNELS = ("R", "G", "B")  # then tracer.AOVS
CACHE_VERSION = 1


def cache_dir() -> Path:
    return disk.default_cache_dir().parent / "truth"


@dataclass
class Truth:
    """Two independent half-sample renders (H, W, C) of every channel, and what made them."""

    a: np.ndarray
    b: np.ndarray
    channels: tuple
    spp: int
    seconds: float
    variant: str
    digest: str
    cached: bool = False
    notes: list = field(default_factory=list)

    def channel(self, name: str, half: str | None = None) -> np.ndarray:
        src = {"a": self.a, "b": self.b}.get(half)
        i = self.channels.index(name)
        if src is None:
            return 0.5 * (self.a[..., i].astype(np.float32) + self.b[..., i].astype(np.float32))
        return src[..., i].astype(np.float32)

    def rgb(self, what: str = "full", half: str | None = None) -> np.ndarray:
        """(H, W, 3) radiance: ``full`` (path traced), ``direct``, ``ambient`` (environment only), ``gi`` (full - direct)."""
        if what == "gi":
            return self.rgb("full", half) - self.rgb("direct", half)
        names = ("R", "G", "B") if what == "full" else tuple(f"{what}.{c}" for c in "RGB")
        return np.stack([self.channel(n, half) for n in names], axis=-1)

    @property
    def hit(self) -> np.ndarray:
        return self.channel("hit")

    @property
    def normal(self) -> np.ndarray:
        n = np.stack([self.channel(c) for c in ("nx", "ny", "nz")], axis=-1)
        return n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)

    def noise(self, what: str = "full") -> dict:
        """The truth's own noise, from its halves: the standard error of the mean image, RMS over pixels, relative
        to the mean radiance (``rel_rmse``), and the same per pixel at the 99th percentile (``rel_p99``)."""
        a, b = self.rgb(what, "a"), self.rgb(what, "b")
        m = 0.5 * (a + b)
        se = 0.5 * np.abs(a - b)  # the standard error of the mean of two estimates, per pixel and channel
        mean = float(np.mean(m))
        lum = m @ np.array([0.2126, 0.7152, 0.0722])
        se_l = se @ np.array([0.2126, 0.7152, 0.0722])
        rel = se_l / np.maximum(lum, 1e-3 * max(float(lum.mean()), 1e-12))
        return {"rel_rmse": float(np.sqrt(np.mean(se ** 2)) / max(mean, 1e-12)), "rel_mean": float(np.mean(rel)),
                "rel_p99": float(np.percentile(rel, 99)), "mean_radiance": mean}


def _mesh(mi, dr, scalar: bool, ts: TruthScene):
    ms = ts.meshes
    pos = np.concatenate([m.positions for m in ms])
    nrm = np.concatenate([m.normals for m in ms])
    uv = np.concatenate([m.uvs for m in ms])
    base = np.cumsum([0] + [len(m.positions) for m in ms])[:-1]
    idx = np.concatenate([m.indices.astype(np.int64) + b for m, b in zip(ms, base)])
    extra = np.concatenate([np.concatenate([m.uvs1, m.handedness[:, None]], axis=1) for m in ms])
    col = np.concatenate([m.colors for m in ms])
    tan = np.concatenate([m.tangents for m in ms])
    fmat = np.concatenate([np.full(len(m.indices), m.material, np.float32) for m in ms])
    F = (lambda a: dr.scalar.ArrayXf(np.ascontiguousarray(a, np.float32).ravel())) if scalar else \
        (lambda a: mi.Float(np.ascontiguousarray(a, np.float32).ravel()))
    U = (lambda a: dr.scalar.ArrayXu(np.ascontiguousarray(a, np.uint32).ravel())) if scalar else \
        (lambda a: mi.UInt32(np.ascontiguousarray(a, np.uint32).ravel()))
    mesh = mi.Mesh("scene", len(pos), len(idx), has_vertex_normals=True, has_vertex_texcoords=True)
    p = mi.traverse(mesh)
    p["vertex_positions"] = F(pos)
    p["vertex_normals"] = F(nrm)
    p["vertex_texcoords"] = F(uv)
    p["faces"] = U(idx)
    p.update()
    mesh.add_attribute("vertex_extra", 3, F(extra))
    mesh.add_attribute("vertex_color", 3, F(col[:, :3]))
    mesh.add_attribute("vertex_alpha", 1, F(col[:, 3]))
    mesh.add_attribute("vertex_tangent", 3, F(tan))
    mesh.add_attribute("face_material", 1, F(fmat))
    return mesh


def build(ts: TruthScene, spp_per_pass: int, max_depth: int):
    """The Mitsuba scene (with its integrator set up) for ``ts``."""
    from . import tracer  # noqa: PLC0415  imports Mitsuba: only when a truth is rendered

    mi, dr = tracer.mi, tracer.dr
    d = {"type": "scene",
         "integrator": {"type": "wgpu_cars_truth", "max_depth": int(max_depth)},
         "sensor": {"type": "perspective", "fov": ts.fov_y, "fov_axis": "y", "near_clip": ts.near, "far_clip": ts.far,
                    "to_world": mi.ScalarTransform4f().look_at(origin=list(ts.eye), target=list(ts.target), up=list(ts.up)),
                    "film": {"type": "hdrfilm", "width": ts.width, "height": ts.height, "rfilter": {"type": "box"},
                             "pixel_format": "rgb", "sample_border": False},
                    "sampler": {"type": "independent", "sample_count": int(spp_per_pass)}}}
    if ts.meshes:
        d["geometry"] = _mesh(mi, dr, tracer.SCALAR, ts)
    scene = mi.load_dict(d)
    env_img = ts.env_image if ts.env_image is not None else np.broadcast_to(np.asarray(ts.ambient, np.float32), (4, 8, 3))
    integ = scene.integrator()
    mats = ts.materials
    if not mats:  # nothing to hit: one material keeps the (never taken) surface code well-formed
        from ...scene.material import Material  # noqa: PLC0415
        from .export import _material  # noqa: PLC0415

        mats = [_material(Material(), "blend")]
    integ.setup(ts, tracer.Materials(mats), tracer.Environment(env_img, ts.env_rotation), tracer.Lights(ts.lights))
    return scene, integ


def render(ts: TruthScene, spp: int = 64, spp_per_pass: int | None = None, max_depth: int = 4, use_cache: bool = True,
           progress=None, log=None) -> Truth:
    """The truth of ``ts`` with ``spp`` samples per pixel (two halves of spp / 2), from the cache when it holds it.

    ``progress``: a tqdm-like bar (``reset(total)``, ``update(n)``) counting the passes; ``max_depth``: path
    vertices (1 is the direct integral alone; ``full`` then equals ``direct``).
    """
    from . import backend  # noqa: PLC0415

    spp = int(spp)
    if spp < 2 or spp % 2:
        raise SettingsError(f"truth: spp must be even and at least 2 (two halves), got {spp}")
    if not 1 <= int(max_depth) <= 64:
        raise SettingsError(f"truth: max_depth must be in 1..64, got {max_depth}")
    _, _, variant = backend.load()
    half = spp // 2
    per = int(spp_per_pass or (8 if variant != "scalar_rgb" else 1))
    per = max(1, min(per, half))
    npass = -(-half // per)
    digest = ts.digest()
    key = f"truth-{digest}-{spp}-{max_depth}-v{CACHE_VERSION}"
    path = cache_dir() / f"{key}.npz"
    from . import tracer  # noqa: PLC0415

    channels = CHANNELS + tracer.AOVS
    shape = (ts.height, ts.width, len(channels))
    if use_cache:
        got = disk.load_entry(path, {"a": (shape, np.float16), "b": (shape, np.float16), "seconds": ((), np.float64)})
        if got is not None:
            return Truth(got["a"], got["b"], channels, spp, float(got["seconds"]), variant, digest, cached=True, notes=list(ts.notes))
    t0 = time.perf_counter()
    scene, _ = build(ts, per, max_depth)
    if progress is not None:
        progress.reset(total=2 * npass)
    acc = [np.zeros(shape, np.float64), np.zeros(shape, np.float64)]
    counts = [0, 0]
    for k in range(2 * npass):
        h = k % 2
        n = min(per, half - (k // 2) * per)
        img = np.asarray(tracer.mi.render(scene, spp=n, seed=k + 1), dtype=np.float64)
        acc[h] += img * n
        counts[h] += n
        if progress is not None:
            progress.update(1)
    a, b = (np.nan_to_num(acc[i] / counts[i]) for i in range(2))
    seconds = time.perf_counter() - t0
    a16 = np.clip(a, -65504, 65504).astype(np.float16)
    b16 = np.clip(b, -65504, 65504).astype(np.float16)
    if use_cache:
        folder = cache_dir()
        if disk.save_entry(path, {"a": a16, "b": b16, "seconds": np.float64(seconds)}):
            disk.prune(folder, keep=[path])
    return Truth(a16, b16, channels, spp, seconds, variant, digest, notes=list(ts.notes))
