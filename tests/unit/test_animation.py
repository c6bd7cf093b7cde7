"""Animation sampling, glTF rigs and posing, against values computed by hand from the glTF 2.0 specification.

The expected numbers come from the specification's formulas (Appendix C: STEP, LINEAR, the spherical
interpolation, the cubic Hermite spline with tangents scaled by the segment duration; "Skins": joint world x
inverse bind; "Morph Targets": A + sum W_m dA_m), written out in each test, not from the code under test.
Files are built by hand (tests/fixtures/gltf_builder.py). No GPU.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from fixtures.animated_gltf import hinge, morph_quad, quat_z, ry, rz, strip, tr
from fixtures.gltf_builder import Gltf

from wgpu_cars.errors import AssetError, AssetWarning, SettingsError
from wgpu_cars.frame import drawlist
from wgpu_cars.frame import shadows as shadow_setup
from wgpu_cars.scene import Camera, Frustum, Light, Scene
from wgpu_cars.scene.animation import MorphTargets, Sampler, clock, deform, rest_scene, sample, slerp
from wgpu_cars.scene.gltf import load_gltf
from wgpu_cars.scene.mesh import MeshData
from wgpu_cars.settings import RenderSettings


def rot_angle(q) -> float:
    """The rotation angle of a unit quaternion, degrees in [0, 180] (q and -q are the same rotation)."""
    return math.degrees(2 * math.acos(min(1.0, abs(float(q[3])))))


def load(g: Gltf, tmp_path, name="a.gltf"):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        model = load_gltf(g.write(tmp_path / name))
    return model, [str(w.message) for w in rec if issubclass(w.category, AssetWarning)]


# ------------------------------------------------------------------------------------------------ sampling


def test_step_holds_each_key_until_the_next_and_uses_a_key_at_its_time():
    s = Sampler([0.0, 1.0, 2.0], [[0, 0, 0], [1, 2, 3], [5, 5, 5]], "STEP")
    assert np.array_equal(sample(s, 0.5), [0, 0, 0])
    assert np.array_equal(sample(s, 1.0), [1, 2, 3])  # the key's own time: its value as it is
    assert np.array_equal(sample(s, 1.999), [1, 2, 3])
    assert np.array_equal(sample(s, 2.0), [5, 5, 5])


def test_linear_is_the_specs_lerp_and_clamps_outside_the_keys():
    # the spec's example: keys from t = 10: before them the first value, after them the last
    s = Sampler([10.0, 14.0], [[0.0, 4.0, -2.0], [8.0, 0.0, 2.0]], "LINEAR")
    assert np.allclose(sample(s, 11.0), 0.75 * np.array([0.0, 4.0, -2.0]) + 0.25 * np.array([8.0, 0.0, 2.0]))  # t = 1/4
    assert np.array_equal(sample(s, 0.0), [0.0, 4.0, -2.0])
    assert np.array_equal(sample(s, -3.0), [0.0, 4.0, -2.0])
    assert np.array_equal(sample(s, 99.0), [8.0, 0.0, 2.0])


def test_slerp_half_way_between_0_and_90_degrees_about_z_is_45():
    s = Sampler([0.0, 2.0], [quat_z(0), quat_z(90)], "LINEAR")
    q = sample(s, 1.0, rotation=True)
    assert np.allclose(q, [0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8)], atol=1e-12)
    q = sample(s, 0.5, rotation=True)  # a quarter of the way: 22.5 degrees (linear in angle, not in the components)
    assert rot_angle(q) == pytest.approx(22.5, abs=1e-9)


def test_slerp_takes_the_short_way_when_the_next_key_is_the_negated_quaternion():
    # -q1 is the same rotation as q1 (90 degrees); the spec's sign s makes the path the short one: 45 at half way.
    # Without the sign flip the path runs the long way (from 0 through 180 to 270 = -90): 135 degrees at half way.
    s = Sampler([0.0, 1.0], [quat_z(0), -quat_z(90)], "LINEAR")
    q = sample(s, 0.5, rotation=True)
    assert rot_angle(q) == pytest.approx(45.0, abs=1e-9)
    assert np.allclose(np.abs(q), np.abs(quat_z(45)), atol=1e-12)
    # the same with a pair far from the identity: 170 -> 200 degrees (= -160) about z is a 30 degree step
    s = Sampler([0.0, 1.0], [quat_z(170), quat_z(200)], "LINEAR")
    mid = sample(s, 0.5, rotation=True)
    assert np.allclose(np.abs(mid), np.abs(quat_z(185)), atol=1e-12)


def test_slerp_of_nearly_equal_quaternions_is_finite_and_unit():
    a = quat_z(10.0)
    b = quat_z(10.0 + 1e-9)
    q = slerp(a, b, 0.5)
    assert np.all(np.isfinite(q)) and np.linalg.norm(q) == pytest.approx(1.0)


def test_cubic_spline_is_the_specs_hermite_with_tangents_scaled_by_the_segment_duration():
    # keys at 1 s and 3 s (t_d = 2); each key: (in-tangent a_k, value v_k, out-tangent b_k)
    a0, v0, b0 = [9.0, 9.0, 9.0], [0.0, 1.0, 2.0], [1.0, 0.0, -1.0]
    a1, v1, b1 = [0.5, 2.0, 0.0], [1.0, 3.0, 0.0], [-9.0, -9.0, -9.0]  # a_1 (first in) and b_n (last out) are not used
    s = Sampler([1.0, 3.0], [[a0, v0, b0], [a1, v1, b1]], "CUBICSPLINE")
    # t_c = 2: t = 1/2; 2t^3 - 3t^2 + 1 = 1/2, t^3 - 2t^2 + t = 1/8, -2t^3 + 3t^2 = 1/2, t^3 - t^2 = -1/8
    # v = 1/2 v0 + 2 (1/8) b0 + 1/2 v1 + 2 (-1/8) a1
    assert np.allclose(sample(s, 2.0), [0.625, 1.5, 0.75], atol=1e-12)
    # t_c = 1.5: t = 1/4; the four basis values are 0.84375, 0.140625, 0.15625, -0.046875
    want = 0.84375 * np.array(v0) + 2 * 0.140625 * np.array(b0) + 0.15625 * np.array(v1) + 2 * -0.046875 * np.array(a1)
    assert np.allclose(sample(s, 1.5), want, atol=1e-12)
    assert np.array_equal(sample(s, 1.0), v0) and np.array_equal(sample(s, 3.0), v1)
    # tangents are derivatives per second: the curve leaves key 0 with slope b0 and arrives at key 1 with slope a1
    eps = 1e-6
    assert np.allclose((sample(s, 1.0 + eps) - sample(s, 1.0)) / eps, b0, atol=1e-4)
    assert np.allclose((sample(s, 3.0) - sample(s, 3.0 - eps)) / eps, a1, atol=1e-4)


def test_cubic_spline_rotations_are_normalised():
    z = np.zeros(4)
    s = Sampler([0.0, 1.0], [[z, quat_z(0), z], [z, quat_z(90), z]], "CUBICSPLINE")
    q = sample(s, 0.5, rotation=True)
    # zero tangents: h00 v0 + h01 v1 = (v0 + v1) / 2, normalised = 45 degrees
    assert np.linalg.norm(q) == pytest.approx(1.0) and rot_angle(q) == pytest.approx(45.0, abs=1e-9)


def test_repeated_key_times_and_one_key_give_finite_values():
    s = Sampler([0.0, 1.0, 1.0, 2.0], [[0.0], [1.0], [5.0], [6.0]], "LINEAR")
    assert sample(s, 1.0)[0] == 5.0  # the last key at that time
    assert sample(s, 0.5)[0] == 0.5 and sample(s, 1.5)[0] == 5.5
    one = Sampler([3.0], [[7.0]], "LINEAR")
    assert sample(one, 0.0)[0] == 7.0 and sample(one, 9.0)[0] == 7.0


def test_sampler_refuses_decreasing_times_and_short_cubic_output():
    with pytest.raises(ValueError, match="key times must increase: key 2"):
        Sampler([0.0, 2.0, 1.0], [[0.0], [1.0], [2.0]])
    with pytest.raises(ValueError, match="CUBICSPLINE needs 3 values per key"):
        Sampler([0.0, 1.0], [[0.0], [1.0]], "CUBICSPLINE")


def test_clock_clamps_or_loops_and_refuses_non_finite_times():
    assert clock(2.5, 2.0) == 2.0 and clock(-1.0, 2.0) == 0.0 and clock(0.7, 2.0) == 0.7
    assert clock(2.5, 2.0, loop=True) == pytest.approx(0.5) and clock(-0.5, 2.0, loop=True) == pytest.approx(1.5)
    assert clock(4.0, 2.0, loop=True) == 0.0
    assert clock(3.0, 0.0, loop=True) == 0.0  # a zero-length animation: its one pose
    for bad in (float("nan"), float("inf")):
        with pytest.raises(SettingsError, match="expected a finite number of seconds"):
            clock(bad, 1.0)


# ------------------------------------------------------------------------------------------------ files


def test_pose_world_matrix_is_parent_times_child_with_the_sampled_rotation(tmp_path):
    g = Gltf()
    root, child = hinge(g)
    model, warned = load(g, tmp_path)
    assert warned == [] and model.warnings == []
    rig = model.rig
    assert rig.parents[child] == root and list(rig.order) == [root, child]
    pose = rig.pose(0, 1.0)  # half way: 45 degrees about the child's Z
    want = tr(2, 0, 0) @ ry(90) @ tr(0, 1, 0) @ rz(45)
    assert np.allclose(pose.world[child], want, atol=1e-12)
    assert np.allclose(rig.pose(None, 0.0).world[child], tr(2, 0, 0) @ ry(90) @ tr(0, 1, 0), atol=1e-12)  # rest: no rotation


def test_scene_at_moves_the_animated_part_and_leaves_the_scene_as_it_was(tmp_path):
    g = Gltf()
    base = g.quad()  # a static quad at the origin (its own node, not animated)
    root, child = hinge(g)
    model, _ = load(g, tmp_path)
    sc = Scene()
    obj = sc.add("thing", model, tr(0, 0, 10))
    before = obj.transforms.copy()
    posed = sc.at(1.0)
    assert [o.name for o in posed.objects] == ["thing", "thing/lid"]
    static, lid = posed.objects
    assert static.model.triangle_count == 2 and lid.model.triangle_count == 2
    # every vertex of the lid where the node matrices put it: object x root x child(t) x local vertex
    local = lid.model.submeshes[0].mesh.positions.astype(np.float64)
    assert np.allclose(local, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    m = lid.transforms[0]
    world = local @ m[:3, :3].T + m[:3, 3]
    want = (np.c_[local, np.ones(4)] @ (tr(0, 0, 10) @ tr(2, 0, 0) @ ry(90) @ tr(0, 1, 0) @ rz(45)).T)[:, :3]
    assert np.allclose(world, want, atol=1e-9)
    assert np.allclose(static.transforms, before)  # the static part: where the object is
    assert sc.objects == [obj] and np.array_equal(obj.transforms, before)  # the scene itself is not changed
    # the same part models every time: uploaded once
    again = sc.at(0.3)
    assert again.objects[0].model is static.model and again.objects[1].model is lid.model
    assert posed.camera is not None and posed.camera == sc.at(1.9).camera  # a sequence keeps one camera
    assert base == 0


def test_a_mesh_under_an_animated_ancestor_moves_with_it(tmp_path):
    g = Gltf()
    quad = g.mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, 1, 2], NORMAL=[[0, 0, 1]] * 3)
    leaf = g.node(root=False, mesh=quad, translation=[0.0, 0.0, 1.0])
    arm = g.node(root=False, children=[leaf])
    g.node(children=[arm])
    g.animate(arm, "translation", [0.0, 1.0], [[0, 0, 0], [4, 0, 0]])
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("m", model)
    posed = sc.at(0.5)
    assert len(posed.objects) == 1  # no static part: the only mesh moves
    assert np.allclose(posed.objects[0].transforms[0][:3, 3], [2.0, 0.0, 1.0])


def test_animations_chosen_by_name_or_index_loop_or_clamp(tmp_path):
    g = Gltf()
    root, child = hinge(g, name="open")
    g.animate(child, "translation", [0.0, 4.0], [[0, 1, 0], [0, 1, 8]], animation="slide")
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("m", model)
    assert sc.animations == [("open", 2.0), ("slide", 4.0)]

    def lid_t(posed):
        return posed.objects[-1].transforms[0]

    default = lid_t(sc.at(1.0))
    assert np.allclose(default, lid_t(sc.at(1.0, "open"))) and np.allclose(default, lid_t(sc.at(1.0, 0)))
    slide = lid_t(sc.at(1.0, "slide"))
    assert np.allclose(slide, tr(2, 0, 0) @ ry(90) @ tr(0, 1, 2), atol=1e-12)  # 1/4 of the way to z = 8, no rotation
    assert np.allclose(slide, lid_t(sc.at(1.0, "1")))  # an index given as digits (the command line's --animation 1)
    assert np.allclose(lid_t(sc.at(5.0, "slide")), tr(2, 0, 0) @ ry(90) @ tr(0, 1, 8), atol=1e-12)  # held at its end
    assert np.allclose(lid_t(sc.at(5.0, "slide", loop=True)), slide, atol=1e-12)  # 5 s mod 4 s = 1 s
    with pytest.raises(SettingsError, match=r"animation 'walk': no model of scene 'scene' has it; its animations: 'open' \(2 s\), "
                                            r"'slide' \(4 s\)"):
        sc.at(0.0, "walk")
    with pytest.raises(SettingsError, match="finite"):
        sc.at(float("nan"))


def test_a_scene_without_animation_is_returned_as_it_is(tmp_path):
    g = Gltf()
    g.quad()
    model, _ = load(g, tmp_path)
    assert model.rig is None
    sc = Scene()
    sc.add("q", model)
    assert sc.at(3.0) is sc


# ------------------------------------------------------------------------------------------------ skins


def test_skinned_strip_bent_90_degrees_by_one_joint_lands_where_the_joint_matrices_put_it(tmp_path):
    g = Gltf()
    j0, j1, pos = strip(g)
    g.animate(j1, "rotation", [0.0, 1.0], [quat_z(0), quat_z(90)])
    model, warned = load(g, tmp_path)
    sc = Scene()
    sc.add("s", model)
    obj = sc.at(1.0).objects[0]  # the skinned part (the file has no other mesh)
    d = obj.deform
    # joint 1: T(0,1,0) Rz(90) times its inverse bind T(0,-1,0): a quarter turn about (0, 1, 0)
    assert np.allclose(d.joint_matrices[1], tr(0, 1, 0) @ rz(90) @ tr(0, -1, 0), atol=1e-12)
    assert np.allclose(d.joint_matrices[0], np.eye(4))
    p, n, t = d.meshes(obj.model)[0]
    # by hand: y = 0 on joint 0 stays; y = 2 on joint 1: T(0,1,0) Rz90 (x, 1, 0) = (-1, 1 + x, 0);
    # y = 1 half and half: ((x, 1, 0) + (0, 1 + x, 0)) / 2
    want = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0.5, 1.5, 0], [-1, 1, 0], [-1, 2, 0]])
    assert np.allclose(p, want, atol=1e-6)
    assert np.allclose(n, [[0, 0, 1]] * 6, atol=1e-6)  # a turn about z keeps +z normals
    assert np.allclose(t[4:], [[0, 1, 0]] * 2, atol=1e-6)  # the tangent (+x) turned a quarter: +y
    # drawn by the GPU: no warning; the part's box is the union of each joint matrix times the box of the vertices it
    # moves: joint 0 keeps [0,1]x[0,1], joint 1 turns [0,1]x[1,2] about (0, 1) into [-1,0]x[1,2]
    assert warned == []
    lo, hi = d.aabb
    assert np.allclose(lo, [-1, 0, 0]) and np.allclose(hi, [1, 2, 0])
    assert np.all(p >= lo - 1e-9) and np.all(p <= hi + 1e-9)


def test_a_skinned_part_is_placed_by_the_object_alone_not_by_its_mesh_node(tmp_path):
    """The spec ignores a skinned mesh node's own transform: the joints place the vertices (model space)."""
    g = Gltf()
    j0, j1, pos = strip(g)
    mesh_node = len(g.json["nodes"]) - 1
    g.json["nodes"][mesh_node]["translation"] = [5.0, 0.0, 0.0]  # must not move the skinned strip
    g.animate(j1, "rotation", [0.0, 1.0], [quat_z(0), quat_z(90)])
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("s", model, tr(0, 0, 3))
    obj = sc.at(1.0).objects[0]
    assert np.allclose(obj.transforms[0], tr(0, 0, 3))  # the object's transform, without the mesh node's (5, 0, 0)
    lo, hi = obj.world_aabbs()
    assert np.allclose(lo[0], [-1, 0, 3]) and np.allclose(hi[0], [1, 2, 3])  # the posed box, placed


