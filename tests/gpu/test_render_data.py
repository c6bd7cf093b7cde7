"""Render data (wgpu_cars/data.py, passes/data.py) against truths computed here, independently of the renderer.

Each truth is numpy from first principles: pixel rays from the camera's position, target and field of view (not
from camera.intrinsics), ray-plane, ray-sphere and ray-triangle intersections in float64, box slabs, and the
projection of known points with K. No golden images.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wgpu_cars.errors import SettingsError
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.camera import Camera
from wgpu_cars.scene.material import Material
from wgpu_cars.scene.mesh import MeshData
from wgpu_cars.scene.model import Model, SubMesh
from wgpu_cars.scene.scene import Scene, transform

W, H = 64, 36


def rays(cam: Camera, w: int, h: int):
    """(origin, (H, W, 3) unit directions, forward) through the pixel centres of a symmetric camera, built from its
    fields alone: pixel (i, j) at angle ((i + 0.5) / w * 2 - 1) * tan(fov/2) * aspect across, y down."""
    eye = np.asarray(cam.position, np.float64)
    f = np.asarray(cam.target, np.float64) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, cam.up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    t = math.tan(math.radians(cam.fov_y) / 2)
    x = ((np.arange(w) + 0.5) / w * 2 - 1) * t * (w / h)
    y = (1 - (np.arange(h) + 0.5) / h * 2) * t
    d = f[None, None] + x[None, :, None] * r[None, None] + y[:, None, None] * u[None, None]
    return eye, d / np.linalg.norm(d, axis=-1, keepdims=True), f


def hit_triangles(eye, dirs, tris):
    """Möller-Trumbore in float64: the nearest hit distance along each ray over (T, 3, 3) triangles (inf: none)."""
    flat = dirs.reshape(-1, 3)
    best = np.full(len(flat), np.inf)
    v0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    for s in range(0, len(flat), 256):
        d = flat[s:s + 256, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("rtk,tk->rt", p, e1)
        ok = np.abs(det) > 1e-12
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tv = eye - v0
        uu = np.einsum("rtk,tk->rt", p, tv) * inv
        q = np.cross(tv, e1)
        vv = np.einsum("rk,tk->rt", d[:, 0], q) * inv
        tt = np.einsum("tk,tk->t", e2, q)[None] * inv
        good = ok & (uu >= 0) & (vv >= 0) & (uu + vv <= 1) & (tt > 1e-9)
        best[s:s + 256] = np.where(good, tt, np.inf).min(axis=1)
    return best.reshape(dirs.shape[:2])


def mesh_triangles(mesh, m):
    p = np.asarray(mesh.positions, np.float64) @ m[:3, :3].T + m[:3, 3]
    return p[np.asarray(mesh.indices).reshape(-1, 3)]


def unlit(rgb):
    return Material(base_color=(*rgb, 1.0), unlit=True)


def interior(mask: np.ndarray) -> np.ndarray:
    """Pixels whose 4 neighbours share their value (away from every edge of the mask)."""
    m = np.pad(mask, 1, mode="edge")
    c = m[1:-1, 1:-1]
    return (c == m[:-2, 1:-1]) & (c == m[2:, 1:-1]) & (c == m[1:-1, :-2]) & (c == m[1:-1, 2:])


@pytest.fixture(scope="module")
def r(gpu):
    return Renderer((W, H), gpu=gpu, cache_dir=False)


CAM = Camera(position=(0.3, 1.7, 4.2), target=(0.0, 0.4, 0.0), fov_y=50.0, near=0.05, far=60.0)


def plane_sphere_scene(segments=96):
    sc = Scene()
    sc.add("ground", Model.single("plane", P.plane((40.0, 40.0)), unlit((0.5, 0.5, 0.5))))
    sph = P.sphere(0.8, segments, segments // 2)
    sc.add("ball", Model.single("sphere", sph, unlit((0.9, 0.2, 0.2))), transform((0.2, 0.8, -0.3)))
    return sc, sph


# -- depth and normals ---------------------------------------------------------------------------------------------------


def test_depth_of_plane_and_sphere_matches_the_ray_intersection(r):
    """Per pixel: depth (camera z) and depth_ray against float64 ray casts, plane analytic, sphere's triangles exact;
    within float32 precision (the error measured here is ~1e-7 relative; the bound is 2e-6)."""
    sc, sph = plane_sphere_scene()
    d = r.render(sc, CAM, outputs=("depth", "depth_ray", "instance"))
    eye, dirs, fwd = rays(CAM, W, H)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_plane = np.where(dirs[..., 1] < 0, -eye[1] / dirs[..., 1], np.inf)
    t_ball = hit_triangles(eye, dirs, mesh_triangles(sph, transform((0.2, 0.8, -0.3))))
    with np.errstate(invalid="ignore"):
        plane_in = (np.abs(eye[0] + t_plane * dirs[..., 0]) < 20) & (np.abs(eye[2] + t_plane * dirs[..., 2]) < 20)
    t = np.minimum(np.where(plane_in, t_plane, np.inf), t_ball)
    truth_ray = np.where(np.isfinite(t), t, 0.0)
    truth_z = truth_ray * (dirs @ fwd)
    inst = d["instance"]
    hit = (truth_ray > 0) & (inst > 0)
    core = hit & interior(inst) & interior(np.isfinite(t_ball))  # not on a silhouette: no half-covered pixels
    assert core.sum() > 0.8 * W * H * 0.6
    rel_z = np.abs(d["depth"][core] - truth_z[core]) / truth_z[core]
    rel_ray = np.abs(d["depth_ray"][core] - truth_ray[core]) / truth_ray[core]
    print("depth rel error max", rel_z.max(), rel_ray.max())
    assert rel_z.max() < 2e-6, rel_z.max()
    assert rel_ray.max() < 2e-6, rel_ray.max()
    # the sphere against the analytic sphere: within its tessellation's sagitta
    c = np.array([0.2, 0.8, -0.3])
    oc = eye - c
    b = dirs @ oc
    disc = b * b - (oc @ oc - 0.64)
    t_true = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    on_ball = core & np.isfinite(t_true) & (t_ball == t) & (disc > 0.05)
    # a facet of 2 pi / 96 by pi / 48 lies within r (1 - cos^2(pi / 96)) of the sphere, along the ray / cos(incidence)
    gap = 0.8 * (1 - math.cos(math.pi / 96) ** 2) / (np.sqrt(np.maximum(disc, 1e-9)) / 0.8)
    assert on_ball.sum() > 50
    assert np.all(np.abs(d["depth_ray"][on_ball] - t_true[on_ball]) <= gap[on_ball] * 1.01)
    assert np.all(d["depth_ray"][on_ball] >= t_true[on_ball] - 1e-5)  # the facets lie inside the sphere
    assert np.all(d["depth"][inst == 0] == 0) and np.all(d["depth_ray"] >= 0)


def test_normals_match_the_analytic_normals(r):
    """World normals: the plane's +Y and the sphere's (p - c) / radius at the ray's hit; camera-space normals are those
    in OpenCV axes. Within fp16 storage plus the sphere's tessellation (2e-3 rad)."""
    sc, sph = plane_sphere_scene(192)
    d = r.render(sc, CAM, outputs=("normal", "normal_camera", "depth_ray", "instance"))
    eye, dirs, fwd = rays(CAM, W, H)
    inst = d["instance"]
    p = eye + dirs * d["depth_ray"][..., None].astype(np.float64)
    c = np.array([0.2, 0.8, -0.3])
    truth = np.where((inst == 2)[..., None], (p - c) / np.linalg.norm(p - c, axis=-1, keepdims=True), [0.0, 1.0, 0.0])
    core = (inst > 0) & interior(inst)
    cosang = np.clip(np.sum(d["normal"][core] * truth[core], axis=-1), -1, 1)
    assert np.degrees(np.arccos(cosang)).max() < np.degrees(2e-3), np.degrees(np.arccos(cosang)).max()
    # camera axes from the camera's fields: x right, y down, z forward
    r_ = np.cross(fwd, CAM.up)
    r_ /= np.linalg.norm(r_)
    down = -np.cross(r_, fwd)
    cam_truth = np.stack([truth @ r_, truth @ down, truth @ fwd], axis=-1)
    assert np.abs(d["normal_camera"][core] - cam_truth[core]).max() < 3e-3
    assert np.all(d["normal"][inst == 0] == 0)
    assert np.allclose(np.linalg.norm(d["normal"][core], axis=-1), 1.0, atol=1e-6)


