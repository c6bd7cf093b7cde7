"""bench --truth: a configuration's errors against the path-traced truth (qa/bench.py truth_errors, truth_pass_errors)."""

from __future__ import annotations

import math

import numpy as np

from wgpu_cars.qa.bench import Bench, truth_errors
from wgpu_cars.qa.truth import resolved_settings
from wgpu_cars.scene import Camera, Material, Model, Scene, transform
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import procedural_sky
from wgpu_cars.scene.lights import Light


def _scene():
    sc = Scene("bench-truth", environment=procedural_sky(64, sun_radiance=0.0))
    sc.add("ground", Model.single("g", P.plane(), Material(roughness=0.9)), transform(scale=(8.0, 1.0, 8.0)))
    sc.add("box", Model.single("b", P.box(), Material(base_color=(0.8, 0.3, 0.2, 1.0), roughness=0.4)), transform(position=(0, 0.5, 0)))
    sc.lights.append(Light("directional", intensity=3.0, direction=(-0.5, -0.8, -0.3), cast_shadows=True))
    sc.camera = Camera(position=(2.5, 2.0, 3.0), target=(0.0, 0.3, 0.0), fov_y=45.0)
    return sc


def test_bench_measures_against_the_truth(gpu):
    sc = _scene()
    b = Bench(sc, (48, 27), frames=1, quick=True, gpu=gpu, log=lambda s: None)
    b.cache_dir = False
    b.truth_spp = 8
    info = b.make_truth()
    assert 0.0 <= info["noise_flip_halves"] < 0.5 and info["gi_fraction"] > 0.0
    b.reference()
    base = b.errors({}, None)["truth"]
    for k in ("flip", "flip_p99", "hdr_rel_mean", "hdr_rel_p99", "flip_full", "ao_bias", "ao_rmse", "shadow_rmse"):
        assert math.isfinite(base[k]), k
    assert base["ambient_bands"] and all(0.2 < v["ratio"] < 5.0 for v in base["ambient_bands"].values())
    # a frame without the sun's shadow is further from the truth than the defaults
    unshadowed = b.errors({"shadows.enabled": False}, None)["truth"]
    assert unshadowed["flip"] > base["flip"] and unshadowed["hdr_rel_mean"] > base["hdr_rel_mean"]
    # the truth against itself is no error
    own = truth_errors(b.truth, b.truth.rgb("direct"), resolved_settings(sc))
    assert own["flip"] < 1e-6 and own["hdr_rel_mean"] < 1e-6
    assert np.all(np.isfinite(b.truth.rgb("full")))