def test_a_scene_without_a_time_draws_skins_and_morph_targets_at_their_rest_pose(tmp_path):
    g = Gltf()
    j0, j1, pos = strip(g)
    g.json["nodes"][j1]["rotation"] = list(quat_z(90))  # the skeleton's rest is bent: not the bind pose
    node, qpos, d_pos, _ = morph_quad(g, mesh_weights=[0.5, 0.0])
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("m", model)
    rest = rest_scene(sc)
    assert rest is not sc and rest_scene(sc).objects == rest.objects  # made once: the same objects every frame
    skinned = next(o for o in rest.objects if o.deform is not None and o.deform.skinned)
    morphed = next(o for o in rest.objects if o.deform is not None and o.deform.morphed)
    assert np.allclose(skinned.deform.meshes(skinned.model)[0][0][4:], [[-1, 1, 0], [-1, 2, 0]], atol=1e-6)
    assert np.allclose(morphed.deform.meshes(morphed.model)[0][0], qpos + 0.5 * d_pos)
    lo, hi = morphed.deform.aabb  # the base box grown by the weighted deltas: z up to 0.5 x 2
    assert np.allclose(lo, [0, 0, 0]) and np.allclose(hi, [1, 1, 1])
    g2 = Gltf()
    g2.quad()
    plain, _ = load(g2, tmp_path, "b.gltf")
    sc2 = Scene()
    sc2.add("q", plain)
    assert rest_scene(sc2) is sc2  # nothing to deform: the scene itself


