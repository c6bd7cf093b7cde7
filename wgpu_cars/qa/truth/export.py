"""A scene as the path tracer sees it: plain numpy data, exactly what the raster renderer draws, and its hash.

Nothing here imports Mitsuba: :func:`export` flattens a :class:`~wgpu_cars.scene.Scene` with its resolved
settings into a :class:`TruthScene` (world-space triangle meshes, one material table, the lights as the
lighting pass receives them, the environment as the IBL sees it, the camera), and
:meth:`TruthScene.digest` hashes all of it: the cache key of a truth render.

What is matched, and how (docs/truth.md has the whole list):

* **Camera**: position, target and the orthonormal up of :func:`~wgpu_cars.scene.camera.look_at_basis`
  (the same basis the raster's view matrix uses, also when looking along ``up``), vertical field of
  view, aspect = width / height of the render. Reversed-Z and the near/far planes only decide depth
  precision in the raster; the truth clips at ``near`` and ``far`` as its depth test does.
* **Meshes**: every instance of every object, baked into world space with the raster's own vertex
  stage (positions by the model matrix, normals by its inverse transpose, tangents by the matrix, the
  bitangent's handedness = the UV mapping's sign x the sign of the determinant); a mirrored instance
  (negative determinant) gets its triangles' winding reversed, so the front face is the one the
  raster draws with ``front_face=cw``.
* **Materials**: the :class:`~wgpu_cars.scene.material.Material` fields and maps as
  ``common/material.wgsl`` reads them: texture matrices (:meth:`Material.uv_matrix`), UV set, wrap
  modes, nearest or linear filtering, sRGB slots decoded to linear before filtering (the GPU's
  ``-srgb`` formats), single-channel maps read from R except a packed ARM map (R, G, B), vertex colours.
* **The glTF material extensions**: clear coat, sheen and specular colour as ``common/layers.wgsl`` layers them
  (their factors and maps in ``MaterialData.layers``); a transmissive material is its fallback coverage
  (``Material.fallback_opacity``, stochastic as the blended ones): the truth does not refract or tint what is
  behind it (a note says so), which is what the raster draws under ``transparency.mode=dither``.
* **Lights**: as ``frame/lights.py`` packs them: radiance = colour x intensity, 1 / range, cos(outer),
  1 / (cos(inner) - cos(outer)).
* **Environment**: the equirectangular image (a cubemap is resampled to one, see :func:`cube_to_equirect`)
  times ``environment.intensity``, rotated by ``environment.rotation``; without one, the constant
  ``ambient`` radiance (times ``lighting.ambient``) lights the scene and ``background`` is what a camera
  ray that misses sees, as in the raster.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field

import numpy as np

from ...errors import AssetError
from ...scene.camera import look_at_basis
from ...scene.color import srgb_to_linear
from ...scene.environment import direction_to_cube, equirect_directions
from ...scene.material import SRGB_SLOTS
from ...vocab import LAYER

FORMAT = 1  # bump when the meaning of any exported field changes: it is part of the cache key
TEX_SLOTS = ("base_color", "normal", "emissive", "ao", "roughness", "metallic", "specular")
# the extension maps of the layers the truth shades (transmission is its coverage: no map of its own)
LAYER_SLOTS = ("clearcoat", "clearcoat_roughness", "clearcoat_normal", "sheen_color", "sheen_roughness", "specular_color",
               "specular_weight")
ALPHA = {"opaque": 0, "mask": 1, "dither": 2, "blend": 2}  # blend and dither: stochastic coverage
CULL = {"back": 0, "front": 1, "none": 2}


@dataclass
class TexData:
    """One material map as the shader samples it: linear float texels, addressing and its UV mapping."""

    image: np.ndarray  # (H, W, 4) float32, linear (sRGB slots decoded); R, G, B, A
    wrap: tuple  # (wrap_u, wrap_v): "repeat" | "mirror-repeat" | "clamp-to-edge"
    linear: bool  # bilinear (True) or nearest (the sampler's mag filter; the truth reads the base level only)
    matrix: np.ndarray  # (2, 3) uv' = M @ (u, v, 1)
    texcoord: int  # 0 or 1


@dataclass
class MaterialData:
    name: str
    base_color: tuple
    emissive: tuple  # emissive x emissive_strength
    roughness: float
    metallic: float
    ao: float
    opacity: float
    alpha_mode: int  # ALPHA
    alpha_cutoff: float
    normal_scale: float
    occlusion_strength: float
    specular: float
    unlit: bool
    double_sided: bool
    packed_arm: bool  # AO, roughness, metallic from one map's R, G, B
    textures: dict = field(default_factory=dict)  # slot -> TexData
    # the clear coat, sheen and specular colour (layers.wgsl's inputs: clearcoat, clearcoat_roughness,
    # clearcoat_normal_scale, sheen_color, sheen_roughness, specular_color, specular_weight); None without any
    # (and then left out of the digest, so the cache keys of scenes without layers stay as they were)
    layers: dict | None = None


@dataclass
class MeshData:
    """One sub-mesh instance in world space (float32), with the per-vertex data the shading needs."""

    positions: np.ndarray  # (N, 3)
    normals: np.ndarray  # (N, 3) world normals, unit
    uvs: np.ndarray  # (N, 2) the first UV set, sampling space (v down)
    uvs1: np.ndarray  # (N, 2) the second UV set (the first where the mesh has none)
    tangents: np.ndarray  # (N, 3) world tangents (before the per-pixel Gram-Schmidt)
    handedness: np.ndarray  # (N,) +-1: the UV mapping's sign x the instance's determinant sign
    colors: np.ndarray  # (N, 4) linear RGBA vertex colour (white where the mesh has none)
    indices: np.ndarray  # (M, 3) uint32
    material: int  # index into TruthScene.materials
    cast_shadows: bool = True


@dataclass
class LightData:
    kind: str
    radiance: tuple
    position: tuple
    direction: tuple  # where the light travels
    inv_range: float
    cos_outer: float
    inv_cone: float
    cast_shadows: bool


@dataclass
class TruthScene:
    width: int
    height: int
    eye: tuple
    target: tuple
    up: tuple  # orthonormal, from look_at_basis
    fov_y: float
    near: float
    far: float
    meshes: list
    materials: list
    lights: list
    env_image: np.ndarray | None  # (H, W, 3) float32, times the intensity; None: constant ambient
    env_rotation: tuple  # (cos, sin) of environment.rotation
    ambient: tuple  # radiance that lights the scene when there is no environment
    background: tuple  # what a missed camera ray sees when there is no environment, or it is not shown
    multiscatter: bool
    cull: int  # CULL: which faces of single-sided materials are drawn
    ao_radius: float  # ssao.radius: the distance of the ray-traced ambient visibility
    sun: int  # index in lights of the shadowed sun (the raster's light 0 when it casts shadows), or -1
    notes: list = field(default_factory=list)  # what is not matched exactly in this scene
    env_visible: bool = True  # environment.visible: camera rays that miss see the environment (else the background)

    @property
    def triangles(self) -> int:
        return sum(len(m.indices) for m in self.meshes)

    def digest(self) -> str:
        """A hash of everything the truth depends on (the cache key, with the sample count)."""
        h = hashlib.sha256()

        def put(x):
            if isinstance(x, np.ndarray):
                a = np.ascontiguousarray(x)
                h.update(f"{a.dtype}{a.shape}".encode())
                h.update(a.tobytes())
            elif isinstance(x, (list, tuple)):
                h.update(f"[{len(x)}".encode())
                for y in x:
                    put(y)
            elif isinstance(x, dict):
                for k in sorted(x):
                    put(k)
                    put(x[k])
            elif hasattr(x, "__dataclass_fields__"):
                put(type(x).__name__)
                put({k: getattr(x, k) for k in x.__dataclass_fields__ if k != "notes" and not (k == "layers" and getattr(x, k) is None)})
            else:
                h.update(repr(x).encode())

        put(FORMAT)
        put(self)
        return h.hexdigest()[:32]


def _texture(mat, slot: str, ref, packed: bool) -> TexData:
    img = np.asarray(ref.image)
    if img.ndim == 2:
        img = img[:, :, None]
    if img.ndim != 3 or img.shape[2] < 1:
        raise AssetError(f"material {mat.name!r}: the {slot} map has shape {img.shape}, not (H, W, C)")
    c = img.shape[2]
    f = img.astype(np.float32) / (255.0 if img.dtype == np.uint8 else 1.0)
    if c == 1:
        rgba = np.concatenate([f, f, f, np.ones_like(f)], axis=2)
    elif c == 2:
        rgba = np.concatenate([f[..., :1]] * 3 + [f[..., 1:2]], axis=2)
    elif c == 3:
        rgba = np.concatenate([f, np.ones_like(f[..., :1])], axis=2)
    else:
        rgba = f[..., :4].copy()
    if slot in SRGB_SLOTS:
        rgba[..., :3] = srgb_to_linear(rgba[..., :3])
    s = ref.sampler
    return TexData(np.ascontiguousarray(rgba, dtype=np.float32), (s.wrap_u, s.wrap_v), s.mag_filter == "linear",
                   mat.uv_matrix(slot).astype(np.float64), int(ref.texcoord))


def _material(mat, transparency_mode: str) -> MaterialData:
    arm = [mat.textures.get(s) for s in ("ao", "roughness", "metallic")]
    packed = bool(all(arm) and [r.channel for r in arm] == [0, 1, 2] and len({r.key for r in arm}) == 1
                  and len({(r.texcoord, r.sampler, r.transform) for r in arm}) == 1)  # as gpu/uploads.py decides
    mode = mat.alpha_mode
    if mode == "blend" and transparency_mode == "dither":
        mode = "dither"
    on = mat.layers
    if on & LAYER["transmission"]:
        mode = "dither"  # its fallback coverage, stochastic (module docstring)
    textures = {slot: _texture(mat, slot, mat.textures[slot], packed) for slot in TEX_SLOTS if slot in mat.textures}
    layers = None
    if on & (LAYER["clearcoat"] | LAYER["sheen"] | LAYER["specular_color"]):
        layers = {"clearcoat": 0.0, "clearcoat_roughness": 0.0, "clearcoat_normal_scale": 1.0, "sheen_color": (0.0, 0.0, 0.0),
                  "sheen_roughness": 0.0, "specular_color": (1.0, 1.0, 1.0), "specular_weight": 1.0}
        if on & LAYER["clearcoat"]:
            c = mat.clearcoat
            layers.update(clearcoat=c.factor, clearcoat_roughness=c.roughness, clearcoat_normal_scale=c.normal_scale)
        if on & LAYER["sheen"]:
            layers.update(sheen_color=tuple(mat.sheen.color), sheen_roughness=mat.sheen.roughness)
        if on & LAYER["specular_color"]:
            layers.update(specular_color=tuple(mat.specular_color.color), specular_weight=mat.specular_color.factor)
        for slot in mat.layer_slots():
            if slot in LAYER_SLOTS:
                textures[slot] = _texture(mat, slot, mat.textures[slot], packed)
    return MaterialData(
        name=mat.name, base_color=tuple(mat.base_color), emissive=tuple(float(e) * mat.emissive_strength for e in mat.emissive),
        roughness=mat.roughness, metallic=mat.metallic, ao=mat.ao, opacity=mat.fallback_opacity, alpha_mode=ALPHA[mode],
        alpha_cutoff=mat.alpha_cutoff, normal_scale=mat.normal_scale, occlusion_strength=mat.occlusion_strength,
        specular=mat.specular, unlit=bool(mat.unlit), double_sided=bool(mat.double_sided), packed_arm=packed, textures=textures,
        layers=layers)


def _material_key(md: MaterialData) -> str:
    h = hashlib.sha1()
    h.update(repr([getattr(md, k) for k in md.__dataclass_fields__ if k not in ("textures", "name")]).encode())
    for slot in sorted(md.textures):
        t = md.textures[slot]
        h.update(f"{slot}{t.wrap}{t.linear}{t.texcoord}{t.image.shape}".encode())
        h.update(np.ascontiguousarray(t.matrix).tobytes())
        h.update(t.image.tobytes())
    return h.hexdigest()


def _instance(mesh, m: np.ndarray, material: int, cast: bool) -> MeshData:
    """The raster's vertex stage (common/material.wgsl surface_vertex) on the CPU, in float64."""
    m = np.asarray(m, dtype=np.float64)
    a = m[:3, :3]
    pos = mesh.positions.astype(np.float64) @ a.T + m[:3, 3]
    det = float(np.linalg.det(a))
    nm = np.linalg.inv(a).T if abs(det) > 1e-300 else np.eye(3)
    n = mesh.normals.astype(np.float64) @ nm.T
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(ln > 1e-12, n / np.maximum(ln, 1e-300), np.array([0.0, 1.0, 0.0]))
    t = mesh.tangents.astype(np.float64) @ a.T
    uv_sign = np.where(np.sum(np.cross(mesh.normals, mesh.tangents) * mesh.bitangents, axis=1) < 0.0, -1.0, 1.0)
    det_sign = -1.0 if det < 0.0 else 1.0
    idx = mesh.indices if det_sign > 0 else mesh.indices[:, ::-1]
    nv = len(pos)
    colors = mesh.colors if mesh.colors is not None else np.ones((nv, 4), np.float32)
    uvs1 = mesh.uvs1 if mesh.uvs1 is not None else mesh.uvs
    return MeshData(pos.astype(np.float32), n.astype(np.float32), np.ascontiguousarray(mesh.uvs, np.float32),
                    np.ascontiguousarray(uvs1, np.float32), t.astype(np.float32), (uv_sign * det_sign).astype(np.float32),
                    np.ascontiguousarray(colors, np.float32), np.ascontiguousarray(idx, np.uint32), material, cast)