# -- instance masks -----------------------------------------------------------------------------------------------------


def test_instance_mask_matches_a_ray_cast_of_the_boxes(r):
    """Three rotated boxes (one instanced object of two and one object) and a ground: the id of the nearest box by a
    float64 slab test per pixel centre; a disagreement only next to an edge of the truth (at most one pixel)."""
    sc = Scene()
    sc.add("ground", Model.single("plane", P.plane((40.0, 40.0)), unlit((0.4, 0.4, 0.4))))
    sizes = [(0.9, 0.7, 0.6), (0.5, 1.1, 0.5)]
    mats = [transform((-0.9, 0.35, 0.0), (0, 25, 0)), transform((0.5, 0.35, 0.4), (0, -40, 0))]
    sc.add("crates", Model.single("box", P.box(sizes[0]), unlit((0.8, 0.3, 0.1))), np.stack(mats))
    pillar = transform((0.4, 0.55, -1.2), (0, 10, 0))
    sc.add("pillar", Model.single("box", P.box(sizes[1]), unlit((0.1, 0.3, 0.8))), pillar)
    big = (160, 90)
    rr = Renderer(big, gpu=r.gpu, cache_dir=False)
    d = rr.render(sc, CAM, outputs=("instance", "semantic"))
    inst = d["instance"].astype(np.int64)
    eye, dirs, _ = rays(CAM, *big)
    best = np.full(dirs.shape[:2], np.inf)
    truth = np.zeros(dirs.shape[:2], np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_plane = np.where(dirs[..., 1] < 0, -eye[1] / dirs[..., 1], np.inf)
    gp = eye + dirs * np.where(np.isfinite(t_plane), t_plane, 0.0)[..., None]
    t_plane = np.where((np.abs(gp[..., 0]) < 20) & (np.abs(gp[..., 2]) < 20), t_plane, np.inf)  # the 40 m ground
    best, truth = np.where(t_plane < best, t_plane, best), np.where(t_plane < best, 1, truth)
    table = d.metadata["ids"]
    for (m, size, ident) in ((mats[0], sizes[0], 2), (mats[1], sizes[0], 3), (pillar, sizes[1], 4)):
        inv = np.linalg.inv(m)
        o = inv[:3, :3] @ eye + inv[:3, 3]
        dl = dirs @ inv[:3, :3].T
        half = np.asarray(size) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-half - o) / dl, (half - o) / dl
        tn = np.minimum(t1, t2).max(axis=-1)
        tf = np.maximum(t1, t2).min(axis=-1)
        t = np.where((tn <= tf) & (tf > 0), tn, np.inf)
        closer = t < best
        best, truth = np.where(closer, t, best), np.where(closer, ident, truth)
    assert table["ids"] == {"1": "ground[0]/plane", "2": "crates[0]/box", "3": "crates[1]/box", "4": "pillar[0]/box"}
    wrong = inst != truth
    assert wrong.sum() < 0.02 * inst.size
    # every disagreement is on an edge of the truth: some 4-neighbour (one pixel away) has the renderer's id
    pad = np.pad(truth, 1, mode="edge")
    neigh = np.stack([pad[:-2, 1:-1], pad[2:, 1:-1], pad[1:-1, :-2], pad[1:-1, 2:]])
    assert np.all((neigh == inst[None]).any(axis=0)[wrong])
    for k in (2, 3, 4):  # each box is there, about its size
        assert abs(int((inst == k).sum()) - int((truth == k).sum())) <= 0.1 * (truth == k).sum() + 4
    assert set(np.unique(d["semantic"])) == {0}  # no classes in this scene