def test_a_bending_skin_redraws_the_shadow_maps_and_a_held_one_keeps_them(tmp_path):
    g = Gltf()
    j0, j1, pos = strip(g)
    g.animate(j1, "rotation", [0.0, 1.0], [quat_z(0), quat_z(90)])
    model, _ = load(g, tmp_path)
    sun = Light("directional", direction=(-0.3, -1.0, -0.2), cast_shadows=True)
    sc = Scene(lights=[sun], camera=Camera(position=(3, 2, 6), target=(0, 1, 0)))
    sc.add("s", model)
    # the part's transforms never change (the object's alone): only its joint matrices say that it bends
    assert np.array_equal(sc.at(0.25).objects[0].transforms, sc.at(0.75).objects[0].transforms)
    assert shadow_key(sc.at(0.25)) != shadow_key(sc.at(0.75))
    assert shadow_key(sc.at(1.0)) == shadow_key(sc.at(3.0))  # held at its last pose
    # a point light's cube is keyed by the casters alone (no fitted box): the pose itself must be in the key
    sc.lights = [Light("point", position=(0.5, 3.0, 1.0), range=10.0, cast_shadows=True)]

    def point_key(scene):
        return shadow_setup.setup(scene, RenderSettings(), scene.camera, 1.0).point_keys

    assert point_key(sc.at(0.25)) != point_key(sc.at(0.75)) and point_key(sc.at(1.0)) == point_key(sc.at(3.0))


