"""Skins and morph targets drawn on the GPU (lavapipe), against the numpy reference deformation.

The truth of each test is :meth:`wgpu_cars.scene.animation.Deform.meshes` (morph, then skin, in float64: itself
checked against vertices worked out by hand from the glTF specification in tests/unit/test_animation.py), placed
by the object's transforms and ray-cast in numpy through every pixel centre. What the GPU drew is read back from
the G-buffer: positions rebuilt from the depth (qa/testing.py ``rel_positions``, the lighting pass's formula) and
the stored world normals. Files are built by hand (tests/fixtures/animated_gltf.py). None of these is a
regression golden.
"""

from __future__ import annotations

import numpy as np
import pytest
from fixtures.animated_gltf import bend_strip, morph_grid, quat_x
from fixtures.gltf_builder import Gltf

from wgpu_cars.errors import AssetWarning
from wgpu_cars.gpu.pipelines import CACHE
from wgpu_cars.qa.testing import rel_positions
from wgpu_cars.scene import Camera, Light, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.gltf import load_gltf
from wgpu_cars.scene.mesh import MeshData
from wgpu_cars.scene.scene import transform

SIZE = (64, 48)
FAST = {"ssao.enabled": False, "bloom.mode": "off", "shadows.enabled": False, "ibl.enabled": False}
CAM = Camera(position=(2.2, 2.6, 3.4), target=(0.55, 0.9, -0.2), fov_y=32.0, near=0.1, far=30.0)
PLACE = transform((0.2, 0.0, 0.3), (0.0, 20.0, 0.0))  # the object's own transform: instance x skin, in that order


def load(g: Gltf, tmp_path, name="a.gltf"):
    return load_gltf(g.write(tmp_path / name))


def scene_of(model, place=PLACE, lights=()) -> Scene:
    sc = Scene(camera=CAM, lights=list(lights))
    sc.add("m", model, place)
    return sc


def reference(posed) -> tuple[np.ndarray, np.ndarray]:
    """World triangles (T,3,3) and their corners' unit normals (T,3,3) of every object of a posed scene, from the numpy
    reference (deformed parts) or the model's own meshes (the rest)."""
    tris, nrms = [], []
    for o in posed.objects:
        meshes = o.deform.meshes(o.model) if o.deform is not None else \
            [(sm.mesh.positions, sm.mesh.normals, None) for sm in o.model.submeshes]
        for (p, n, _), sm in zip(meshes, o.model.submeshes):
            for m in o.transforms:
                wp = np.asarray(p, np.float64) @ m[:3, :3].T + m[:3, 3]
                wn = np.asarray(n, np.float64) @ np.linalg.inv(m[:3, :3])
                wn /= np.linalg.norm(wn, axis=1, keepdims=True)
                idx = np.asarray(sm.mesh.indices).reshape(-1, 3)
                tris.append(wp[idx])
                nrms.append(wn[idx])
    return np.concatenate(tris), np.concatenate(nrms)


def ray_cast(inv_vp, eye, size, tris, nrms):
    """Per pixel centre: hit mask, the nearest hit (camera-relative) and the barycentric blend of the corners' normals."""
    w, h = size
    far = rel_positions(inv_vp, np.full((h, w), 0.5))
    d = far / np.linalg.norm(far, axis=-1, keepdims=True)  # rays from the camera (the origin of camera-relative space)
    v0, v1, v2 = (tris[:, k] - eye for k in range(3))
    e1, e2 = v1 - v0, v2 - v0
    dd = d.reshape(-1, 1, 3)
    pv = np.cross(dd, e2[None])
    det = np.einsum("ptk,tk->pt", pv, e1)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = -v0[None]
    u = np.einsum("ptk,ptk->pt", tv, pv) * inv
    qv = np.cross(tv, e1[None])
    v = np.einsum("pk,ptk->pt", dd[:, 0], qv) * inv
    t = np.einsum("tk,ptk->pt", e2, qv) * inv
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    t = np.where(hit, t, np.inf)
    k = np.argmin(t, axis=1)
    rows = np.arange(len(k))
    mask = np.isfinite(t[rows, k])
    pts = dd[:, 0] * np.where(mask, t[rows, k], 0.0)[:, None]
    uu, vv = u[rows, k], v[rows, k]
    n = nrms[k, 0] * (1 - uu - vv)[:, None] + nrms[k, 1] * uu[:, None] + nrms[k, 2] * vv[:, None]
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return mask.reshape(h, w), pts.reshape(h, w, 3), n.reshape(h, w, 3)