# -- motion ---------------------------------------------------------------------------------------------------------------


def project(cam: Camera, w: int, h: int, p: np.ndarray) -> np.ndarray:
    """Pixel coordinates (framebuffer: pixel centres at +0.5) of world points, from the camera's fields alone."""
    eye = np.asarray(cam.position, np.float64)
    f = np.asarray(cam.target, np.float64) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, cam.up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    q = p - eye
    z = q @ f
    t = math.tan(math.radians(cam.fov_y) / 2)
    x = (q @ r) / z / (t * w / h)
    y = (q @ u) / z / t
    return np.stack([(x + 1) / 2 * w, (1 - y) / 2 * h], axis=-1)


def test_motion_matches_the_reprojection_of_a_known_camera_move_and_object_move(r):
    """Backward and forward flow: the point seen at each pixel centre (ray cast on the ground, exact), projected with the
    previous and the next camera; a box that moves between frames, through its own transforms. Within 2e-3 px."""
    sc = Scene()
    sc.add("ground", Model.single("plane", P.plane((40.0, 40.0)), unlit((0.5, 0.5, 0.5))))
    box_now = transform((0.0, 0.5, 0.0), (0, 20, 0))
    sc.add("box", Model.single("box", P.box(), unlit((0.8, 0.2, 0.2))), box_now)
    prev_cam = Camera(position=(0.5, 1.6, 4.4), target=(0.1, 0.45, 0.05), fov_y=50.0, near=0.05, far=60.0)
    next_cam = Camera(position=(0.1, 1.8, 4.0), target=(-0.1, 0.4, 0.0), fov_y=48.0, near=0.05, far=60.0)
    box_prev = transform((-0.3, 0.5, 0.1), (0, 5, 0))
    prev_scene = Scene(objects=[sc.objects[0]])
    prev_scene.add("box", sc.objects[1].model, box_prev)
    d = r.render(sc, CAM, outputs=("motion", "motion_next", "instance", "coordinates"), previous=(prev_scene, prev_cam), next=next_cam)
    inst = d["instance"]
    eye, dirs, _ = rays(CAM, W, H)
    ground = (inst == 1) & interior(inst)
    t = -eye[1] / dirs[..., 1]
    p = eye + dirs * t[..., None]
    px = np.stack(np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5), axis=-1)
    back = project(prev_cam, W, H, p) - px
    fwd = project(next_cam, W, H, p) - px
    assert np.abs(d["motion"][ground] - back[ground]).max() < 2e-3
    assert np.abs(d["motion_next"][ground] - fwd[ground]).max() < 2e-3
    # the box: its object-space point (coordinates) through its previous transform and camera
    on_box = (inst == 2) & interior(inst)
    assert on_box.sum() > 20
    local = np.concatenate([d["coordinates"][on_box].astype(np.float64), np.ones((on_box.sum(), 1))], axis=1)
    now_px = project(CAM, W, H, (local @ box_now.T)[:, :3])
    prev_px = project(prev_cam, W, H, (local @ box_prev.T)[:, :3])
    assert np.abs(now_px - px[on_box]).max() < 2e-3  # the coordinates are the point at the pixel centre
    assert np.abs(d["motion"][on_box] - (prev_px - now_px)).max() < 2e-3
    assert np.abs(d["motion"][on_box]).max() > 2.0  # it did move
    # nothing moves: exactly 0
    still = r.render(sc, CAM, outputs=("motion",), previous=CAM)
    assert np.all(still["motion"] == 0.0)