@pytest.mark.parametrize("jtype,wtype", [(np.uint8, np.float32), (np.uint16, np.float32), (np.uint8, np.uint8), (np.uint16, np.uint16)])
def test_joints_and_weights_of_every_allowed_component_type(tmp_path, jtype, wtype):
    g = Gltf()
    full = np.iinfo(wtype).max if wtype != np.float32 else 1.0
    w = np.array([[full, 0, 0, 0]] * 2 + [[full / 2, full / 2, 0, 0]] * 2 + [[0, full, 0, 0]] * 2).astype(wtype)
    strip(g, jtype, w)
    model, _ = load(g, tmp_path)
    sv = model.rig.parts[0].skin_vertices[0]
    # a joint with weight 0 is set to joint 0 (the spec: unused joints SHOULD be 0; then no index is out of range)
    assert sv.joints.dtype == np.uint16 and np.array_equal(sv.joints[:, :2], [[0, 0]] * 2 + [[0, 1]] * 4)
    assert np.allclose(sv.weights.sum(axis=1), 1.0, atol=1e-6)  # unorm halves (127/255 twice) renormalised to sum 1
    assert np.allclose(sv.weights[2], [0.5, 0.5, 0, 0], atol=1e-6) and np.array_equal(sv.weights[5], [0, 1, 0, 0])