def drawn(r, sc, **kw):
    """The G-buffer of one frame: coverage, camera-relative positions from the depth, world normals; and the frame."""
    r.keep_resources = True
    r.render(sc, debug_view="normal", **kw)
    f = r.last_frame
    depth = r.read_resource("depth")[..., 0]
    inv_vp = np.linalg.inv(f.proj @ f.view_rot)
    return depth > 0, rel_positions(inv_vp, depth), r.read_resource("gb_normal")[..., :3].astype(np.float64), f, inv_vp


def check_against_reference(r, sc, posed, pos_tol=2e-4, normal_tol=5e-3, **kw):
    """The G-buffer of ``sc`` (rendered with ``kw``) against the numpy reference of ``posed``; returns (coverage,
    worst position error, worst normal error)."""
    mask, rel, nrm, f, inv_vp = drawn(r, sc, **kw)
    tris, nrms = reference(posed)
    ref_mask, ref_pts, ref_n = ray_cast(inv_vp, f.origin, SIZE, tris, nrms)
    # coverage may differ only on the silhouette: a pixel whose centre the reference puts on the other side of an edge
    pad = np.pad(ref_mask, 1, mode="edge")
    near_edge = np.zeros_like(ref_mask)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near_edge |= pad[1 + dy: 1 + dy + ref_mask.shape[0], 1 + dx: 1 + dx + ref_mask.shape[1]] != ref_mask
    bad = (mask != ref_mask) & ~near_edge
    assert not bad.any(), f"coverage differs away from the silhouette at {int(bad.sum())} pixels"
    both = mask & ref_mask
    assert both.mean() > 0.08, f"only {both.mean():.1%} of the image to compare"
    err = np.linalg.norm(rel - ref_pts, axis=-1)[both]
    nerr = np.linalg.norm(nrm - ref_n, axis=-1)[both]
    assert err.max() <= pos_tol, f"positions: max {err.max():.3g} m from the reference (median {np.median(err):.3g})"
    assert nerr.max() <= normal_tol, f"normals: max {nerr.max():.3g} from the reference"
    return both.mean(), float(err.max()), float(nerr.max())


def bent(tmp_path, eight=False, morph=None, rows=5):
    g = Gltf()
    j0, j1, node = bend_strip(g, rows=rows, eight=eight, morph=morph)
    g.json["nodes"][node]["translation"] = [5.0, 0.0, 0.0]  # a skinned mesh node's own transform is ignored (the spec)
    g.animate(j1, "rotation", [0.0, 1.0], [quat_x(0.0), quat_x(-90.0)])
    return load(g, tmp_path)


def test_a_strip_bent_90_degrees_by_one_joint_lands_where_the_joint_matrices_put_it(tmp_path, renderer_factory):
    model = bent(tmp_path)
    sc = scene_of(model)
    posed = sc.at(1.0)
    d = posed.objects[0].deform
    assert d is not None and d.skinned
    r = renderer_factory(SIZE, FAST)
    cov, err, nerr = check_against_reference(r, sc, posed, time=1.0)
    print(f"skinned strip: {cov:.0%} of pixels compared, max position error {err:.2g} m, normal {nerr:.2g}")  # -s
    # the test sees the bend: the unbent strip (the rest pose) is far from the bent reference
    mask, rel, *_ = drawn(r, sc, time=0.0)
    tris, nrms = reference(posed)
    ref_mask, ref_pts, _ = ray_cast(np.linalg.inv(r.last_frame.proj @ r.last_frame.view_rot), r.last_frame.origin, SIZE, tris, nrms)
    both = mask & ref_mask
    assert np.linalg.norm(rel - ref_pts, axis=-1)[both].max() > 0.1
    assert r.last_stats["created_this_frame"]["pipelines"] == 0  # the deformed variant was made by the first frame