# -- intrinsics -------------------------------------------------------------------------------------------------------------


def checkerboard(n=(7, 5), square=0.25):
    """A board in the z = 0 plane, black and white unlit squares (two sub-meshes), corner (0, 0) at the origin."""
    white, black = [], []
    for i in range(n[0]):
        for j in range(n[1]):
            q = P.plane((square, square))
            pos = np.asarray(q.positions, np.float64)  # (x, 0, z) facing +y, rotated 90 degrees about x: (x, -z, 0) facing +z
            pos = np.stack([pos[:, 0] + (i + 0.5) * square, (j + 0.5) * square - pos[:, 2], pos[:, 1]], axis=1)
            (white if (i + j) % 2 else black).append((pos, np.asarray(q.indices)))

    def merge(parts):
        pos = np.concatenate([p for p, _ in parts])
        idx = np.concatenate([i + k * 4 for k, (_, i) in enumerate(parts)])
        return MeshData.build(pos.astype(np.float32), idx.astype(np.uint32), normals=np.tile([0.0, 0.0, 1.0], (len(pos), 1)))

    model = Model("board", [SubMesh("white", merge(white), 0), SubMesh("black", merge(black), 1)],
                  [unlit((1.0, 1.0, 1.0)), unlit((0.0, 0.0, 0.0))])
    return model