def test_eight_influences_from_joints_1_and_weights_1(tmp_path):
    g = Gltf()
    j1 = g.accessor(np.array([[1, 0, 0, 0]] * 6, np.uint8))
    w1 = g.accessor(np.array([[0.25, 0, 0, 0]] * 6, np.float32))
    strip(g, weights=np.array([[0.75, 0, 0, 0]] * 6, np.float32), JOINTS_1=j1, WEIGHTS_1=w1)
    model, _ = load(g, tmp_path)
    sv = model.rig.parts[0].skin_vertices[0]
    assert sv.influences == 8 and np.allclose(sv.weights[0], [0.75, 0, 0, 0, 0.25, 0, 0, 0]) and sv.joints[0, 4] == 1


def test_flat_normal_primitives_keep_each_corners_skin_data(tmp_path):
    g = Gltf()
    strip(g, flat=True)
    model, _ = load(g, tmp_path)
    part = model.rig.parts[0]
    mesh, sv = part.local[0], part.skin_vertices[0]
    assert mesh.vertex_count == 12  # corners split for flat normals
    src = np.array([0, 1, 3, 0, 3, 2, 2, 3, 5, 2, 5, 4])
    w_file = np.array([[1, 0]] * 2 + [[0.5, 0.5]] * 2 + [[0, 1]] * 2)
    assert np.allclose(sv.weights[:, :2], w_file[src])


