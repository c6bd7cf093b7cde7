"""The forward-rendering peers: the same scene in pygfx, in pyrender and in wgpu-cars, timed in alternated rounds.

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

``bench --peer pyrender`` (``bench --peer all``: both peers) renders the same scene
with pyrender 0.1.45 (the ``pyrender`` extra): OpenGL through EGL on Mesa
(llvmpipe on a machine without a GPU; ``PYOPENGL_PLATFORM=egl`` unless set), a
forward renderer with a shadowed directional light and no image-based lighting,
so it is compared with wgpu-cars' ``high`` and with the sun and its shadow alone
(``sun+shadow``: no SSAO, bloom, IBL or sky). The same sphere (trimesh's
``uv_sphere(1.5, [160, 160])``, 101k triangles) and plane, the same materials,
ambient 0.3, the sun's direction and 2.5, the camera; the shadow flag
``SHADOWS_DIRECTIONAL``; a frame is ``OffscreenRenderer.render`` (colour and
depth read back to numpy). pyrender 0.1.45 pins PyOpenGL 3.1.0, which works here
through EGL; it uses ``numpy.infty``, which numpy 2 removed: the alias is put
back (``numpy.infty = numpy.inf``) before pyrender is imported, the only change.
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

    name = "pygfx"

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


class PyrenderPeer:
    """The peer scene in pyrender 0.1.45 (EGL), built from the same numbers as peer.toml, without the environment
    (pyrender has no image-based lighting and no sky)."""

    name = "pyrender"

    def __init__(self, size=(1280, 720)):
        import os  # noqa: PLC0415

        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # no display: an EGL context (Mesa llvmpipe without a GPU)
        if not hasattr(np, "infty"):
            np.infty = np.inf  # pyrender 0.1.45 still says numpy.infty, which numpy 2 removed
        import pyrender  # noqa: PLC0415  optional: pyrender (the pyrender extra)
        import trimesh  # noqa: PLC0415

        self.pyrender = pyrender
        scene = pyrender.Scene(ambient_light=(0.3, 0.3, 0.3), bg_color=(0.0, 0.0, 0.0, 1.0))
        sphere = trimesh.creation.uv_sphere(radius=1.5, count=[160, 160])  # 101,120 triangles (pygfx's 320 x 160: 102,400)
        mat = pyrender.MetallicRoughnessMaterial(baseColorFactor=(1.0, 1.0, 1.0, 1.0), metallicFactor=0.6, roughnessFactor=0.35)
        scene.add(pyrender.Mesh.from_trimesh(sphere, material=mat, smooth=True), pose=_translation(0.0, 1.5, 0.0))
        h = 6.0
        plane = trimesh.Trimesh(vertices=[[-h, 0, -h], [h, 0, -h], [h, 0, h], [-h, 0, h]], faces=[[0, 2, 1], [0, 3, 2]], process=False)
        ground = pyrender.MetallicRoughnessMaterial(baseColorFactor=(1.0, 1.0, 1.0, 1.0), metallicFactor=0.0, roughnessFactor=0.8)
        scene.add(pyrender.Mesh.from_trimesh(plane, material=ground, smooth=False))
        scene.add(pyrender.DirectionalLight(color=np.ones(3), intensity=2.5), pose=_look_at((4.0, 8.0, 5.0), (0.0, 0.0, 0.0)))
        scene.add(pyrender.PerspectiveCamera(yfov=math.radians(50.0), aspectRatio=size[0] / size[1]),
                  pose=_look_at((0.0, 3.5, 8.0), (0.0, 1.0, 0.0)))
        self.scene = scene
        self.triangles = int(len(sphere.faces) + len(plane.faces))
        self.renderer = pyrender.OffscreenRenderer(int(size[0]), int(size[1]))

    def frame(self) -> np.ndarray:
        color, _depth = self.renderer.render(self.scene, flags=self.pyrender.RenderFlags.SHADOWS_DIRECTIONAL)
        return color


def _translation(x, y, z) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def _look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """A camera/light pose (OpenGL: looking down its -Z) at ``eye`` towards ``target``."""
    eye, target, up = (np.asarray(v, np.float64) for v in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = r, u, -f, eye
    return m


PEERS = {"pygfx": ("pygfx", "peer", PygfxPeer), "pyrender": ("pyrender", "pyrender", PyrenderPeer)}


def available(peer: str = "pygfx") -> str | None:
    """None when the peer can be imported, else why not (one line)."""
    module, extra, _ = PEERS[peer]
    try:
        __import__(module)
    except ImportError as exc:
        return f"{peer} is not installed ({exc}); install the {extra} extra: pip install 'wgpu-cars[{extra}]'"
    return None


@dataclass
class PeerResult:
    config: str
    ours_ms: list = field(default_factory=list)
    peer_ms: dict = field(default_factory=dict)  # peer name -> its frames' ms

    @property
    def ours(self) -> float:
        return statistics.median(self.ours_ms)

    def peer(self, name: str) -> float:
        v = self.peer_ms.get(name)
        return statistics.median(v) if v else float("nan")

    def ratio(self, name: str) -> float:
        return self.ours / self.peer(name) if self.peer_ms.get(name) else float("nan")


# the configurations of the issues: the full frame (high), the defaults, the pygfx peer's feature set, low, and the
# pyrender peer's (a shadowed sun: no SSAO, bloom, IBL or sky)
CONFIGS = {
    "high": {"preset": "high"},
    "default": {},
    "shadows+ibl": {"ssao.enabled": False, "bloom.mode": "off"},
    "low": {"preset": "low"},
    "sun+shadow": {"ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False, "environment.visible": False},
}
# which configurations each peer is compared with
PEER_CONFIGS = {"pygfx": ("high", "default", "shadows+ibl", "low"), "pyrender": ("high", "sun+shadow")}


def run(size=(1280, 720), frames: int = 10, warmup: int = 3, rounds: int = 2, configs=None, log=print, peers=("pygfx",)) -> dict:
    """Alternated rounds of each peer and of each wgpu-cars configuration; medians of ``frames`` frames per round."""
    scene = load_scene(SCENE)
    why = {p: available(p) for p in peers}
    live = {p: PEERS[p][2](size) for p in peers if why[p] is None}
    configs = configs or list(dict.fromkeys(c for p in peers for c in PEER_CONFIGS[p]))
    renderers = {c: Renderer(size, settings=CONFIGS[c]) for c in configs}
    results = {c: PeerResult(c) for c in configs}
    for r in renderers.values():
        for _ in range(warmup):
            r.render(scene)
    for peer in live.values():
        for _ in range(warmup):
            peer.frame()
    for rnd in range(rounds):
        for c in configs:  # A B A B within each configuration's frames
            against = [p for p in live if c in PEER_CONFIGS[p]]
            for _ in range(frames):
                for name in against:
                    t0 = time.perf_counter()
                    live[name].frame()
                    results[c].peer_ms.setdefault(name, []).append((time.perf_counter() - t0) * 1e3)
                t0 = time.perf_counter()
                renderers[c].render(scene)
                results[c].ours_ms.append((time.perf_counter() - t0) * 1e3)
            res = results[c]
            vs = "   ".join(f"{n} {res.peer(n):7.1f} ms (ratio {res.ratio(n):5.2f})" for n in against)
            log(f"round {rnd + 1}: {c:<12} wgpu-cars {res.ours:7.1f} ms   {vs}")
    report = {"size": list(size), "frames": frames, "rounds": rounds,
              "peers": {p: why[p] or {"pygfx": "pygfx 0.17", "pyrender": "pyrender 0.1.45 (EGL)"}[p] for p in peers},
              "triangles_peer": {p: live[p].triangles for p in live},
              "configs": {c: {"wgpu_cars_ms": round(r.ours, 2), "wgpu_cars_all": [round(x, 2) for x in r.ours_ms],
                              **{f"{p}_ms": round(r.peer(p), 2) for p in r.peer_ms},
                              **{f"ratio_{p}": round(r.ratio(p), 3) for p in r.peer_ms},
                              **{f"{p}_all": [round(x, 2) for x in v] for p, v in r.peer_ms.items()}}
                          for c, r in results.items()},
              "passes": {c: {k: v.get("ms") for k, v in renderers[c].last_stats["passes"].items() if v.get("ran")} for c in configs}}
    for w in why.values():
        if w:
            log(f"note: {w}; wgpu-cars was timed without it")
    return report
