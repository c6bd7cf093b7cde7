"""The forward-rendering peer: the same scene in pygfx and in wgpu-cars, timed in alternated rounds.

``wgpu-cars bench --peer`` renders ``assets/scenes/peer.toml`` with wgpu-cars
and, when pygfx is installed (the ``peer`` extra), the same scene with
pygfx 0.17: a 102k-triangle sphere (``sphere_geometry(1.5, 320, 160)``,
metalness 0.6, roughness 0.35) on a 12 x 12 plane (roughness 0.8), an
ambient light of 0.3, a shadow-casting directional light of 2.5 at (4, 8, 5)
with a 12 x 12 shadow camera and bias 0.002, and a 256^2 six-face gradient
cube as skybox and environment map; camera fov 50 at (0, 3.5, 8) looking at
(0, 1, 0). A frame is a render plus the read-back to numpy on both sides
(pygfx: ``canvas.draw()`` of an offscreen RenderCanvas, ``pixel_scale=1``,
``ppaa="none"``). Rounds alternate the renderers (A B A B ...), so slow
phases of a shared machine hit both; the report gives each side's median and
the ratio of medians per configuration.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path

import imageio.v3 as iio
import numpy as np
from rendercanvas.offscreen import RenderCanvas

from ..renderer import Renderer
from ..scene import load_scene

ASSETS = Path(__file__).resolve().parents[2] / "assets" / "scenes"
SCENE = ASSETS / "peer.toml"
FACES = ("px", "nx", "py", "ny", "pz", "nz")
FACE_SIZE = 256


def gradient_faces(size: int = FACE_SIZE) -> np.ndarray:
    """(6, size, size, 4) uint8 sRGB: the six faces (+X, -X, +Y, -Y, +Z, -Z) of a sky-to-ground gradient cube.

    Each side face runs from a pale blue top to a warm grey bottom, tinted per face so orientation
    errors show; +Y is the sky's top colour, -Y the ground's.
    """
    t = np.linspace(0.0, 1.0, size)[:, None, None]  # 0 at the top row
    top = np.array([0.55, 0.70, 0.95])
    bottom = np.array([0.30, 0.27, 0.24])
    tints = [(1.0, 0.95, 0.9), (0.9, 0.95, 1.0), None, None, (1.0, 1.0, 0.92), (0.92, 1.0, 1.0)]
    faces = []
    for tint in tints:
        if tint is None:
            continue
        c = (top * (1 - t) + bottom * t) * np.array(tint)
        faces.append(np.broadcast_to(c, (size, size, 3)))
    px, nx, pz, nz = faces
    py = np.broadcast_to(top, (size, size, 3))
    ny = np.broadcast_to(bottom, (size, size, 3))
    out = np.stack([px, nx, py, ny, pz, nz])
    rgba = np.concatenate([out, np.ones(out.shape[:3] + (1,))], axis=3)
    return np.clip(np.rint(rgba * 255.0), 0, 255).astype(np.uint8)


def write_faces(folder: Path = ASSETS / "peer") -> list[Path]:
    """Write the six faces as PNGs (the scene file's environment); returns their paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, face in zip(FACES, gradient_faces()):
        p = folder / f"{name}.png"
        iio.imwrite(p, face)
        paths.append(p)
    return paths


class PygfxPeer:
    """The peer scene in pygfx, built from the same numbers as peer.toml."""

    def __init__(self, size=(1280, 720)):
        import pygfx as gfx  # noqa: PLC0415  optional: pygfx (the peer extra)
        import pylinalg as la  # noqa: PLC0415  optional: pylinalg (comes with pygfx, the peer extra)
        self.canvas = RenderCanvas(size=tuple(size), pixel_ratio=1)
        self.renderer = gfx.WgpuRenderer(self.canvas, pixel_scale=1, ppaa="none")
        scene = gfx.Scene()
        faces = gradient_faces()
        env = gfx.Texture(faces, dim=2, size=(FACE_SIZE, FACE_SIZE, 6), generate_mipmaps=True)
        sphere = gfx.Mesh(gfx.sphere_geometry(1.5, 320, 160), gfx.MeshStandardMaterial(roughness=0.35, metalness=0.6, env_map=env))
        sphere.local.position = (0.0, 1.5, 0.0)
        sphere.cast_shadow = True
        sphere.receive_shadow = True
        plane = gfx.Mesh(gfx.plane_geometry(12, 12), gfx.MeshStandardMaterial(roughness=0.8, env_map=env))
        plane.local.rotation = la.quat_from_euler((-math.pi / 2, 0.0, 0.0))
        plane.receive_shadow = True
        light = gfx.DirectionalLight(intensity=2.5, cast_shadow=True)
        light.local.position = (4.0, 8.0, 5.0)
        light.shadow.camera.width = 12
        light.shadow.camera.height = 12
        light.shadow.bias = 0.002
        scene.add(sphere, plane, light, gfx.AmbientLight(intensity=0.3), gfx.Background(None, gfx.BackgroundSkyboxMaterial(map=env)))
        self.camera = gfx.PerspectiveCamera(50, size[0] / size[1])
        self.camera.local.position = (0.0, 3.5, 8.0)
        self.camera.look_at((0.0, 1.0, 0.0))
        self.scene = scene
        self.triangles = int(sphere.geometry.indices.data.shape[0] + plane.geometry.indices.data.shape[0])
        self.canvas.request_draw(lambda: self.renderer.render(self.scene, self.camera))

    def frame(self) -> np.ndarray:
        return np.asarray(self.canvas.draw())


def available() -> str | None:
    """None when pygfx can be imported, else why not (one line)."""
    try:
        import pygfx  # noqa: F401, PLC0415  optional: pygfx (the peer extra)
    except ImportError as exc:
        return f"pygfx is not installed ({exc}); install the peer extra: pip install 'wgpu-cars[peer]'"
    return None


@dataclass
class PeerResult:
    config: str
    ours_ms: list = field(default_factory=list)
    peer_ms: list = field(default_factory=list)

    @property
    def ours(self) -> float:
        return statistics.median(self.ours_ms)

    @property
    def peer(self) -> float:
        return statistics.median(self.peer_ms) if self.peer_ms else float("nan")

    @property
    def ratio(self) -> float:
        return self.ours / self.peer if self.peer_ms else float("nan")


# the configurations of the issue: the full frame (high), the defaults, and the peer's feature set
CONFIGS = {
    "high": {"preset": "high"},
    "default": {},
    "shadows+ibl": {"ssao.enabled": False, "bloom.mode": "off"},
    "low": {"preset": "low"},
}


def run(size=(1280, 720), frames: int = 10, warmup: int = 3, rounds: int = 2, configs=None, log=print) -> dict:
    """Alternated rounds of the peer and of each wgpu-cars configuration; medians of ``frames`` frames."""
    scene = load_scene(SCENE)
    why = available()
    peer = PygfxPeer(size) if why is None else None
    configs = configs or list(CONFIGS)
    renderers = {c: Renderer(size, settings=CONFIGS[c]) for c in configs}
    results = {c: PeerResult(c) for c in configs}
    for r in renderers.values():
        for _ in range(warmup):
            r.render(scene)
    for _ in range(warmup if peer else 0):
        peer.frame()
    for rnd in range(rounds):
        for c in configs:  # A B A B within each configuration's frames
            for _ in range(frames):
                if peer is not None:
                    t0 = time.perf_counter()
                    peer.frame()
                    results[c].peer_ms.append((time.perf_counter() - t0) * 1e3)
                t0 = time.perf_counter()
                renderers[c].render(scene)
                results[c].ours_ms.append((time.perf_counter() - t0) * 1e3)
            res = results[c]
            log(f"round {rnd + 1}: {c:<12} wgpu-cars {res.ours:7.1f} ms   pygfx {res.peer:7.1f} ms   ratio {res.ratio:5.2f}")
    report = {"size": list(size), "frames": frames, "rounds": rounds, "pygfx": why or "pygfx 0.17",
              "triangles_peer": peer.triangles if peer else None,
              "configs": {c: {"wgpu_cars_ms": round(r.ours, 2), "pygfx_ms": round(r.peer, 2), "ratio": round(r.ratio, 3),
                              "wgpu_cars_all": [round(x, 2) for x in r.ours_ms], "pygfx_all": [round(x, 2) for x in r.peer_ms]}
                          for c, r in results.items()},
              "passes": {c: {k: v.get("ms") for k, v in renderers[c].last_stats["passes"].items() if v.get("ran")} for c in configs}}
    if why:
        log(f"note: {why}; wgpu-cars was timed alone")
    return report
