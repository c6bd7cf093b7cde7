"""Light-frustum fitting and cascade splits, in numpy."""

import numpy as np
import pytest

from wgpu_cars.frame import shadows as geo
from wgpu_cars.scene import Camera
from wgpu_cars.scene.environment import direction_to_cube

rng = np.random.default_rng(5)


def random_boxes(n, spread=20.0):
    c = rng.uniform(-spread, spread, (n, 3))
    c[:, 1] = rng.uniform(0, 3, n)
    e = rng.uniform(0.1, 1.5, (n, 3))
    return c - e, c + e


def clip(vp, pts):
    h = np.c_[pts, np.ones(len(pts))] @ vp.T
    return h[:, :3] / h[:, 3:4]


def inside_box(ndc, eps=1e-9):
    return (np.abs(ndc[:, 0]) <= 1 + eps) & (np.abs(ndc[:, 1]) <= 1 + eps) & (ndc[:, 2] >= -eps) & (ndc[:, 2] <= 1 + eps)


def corners(lo, hi):
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def test_practical_splits_are_monotonic_and_cover_the_range():
    for lam in (0.0, 0.5, 0.75, 1.0):
        for n in (1, 2, 3, 4):
            s = geo.practical_splits(0.1, 200.0, n, lam)
            assert s[0] == 0.1 and s[-1] == 200.0
            assert np.all(np.diff(s) > 0)


def test_practical_splits_are_the_published_scheme():
    # Zhang et al. 2006 (parallel-split shadow maps; GPU Gems 3, ch. 10): C_i = lam C_log + (1 - lam) C_uni with
    # C_log = n (f / n)^(i / m) and C_uni = n + (f - n) i / m; shadows.split_lambda: 0 uniform .. 1 logarithmic
    assert geo.practical_splits(1.0, 100.0, 2, 1.0) == pytest.approx([1.0, 10.0, 100.0])
    assert geo.practical_splits(1.0, 100.0, 2, 0.0) == pytest.approx([1.0, 50.5, 100.0])
    assert geo.practical_splits(1.0, 1000.0, 3, 1.0) == pytest.approx([1.0, 10.0, 100.0, 1000.0])
    assert geo.practical_splits(1.0, 1000.0, 3, 0.75) == pytest.approx([1.0, 0.75 * 10 + 0.25 * 334, 0.75 * 100 + 0.25 * 667, 1000.0])
    # and fit_cascades cuts the view at those distances
    cam = Camera(position=(0, 5, 10), target=(0, 0, 0), fov_y=50, near=0.5, far=100)
    cascades = geo.fit_cascades((-0.3, -1.0, -0.2), cam, 1.5, random_boxes(10), 1024, 4, 0.9, 60.0)
    ends = [c.far for c in cascades]
    uni, log = 0.5 + 59.5 * np.arange(1, 5) / 4, 0.5 * 120.0 ** (np.arange(1, 5) / 4)
    assert ends == pytest.approx(0.9 * log + 0.1 * uni)


@pytest.mark.parametrize("direction", [(-0.4, -1.0, -0.3), (0.0, -1.0, 0.0), (1.0, -0.2, 0.0)])
def test_static_fit_contains_every_caster(direction):
    lo, hi = random_boxes(60)
    receiver = (np.array([-40, -0.1, -40.0]), np.array([40, 5, 40.0]))
    c = geo.fit_static(direction, (lo, hi), receiver, 2048)
    for a, b in zip(lo, hi):
        assert np.all(inside_box(clip(c.view_proj, corners(a, b))))


@pytest.mark.parametrize("count", [2, 3, 4])
def test_cascades_contain_view_points_and_their_casters(count):
    cam = Camera(position=(12, 6, 18), target=(0, 0, 0), fov_y=50, near=0.1, far=120)
    direction = np.array([-0.5, -1.0, -0.25])
    direction /= np.linalg.norm(direction)
    lo, hi = random_boxes(80, spread=60)
    cascades = geo.fit_cascades(direction, cam, 16 / 9, (lo, hi), 2048, count, 0.75, 80.0)
    assert len(cascades) == count
    assert np.all(np.diff([c.far for c in cascades]) > 0) and cascades[0].near == pytest.approx(0.1)
    # every point of the (shadowed part of the) view frustum is inside the cascade for its distance
    pts = geo.frustum_slice_corners(cam, 16 / 9, 0.1, 80.0)
    samples = [pts[i] + (pts[j] - pts[i]) * t for i in range(8) for j in range(8) for t in rng.uniform(0, 1, 5)]
    fwd = cam.forward()
    for p in samples:
        d = float(np.dot(p - cam.eye, fwd))
        c = next(c for c in cascades if c.near - 1e-9 <= d <= c.far + 1e-9)
        assert inside_box(clip(c.view_proj, p[None]))[0]
    # a caster between the light and a slice point is inside that cascade's box too (near plane pulled back)
    for c in cascades:
        for p in samples[:50]:
            blocker = p - direction * 15.0  # 15 m towards the light
            ndc = clip(c.view_proj, np.array([p, blocker]))
            if inside_box(ndc[:1])[0] and np.max(np.abs(ndc[1, :2])) <= 1:
                assert ndc[1, 2] >= -1e-9 or blocker[1] > hi[:, 1].max()  # only cut when above every caster


def test_cascades_are_texel_snapped_in_world_space():
    cam = Camera(position=(0, 5, 10), target=(0, 0, 0), fov_y=50, near=0.1, far=100)
    direction = (-0.3, -1.0, -0.2)
    boxes = random_boxes(10)
    a = geo.fit_cascades(direction, cam, 1.5, boxes, 1024, 2, 0.75, 50.0)
    cam2 = Camera(position=(0.013, 5, 10), target=(0.013, 0, 0), fov_y=50, near=0.1, far=100)  # move by ~1/4 texel
    b = geo.fit_cascades(direction, cam2, 1.5, boxes, 1024, 2, 0.75, 50.0)
    for ca, cb in zip(a, b):
        # the ortho box moved by whole texels only: a world point maps to texel centres that differ by integers
        p = np.array([[1.0, 0.0, 2.0]])
        ta = (clip(ca.view_proj, p)[0, :2] * 0.5 + 0.5) * 1024
        tb = (clip(cb.view_proj, p)[0, :2] * 0.5 + 0.5) * 1024
        assert np.allclose((ta - tb) - np.round(ta - tb), 0.0, atol=1e-6)


def test_cube_faces_match_the_cube_sampling_convention():
    pos = np.array([1.0, 2.0, 3.0])
    for face in range(6):
        vp = geo.cube_face_view_proj(pos, face, 0.1, 10.0)
        for s, t in ((0.2, 0.3), (0.8, 0.6), (0.5, 0.5)):
            # build a direction that the cube sampler maps to (face, s, t), check the face camera sees it there
            F, S, T = (np.array(v, float) for v in geo.CUBE_FACES[face])
            d = F + (2 * s - 1) * S + (2 * t - 1) * T
            f2, s2, t2 = direction_to_cube(d[None])
            assert f2[0] == face and s2[0] == pytest.approx(s) and t2[0] == pytest.approx(t)
            ndc = clip(vp, (pos + d * 2.0)[None])[0]
            assert ndc[0] * 0.5 + 0.5 == pytest.approx(s) and 0.5 - ndc[1] * 0.5 == pytest.approx(t)
            assert 0 <= ndc[2] <= 1