def test_eight_influences_from_joints_1_and_weights_1(tmp_path, renderer_factory):
    model = bent(tmp_path, eight=True)
    assert model.rig.parts[0].skin_vertices[0].influences == 8
    sc = scene_of(model)
    r = renderer_factory(SIZE, FAST)
    check_against_reference(r, sc, sc.at(1.0), time=1.0)
    # the same shape as the 4-influence file: joint 1's weights come from the second set
    four = scene_of(bent(tmp_path / "four"))
    m8, rel8, *_ = drawn(r, sc, time=0.6)
    m4, rel4, *_ = drawn(r, four, time=0.6)
    assert np.array_equal(m8, m4) and np.abs(rel8 - rel4)[m8].max() < 1e-5


def test_a_morph_target_at_weight_half_moves_every_vertex_half_way(tmp_path, renderer_factory):
    g = Gltf()
    node, pos, deltas = morph_grid(g, n=5, weights=(0.5, 0.0))
    model = load(g, tmp_path)
    sc = scene_of(model, transform((0.0, 0.4, 0.0), (-50.0, 0.0, 0.0)))  # tilted towards the camera
    rest = sc.at(0.0)
    (obj,) = [o for o in rest.objects if o.deform is not None]
    p = obj.deform.meshes(obj.model)[0][0]
    assert np.allclose(p, pos + 0.5 * deltas[0][0], atol=1e-6)  # the reference: half way, per vertex
    r = renderer_factory(SIZE, FAST)
    cov, err, nerr = check_against_reference(r, sc, rest)  # no time: the rest pose at the mesh's weights
    print(f"morphed grid: {cov:.0%} compared, max position error {err:.2g} m, normal {nerr:.2g}")
    # weight 1 would put every vertex at the full delta, 0 at none: both are far from what was drawn
    mask, rel, *_ = drawn(r, sc)
    for w in (0.0, 1.0):
        obj.deform.weights = np.array([w, 0.0])
        tris, nrms = reference(rest)
        ref_mask, ref_pts, _ = ray_cast(np.linalg.inv(r.last_frame.proj @ r.last_frame.view_rot), r.last_frame.origin, SIZE, tris, nrms)
        both = mask & ref_mask
        assert np.linalg.norm(rel - ref_pts, axis=-1)[both].max() > 0.05, w


def test_flat_normals_of_a_morphed_primitive_are_its_morphed_faces_normals(tmp_path, renderer_factory):
    g = Gltf()
    morph_grid(g, n=4, normals=False, weights=(0.7, 0.4))  # no NORMAL: the spec's flat normals, split corners
    model = load(g, tmp_path)
    part = model.rig.parts[0]
    assert part.morph[0].flat_normals and part.local[0].vertex_count == 3 * 18
    sc = scene_of(model, transform((0.0, 0.4, 0.0), (-50.0, 0.0, 0.0)))
    r = renderer_factory(SIZE, FAST)
    check_against_reference(r, sc, sc.at(0.0))  # each face's normal after the morph, not the base face's


def test_morph_then_skin_in_the_specs_order(tmp_path, renderer_factory):
    rng = np.random.default_rng(5)
    lift = (rng.uniform(-1, 1, (10, 3)) * [0.1, 0.05, 0.4]).astype(np.float32)
    model = bent(tmp_path, morph=lift)
    sc = scene_of(model)
    posed = sc.at(1.0)
    d = posed.objects[0].deform
    assert d.skinned and d.morphed
    r = renderer_factory(SIZE, FAST)
    check_against_reference(r, sc, posed, time=1.0)