def test_inverse_bind_matrices_are_read_column_major(tmp_path):
    g = Gltf()
    j0, j1, _ = strip(g)
    model, _ = load(g, tmp_path)
    sk = model.rig.skins[0]
    assert np.allclose(sk.inverse_bind[1], tr(0, -1, 0))  # written column-major by the builder, as the spec stores it
    assert np.allclose(model.rig.pose(None, 0.0).joint_matrices(0), np.eye(4)[None].repeat(2, 0))  # bind pose: identity


def test_a_broken_skin_is_one_warning_and_the_mesh_draws_unskinned(tmp_path):
    g = Gltf()
    strip(g)
    g.json["skins"][0]["inverseBindMatrices"] = 0  # accessor 0 is the strip's POSITION (VEC3), not MAT4
    model, warned = load(g, tmp_path)
    line = [w for w in warned if "skins[0].inverseBindMatrices" in w]
    assert len(line) == 1 and "expected MAT4" in line[0] and line[0].endswith("skin 0 is not applied")
    assert model.triangle_count == 4


# ------------------------------------------------------------------------------------------------ morph targets


def test_a_morph_target_at_weight_half_moves_every_vertex_half_way(tmp_path):
    g = Gltf()
    node, pos, d_pos, d_up = morph_quad(g, mesh_weights=[0.5, 0.0])
    model, warned = load(g, tmp_path)
    assert np.array_equal(model.rig.weights[node], [0.5, 0.0])
    sc = Scene()
    sc.add("m", model)
    obj = sc.at(0.0).objects[0]
    p, n, _ = obj.deform.meshes(obj.model)[0]
    assert np.allclose(p, pos + 0.5 * d_pos)  # the spec's A + W dA, per vertex
    assert np.allclose(p[0], [0, 0, 1]) and np.allclose(p[2], [1, 1, 0])
    assert warned == []  # drawn on the GPU: no warning