def cube_to_equirect(faces: list, height: int | None = None) -> np.ndarray:
    """A cubemap (six (S,S,3) faces, +X -X +Y -Y +Z -Z) resampled to an equirectangular image, bilinear per face.

    The raster samples the cube itself; this resampling (at 4S x 2S texels) is the one place the truth's
    environment is not the raster's to the texel.
    """
    s = faces[0].shape[0]
    h = int(height or 2 * s)
    d = equirect_directions(h, 2 * h).reshape(-1, 3)
    face, u, v = direction_to_cube(d)
    out = np.zeros((len(d), 3), np.float32)
    for f in range(6):
        sel = face == f
        x = np.clip(u[sel] * s - 0.5, 0.0, s - 1.0)
        y = np.clip(v[sel] * s - 0.5, 0.0, s - 1.0)
        x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
        x1, y1 = np.minimum(x0 + 1, s - 1), np.minimum(y0 + 1, s - 1)
        fx, fy = (x - x0)[:, None], (y - y0)[:, None]
        img = faces[f]
        out[sel] = ((img[y0, x0] * (1 - fx) + img[y0, x1] * fx) * (1 - fy) + (img[y1, x0] * (1 - fx) + img[y1, x1] * fx) * fy)
    return out.reshape(h, 2 * h, 3)