def test_skinned_part_is_culled_by_its_posed_box(tmp_path, renderer_factory):
    """A joint that carries the whole strip out of the view: the part is culled by its posed box (not by its rest box,
    which stays in view), and drawn again where the joint brings it back."""
    g = Gltf()
    j0, j1, node = bend_strip(g)
    g.animate(j0, "translation", [0.0, 1.0], [[0.0, 0.0, 0.0], [0.0, 0.0, 400.0]])  # far behind the camera
    sc = scene_of(load(g, tmp_path), np.eye(4))
    r = renderer_factory(SIZE, FAST)
    r.render(sc, time=1.0)
    assert r.last_stats["culling"]["instances_culled"] == 1 and r.last_stats["culling"]["instances_drawn"] == 0
    r.render(sc, time=0.0)
    assert r.last_stats["culling"]["instances_drawn"] == 1


def baked(posed) -> Scene:
    """The posed scene with every deformed part replaced by its reference shape as a static mesh."""
    out = Scene(camera=posed.camera, lights=posed.lights)
    for o in posed.objects:
        if o.deform is None:
            out.add(o.name, o.model, o.transforms)
            continue
        subs = []
        for (p, n, _), sm in zip(o.deform.meshes(o.model), o.model.submeshes):
            subs.append(MeshData.build(p, sm.mesh.indices, n, sm.mesh.uvs, uv_origin="top"))
        m = Model(name=o.model.name + "/baked", submeshes=[type(o.model.submeshes[0])(s.name, mesh, s.material)
                                                          for s, mesh in zip(o.model.submeshes, subs)],
                  materials=o.model.materials)
        out.add(o.name, m, o.transforms)
    return out


SUN = Light("directional", intensity=3.0, direction=(-0.3, -1.0, -0.5), cast_shadows=True)


def floor_scene(model) -> Scene:
    sc = Scene(camera=CAM, lights=[SUN])
    sc.add("floor", Model.single("floor", P.plane((6.0, 6.0)), Material(base_color=(0.8, 0.8, 0.8, 1.0))), transform((0, -0.01, 0)))
    sc.add("m", model, transform((0.0, 0.3, 0.0)))
    return sc


def test_a_bending_skin_casts_the_shadow_of_its_pose_and_redraws_the_map_only_while_it_moves(tmp_path, renderer_factory):
    model = bent(tmp_path)
    sc = floor_scene(model)
    lit = {**FAST, "shadows.enabled": True, "shadows.map_size": 256}
    r = renderer_factory(SIZE, lit)
    want = r.render(baked(sc.at(0.7)))[..., :3].astype(int)
    got = r.render(sc, time=0.7)[..., :3].astype(int)
    diff = np.abs(got - want).max(axis=2)
    # the map is fitted to the casters' boxes: the posed box (joint boxes) is looser than the baked mesh's, so texel edges
    # may move; nothing else
    assert (diff > 2).mean() < 0.02, f"{(diff > 2).mean():.1%} of pixels differ by more than 2 levels"
    shadowed = np.abs(r.render(sc, time=0.0)[..., :3].astype(int) - got).max(axis=2) > 8
    assert shadowed.mean() > 0.02  # the test sees the pose (and its shadow) change

    # a point light too: its cube is keyed by the casters alone (the sun's map also by its fit to their boxes)
    sc.lights = [SUN, Light("point", intensity=8.0, position=(1.5, 3.0, 1.5), range=10.0, cast_shadows=True)]

    def ran(t):
        r.render(sc, time=t)
        p = r.last_stats["passes"]
        return p["shadow_dir"]["ran"], p["shadow_local"]["ran"]

    assert [ran(t) for t in (0.2, 0.4, 1.0, 2.0, 3.0)] == [(True, True)] * 3 + [(False, False)] * 2  # ends at 1 s, then holds
    still = floor_scene(_still(tmp_path))
    r.render(still)
    r.render(still)
    assert not r.last_stats["passes"]["shadow_dir"]["ran"]  # a still skinned scene keeps its map