def test_node_weights_override_mesh_weights_and_an_animation_samples_them(tmp_path):
    g = Gltf()
    node, pos, d_pos, d_up = morph_quad(g, mesh_weights=[0.5, 0.0], node_weights=[0.0, 0.25])
    g.animate(node, "weights", [0.0, 2.0], [0.0, 0.0, 1.0, 0.5])  # key 0: (0, 0), key 1: (1, 0.5)
    model, _ = load(g, tmp_path)
    assert np.array_equal(model.rig.weights[node], [0.0, 0.25])
    sc = Scene()
    sc.add("m", model)
    obj = sc.at(1.0).objects[0]
    assert np.allclose(obj.deform.weights, [0.5, 0.25])
    p = obj.deform.meshes(obj.model)[0][0]
    assert np.allclose(p, pos + 0.5 * d_pos + 0.25 * d_up)


def test_cubic_spline_weights_are_laid_out_in_tangents_values_tangents_per_key(tmp_path):
    g = Gltf()
    node, *_ = morph_quad(g)
    # per key: in-tangents of both targets, values of both, out-tangents of both (the spec: a1 a2 v1 v2 b1 b2)
    out = [0, 0, 0.0, 1.0, 0, 0,   0, 0, 1.0, 0.0, 0, 0]
    g.animate(node, "weights", [0.0, 1.0], out, "CUBICSPLINE")
    model, _ = load(g, tmp_path)
    s = model.rig.animations[0].channels[0].sampler
    assert np.array_equal(s.values(), [[0.0, 1.0], [1.0, 0.0]])
    assert np.allclose(sample(s, 0.5), [0.5, 0.5])  # zero tangents: the Hermite basis's 1/2, 1/2


def test_deform_of_a_flat_shaded_morph_recomputes_face_normals():
    tri = np.array([[0, 1, 2]])
    mesh = MeshData.build(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]]), tri, uv_origin="top")
    lift = MorphTargets(positions=np.array([[[0, 0, 0], [0, 0, 1.0], [0, 0, 0]]], np.float32), flat_normals=True)
    p, n, _ = deform(mesh, targets=lift, weights=[1.0])
    face = np.cross(p[1] - p[0], p[2] - p[0])
    assert np.allclose(n, np.tile(face / np.linalg.norm(face), (3, 1)))


# ------------------------------------------------------------------------------------------------ warnings


def test_a_broken_animation_is_one_warning_and_the_file_loads(tmp_path):
    g = Gltf()
    hinge(g)
    g.json["animations"][0]["samplers"][0]["interpolation"] = "BOUNCY"
    model, warned = load(g, tmp_path)
    assert warned == [f"{tmp_path / 'a.gltf'}: animations[0].samplers[0].interpolation: 'BOUNCY' is not LINEAR, STEP or CUBICSPLINE; "
                      "animation 0 is not played"]
    assert model.triangle_count == 2 and model.rig.animations == []


def test_channels_the_spec_forbids_are_warned_and_not_played(tmp_path):
    g = Gltf()
    root, child = hinge(g)
    g.json["nodes"][root]["matrix"] = list(np.eye(4).reshape(-1))
    for k in ("translation", "rotation"):
        del g.json["nodes"][root][k]
    g.animate(root, "translation", [0.0, 1.0], [[0, 0, 0], [1, 0, 0]])
    g.animate(child, "weights", [0.0, 1.0], [0.0, 1.0])
    model, warned = load(g, tmp_path)
    text = "\n".join(warned)
    assert "animation channels on a node given by a matrix are not played" in text
    assert "weights channels on a node without morph targets are not played" in text
    assert [c.path for c in model.rig.animations[0].channels] == ["rotation"]


# ------------------------------------------------------------------------------------------------ shadows and culling


def shadow_key(scene):
    s = RenderSettings()
    return shadow_setup.setup(scene, s, scene.camera or scene.frame_camera(), 1.0).dir_key


def test_shadow_keys_change_when_a_caster_moves_and_stay_when_nothing_does(tmp_path):
    g = Gltf()
    hinge(g)
    model, _ = load(g, tmp_path)
    sun = Light("directional", direction=(-0.3, -1.0, -0.2), cast_shadows=True)
    sc = Scene(lights=[sun], camera=Camera(position=(8, 6, 8), target=(2, 1, 0)))
    sc.add("m", model)
    assert shadow_key(sc.at(0.5)) != shadow_key(sc.at(1.0))  # the lid turned
    assert shadow_key(sc.at(2.0)) == shadow_key(sc.at(5.0))  # held at its last pose: the map is kept
    assert shadow_key(sc.at(1.0)) == shadow_key(sc.at(1.0))  # new objects, same content
    g2 = Gltf()
    g2.quad()
    static, _ = load(g2, tmp_path, "b.gltf")
    sc2 = Scene(lights=[sun], camera=sc.camera)
    sc2.add("q", static)
    assert shadow_key(sc2.at(0.0)) == shadow_key(sc2.at(9.0)) == shadow_key(sc2)