def export(scene, settings, size, camera=None) -> TruthScene:
    """The :class:`TruthScene` of ``scene`` rendered at ``size`` (w, h) with the resolved ``settings`` (RenderSettings)."""
    w, h = int(size[0]), int(size[1])
    cam = camera or scene.camera or scene.frame_camera()
    _, up, _ = look_at_basis(cam.position, cam.target, cam.up)
    notes = []
    materials: list = []
    mat_index: dict = {}
    by_content: dict = {}
    meshes = []
    for obj in scene.objects:
        model = obj.model
        for sm in model.submeshes:
            if sm.mesh.triangle_count == 0:
                continue
            key = (id(model), sm.material)
            if key not in mat_index:
                md = _material(model.materials[sm.material], settings.transparency.mode)
                same = _material_key(md)  # identical materials share one entry: the tracer's dispatch stays small
                if same not in by_content:
                    by_content[same] = len(materials)
                    materials.append(md)
                mat_index[key] = by_content[same]
            for t in obj.transforms:
                meshes.append(_instance(sm.mesh, t, mat_index[key], obj.cast_shadows))
    lights = []
    for l in scene.lights:
        cos_outer = math.cos(math.radians(l.outer_angle))
        span = math.cos(math.radians(l.inner_angle)) - cos_outer
        lights.append(LightData(l.kind, tuple(float(x) for x in np.asarray(l.radiance)), tuple(l.position), tuple(l.direction),
                                1.0 / l.range if l.kind != "directional" else 0.0, cos_outer, 1.0 / span if span > 1e-6 else 1e6,
                                bool(l.cast_shadows)))
    # the sun of the per-pass comparison: the raster's light 0, the first directional light that casts shadows
    sun = next((i for i, l in enumerate(scene.lights) if l.kind == "directional" and l.cast_shadows), -1)
    env = scene.environment
    env_image = None
    if env is not None:
        if env.kind == "equirect":
            img = env.image
        else:
            img = cube_to_equirect(env.faces)
            notes.append("the cubemap environment is resampled to an equirectangular image (bilinear, 4S x 2S)")
        env_image = np.ascontiguousarray(np.asarray(img[..., :3], np.float32) * np.float32(settings.environment.intensity))
        if not settings.ibl.enabled:
            notes.append("ibl.enabled=false: the raster lights with the constant ambient, the truth with the environment")
    rot = math.radians(settings.environment.rotation)
    if settings.lighting.model != "pbr":
        notes.append(f"lighting.model={settings.lighting.model}: the truth shades with the PBR model only")
    if settings.transparency.mode == "blend" and any(o.model.materials[sm.material].layers & LAYER["transmission"]
                                                     for o in scene.objects for sm in o.model.submeshes):
        notes.append("transmissive materials: the raster refracts the frame behind them (transparency.mode=blend), the truth "
                     "takes them as their fallback coverage (untinted, unrefracted)")
    if settings.lighting.specular_aa:
        notes.append("lighting.specular_aa widens the raster's roughness; the truth uses the material's and supersamples instead")
    return TruthScene(
        width=w, height=h, eye=tuple(cam.position), target=tuple(cam.target), up=tuple(float(x) for x in up), fov_y=float(cam.fov_y),
        near=float(cam.near), far=float(cam.far), meshes=meshes, materials=materials, lights=lights, env_image=env_image,
        env_rotation=(math.cos(rot), math.sin(rot)),
        ambient=tuple(float(x) for x in np.asarray(scene.ambient, dtype=np.float64) * settings.lighting.ambient),
        background=tuple(float(x) for x in scene.background), multiscatter=bool(settings.ibl.multiscatter),
        cull=CULL[settings.culling.face], ao_radius=float(settings.ssao.radius), sun=sun, notes=notes,
        env_visible=bool(settings.environment.visible))