def _still(tmp_path):
    g = Gltf()
    bend_strip(g)
    return load(g, tmp_path, "still.gltf")


def test_a_blended_skinned_surface_in_the_transparent_pass(tmp_path, renderer_factory):
    g = Gltf()
    j0, j1, node = bend_strip(g)
    g.animate(j1, "rotation", [0.0, 1.0], [quat_x(0.0), quat_x(-90.0)])
    mat = g.material(alphaMode="BLEND", pbrMetallicRoughness={"baseColorFactor": [0.9, 0.4, 0.2, 0.5]})
    g.json["meshes"][0]["primitives"][0]["material"] = mat
    sc = floor_scene(load(g, tmp_path))
    r = renderer_factory(SIZE, {**FAST, "shadows.enabled": False})
    got = r.render(sc, time=1.0)[..., :3].astype(int)
    assert r.last_stats["passes"]["transparent"]["ran"]
    want = r.render(baked(sc.at(1.0)))[..., :3].astype(int)
    diff = np.abs(got - want).max(axis=2)
    assert diff.max() <= 2, f"max {diff.max()} levels"
    assert np.abs(r.render(sc, time=0.0)[..., :3].astype(int) - got).max() > 30


def test_a_static_scene_makes_no_deformed_pipeline_and_binds_nothing_more(tmp_path, renderer_factory):
    g = Gltf()
    g.quad()
    sc = scene_of(load(g, tmp_path))
    sc.lights = [SUN]
    r = renderer_factory(SIZE, {**FAST, "shadows.enabled": True})
    before = set(CACHE._pipelines)
    r.render(sc)
    made = [k[1] for k in set(CACHE._pipelines) - before]
    assert r.last_frame.deforms is None and r.deforms.cache.created == 0
    assert all(dict(p.flags).get("DEFORMED") is not True and len(p.groups) <= 3 for p in made)


@pytest.mark.parametrize("weights", [(0.5, 0.0), (0.0, 0.0)])
def test_morph_weights_of_zero_draw_the_base_shape(tmp_path, renderer_factory, weights):
    g = Gltf()
    morph_grid(g, n=3, weights=weights)
    sc = scene_of(load(g, tmp_path), transform((0.0, 0.4, 0.0), (-50.0, 0.0, 0.0)))
    r = renderer_factory(SIZE, FAST)
    check_against_reference(r, sc, sc.at(0.0))


def test_morph_targets_beyond_the_devices_binding_are_drawn_as_the_base_shape_with_one_warning(tmp_path, renderer_factory):
    g = Gltf()
    morph_grid(g, n=4, weights=(0.5, 0.0))
    sc = scene_of(load(g, tmp_path, "big.gltf"), transform((0.0, 0.4, 0.0), (-50.0, 0.0, 0.0)))
    r = renderer_factory(SIZE, FAST)
    r.deforms.cache.limit = 1000  # below the grid's 2 targets x 16 vertices x 2 attributes x 16 bytes
    with pytest.warns(AssetWarning) as rec:
        r.render(sc)
    msgs = [str(w.message) for w in rec if "morph targets" in str(w.message)]
    assert len(msgs) == 1 and "big.gltf: node0: 2 morph targets of 16 vertices x 2 attributes need" in msgs[0]
    assert msgs[0].endswith("drawn with its base shape")
    base = sc.at(0.0)
    for o in base.objects:
        if o.deform is not None:
            o.deform.weights = np.zeros_like(o.deform.weights)
    check_against_reference(r, sc, base)  # the base shape, not a wrong one


