"""IBL: BRDF LUT vs a 16k-sample numpy reference, furnace tests, irradiance, prefilter, cache."""

import numpy as np
import pytest

from wgpu_cars.frame.shadows import CUBE_FACES
from wgpu_cars.gpu import textures as T
from wgpu_cars.passes import environment as envmaps
from wgpu_cars.passes import lighting
from wgpu_cars.passes.ibl import IBLCache
from wgpu_cars.qa.bench import Bench
from wgpu_cars.qa.reference import ibl as RI
from wgpu_cars.renderer import Renderer
from wgpu_cars.scene import Camera, Environment, Material, Model, Scene
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import equirect_directions, procedural_sky


@pytest.fixture(scope="module")
def lut_reference():
    return RI.brdf_lut(32, 16384)


def gpu_lut(gpu, size, samples):
    return IBLCache(gpu.device, cache_dir=False).generate_brdf_lut(size, samples)


def test_brdf_lut_with_the_originals_1024_samples_matches_the_reference(gpu, lut_reference):
    lut = gpu_lut(gpu, 32, 1024)
    err = np.abs(lut - lut_reference).max(axis=2)
    nv = (np.arange(32) + 0.5) / 32
    assert err[:, nv >= 0.05].max() <= 0.02
    assert err.max() <= 0.04
    # more samples converge on the reference
    assert np.abs(gpu_lut(gpu, 32, 8192) - lut_reference).max() < err.max()