def test_checkerboard_corners_project_through_K_within_a_tenth_of_a_pixel(gpu):
    """A camera made from an off-centre K with fx != fy and a cam_to_world (OpenCV): the board's inner corners projected
    with that K and pose (numpy, no renderer code) are found in the rendered image within 0.1 px. The image's edges are
    found per row and column (the colour flips between two pixel centres) and a line is fitted to each board line."""
    w, h = 320, 240
    K = np.array([[300.0, 0.0, 171.3], [0.0, 280.0, 112.6], [0.0, 0.0, 1.0]])
    # OpenCV camera 2.2 m in front of the board (+z of the board towards the camera), tilted
    ang = math.radians(18.0)
    R_cv = np.array([[1, 0, 0], [0, -1, 0], [0, 0, -1]], np.float64)  # looking down -z of the board, y down
    tilt = np.array([[math.cos(ang), 0, math.sin(ang)], [0, 1, 0], [-math.sin(ang), 0, math.cos(ang)]])
    roll = np.array([[math.cos(0.1), -math.sin(0.1), 0], [math.sin(0.1), math.cos(0.1), 0], [0, 0, 1]])
    R = tilt @ R_cv @ roll
    centre = np.array([0.875, 0.625, 0.0])
    pos = centre - R[:, 2] * 2.2
    c2w = np.eye(4)
    c2w[:3, :3], c2w[:3, 3] = R, pos
    cam = Camera.from_intrinsics(K, w, h, near=0.1, far=20.0, cam_to_world=c2w)
    assert np.allclose(cam.intrinsics(w, h), K)
    assert np.allclose(cam.cam_to_world("opencv"), c2w, atol=1e-12)
    sc = Scene()
    sc.add("board", checkerboard())
    img = Renderer((w, h), gpu=gpu, cache_dir=False).render(sc, cam).astype(np.float64)[..., 0] > 127

    def proj(pts):
        q = (pts - pos) @ R  # world -> OpenCV camera
        return np.stack([K[0, 0] * q[:, 0] / q[:, 2] + K[0, 2], K[1, 1] * q[:, 1] / q[:, 2] + K[1, 2]], axis=1)

    def fit(a, b):
        """A board line through image points a -> b: x = f(y) (or y = f(x)) fitted to the colour flips near it."""
        steep = abs(b[1] - a[1]) > abs(b[0] - a[0])
        pts = []
        span = np.linspace(0.0, 1.0, 400)
        for s in np.unique(np.round(a[1 if steep else 0] + span * (b[1 if steep else 0] - a[1 if steep else 0])).astype(int)):
            u = (s - a[1 if steep else 0]) / (b[1 if steep else 0] - a[1 if steep else 0])
            guess = a[0 if steep else 1] + u * (b[0 if steep else 1] - a[0 if steep else 1])
            lo = int(math.floor(guess)) - 2
            line = img[s, lo:lo + 6] if steep else img[lo:lo + 6, s]
            flips = np.nonzero(line[1:] != line[:-1])[0]
            if len(flips) == 1:
                pts.append((s, lo + flips[0] + 0.5))  # the edge lies between the two pixel centres
        pts = np.array(pts)
        k, c = np.polyfit(pts[:, 0], pts[:, 1], 1)
        return steep, k, c

    sq = 0.25
    # each inner board line, fitted once along the whole board (perspective keeps lines straight)
    vert = {i: fit(*proj(np.array([[i * sq, 0.02 * sq, 0], [i * sq, 4.98 * sq, 0]]))) for i in range(1, 7)}
    horiz = {j: fit(*proj(np.array([[0.02 * sq, j * sq, 0], [6.98 * sq, j * sq, 0]]))) for j in range(1, 5)}
    err = []
    for i in range(1, 7):
        for j in range(1, 5):
            expect = proj(np.array([[i * sq, j * sq, 0.0]]))[0]
            (steep_v, kv, cv), (steep_h, kh, ch) = vert[i], horiz[j]  # x = kv y + cv (steep), y = kh x + ch
            assert steep_v and not steep_h
            y = (kh * cv + ch) / (1 - kh * kv)
            x = kv * y + cv
            err.append(np.hypot(x - expect[0], y - expect[1]))
    err = np.array(err)
    print("checkerboard corner error px: max", err.max(), "median", np.median(err))
    assert err.max() < 0.1, err.max()


# -- layers, culling, ids ----------------------------------------------------------------------------------------------------