def big_strip(tmp_path, name: str, rest_deg: float = 0.0):
    """A bent strip whose skin has 1,100 joints (the uniform block holds 1,024): its two joints are the skin's last two;
    joint 1 rests turned ``rest_deg`` about X and an animation turns it to -90 degrees."""
    g = Gltf()
    j0, j1, node = bend_strip(g)
    extra = [g.node(root=False) for _ in range(1098)]
    g.json["nodes"][j0]["children"] = [j1] + extra
    g.json["nodes"][j1]["rotation"] = list(quat_x(rest_deg))
    sk = g.json["skins"][0]
    sk["joints"] = extra + [j0, j1]
    inverse = np.repeat(np.eye(4)[None], 1100, axis=0)
    inverse[1099] = np.array([[1, 0, 0, 0], [0, 1, 0, -1.0], [0, 0, 1, 0], [0, 0, 0, 1]])
    sk["inverseBindMatrices"] = g.accessor(np.ascontiguousarray(inverse.astype(np.float32).transpose(0, 2, 1)).reshape(1100, 16))
    prim = g.json["meshes"][0]["primitives"][0]
    prim["attributes"]["JOINTS_0"] = g.accessor(np.array([[1098, 1099, 0, 0]] * 10, np.uint16))
    g.animate(j1, "rotation", [0.0, 1.0], [quat_x(rest_deg), quat_x(-90.0)])
    return load(g, tmp_path, name)


def test_a_skin_of_more_joints_than_the_uniform_block_holds_reads_them_from_storage(tmp_path, renderer_factory):
    sc = scene_of(big_strip(tmp_path, "a.gltf"))
    sc.add("other", big_strip(tmp_path, "b.gltf", 40.0), transform((-1.4, 0.0, 0.0)))  # another pose, after the first's joints
    r = renderer_factory(SIZE, FAST)
    check_against_reference(r, sc, sc.at(0.5), time=0.5)
    assert all(r.last_frame.deforms.variant(i).big for i in (0, 1))


def test_skinned_objects_of_different_poses_in_one_frame_read_their_own_joints(tmp_path, renderer_factory):
    """Each object's matrices at its own offset of the uniform block buffer: two files in different poses, one frame."""
    g = Gltf()
    j0, j1, node = bend_strip(g)
    g.json["nodes"][j1]["rotation"] = list(quat_x(35.0))  # a bent rest, no animation
    sc = scene_of(bent(tmp_path))
    sc.add("other", load(g, tmp_path, "b.gltf"), transform((-1.4, 0.0, 0.0)))
    r = renderer_factory(SIZE, FAST)
    posed = sc.at(0.8)
    assert not np.allclose(posed.objects[0].deform.joint_matrices, posed.objects[1].deform.joint_matrices)
    check_against_reference(r, sc, posed, time=0.8)


@pytest.mark.parametrize("kind", ["skin", "morph"])
def test_render_data_of_a_deformed_part_is_where_the_gbuffer_draws_it(tmp_path, renderer_factory, kind):
    # the data pass draws deformed parts through the G-buffer's deformed vertex path: its ids cover exactly the posed
    # shape the G-buffer covers (drawn at the rest shape, the bent strip's ids would miss most of it), its world normals
    # and depth are the G-buffer's
    if kind == "skin":
        sc = scene_of(bent(tmp_path))
    else:
        g = Gltf()
        morph_grid(g, n=5, weights=(1.0, 1.0))
        sc = scene_of(load(g, tmp_path), transform((0.0, 0.4, 0.0), (-50.0, 0.0, 0.0)))
    r = renderer_factory(SIZE, FAST)
    mask, _, nrm, *_ = drawn(r, sc, time=1.0)
    out = r.render_data(sc, outputs=("instance", "normal"), layer="first", time=1.0)  # "first": the data pass's own normal
    ids = out["instance"].reshape(mask.shape)
    assert mask.mean() > 0.05
    assert np.array_equal(ids > 0, mask), f"{int(((ids > 0) != mask).sum())} pixels where ids and the G-buffer differ"
    err = np.linalg.norm(out["normal"][mask] - nrm[mask], axis=-1)
    assert err.max() < 2e-2, f"normals: max {err.max():.3g} from the G-buffer's"
