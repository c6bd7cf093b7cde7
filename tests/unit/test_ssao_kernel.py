"""The SSAO sample kernel the pass uploads, against the original's published distribution (LearnOpenGL, SSAO):

    sample = normalize(rand(-1, 1), rand(-1, 1), rand(0, 1)) * rand(0, 1)
    sample *= lerp(0.1, 1.0, (i / n)^2)

so sample i lies in the +z half of the ball of radius lerp(0.1, 1, (i/n)^2) (an envelope that a kernel scaled by
lerp(0.1, 1, i/n) breaks for about half its samples), and with the uniform radius factor the mean length is
0.5 (0.1 + 0.9 mean((i/n)^2)) = 0.5 (0.1 + 0.9 (n - 1)(2n - 1) / (6 n^2)): the samples cluster near the centre.
The GPU tests (tests/gpu/test_ssao.py) only see occluded or open, which either kernel gives.
"""

import numpy as np
import pytest

from wgpu_cars.passes.ssao import MAX_SAMPLES, SSAOPass, make_kernel


def envelope(n):
    t = np.arange(n) / n
    return 0.1 + 0.9 * t * t


@pytest.mark.parametrize("n", [4, 8, 16, 32, 64])
def test_the_uploaded_kernel_lies_in_the_hemisphere_under_the_originals_envelope(n):
    k = SSAOPass().kernel(n)
    assert k.shape == (MAX_SAMPLES, 4) and not k[n:].any() and not k[:, 3].any()
    v = k[:n, :3].astype(np.float64)
    assert np.all(v[:, 2] >= 0.0)  # +z: the hemisphere around the normal
    length = np.linalg.norm(v, axis=1)
    assert np.all(length <= envelope(n) * (1 + 1e-6)), np.flatnonzero(length > envelope(n) * (1 + 1e-6))


def test_the_kernel_clusters_near_the_centre_as_the_original():
    n = 64
    means = [np.linalg.norm(make_kernel(n, seed)[:, :3].astype(np.float64), axis=1).mean() for seed in range(16)]
    expect = 0.5 * (0.1 + 0.9 * (n - 1) * (2 * n - 1) / (6 * n * n))  # 0.1965; a lerp(0.1, 1, i/n) kernel gives 0.271
    # the sample-to-sample spread of the mean over 16 seeds of 64 samples is about 0.005
    assert abs(float(np.mean(means)) - expect) < 0.02, (np.mean(means), expect)