def uniform_env(value=1.0, w=64):
    return Environment("equirect", "uniform", image=np.full((w // 2, w, 3), value, np.float32))


def furnace_scene(roughness, metallic):
    sc = Scene(environment=uniform_env())
    sc.add("ball", Model.single("ball", P.sphere(1.0, 48, 24), Material(base_color=(1, 1, 1, 1), roughness=roughness, metallic=metallic)))
    sc.camera = Camera(position=(0, 0, 3.2), target=(0, 0, 0), fov_y=45, near=0.5, far=10)
    return sc


# small IBL maps: a uniform environment needs no resolution, and the tests stay fast
FURNACE = {"ssao.enabled": False, "bloom.mode": "off", "lighting.specular_aa": False, "environment.cube_size": 64,
           "ibl.prefilter_size": 32, "ibl.irradiance_size": 8, "ibl.lut_size": 64}
ROUGH = (0.05, 0.25, 0.5, 0.75, 1.0)


@pytest.mark.parametrize("metallic", [0.0, 1.0])
def test_white_furnace_with_multiscatter_keeps_energy(renderer_factory, metallic):
    rd = renderer_factory((48, 48), FURNACE)  # one renderer: the IBL maps are made once
    rd.keep_resources = True
    for r in ROUGH:
        hdr = rd.render_hdr(furnace_scene(r, metallic))[..., :3]
        ball = rd.read_resource("depth")[..., 0] > 0
        v = hdr[ball]
        assert v.min() >= 0.95 and v.max() <= 1.0 + 2e-3, (r, metallic, v.min(), v.max())


def test_white_furnace_without_multiscatter_loses_energy_that_falls_with_smoothness(renderer_factory):
    losses = []
    rd = renderer_factory((48, 48), dict(FURNACE, **{"ibl.multiscatter": False}))
    rd.keep_resources = True
    for r in ROUGH:
        hdr = rd.render_hdr(furnace_scene(r, 1.0))[..., :3]
        ball = rd.read_resource("depth")[..., 0] > 0
        losses.append(1.0 - float(hdr[ball].mean()))
    print("single-scattering furnace loss by roughness", dict(zip(ROUGH, np.round(losses, 4))))
    assert all(b > a for a, b in zip(losses, losses[1:]))  # rougher loses more
    assert losses[0] < 0.02 and losses[-1] > 0.15


def ibl_maps(renderer_factory, env, settings=None):
    r = renderer_factory((8, 8), settings)
    sc = Scene(environment=env)
    sc.add("dot", Model.single("dot", P.sphere(0.1, 8, 4), Material()))
    r.render(sc)
    return r, r.last_resources


def cube_faces(device, tex, mip=0):
    return np.stack([T.read(device, tex, mip, f)[..., :3] for f in range(6)])


def cube_texel_dirs(size):
    out = np.zeros((6, size, size, 3))
    st = (np.arange(size) + 0.5) / size * 2 - 1
    for f, (F, S, T_) in enumerate(CUBE_FACES):
        d = np.array(F)[None, None] + st[None, :, None] * np.array(S) + st[:, None, None] * np.array(T_)
        out[f] = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return out


def test_irradiance_of_a_uniform_environment_equals_it(renderer_factory, gpu):
    r, res = ibl_maps(renderer_factory, uniform_env(1.0))
    irr = cube_faces(gpu.device, res["ibl_irradiance"])
    assert np.abs(irr - 1.0).max() <= 1e-3


def test_irradiance_of_a_bright_hemisphere_matches_the_cosine_integral(renderer_factory, gpu):
    w = 256
    d = equirect_directions(w // 2, w)
    img = np.where(d[..., 1:2] > 0, 1.0, 0.0).astype(np.float32) * np.ones(3, np.float32)
    r, res = ibl_maps(renderer_factory, Environment("equirect", "upper hemisphere", image=img), {"ibl.irradiance_samples": 2048})
    irr = cube_faces(gpu.device, res["ibl_irradiance"])[..., 0]
    dirs = cube_texel_dirs(irr.shape[1])
    analytic = (1.0 + dirs[..., 1]) / 2.0  # (1/pi) integral over the lit hemisphere of cos
    err = np.abs(irr - analytic)
    print(f"hemisphere irradiance: max abs error {err.max():.4f}, mean {err.mean():.5f}")
    assert err.max() < 0.03 and err.mean() < 0.006
    # the brute-force integral over the actual texels agrees with the analytic one
    sample = dirs.reshape(-1, 3)[::97]
    brute = RI.irradiance_brute_force(Environment("equirect", "h", image=img), sample)[:, 0]
    assert np.abs(brute - (1 + sample[:, 1]) / 2).max() < 0.01


def test_prefiltered_mip0_reproduces_the_environment(renderer_factory, gpu):
    w = 512
    d = equirect_directions(w // 2, w)
    img = (0.5 + 0.5 * d * np.array([1.0, 0.6, -0.8])).astype(np.float32) * np.array([2.0, 1.0, 0.5], np.float32)
    env = Environment("equirect", "gradient", image=img)
    r, res = ibl_maps(renderer_factory, env)
    pre = cube_faces(gpu.device, res["ibl_prefilter"], 0)
    cube = res["env_cube"]
    level = int(np.log2(cube.width // pre.shape[1]))
    src = cube_faces(gpu.device, cube, level)  # the box-filtered environment at the prefilter's size
    assert np.abs(pre - src).max() <= 2e-3 * src.max()
    # and it is the environment: compare with the analytic function at the texel directions
    dirs = cube_texel_dirs(pre.shape[1])
    exact = (0.5 + 0.5 * dirs * np.array([1.0, 0.6, -0.8])) * np.array([2.0, 1.0, 0.5])
    assert np.abs(pre - exact).max() < 0.02


def test_prefilter_levels_get_blurrier(renderer_factory, gpu):
    r, res = ibl_maps(renderer_factory, procedural_sky(256))
    pre = res["ibl_prefilter"]
    contrast = [float(cube_faces(gpu.device, pre, m).max()) for m in range(pre.mip_level_count)]
    assert all(b <= a * 1.001 for a, b in zip(contrast, contrast[1:]))  # the sun spreads out level by level


def test_second_run_with_the_same_environment_skips_the_precompute(gpu, tmp_path):
    sc = Scene(environment=procedural_sky(128))
    sc.add("dot", Model.single("dot", P.sphere(0.1, 8, 4), Material()))
    a = Renderer((8, 8), gpu=gpu, cache_dir=tmp_path)
    a.render(sc)
    assert a.ibl.precompute_runs == 1 and a.last_stats["ibl"]["source"] == "computed"
    a.render(sc)
    assert a.ibl.precompute_runs == 1 and a.last_stats["ibl"]["source"] == "memory"
    b = Renderer((8, 8), gpu=gpu, cache_dir=tmp_path)  # a new process would see the same files
    b.render(sc)
    assert b.ibl.precompute_runs == 0 and b.ibl.lut_runs == 0 and b.last_stats["ibl"]["source"] == "disk"
    assert np.array_equal(T.read(gpu.device, a.last_resources["ibl_prefilter"], 1, 2),
                          T.read(gpu.device, b.last_resources["ibl_prefilter"], 1, 2))
    c = Renderer((8, 8), settings={"ibl.prefilter_samples": 64}, gpu=gpu, cache_dir=tmp_path)  # other settings: other key
    c.render(sc)
    assert c.ibl.precompute_runs == 1


def test_no_environment_means_no_ibl_bindings(renderer_factory):
    sc = Scene()
    sc.add("dot", Model.single("dot", P.sphere(0.1, 8, 4), Material()))
    r = renderer_factory((8, 8))
    r.render(sc)
    assert "ibl_irradiance" not in r.last_graph.available and r.last_stats["ibl"]["source"] == "none"
    assert any(p.name == "lighting" for p in r.last_graph.order)
    prog_groups = [g.label for g in lighting.program("pbr", lighting.Variant()).groups if g]
    assert not any("ibl" in label for label in prog_groups)
    assert r.last_stats["passes"]["skybox"]["reason"] == "missing input env_cube: scene has no environment"


def test_split_sum_ibl_is_close_to_the_monte_carlo_ground_truth(gpu):
    # spheres under the default sky, IBL only, against the reflected-radiance integral of the
    # same material model (reference/groundtruth.py). The split sum with the Schlick-GGX LUT
    # is an approximation: dielectrics land within a few percent, metals within about 10%.
    b = Bench(None, (320, 144), 1, True, gpu=gpu)
    b.cache_dir = False
    res = b.ibl_ground_truth(size=(320, 144), per_sphere=25, samples=256, only=("default IBL, single scattering",))
    assert res["points"] == 250
    c = res["configs"][0]
    for name, bias in c["bias_by_sphere"].items():
        assert abs(bias) < (0.06 if name.startswith("dielectric") else 0.12), (name, bias)
    assert c["median_abs_rel"] < 0.08


def test_the_environment_cube_comes_from_the_disk_cache_on_a_second_start(gpu, tmp_path, monkeypatch):
    # a warm start compiles neither the equirect conversion nor the mip chain: the cube is read back
    sc = Scene(environment=procedural_sky(128))
    sc.add("ball", Model.single("ball", P.sphere(0.4, 16, 8), Material(metallic=1.0, roughness=0.2)))
    a = Renderer((32, 24), gpu=gpu, cache_dir=tmp_path)
    first = a.render(sc)
    assert list(tmp_path.glob("envcube-*.npz"))

    def no_build(*args, **kw):
        raise AssertionError("the cube was built again")

    monkeypatch.setattr(envmaps, "build_cube", no_build)
    b = Renderer((32, 24), gpu=gpu, cache_dir=tmp_path)
    assert np.array_equal(b.render(sc), first)
    cube_a, cube_b = a.last_resources["env_cube"], b.last_resources["env_cube"]
    for m in range(cube_a.mip_level_count):
        assert np.array_equal(T.read(gpu.device, cube_a, m, 3), T.read(gpu.device, cube_b, m, 3))
