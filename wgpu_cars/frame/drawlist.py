"""Draw lists: frustum culling and instance selection, in vectorised numpy.

For every scene object (a model plus K instance transforms) the visible
instances are selected against a frustum, made camera-relative in float64,
and packed as float32 column-major matrices into one instance array. Each
object then becomes one ``draw_indexed`` per sub-mesh, whatever K is. The
same function serves the camera and every shadow view.

Instances whose transform mirrors (a negative determinant, such as a scale of -1 on one axis) turn every
triangle's winding on screen round, so they are a batch of their own (``Batch.mirrored``), which the
passes draw with the opposite front face: culling and ``front_facing`` then mean what they mean for
the other instances. Model files bake a mirroring node into the vertices and reverse the triangles, so
this is for the instance transforms of a scene.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import limits
from ..scene.camera import Frustum


@dataclass
class Batch:
    object_index: int
    model: object
    first_instance: int
    instance_count: int
    mirrored: bool = False  # the transforms have a negative determinant: draw with front_face "cw"
    indices: np.ndarray | None = None  # which of the object's instances these are, in draw order (int64; the data pass's ids)


@dataclass
class DrawList:
    instances: np.ndarray  # (N,16) float32, column-major camera-relative model matrices
    batches: list = field(default_factory=list)
    instances_total: int = 0
    instances_culled: int = 0
    triangles: int = 0

    @property
    def instances_drawn(self) -> int:
        return int(sum(b.instance_count for b in self.batches))

    @property
    def draws(self) -> int:
        return int(sum(len(b.model.submeshes) for b in self.batches if b.instance_count))

    def stats(self) -> dict:
        return {
            "draws": self.draws,
            "instances_drawn": self.instances_drawn,
            "instances_culled": int(self.instances_culled),
            "triangles_submitted": int(self.triangles),
        }


def relative_matrices(transforms: np.ndarray, origin: np.ndarray) -> np.ndarray:
    rel = np.array(transforms, dtype=np.float64, copy=True)
    rel[:, :3, 3] -= origin
    return rel


def pack_columns(mats: np.ndarray) -> np.ndarray:
    """(K,4,4) math-convention matrices -> (K,16) float32 in WGSL column order."""
    return np.ascontiguousarray(np.swapaxes(mats, 1, 2).reshape(len(mats), 16), dtype=np.float32)


def lod_levels(model, rel: np.ndarray, lod_scale: float) -> np.ndarray:
    """Per instance (camera-relative matrices ``rel``), the index into ``[model] + [m for _, m in model.lods]`` to draw:
    the pixels its bounding sphere spans, 2 r s lod_scale / d (r: the model box's half diagonal, s: the instance's largest
    axis scale, d: its centre's distance from the camera, at least r s), against each level's max_pixels.
    ``lod_scale``: render height / (2 tan(fov_y / 2)), pixels per metre at one metre."""
    lo, hi = (np.asarray(v, np.float64) for v in model.aabb)
    centre = (lo + hi) * 0.5
    radius = float(np.linalg.norm(hi - lo)) * 0.5
    c = rel[:, :3, :3] @ centre + rel[:, :3, 3]
    s = np.linalg.norm(rel[:, :3, :3], axis=1).max(axis=1)
    r = radius * s
    px = 2.0 * r * lod_scale / np.maximum(np.linalg.norm(c, axis=1), np.maximum(r, 1e-12))
    level = np.zeros(len(rel), np.int64)
    for k, (max_px, _) in enumerate(model.lods, 1):
        level[px <= max_px] = k
    return level


def build(objects, origin, frustum: Frustum | None, only_casters: bool = False, extra_planes=None,
          lod_scale: float | None = None) -> DrawList:
    """Select visible instances of ``objects`` against ``frustum`` (None: keep all).

    ``frustum`` is expressed in camera-relative coordinates (world minus
    ``origin``), like the matrices this returns. ``lod_scale`` (render height / (2 tan(fov_y / 2))): a model with
    :attr:`~wgpu_cars.scene.model.Model.lods` is drawn per instance at the level its size on screen picks
    (:func:`lod_levels`), one batch per level; None: always the full model (shadow views).
    """
    origin = np.asarray(origin, dtype=np.float64)
    chunks = []
    batches = []
    total = culled = tris = 0
    first = 0
    for i, obj in enumerate(objects):
        if only_casters and not obj.cast_shadows:
            continue
        k = len(obj.transforms)
        total += k
        rel = relative_matrices(obj.transforms, origin)
        kept = np.arange(k)
        if frustum is not None:
            lo, hi = obj.local_aabb  # a deformed part's posed box (skins, morph targets)
            mask = frustum.visible(lo, hi, rel)
            if extra_planes is not None:
                mask &= Frustum(extra_planes).visible(lo, hi, rel)
            rel = rel[mask]
            kept = kept[mask]
        n = len(rel)
        culled += k - n
        if n == 0:
            continue
        if lod_scale is not None and obj.model.lods:
            level = lod_levels(obj.model, rel, lod_scale)
            models = [obj.model] + [m for _, m in obj.model.lods]
            groups = [(models[lv], rel[level == lv], kept[level == lv]) for lv in range(len(models)) if (level == lv).any()]
        else:
            groups = [(obj.model, rel, kept)]
        for model, grel, gkept in groups:
            mirror = np.linalg.det(grel[:, :3, :3]) < 0.0
            parts = ((grel[~mirror], gkept[~mirror], False), (grel[mirror], gkept[mirror], True)) if mirror.any() \
                else ((grel, gkept, False),)
            for part, idx, mirrored in parts:
                if len(part):
                    chunks.append(pack_columns(part))
                    batches.append(Batch(i, model, first, len(part), mirrored, idx))
                    first += len(part)
            tris += len(grel) * model.triangle_count
    limits.MAX_TRIANGLES.check(tris, "scene", f"{'shadow casters' if only_casters else 'the view'}: instances x triangles",
                               "use fewer instances or simpler models")
    inst = np.concatenate(chunks) if chunks else np.zeros((0, 16), np.float32)
    return DrawList(inst, batches, total, culled, tris)


def brute_force_visible(lo, hi, matrices, vp) -> int:
    """Reference count for tests: an instance is outside when all 8 AABB corners are outside one plane."""
    planes = Frustum.from_matrix(vp).planes
    corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    count = 0
    for m in matrices:
        w = corners @ m.T  # (8,4)
        d = w[:, :3] @ planes[:, :3].T + planes[:, 3]  # (8,6)
        if not np.any(np.all(d < 0, axis=0)):
            count += 1
    return count