def test_culling_follows_the_pose_an_object_moved_into_view_is_drawn(tmp_path):
    g = Gltf()
    quad = g.mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [0, 1, 2, 0, 2, 3], NORMAL=[[0, 0, 1]] * 4)
    node = g.node(mesh=quad)
    g.animate(node, "translation", [0.0, 1.0], [[0, 0, -1000.0], [0, 0, 0]])  # from far behind the camera to in front of it
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("m", model)
    cam = Camera(position=(0.5, 0.5, 5.0), target=(0.5, 0.5, 0.0), near=0.1, far=50.0)
    frustum = Frustum.from_matrix(cam.projection(1.0) @ cam.rotation())

    def drawn(t):
        d = drawlist.build(sc.at(t).objects, cam.eye, frustum)
        return d.instances_drawn, d.instances_culled

    assert drawn(0.0) == (0, 1)  # at t = 0 the quad is 1000 m behind the camera
    assert drawn(1.0) == (1, 0)  # the animation brings it into view
    assert drawlist.build(sc.objects, cam.eye, frustum).instances_drawn == 1  # the rest pose (translation 0): in view


def test_an_animation_that_scales_a_part_to_zero_gives_finite_transforms_and_no_draw_errors(tmp_path):
    g = Gltf()
    quad = g.mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, 1, 2], NORMAL=[[0, 0, 1]] * 3)
    node = g.node(mesh=quad, scale=[0.0, 0.0, 0.0])  # a pop-in: zero at rest and at the first key
    g.animate(node, "scale", [0.0, 1.0], [[0, 0, 0], [1, 1, 1]])
    model, warned = load(g, tmp_path)
    assert warned == []
    sc = Scene()
    sc.add("m", model)
    for t in (0.0, 0.5, 1.0):
        (obj,) = sc.at(t).objects
        assert np.all(np.isfinite(obj.transforms)) and np.allclose(obj.transforms[0][:3, :3], np.eye(3) * t)
        cam = Camera(position=(0.5, 0.5, 3.0), target=(0.5, 0.5, 0.0))
        d = drawlist.build([obj], cam.eye, Frustum.from_matrix(cam.projection(1.0) @ cam.rotation()))
        assert np.all(np.isfinite(d.instances))
    assert np.allclose(sc.at(1.0).objects[0].model.submeshes[0].mesh.positions, [[0, 0, 0], [1, 0, 0], [1, 1, 0]])  # not collapsed


def test_posed_parts_beyond_the_coordinate_range_are_one_line(tmp_path):
    g = Gltf()
    quad = g.mesh([[0, 0, 0], [1, 0, 0], [1, 1, 0]], [0, 1, 2], NORMAL=[[0, 0, 1]] * 3)
    node = g.node(mesh=quad)
    g.animate(node, "translation", [0.0, 1.0], [[0, 0, 0], [1e16, 0, 0]])
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("m", model)
    assert sc.at(0.0).objects[0].transforms[0][0, 3] == 0.0
    with pytest.raises(AssetError, match=r"object 'm/node0': instance 0 places the model at 1e\+16.*\(posed by its animation\)"):
        sc.at(1.0)


def test_every_instance_of_an_animated_model_is_posed(tmp_path):
    g = Gltf()
    _, child = hinge(g)
    model, _ = load(g, tmp_path)
    sc = Scene()
    sc.add("m", model, np.stack([tr(0, 0, 0), tr(10, 0, 0), ry(180)]))
    (lid,) = sc.at(1.0).objects  # the hinge's only mesh is the lid
    node = tr(2, 0, 0) @ ry(90) @ tr(0, 1, 0) @ rz(45)
    assert lid.transforms.shape == (3, 4, 4)
    assert np.allclose(lid.transforms, [tr(0, 0, 0) @ node, tr(10, 0, 0) @ node, ry(180) @ node], atol=1e-12)
