"""One Renderer hammered from four threads: every frame is the single-threaded frame, and the process lives.

The hammering runs in a subprocess, so a wgpu panic (which aborts the process) is a failing test with its
exit status, not a dead pytest.
"""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from wgpu_cars.errors import SettingsError
from wgpu_cars.renderer import Renderer

SCRIPT = textwrap.dedent("""
    import sys, threading
    import numpy as np
    from wgpu_cars.renderer import Renderer
    from wgpu_cars.scene import Light, Material, Model, Scene
    from wgpu_cars.scene import primitives as P

    def scene(k):
        # two scenes of different instance counts: their frames rewrite the shared instance and light streams
        sc = Scene(lights=[Light("directional", direction=(-0.3, -1, -0.2), intensity=3, cast_shadows=True),
                           Light("point", position=(0, 1.5, k * 0.3), intensity=4, range=6)])
        t = np.tile(np.eye(4), (k, 1, 1))
        t[:, 0, 3] = np.linspace(-2, 2, k)
        sc.add("balls", Model.single("ball", P.sphere(0.3, 12, 6), Material(base_color=(0.8, 0.3, 0.2, 1))), t)
        sc.add("floor", Model.single("floor", P.plane((8, 8)), Material()), np.diag([1, 1, 1, 1.0]) @ np.eye(4))
        return sc

    scenes = [scene(3), scene(40)]
    r = Renderer((48, 32), settings={"ssao.enabled": False, "bloom.mode": "off", "shadows.map_size": 256}, cache_dir=False)
    ref = [(r.render(s), r.render_hdr(s)) for s in scenes]
    assert not np.array_equal(ref[0][0], ref[1][0])
    bad, errors = [], []

    def work(i):
        try:
            for n in range(6):
                k = (i + n) % 2
                if n % 3 == 2:
                    got, want = r.render_hdr(scenes[k]), ref[k][1]
                else:
                    got, want = r.render(scenes[k]), ref[k][0]
                if not np.array_equal(got, want):
                    bad.append((i, n, k))
        except BaseException as exc:
            errors.append(f"thread {i}: {type(exc).__name__}: {exc}")

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    print(f"frames {4 * 6}, wrong {len(bad)} {bad[:5]}, errors {errors[:3]}")
    sys.exit(1 if bad or errors else 0)
""")


def test_one_renderer_from_four_threads(gpu):
    p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"rc {p.returncode} (134 = abort):\n{p.stdout[-2000:]}\n{p.stderr[-3000:]}"
    assert "wrong 0" in p.stdout


@pytest.mark.parametrize("size", [(2.7, 3.9), (64.5, 64), (True, 4), ("wide", 3), (64,), (float("nan"), 4), (0, 8), (20000, 8)])
def test_renderer_refuses_sizes_that_are_not_whole_pixels(gpu, size):
    with pytest.raises(SettingsError, match="size must be"):
        Renderer(size=size, gpu=gpu, cache_dir=False)


def test_renderer_takes_integral_sizes(gpu):
    assert Renderer(size=(np.int64(8), 6.0), gpu=gpu, cache_dir=False).size == (8, 6)
