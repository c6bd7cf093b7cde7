"""An environment panorama with an asymmetric marker, seen from inside, reads the right way round (not mirrored)
in the raster image AND in the path-traced truth.

The convention (scene/environment.py, common/envmap.wgsl, docs/truth.md): u = atan2(d.z, d.x) / 2pi + 0.5,
v = acos(d.y) / pi, so the centre of the panorama (u = 0.5, v = 0.5) is the direction +X, and u grows towards
+Z. A camera at the origin looking along +X with +Y up has +Z on its right (right = forward x up), so the image
must show the panorama as it is stored: a marker to the right of the centre in the file is to the right of the
centre on screen. A mirror of u (u -> 1 - u, e.g. atan2(-d.z, d.x) in the shader or a flipped image in the
loader) keeps the centre and moves the second marker to the left: this test fails on it (planted and seen).
"""

from __future__ import annotations

import numpy as np

from wgpu_cars.qa.truth import export, resolved_settings
from wgpu_cars.qa.truth.render import render
from wgpu_cars.scene import Camera, Scene
from wgpu_cars.scene.environment import Environment


def marker_panorama(h=64):
    w = 2 * h
    img = np.full((h, w, 3), 0.05, np.float32)
    v0 = h // 2

    def blob(u, rgb, r=3):
        c = int(u * w)
        img[v0 - r:v0 + r, c - r:c + r] = rgb

    blob(0.5, (4.0, 0.0, 0.0))  # red at the centre: +X
    blob(0.6, (0.0, 4.0, 0.0))  # green at u = 0.6: 36 degrees from +X towards +Z
    return Environment("equirect", "marker", image=img)


def _centres(img):
    red = img[..., 0] - img[..., 1]
    green = img[..., 1] - img[..., 0]
    cols = np.arange(img.shape[1])
    rc = float((np.clip(red, 0, None).sum(axis=0) * cols).sum() / max(np.clip(red, 0, None).sum(), 1e-9))
    gc = float((np.clip(green, 0, None).sum(axis=0) * cols).sum() / max(np.clip(green, 0, None).sum(), 1e-9))
    return rc, gc


def _scene():
    sc = Scene("panorama", environment=marker_panorama())
    sc.camera = Camera(position=(0.0, 0.0, 0.0), target=(1.0, 0.0, 0.0), fov_y=60.0)
    return sc


def test_panorama_reads_the_right_way_round_in_raster_and_truth(renderer_factory):
    size = (64, 32)
    sc = _scene()
    raster = renderer_factory(size, {"bloom.mode": "off"}).render_hdr(sc)[..., :3]
    ts = export(sc, resolved_settings(sc), size)
    truth = render(ts, spp=2, max_depth=1, use_cache=False).rgb("full")
    for name, img in (("raster", raster), ("truth", truth)):
        rc, gc = _centres(img)
        assert abs(rc - (size[0] - 1) / 2) < 2.0, f"{name}: the panorama's centre (+X) is at column {rc:.1f}, not the middle"
        # 36 degrees right of the centre: tan(36) / tan(half the horizontal fov) x half the width
        want = (size[0] - 1) / 2 + np.tan(np.radians(36.0)) / (np.tan(np.radians(30.0)) * size[0] / size[1]) * size[0] / 2
        assert gc > rc, f"{name}: the marker at u = 0.6 (towards +Z) is left of the centre: the panorama is mirrored"
        assert abs(gc - want) < 2.5, f"{name}: the marker at u = 0.6 is at column {gc:.1f}, expected {want:.1f}"
