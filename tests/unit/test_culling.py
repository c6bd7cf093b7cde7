"""Frustum planes, the original's is_on_frustum, and instanced culling vs brute force."""

import numpy as np
import pytest

from wgpu_cars.frame import drawlist
from wgpu_cars.scene import Camera, Material, Model
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.camera import Frustum, orthographic
from wgpu_cars.scene.scene import SceneObject, transform

UNIT = (np.array([-0.5, -0.5, -0.5]), np.array([0.5, 0.5, 0.5]))


def box_frustum():
    # ortho box x, y in [-10, 10], z in [-1, -21] (looking down -z); clip z in [0, 1]
    return Frustum.from_matrix(orthographic(-10, 10, -10, 10, 1, 21))


def test_box_inside_outside():
    f = box_frustum()
    assert f.is_on_frustum(UNIT, transform((0, 0, -5)))
    assert not f.is_on_frustum(UNIT, transform((0, 0, 5)))  # behind the near plane


@pytest.mark.parametrize("axis,limit", [(0, 10), (1, 10), (2, None)])
def test_straddling_each_plane(axis, limit):
    f = box_frustum()
    if axis == 2:
        # near plane at z = -1, far at z = -21
        for z, inside in ((-0.6, True), (-0.4, False), (-21.4, True), (-21.6, False)):
            assert f.is_on_frustum(UNIT, transform((0, 0, z))) is inside, z
        return
    for sign in (-1, 1):
        for off, inside in ((0.4, True), (0.6, False)):
            pos = [0.0, 0.0, -5.0]
            pos[axis] = sign * (limit + off)
            assert f.is_on_frustum(UNIT, transform(pos)) is inside, (axis, sign, off)


def test_perspective_frustum_reversed_z():
    cam = Camera(position=(0, 0, 0), target=(0, 0, -1), fov_y=90, near=0.5, far=50)
    vp = cam.projection(1.0) @ cam.view()
    f = Frustum.from_matrix(vp)
    assert f.is_on_frustum(UNIT, transform((0, 0, -10)))
    assert not f.is_on_frustum(UNIT, transform((0, 0, -60)))  # beyond far
    assert not f.is_on_frustum(UNIT, transform((20, 0, -10)))  # left of the 90 degree cone
    assert f.is_on_frustum(UNIT, transform((10.3, 0, -10)))  # straddles the right plane


def test_rotated_and_scaled_instances():
    f = box_frustum()
    # a long thin box rotated 45 degrees: its x extent is 4 cos 45 + 0.1 sin 45 = 2.90
    assert f.is_on_frustum(UNIT, transform((12.8, 0, -5), (0, 0, 45), (8.0, 0.2, 0.2)))
    assert not f.is_on_frustum(UNIT, transform((13.0, 0, -5), (0, 0, 45), (8.0, 0.2, 0.2)))
    # the same box unrotated would reach from 9 to 17 and be visible
    assert f.is_on_frustum(UNIT, transform((13.0, 0, -5), (0, 0, 0), (8.0, 0.2, 0.2)))
    # a mirrored (negative scale) instance is tested like any other
    assert f.is_on_frustum(UNIT, transform((0, 0, -5), (0, 0, 0), (-1.0, 1.0, 1.0)))


def test_visible_instances_match_brute_force():
    rng = np.random.default_rng(3)
    cam = Camera(position=(0, 5, 20), target=(0, 0, 0), fov_y=50, near=0.1, far=60)
    vp = cam.projection(16 / 9) @ cam.view()
    mats = np.array([transform(rng.uniform(-60, 60, 3), rng.uniform(0, 360, 3), rng.uniform(0.2, 3.0, 3)) for _ in range(3000)])
    model = Model.single("cone", P.cone(0.3, 1.0), Material())
    obj = SceneObject("cones", model, mats)
    # camera-relative culling, as the renderer does it
    rel_vp = cam.projection(16 / 9) @ cam.rotation()
    dl = drawlist.build([obj], cam.eye, Frustum.from_matrix(rel_vp))
    expected = drawlist.brute_force_visible(*model.aabb, mats, vp)
    assert 0 < expected < 3000
    assert dl.instances_drawn == expected
    assert dl.instances_culled == 3000 - expected
    assert len(dl.batches) == 1  # one draw per sub-mesh for the whole batch
    assert dl.draws == len(model.submeshes)


def test_camera_relative_matrices_keep_precision_far_from_origin():
    far = transform((1e5 + 0.25, 0.0, 0.0))
    rel = drawlist.relative_matrices(far[None], np.array([1e5, 0.0, 0.0]))
    packed = drawlist.pack_columns(rel)
    assert packed[0, 12] == pytest.approx(0.25, abs=1e-6)  # translation column survives float32


def test_look_at_straight_up_is_finite():
    cam = Camera(position=(0, 0, 0), target=(0, 10, 0))
    m = cam.rotation()
    assert np.all(np.isfinite(m))
    assert np.allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-9)


def test_mirrored_instances_are_a_batch_of_their_own():
    # a negative determinant turns the winding round on screen: those instances are drawn with the other front face
    model = Model.single("box", P.box((1, 1, 1)), Material())
    mats = np.stack([transform((0, 0, 0)), transform((2, 0, 0), scale=(-1, 1, 1)), transform((4, 0, 0)),
                     transform((6, 0, 0), (0, 90, 0), (1, -2, 1))])
    dl = drawlist.build([SceneObject("boxes", model, mats)], np.zeros(3), None)
    assert [(b.first_instance, b.instance_count, b.mirrored) for b in dl.batches] == [(0, 2, False), (2, 2, True)]
    got = dl.instances.reshape(-1, 4, 4).transpose(0, 2, 1)
    assert np.allclose(got, mats[[0, 2, 1, 3]])  # every instance once, the unmirrored ones first, each in its order
    assert dl.instances_drawn == 4 and dl.draws == 2 and dl.triangles == 4 * model.triangle_count
    plain = drawlist.build([SceneObject("boxes", model, mats[[0, 2]])], np.zeros(3), None)
    assert [b.mirrored for b in plain.batches] == [False]  # nothing mirrored: one batch, as before
