"""GPU tiled light culling: conservative (no lit pixel misses its light), tight (depth range), deterministic."""

import numpy as np
import pytest

from wgpu_cars.gpu import textures as T
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene.builtin import cars_scene

SIZE = (320, 180)


def tile_masks(r):
    """(tiles_y, tiles_x, 4) uint32 masks of the last frame, and its packed lights."""
    return T.read(r.device, r.last_resources["light_tiles"]), r.last_frame.lights


def view_positions(r, sc):
    depth = r.read_resource("depth")[..., 0]
    cam = sc.camera
    w, h = SIZE
    vp = cam.projection(w / h) @ cam.rotation()
    inv = np.linalg.inv(vp)
    ys, xs = np.mgrid[0:h, 0:w]
    ndc = np.stack([(xs + 0.5) / w * 2 - 1, 1 - (ys + 0.5) / h * 2, depth, np.ones_like(depth)], -1)
    p = ndc @ inv.T
    return p[..., :3] / p[..., 3:4], depth > 0  # camera-relative world positions


@pytest.fixture(scope="module")
def rendered(gpu):
    sc = cars_scene()
    r = Renderer(SIZE, gpu=gpu, cache_dir=False)
    r.keep_resources = True
    r.render(sc)
    return r, sc


def test_every_lit_pixel_has_its_light_in_the_tile_mask(rendered):
    r, sc = rendered
    masks, lp = tile_masks(r)
    pos, geo = view_positions(r, sc)
    first = lp.num_directional + lp.num_shadowed_local
    missing = 0
    for k in range(lp.num_binned):
        light = lp.lights[first + k]
        rel = np.asarray(light.position) - sc.camera.eye
        lit = geo & (np.linalg.norm(pos - rel, axis=-1) < light.range)  # inside the range sphere: may receive light
        ty, tx = np.nonzero(lit)
        bit = (masks[ty // 16, tx // 16, k // 32] >> np.uint32(k % 32)) & np.uint32(1)
        missing += int((bit == 0).sum())
    assert missing == 0


def test_depth_bounds_make_tiles_tight(rendered):
    r, sc = rendered
    masks, lp = tile_masks(r)
    per_tile = np.unpackbits(masks.view(np.uint8), axis=-1).sum(axis=-1)
    assert lp.num_binned >= 8
    assert per_tile.mean() < 1.5  # the screen-rectangle binning of the same lights gave 2.9 per tile at 720p
    # sky-only tiles get no lights at all
    _, geo = view_positions(r, sc)
    for ty in range(lp.tiles_y):
        for tx in range(lp.tiles_x):
            if not geo[ty * 16 : (ty + 1) * 16, tx * 16 : (tx + 1) * 16].any():
                assert per_tile[ty, tx] == 0


def test_masks_are_the_same_every_frame(rendered):
    r, sc = rendered
    a, _ = tile_masks(r)
    a = a.copy()
    r.render(sc)
    b, _ = tile_masks(r)
    assert np.array_equal(a, b)