def test_first_layer_shows_the_blended_surface_in_front_and_opaque_sees_through_it(r):
    sc = Scene()
    sc.add("wall", Model.single("box", P.box((3.0, 2.0, 0.2)), unlit((0.2, 0.6, 0.2))), transform((0, 0.8, -0.5)))
    glass = Material(base_color=(0.7, 0.8, 1.0, 0.4), alpha_mode="blend", roughness=0.1)
    sc.add("glass", Model.single("pane", P.box((1.0, 1.0, 0.02)), glass), transform((0.1, 0.7, 1.2)), semantic_class="glass")
    op = r.render(sc, CAM, outputs=("instance", "depth", "semantic"))
    first = r.render(sc, CAM, outputs=("instance", "depth", "semantic", "normal"), layer="first")
    pane = first["instance"] == 2
    assert pane.sum() > 30
    assert set(np.unique(op["instance"][pane])) <= {0, 1}  # seen through
    both = pane & (op["instance"] == 1)
    assert np.all(first["depth"][both] < op["depth"][both] - 0.5)
    assert np.all(first["semantic"][pane] == first.metadata["ids"]["classes"]["glass"])
    assert np.all(op["semantic"] == 0)
    assert np.allclose(first["normal"][pane & interior(pane)] @ np.array([0, 0, 1.0]), 1.0, atol=2e-3)  # the pane faces +z
    away = ~pane & (first["instance"] > 0)
    assert np.array_equal(first["instance"][away], op["instance"][away])
    assert first.metadata["layer"] == "first" and op.metadata["layer"] == "opaque"


def test_outputs_cost_nothing_unless_asked(r):
    sc, _ = plane_sphere_scene(24)
    r.render(sc, CAM)
    assert r.last_stats["passes"]["data"]["ran"] is False
    r.render(sc, CAM, outputs=("depth",))
    p = r.last_stats["passes"]
    assert p["gbuffer"]["ran"] and not p["data"]["ran"] and not p["lighting"]["ran"]  # only the G-buffer for depth
    r.render(sc, CAM, outputs=("instance",))
    p = r.last_stats["passes"]
    assert p["data"]["ran"] and not p["gbuffer"]["ran"] and not p["tonemap"]["ran"]
    assert "data_coords" not in r.last_resources and "data_motion" not in r.last_resources
    d = r.render(sc, CAM, outputs="color,instance,coordinates,motion,motion_next")
    assert {"data_coords", "data_motion", "data_motion_next"} <= set(r.last_resources)
    assert all(np.all(np.isfinite(v)) for v in d.values() if v.dtype.kind == "f")
    assert np.all(d["motion"] == 0) and np.all(d["motion_next"] == 0)  # no previous or next frame: nothing moves


def test_ids_are_stable_across_cameras_and_the_depth_mask_is_the_instance_mask(r):
    sc, _ = plane_sphere_scene(32)
    sc.objects[1].semantic_class = "ball"
    a = r.render(sc, CAM, outputs=("instance", "depth", "semantic"))
    other = Camera(position=(-2.0, 2.5, 3.0), target=(0.2, 0.6, -0.3), fov_y=40.0, near=0.05, far=60.0)
    b = r.render(sc, other, outputs=("instance", "semantic"))
    assert a.metadata["ids"] == b.metadata["ids"]
    assert a.ids.lookup(2) == {"object": "ball", "instance": 0, "submesh": "sphere", "class": "ball"}
    assert np.array_equal(a["instance"] > 0, a["depth"] > 0)  # the data pass draws what the G-buffer draws
    assert set(np.unique(a["semantic"])) == {0, 1}
    fixed = r.render(sc, CAM, outputs=("semantic",), classes={"ball": 7})
    assert set(np.unique(fixed["semantic"])) == {0, 7}
    with pytest.raises(SettingsError, match="classes"):
        r.render(sc, CAM, outputs=("semantic",), classes=["car"])


def test_bad_requests_are_one_line(r):
    sc, _ = plane_sphere_scene(16)
    for kw, msg in ((dict(outputs=("depht",)), "unknown output 'depht'"), (dict(outputs=()), "at least one"),
                    (dict(outputs=("depth",), layer="top"), "layer='top'"), (dict(layer="first"), "goes with outputs"),
                    (dict(outputs=("motion",), previous="x"), "previous"), (dict(outputs=("depth",), debug_view="normal"), "give one")):
        with pytest.raises(SettingsError, match=msg):
            r.render(sc, CAM, **kw)
    with pytest.raises(SettingsError, match="render_scale=1"):
        r.render(sc, CAM, outputs=("depth",), live={"render_scale": 0.5})
