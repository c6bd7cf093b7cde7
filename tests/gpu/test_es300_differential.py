"""Differential tests: the GLSL ES 3.00 reference set against the WGSL port, on the same inputs.

The WGSL side is the real pass (wgpu_cars.qa.testing.PassHarness); the GLSL side
is shaders_wgsl/es300 compiled by glslang, split by spirv-opt and run through
naga by wgpu_cars.qa.es300.EsProgram, on the same GPU textures and samplers and
the same uniform values (taken from the harness's frame: matrices, packed
lights, ambient).

Tolerance: 1e-3, absolute for values up to 1 and relative above. The GLSL
side renders into rgba32float. Where the pass writes an fp16 target (HDR,
bloom, SSAO), that target keeps 11 significant bits, and lavapipe rounds
float -> half toward zero (measured: the WGSL values sit up to 2^-10 = 9.8e-4
relative below the fp32 GLSL values, never above), so a relative bound is
the only one that holds for HDR values above 2 whatever the maths. For the
tone map and the post filters, whose pass writes rgba8unorm, the WGSL program
is also run with its target swapped to rgba32float (same module, same
constants, same bind group) and compared absolutely before quantisation;
the pass itself is then checked at 8 bits.

Coverage, per pass (docs/testing.md has the same table):

* gbuffer (vertex and fragment: TBN, mirrored instances, every map, packed ARM, mask and dither, specular AA), the
  deformed gbuffer vertex stage (skins of 4 and 8 influences, morphed positions, normals and tangents; not flat normals),
  shadow depth (cascades, point cube faces, spot, alpha-tested casters), lighting (both BRDFs, emission, SSAO at
  full and half resolution, the bright target, IBL single and multiple scattering, and the sun's shadow lookup:
  hard / PCF / Poisson, one map and 3 cascades), ssao, ssao_blur, skybox, bloom_blur (Gaussian), bloom_mips
  (first and later downsamples, tent upsample), tonemap (every operator and encoding), post filters, FXAA, resolve
  (tent, exact half, Catmull-Rom; display and HDR): here.
* Point and spot shadow lookups: not here (they need cube-map arrays, which GLSL ES 3.00 lacks); their maps are
  compared here (shadow depth), their lookups by the ray-traced tests (tests/gpu/test_shadows.py).
* The IBL precompute (equirect_to_cube, ibl_irradiance, ibl_prefilter, ibl_brdf_lut): compute shaders, and
  GLSL ES 3.00 has no compute stage (it came with ES 3.10), so no ES 3.00 reference can exist. Their independent
  checks: the BRDF LUT against a 16k-sample numpy integration, irradiance of a uniform and of a half-bright
  environment against the cosine integral, the split sum against a Monte Carlo ground truth (tests/gpu/test_ibl.py),
  and the environment cube against the GPU's own cube sampling (tests/gpu/test_environment.py).
* light_tiles (the GPU light culling) and mipgen: no counterpart in the original; the tile masks are checked against
  a CPU test of every light (tests/gpu/test_light_tiles.py).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import wgpu
from fixtures.animated_gltf import bend_strip, morph_grid, quat_x
from fixtures.gltf_builder import Gltf
from fixtures.groups import skip

from wgpu_cars import vocab as V
from wgpu_cars.frame import drawlist
from wgpu_cars.frame import shadows as geo
from wgpu_cars.gpu import textures as T
from wgpu_cars.gpu import textures as Tx
from wgpu_cars.passes import post as post_mod
from wgpu_cars.passes import tonemap as tonemap_mod
from wgpu_cars.passes.bloom import BLOOM, BloomPass, down_program, up_program
from wgpu_cars.passes.lighting import LightingPass
from wgpu_cars.passes.post import RESOLVE_PARAMS, FxaaPass, PostFilterPass, fxaa_program, resolve_program
from wgpu_cars.passes.skybox import SkyboxPass
from wgpu_cars.passes.ssao import SSAOBlurPass, SSAOPass
from wgpu_cars.passes.tonemap import TonemapPass
from wgpu_cars.qa import es300
from wgpu_cars.qa.testing import PassHarness
from wgpu_cars.scene import Camera, Material, Model, Scene, TextureRef
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.gltf import load_gltf
from wgpu_cars.scene.lights import Light
from wgpu_cars.scene.material import SRGB_SLOTS
from wgpu_cars.scene.scene import transform
from wgpu_cars.settings import RenderSettings
from wgpu_cars.vocab import ALPHA_MODE
from wgpu_cars.vocab import SHADOW_FILTER as SHADOW_FILTERS

N = 32
TOL = 1e-3
U = wgpu.TextureUsage


@pytest.fixture(scope="module")
def tools():
    missing = {k: v for k, v in es300.tools().items() if k.endswith(".missing")}
    if missing:
        skip("glsl-es", "GLSL ES toolchain missing: " + "; ".join(missing.values()))


def es(name: str, *targets: str) -> es300.EsProgram:
    prog = next(p for p in es300.programs() if p.name == name)
    return dataclasses.replace(prog, targets=tuple(targets)) if targets else prog


def fp16_identical(w: np.ndarray, g: np.ndarray) -> float:
    """Fraction of WGSL fp16 texels equal to the fp32 GLSL value stored as fp16 (rounded to nearest or toward zero)."""
    nearest = g.astype(np.float16)
    toward_zero = np.where(np.abs(nearest.astype(np.float64)) > np.abs(g), np.nextafter(nearest, np.float16(0)), nearest)
    return float(np.mean((w == nearest.astype(np.float64)) | (w == toward_zero.astype(np.float64))))


def compare(name: str, wgsl: np.ndarray, glsl: np.ndarray, channels: int, relative: bool = True) -> float:
    """Max difference, absolute up to 1 and relative above (``relative``); asserts it is <= TOL."""
    w = wgsl[..., :channels].astype(np.float64)
    g = glsl[..., :channels].astype(np.float64)
    assert np.all(np.isfinite(w)) and np.all(np.isfinite(g)), f"{name}: non-finite output"
    err = np.abs(w - g) / (np.maximum(1.0, np.abs(g)) if relative else 1.0)
    worst = np.unravel_index(np.argmax(err), err.shape)
    same = f", {fp16_identical(w, g):.1%} of texels bit-identical after fp16 storage" if relative else ""
    print(f"{name}: max {'abs/rel' if relative else 'abs'} difference {err.max():.3g} "
          f"(abs {np.abs(w - g).max():.3g}) at {worst[:2]}: wgsl {w[worst]:.6g}, glsl {g[worst]:.6g}{same}")  # shown with -s
    assert err.max() <= TOL, f"{name}: WGSL and GLSL ES differ by {err.max():.3g} at pixel {worst[:2]} (wgsl {w[worst]}, glsl {g[worst]})"
    return float(err.max())


def texture(device, data: np.ndarray, fmt: str, label: str, mips: int = 1, layers: int = 1):
    """A texture of any size from (layers, mips) of (H, W, C) data, or one (H, W, C) array."""
    bpp, dtype, ch = T.FORMAT_INFO[fmt]
    levels = data if isinstance(data, list) else [[data]]
    h, w = levels[0][0].shape[:2]
    tex = T.create(device, (w, h), fmt, U.TEXTURE_BINDING | U.COPY_DST | U.RENDER_ATTACHMENT, mips=mips, layers=layers, label=label)
    for layer, chain in enumerate(levels):
        for mip, a in enumerate(chain):
            a = np.ascontiguousarray(np.asarray(a)[..., :ch].astype(dtype))
            device.queue.write_texture({"texture": tex, "mip_level": mip, "origin": (0, 0, layer)}, a,
                                       {"offset": 0, "bytes_per_row": a.shape[1] * bpp, "rows_per_image": a.shape[0]},
                                       (a.shape[1], a.shape[0], 1))
    return tex


def run_wgsl(h: PassHarness, prog, resources: dict, size) -> np.ndarray:
    """One full-screen draw of a WGSL program (group 1 = ``resources``) into its (swapped) targets."""
    dev = h.device
    views = {k: v.create_view() if isinstance(v, wgpu.GPUTexture) else v for k, v in resources.items()}
    bg = prog.groups[1].create(dev, views)
    out = T.create(dev, size, prog.targets[0][0], U.RENDER_ATTACHMENT | U.COPY_SRC, label="wgsl float target")
    enc = dev.create_command_encoder()
    rp = enc.begin_render_pass(color_attachments=[{"view": out.create_view(), "load_op": "clear", "store_op": "store",
                                                   "clear_value": (0, 0, 0, 0)}])
    rp.set_pipeline(prog.pipeline(dev))
    rp.set_bind_group(1, bg)
    rp.draw(3)
    rp.end()
    dev.queue.submit([enc.finish()])
    return T.read(dev, out)


def hdr_image(rng, n=N, specials=True) -> np.ndarray:
    """HDR radiance over the half-float range, with NaN, Inf, negative and maximal texels (as fp16 stores them)."""
    img = rng.uniform(0.0, 1.0, (n, n, 3)) * np.geomspace(1e-4, 3e4, n * n).reshape(n, n, 1)
    img = rng.permuted(img.reshape(-1, 3), axis=0).reshape(n, n, 3)
    if specials:
        img[0, :6] = [[np.nan, 0.5, 1.0], [np.inf, 0.0, 2.0], [-np.inf, -1.0, 0.3], [65504.0] * 3, [0.0] * 3, [1e-7, 2.0, -0.0]]
    with np.errstate(over="ignore", invalid="ignore"):
        return np.concatenate([img, np.ones((n, n, 1))], axis=-1).astype(np.float16).astype(np.float32)


# -- bloom blur ---------------------------------------------------------------------


@pytest.mark.parametrize("iterations", [1, 2])
def test_bloom_blur_matches(gpu, tools, iterations):
    h = PassHarness((N, N), gpu=gpu)
    src = h.texture(hdr_image(np.random.default_rng(1)), "rgba16float", label="bright")
    out = h.run(BloomPass, {"bright": src}, {"bloom": "rgba16float", "bloom_ping": "rgba16float"},
                settings={"bloom.mode": "gaussian", "bloom.iterations": iterations, "bloom.resolution": "full"})["bloom"]
    smp = h.frame.samplers["linear"]
    # the GLSL ping-pong mirrors the pass: horizontal first, the intermediate stored as rgba16float like bloom_ping
    tex = src
    for i in range(iterations):
        last = i == iterations - 1
        prog = es("bloom_blur", "rgba32float" if last else "rgba16float")
        if last:
            ref = prog.run(h.device, (N, N), {"horizontal": i % 2 == 0}, {"image": tex}, {"image": smp})[0]
        else:
            tex = _render_to_texture(h, prog, {"horizontal": True}, {"image": tex}, {"image": smp})
    compare(f"bloom_blur x{iterations}", out, ref, 3)
    assert ref[..., :3].max() > 1e3  # the bright texels went through


def _render_to_texture(h, prog, uniforms, textures, samplers):
    """Run ``prog`` and upload its result as a sampleable texture of its own format (the ping target)."""
    data = prog.run(h.device, (N, N), uniforms, textures, samplers)[0]
    return texture(h.device, data, prog.targets[0], "es300 ping")


# -- SSAO blur ----------------------------------------------------------------------


@pytest.mark.parametrize("half", [False, True], ids=["full", "half"])
@pytest.mark.parametrize("blur", ["box", "bilateral"])
def test_ssao_blur_matches(gpu, tools, blur, half):
    rng = np.random.default_rng(2)
    h = PassHarness((N, N), gpu=gpu)
    n_ao = N // 2 if half else N
    # occlusion in [0, 1] and view depths with steps (silhouettes), normals in a few patches
    ao = rng.uniform(0.0, 1.0, (n_ao, n_ao))
    depth = np.where(np.arange(n_ao)[None, :] < n_ao // 2, 2.0, 9.0) + rng.uniform(0.0, 0.3, (n_ao, n_ao))
    raw = np.stack([ao, depth], axis=-1).astype(np.float16).astype(np.float32)
    # cos 0.6-1 between neighbours
    normals = rng.normal(size=(4, 4, 3)).repeat(N // 4, 0).repeat(N // 4, 1) + rng.normal(scale=0.5, size=(N, N, 3))
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    gb_normal = np.concatenate([normals, np.ones((N, N, 1))], axis=-1).astype(np.float16).astype(np.float32)
    t_raw = texture(h.device, raw, "rg16float", "ssao_raw")
    t_n = h.texture(gb_normal, "rgba16float", label="gb_normal")
    out = h.run(SSAOBlurPass, {"ssao_raw": t_raw, "gb_normal": t_n}, {"ssao": ("rg16float", (n_ao, n_ao))},
                settings={"ssao.blur": blur})["ssao"]
    ref = es("ssao_blur", "rgba32float").run(h.device, (n_ao, n_ao), {"useBox": blur == "box"}, {"ssaoInput": t_raw, "gNormal": t_n})[0]
    compare(f"ssao_blur {blur} {'half' if half else 'full'}", out, ref, 2)
    assert np.ptp(ref[..., 0]) > 0.1  # not a constant image


# -- tone mapping ----------------------------------------------------------------------


@pytest.fixture(scope="module")
def tonemap_inputs(gpu):
    h = PassHarness((N, N), gpu=gpu)
    rng = np.random.default_rng(3)
    hdr = hdr_image(rng)
    hdr[1, :] = np.concatenate([np.linspace(0.0, 4.0, N)[:, None].repeat(3, 1), np.ones((N, 1))], axis=1)  # the toe and shoulder
    bloom = np.concatenate([rng.uniform(0.0, 1.0, (N // 2, N // 2, 3)), np.ones((N // 2, N // 2, 1))], -1).astype(np.float32)
    return h, h.texture(hdr, "rgba16float", label="hdr"), texture(h.device, bloom, "rgba16float", "bloom")


def _tonemap_glsl(h, t_hdr, t_bloom, op, enc, bloom, exposure, strength):
    u = {"useBloom": bloom, "exposure": exposure, "bloomStrength": strength, "toneMapper": V.TONEMAP[op],
         "encoding": V.ENCODING[enc]}
    return es("tonemap", "rgba32float").run(h.device, (N, N), u, {"scene": t_hdr, "bloomBlur": t_bloom},
                                            {"bloomBlur": h.frame.samplers["linear"]})[0]


@pytest.mark.parametrize("bloom", [False, True], ids=["no_bloom", "bloom"])
@pytest.mark.parametrize("encoding", list(V.ENCODING))
@pytest.mark.parametrize("operator", list(V.TONEMAP))
def test_tonemap_matches_before_quantisation(gpu, tools, tonemap_inputs, operator, encoding, bloom):
    h, t_hdr, t_bloom = tonemap_inputs
    exposure, strength = 0.7, 0.3
    prog = dataclasses.replace(tonemap_mod.program(operator, encoding, bloom), targets=(("rgba32float", None),))
    res = {"u_tonemap": h.device.create_buffer_with_data(data=tonemap_mod.TONEMAP_PARAMS.pack(exposure=exposure, bloom_strength=strength),
                                                          usage=wgpu.BufferUsage.UNIFORM), "t_hdr": t_hdr}
    if bloom:
        res.update({"t_bloom": t_bloom, "smp_linear": h.frame.samplers["linear"]})
    wgsl = run_wgsl(h, prog, res, (N, N))
    glsl = _tonemap_glsl(h, t_hdr, t_bloom, operator, encoding, bloom, exposure, strength)
    compare(f"tonemap {operator}/{encoding}/{'bloom' if bloom else '-'} (float)", wgsl, glsl, 3, relative=False)
    assert np.ptp(glsl[1, :, 0]) > 0.3  # the ramp spans the curve


@pytest.mark.parametrize("operator", list(V.TONEMAP))
def test_tonemap_pass_quantises_the_reference(gpu, tools, tonemap_inputs, operator):
    # the real pass (8-bit target): within half an LSB of the GLSL value, plus the 1e-3 budget
    h, t_hdr, t_bloom = tonemap_inputs
    out = h.run(TonemapPass, {"hdr": t_hdr},
                settings={"tonemap.operator": operator, "output.encoding": "srgb", "tonemap.exposure": 0.7})["ldr"]
    glsl = _tonemap_glsl(h, t_hdr, t_bloom, operator, "srgb", False, 0.7, 1.0)
    lsb = np.abs(out[..., :3].astype(np.float64) - glsl[..., :3].astype(np.float64) * 255.0)
    print(f"tonemap pass {operator}: max {lsb.max():.3f} LSB from the GLSL value")  # shown with -s
    assert lsb.max() <= 0.5 + 255.0 * TOL


# -- post filters --------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(V.POST_FILTER))
def test_post_filter_matches(gpu, tools, name):
    h = PassHarness((N, N), gpu=gpu)
    rng = np.random.default_rng(5)
    img = rng.integers(0, 256, (N, N, 4), dtype=np.uint8)
    img[:4, :4] = 255
    img[-4:, -4:] = 0  # clamped edges of the sharpen kernel
    t_ldr = h.texture(img, "rgba8unorm", label="ldr")
    prog = dataclasses.replace(post_mod.post_program(name), targets=(("rgba32float", None),))
    wgsl = run_wgsl(h, prog, {"t_ldr": t_ldr}, (N, N))
    glsl = es("post_filter", "rgba32float").run(h.device, (N, N), {"filterMode": V.POST_FILTER[name]}, {"screenTexture": t_ldr})[0]
    compare(f"post {name} (float)", wgsl, glsl, 3, relative=False)
    out = h.run(PostFilterPass, {"ldr": t_ldr}, settings={"post.filter": name})["ldr_post"]
    lsb = np.abs(out[..., :3].astype(np.float64) - glsl[..., :3].astype(np.float64) * 255.0)
    assert lsb.max() <= 0.5 + 255.0 * TOL


# -- deferred lighting (BRDF evaluation) -------------------------------------------------------

LIGHTS = [
    Light("directional", color=(1.0, 0.95, 0.9), intensity=1.5, direction=(0.3, -0.5, -0.8)),
    Light("point", color=(0.9, 1.0, 0.8), intensity=3.0, position=(0.5, 0.4, 1.0), range=6.0),
    Light("point", color=(1.0, 0.5, 0.2), intensity=2.0, position=(-0.4, -0.3, 0.2), range=1.5),
    Light("spot", color=(1.0, 0.7, 0.5), intensity=5.0, position=(-0.6, 0.8, 1.5), direction=(0.3, -0.4, -1.0),
          range=8.0, inner_angle=20.0, outer_angle=40.0),
]


def lighting_harness(gpu, settings=None):
    sc = Scene(ambient=(0.02, 0.03, 0.04), background=(0.1, 0.2, 0.3))
    sc.lights = LIGHTS
    sc.camera = Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov_y=50.0, near=0.1, far=50.0)
    return PassHarness((N, N), sc, settings=settings, gpu=gpu)


def gbuffer(h, rng):
    depth = rng.uniform(0.02, 0.05, (N, N)).astype(np.float32)  # 2-5 m in front of the camera
    depth[0, :5] = 0.0  # sky: neither side shades it (the depth test), both keep the clear colour
    p = h.positions(depth)
    n = rng.normal(size=(N, N, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    v = -p / np.linalg.norm(p, axis=-1, keepdims=True)
    n = np.where((np.sum(n * v, axis=-1) < 0)[..., None], -n, n)
    n[N // 2:, : N // 2] = (v + 0.8 * -np.asarray(LIGHTS[0].direction))[N // 2:, : N // 2]  # near the sun's half vector
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    albedo = rng.integers(0, 256, (N, N, 4), dtype=np.uint8)
    arm = rng.integers(0, 256, (N, N, 4), dtype=np.uint8)
    arm[2, :, 1] = 0  # roughness 0: clamped to 0.045
    arm[3, :, 2] = 255  # metals
    arm[..., 3] = 127  # the specular level 0.5 (F0 0.04, the reference's constant), common/gbuffer.wgsl
    emissive = rng.uniform(0.0, 2.0, (N, N, 3)) * (rng.uniform(size=(N, N, 1)) < 0.3)
    return {
        "depth": h.texture(depth, "depth32float", label="depth"),
        "gb_normal": h.texture(np.concatenate([n, np.ones((N, N, 1))], -1).astype(np.float32), "rgba16float", label="gb_normal"),
        "gb_albedo": h.texture(albedo, "rgba8unorm-srgb", label="gb_albedo"),
        "gb_arm": h.texture(arm, "rgba8unorm", label="gb_arm"),
        "gb_emissive": h.texture(np.concatenate([emissive, np.ones((N, N, 1))], -1).astype(np.float32), "rgba16float", label="gb_emissive"),
    }, depth


def frame_uniforms(h) -> dict:
    """The GLSL uniforms from the harness's frame: what the WGSL reads from u_frame, u_lighting and u_lights."""
    f = h.frame
    rot, proj = f.view_rot, f.proj
    w, hh = f.render_size
    lp = f.lights
    # the GLSL reference keeps the original's vec4 packing of a light
    lights = [{"positionRange": (*r["position"], r["inv_range"]), "directionKind": (*r["direction"], float(r["kind"])),
               "colorShadow": (*r["color"], float(r["shadow_slot"])), "spot": (r["cos_outer"], r["inv_cone"], 0.0, 0.0)}
              for r in lp.data[: len(lp.lights)]]
    return {"invViewProj": np.linalg.inv(proj @ rot), "view": rot, "viewport": (w, hh, 1.0 / w, 1.0 / hh), "ambient": f.ambient,
            "lights": lights, "lightCount": len(lp.lights), "directionalCount": lp.num_directional}


def glsl_lighting(h, inputs, uniforms, textures=None, samplers=None):
    tex = {"gDepth": inputs["depth"], "gNormal": inputs["gb_normal"], "gAlbedo": inputs["gb_albedo"], "gARM": inputs["gb_arm"],
           "gEmissive": inputs["gb_emissive"]}
    tex.update(textures or {})
    clear = [(*h.frame.background, 1.0), (0.0, 0.0, 0.0, 1.0)]
    return es("lighting", "rgba32float", "rgba32float").run(h.device, (N, N), {**frame_uniforms(h), **uniforms}, tex, samplers,
                                                             depth=inputs["depth"], clear=clear)


@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
def test_lighting_brdf_matches(gpu, tools, model):
    h = lighting_harness(gpu)
    inputs, depth = gbuffer(h, np.random.default_rng(6))
    wgsl_in = {k: v for k, v in inputs.items() if k != "gb_emissive"}
    out = h.run(LightingPass, wgsl_in, settings={"lighting.model": model})["hdr"]
    glsl = glsl_lighting(h, inputs, {"lightingModel": 0 if model == "pbr" else 1})[0]
    compare(f"lighting {model}", out, glsl, 3)
    assert np.allclose(glsl[0, :5, :3], h.frame.background)  # sky pixels untouched on the GLSL side too
    assert glsl[..., :3].max() > 1.0 and (glsl[..., :3] > 0).mean() > 0.9


@pytest.mark.parametrize("half_ao", [False, True], ids=["full_ao", "half_ao"])
def test_lighting_emissive_ssao_bright_match(gpu, tools, half_ao):
    h = lighting_harness(gpu)
    rng = np.random.default_rng(7)
    inputs, depth = gbuffer(h, rng)
    n_ao = N // 2 if half_ao else N
    # AO with the view depth of the (resampled) pixels in G, as the SSAO pass stores it
    view_depth = -(h.positions(depth) @ h.frame.view_rot[:3, :3].T)[..., 2]
    vd = view_depth[::2, ::2] if half_ao else view_depth
    ssao = texture(h.device, np.stack([rng.uniform(0.2, 1.0, (n_ao, n_ao)), vd], -1).astype(np.float32), "rg16float", "ssao")
    threshold = 0.8
    outs = h.run(LightingPass, {**inputs, "ssao": ssao}, {"hdr": "rgba16float", "bright": "rgba16float"},
                 settings={"ssao.resolution": "half" if half_ao else "full", "bloom.mode": "gaussian", "bloom.threshold": threshold})
    glsl = glsl_lighting(h, inputs, {"useEmissive": True, "useSSAO": True, "halfResAO": half_ao, "bloomThreshold": threshold},
                         {"ssao": ssao})
    compare(f"lighting emissive+ssao({'half' if half_ao else 'full'})", outs["hdr"], glsl[0], 3)
    compare("lighting bright target", outs["bright"], glsl[1], 3)
    assert 0.05 < (glsl[1][..., 0] > 0).mean() < 0.95  # the threshold split the image


@pytest.mark.parametrize("multiscatter", [False, True], ids=["single", "multiscatter"])
@pytest.mark.parametrize("model", ["pbr", "blinn_phong"])
def test_lighting_ibl_matches(gpu, tools, model, multiscatter):
    settings = RenderSettings().with_overrides({"environment.rotation": 35.0, "environment.intensity": 1.5})
    h = lighting_harness(gpu, settings)
    rng = np.random.default_rng(8)
    inputs, _ = gbuffer(h, rng)
    dev = h.device
    irr = texture(dev, [[rng.uniform(0.0, 1.0, (8, 8, 4))] for _ in range(6)], "rgba16float", "irradiance", layers=6)
    pre = texture(dev, [[rng.uniform(0.0, 3.0, (16 >> m, 16 >> m, 4)) for m in range(5)] for _ in range(6)], "rgba16float", "prefilter",
                  mips=5, layers=6)
    a = rng.uniform(0.0, 1.0, (16, 16, 1))
    lut = texture(dev, np.concatenate([a, rng.uniform(0.0, 1.0, (16, 16, 1)) * (1.0 - a)], -1), "rg16float", "brdf_lut")
    cube = lambda t: t.create_view(dimension="cube")  # noqa: E731
    wgsl_in = {k: v for k, v in inputs.items() if k != "gb_emissive"}
    out = h.run(LightingPass, {**wgsl_in, "ibl_irradiance": irr, "ibl_prefilter": pre, "brdf_lut": lut},
                settings={"lighting.model": model, "ibl.multiscatter": multiscatter})["hdr"]
    smp = h.frame.samplers["linear"]
    glsl = glsl_lighting(h, inputs, {"lightingModel": 0 if model == "pbr" else 1, "useIBL": True, "multiscatter": multiscatter,
                                     "iblParams": (*h.frame.env_rotation, h.frame.env_intensity, 4.0)},
                         {"irradianceMap": cube(irr), "prefilterMap": cube(pre), "brdfLUT": lut},
                         {"irradianceMap": smp, "prefilterMap": smp, "brdfLUT": smp})[0]
    compare(f"lighting ibl {model} {'ms' if multiscatter else 'ss'}", out, glsl, 3)


# -- SSAO and the skybox (beyond the brief's list: the rest of the per-pixel reference set) -----------


@pytest.mark.parametrize("samples, half", [(16, True), (64, False)], ids=["16_half", "64_full"])
def test_ssao_matches(gpu, tools, samples, half):
    settings = RenderSettings().with_overrides({"ssao.samples": samples, "ssao.radius": 0.4, "ssao.resolution": "half" if half else "full"})
    h = lighting_harness(gpu, settings)
    rng = np.random.default_rng(9)
    # a bumpy surface 2-5 m away, sky in one corner, normals from the bumps (mostly facing the camera)
    y, x = np.mgrid[0:N, 0:N] / N
    depth = (0.03 + 0.01 * np.sin(9.0 * x) * np.cos(7.0 * y) + rng.uniform(0.0, 0.002, (N, N))).astype(np.float32)
    depth[:4, :4] = 0.0
    n = np.stack([np.cos(9.0 * x) * 0.5, np.sin(7.0 * y) * 0.5, np.ones_like(x)], -1) + rng.normal(scale=0.1, size=(N, N, 3))
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    t_depth = h.texture(depth, "depth32float", label="depth")
    t_n = h.texture(np.concatenate([n, np.ones((N, N, 1))], -1).astype(np.float32), "rgba16float", label="gb_normal")
    res = SSAOPass()
    n_out = N // 2 if half else N
    out = h.run(res, {"depth": t_depth, "gb_normal": t_n}, {"ssao_raw": ("rg16float", (n_out, n_out))})["ssao_raw"]
    f = h.frame
    proj = f.proj
    u = {"samples": res.kernel(samples)[:samples, :3], "kernelSize": samples, "radius": 0.4, "bias": settings.ssao.bias,
         "size": (n_out, n_out, N, N), "projection": proj, "invProjection": np.linalg.inv(proj), "view": f.view_rot,
         "clipRange": (f.camera.near, f.camera.far)}
    glsl = es("ssao", "rgba32float").run(h.device, (n_out, n_out), u, {"gDepth": t_depth, "gNormal": t_n, "texNoise": res.noise},
                                         clear=(1.0, 0.0, 0.0, 1.0))[0]
    compare(f"ssao {samples} {'half' if half else 'full'}", out, glsl, 2)
    assert glsl[..., 0].min() < 0.8 and np.ptp(glsl[..., 1]) > 1.0  # something is occluded; view depth varies


def test_skybox_matches(gpu, tools):
    settings = RenderSettings().with_overrides({"environment.rotation": -50.0, "environment.intensity": 2.5})
    h = lighting_harness(gpu, settings)
    rng = np.random.default_rng(10)
    cube = texture(h.device, [[rng.uniform(0.0, 1.0, (8, 8, 4)) * (face + 1)] for face in range(6)], "rgba16float", "env_cube", layers=6)
    depth = np.zeros((N, N), np.float32)
    depth[N // 2:, N // 2:] = 0.5  # geometry: the sky is not drawn there
    t_depth = h.texture(depth, "depth32float", label="depth")
    out = h.run(SkyboxPass(), {"depth": t_depth, "env_cube": cube})["hdr"]
    f = h.frame
    u = {"invViewProj": np.linalg.inv(f.proj @ f.view_rot), "rotation": f.env_rotation, "skyboxIntensity": f.env_intensity}
    glsl = es("skybox", "rgba32float").run(h.device, (N, N), u, {"skybox": cube.create_view(dimension="cube")},
                                           {"skybox": f.samplers["linear"]}, depth=t_depth)[0]
    compare("skybox", out, glsl, 3)
    assert np.all(glsl[N // 2:, N // 2:, :3] == 0.0) and glsl[: N // 2, :, :3].min() > 0.0


# -- FXAA, mip bloom, resolve (passes the original did not have; ES 3.00 references written from the algorithms) --------


def _uniform(h, data: bytes):
    return h.device.create_buffer_with_data(data=data, usage=wgpu.BufferUsage.UNIFORM)


def edge_image(rng, n=N) -> np.ndarray:
    """An 8-bit display image with hard (aliased) edges: discs and slanted bars of random colours on a gradient."""
    y, x = np.mgrid[0:n, 0:n] + 0.5
    img = np.stack([x / n, y / n, np.full_like(x, 0.3)], -1) * 0.5
    for _ in range(6):
        cx, cy, r = rng.uniform(0, n, 2).tolist() + [rng.uniform(3, n / 3)]
        img[(x - cx) ** 2 + (y - cy) ** 2 < r * r] = rng.uniform(0, 1, 3)
    for _ in range(3):
        a, b, c = rng.normal(), rng.normal(), rng.uniform(-n, n)
        img[np.abs(a * x + b * y + c) < 2.0] = rng.uniform(0, 1, 3)
    out = np.concatenate([img, np.ones((n, n, 1))], -1)
    return np.clip(out * 255 + 0.5, 0, 255).astype(np.uint8)


def test_fxaa_matches(gpu, tools):
    h = PassHarness((N, N), gpu=gpu)
    img = edge_image(np.random.default_rng(11))
    t_ldr = h.texture(img, "rgba8unorm", label="ldr")
    smp = h.frame.samplers["linear"]
    prog = dataclasses.replace(fxaa_program(), targets=(("rgba32float", None),))
    wgsl = run_wgsl(h, prog, {"t_ldr": t_ldr, "smp_linear": smp}, (N, N))
    glsl = es("fxaa", "rgba32float").run(h.device, (N, N), {}, {"screenTexture": t_ldr}, {"screenTexture": smp})[0]
    compare("fxaa (float)", wgsl, glsl, 3, relative=False)
    changed = np.abs(glsl[..., :3] - img[..., :3] / 255.0).max(axis=-1) > 1.5 / 255.0
    assert 0.05 < changed.mean() < 0.6  # edges were found and blended, flat areas left alone
    out = h.run(FxaaPass, {"ldr": t_ldr}, settings={"aa": "fxaa"})["ldr_aa"]
    lsb = np.abs(out[..., :3].astype(np.float64) - glsl[..., :3].astype(np.float64) * 255.0)
    assert lsb.max() <= 0.5 + 255.0 * TOL


@pytest.mark.parametrize("stage", ["down_first", "down", "up"])
def test_bloom_mips_matches(gpu, tools, stage):
    h = PassHarness((N, N), gpu=gpu)
    rng = np.random.default_rng(12)
    src_n = N // 2 if stage == "up" else N  # the upsample reads the smaller level
    out_n = N if stage == "up" else N // 2
    data = hdr_image(rng, src_n, specials=stage == "down_first")
    t_src = texture(h.device, data, "rgba16float", "bloom src")
    threshold, knee, radius = 1.0, 0.5, 1.3
    ubuf = _uniform(h, BLOOM.pack(threshold=threshold, knee=knee, radius=radius))
    prog = up_program() if stage == "up" else down_program(stage == "down_first")
    prog = dataclasses.replace(prog, targets=(("rgba32float", None),))  # the up pass's additive blend is pipeline state
    smp = h.frame.samplers["linear"]
    wgsl = run_wgsl(h, prog, {"u_bloom": ubuf, "t_src": t_src, "smp_linear": smp}, (out_n, out_n))
    glsl = es("bloom_mips", "rgba32float").run(h.device, (out_n, out_n), {"stage": {"down": 0, "down_first": 1, "up": 2}[stage],
                                                                            "threshold": threshold, "knee": knee, "radius": radius},
                                               {"source": t_src}, {"source": smp})[0]
    if stage == "down_first":
        compare(f"bloom_mips {stage}", wgsl, glsl, 3)
    else:
        # without the first level's sanitising, a NaN or Inf texel may pass; these inputs have none
        assert np.all(np.isfinite(data))
        compare(f"bloom_mips {stage}", wgsl, glsl, 3)
    assert glsl[..., :3].max() > 1.0


@pytest.mark.parametrize("mode, src_n, display", [("tent", 48, True), ("tent", 48, False), ("half", 64, False), ("half", 64, True),
                                                   ("catmull_rom", 20, True), ("catmull_rom", 20, False)])
def test_resolve_matches(gpu, tools, mode, src_n, display):
    h = PassHarness((N, N), gpu=gpu)
    rng = np.random.default_rng(13)
    if display:
        t_src = texture(h.device, edge_image(rng, src_n), "rgba8unorm", "ldr src")
    else:
        t_src = texture(h.device, hdr_image(rng, src_n), "rgba16float", "hdr src")
    scale = (src_n / N, src_n / N)
    ubuf = _uniform(h, RESOLVE_PARAMS.pack(scale=scale, display=int(display)))
    prog = dataclasses.replace(resolve_program("rgba8unorm" if display else "rgba16float", mode), targets=(("rgba32float", None),))
    smp = h.frame.samplers["linear"]
    wgsl = run_wgsl(h, prog, {"u_resolve": ubuf, "t_src": t_src, "smp_linear": smp}, (N, N))
    glsl = es("resolve", "rgba32float").run(h.device, (N, N), {"mode": V.RESOLVE[mode], "scale": scale, "display": display},
                                            {"source": t_src}, {"source": smp})[0]
    compare(f"resolve {mode} {'display' if display else 'hdr'}", wgsl, glsl, 4 if display else 3, relative=not display)


# -- the G-buffer and the shadow maps: meshes drawn by both sides from the renderer's own buffers --------------------
#
# The WGSL side is a real frame (Renderer with keep_resources); the GLSL side draws the same vertex, index and
# instance buffers (the frame's draw list, batch by batch) with uniforms from the same Material and matrices, and
# the same GPU textures. Written against the G-buffer interface as it is (MAPS bits, ALPHA_MODE opaque / mask /
# dither, Material uniform fields): a change there needs the same change in es300/gbuffer.frag and in _material below.

GB_SIZE = (48, 40)


def gbuffer_scene():
    rng = np.random.default_rng(14)
    sc = Scene(name="gbuffer-differential")
    img = lambda c=4: rng.integers(0, 256, (16, 16, c), dtype=np.uint8)  # noqa: E731
    normal = img()
    normal[..., 2] = 200  # tangent-space normals tilted every way, z > 0
    alpha = img()
    alpha[..., 3] = np.where(rng.uniform(size=(16, 16)) < 0.5, 40, 230)
    mats = {
        "plain": Material(base_color=(0.8, 0.3, 0.2, 1.0), roughness=0.4, metallic=1.0, ao=0.6),
        "maps": Material(base_color=(0.9, 0.9, 0.7, 1.0), roughness=0.8, metallic=0.5, emissive=(1.5, 0.5, 0.2), normal_scale=1.7,
                         textures={"base_color": TextureRef("d-albedo", img()), "normal": TextureRef("d-normal", normal),
                                   "emissive": TextureRef("d-emissive", img()), "roughness": TextureRef("d-rough", img(), channel=0),
                                   "metallic": TextureRef("d-metal", img(), channel=0), "ao": TextureRef("d-ao", img(), channel=0)},
                         uv_scale=(2.0, 1.5), uv_offset=(0.25, -0.1)),
        "packed": Material(roughness=0.9, metallic=1.0,
                           textures={"ao": TextureRef("d-arm", img(), 0), "roughness": TextureRef("d-arm", img(), 1)}),
        "mask": Material(base_color=(0.5, 0.8, 0.4, 1.0), alpha_mode="mask", alpha_cutoff=0.5,
                         textures={"base_color": TextureRef("d-alpha", alpha)}),
        "dither": Material(base_color=(0.3, 0.4, 0.9, 1.0), alpha_mode="dither", opacity=0.45),
    }
    arm = mats["packed"].textures["ao"].image
    mats["packed"].textures = {"ao": TextureRef("d-arm", arm, 0), "roughness": TextureRef("d-arm", arm, 1),
                               "metallic": TextureRef("d-arm", arm, 2)}
    sc.add("plain", Model.single("plain", P.sphere(0.5, 24, 12), mats["plain"]),
           np.stack([transform((-0.9, 0.5, 0.0)), transform((0.9, 0.5, -0.4), scale=(-1.0, 1.0, 1.0))]))  # one mirrored instance
    sc.add("maps", Model.single("maps", P.box((0.8, 0.8, 0.8)), mats["maps"]),  # a mirrored instance: the tangent frame's handedness
           np.stack([transform((0.0, 0.4, 0.8), (20, 35, 0)), transform((-1.3, 0.9, -0.5), (10, -30, 0), scale=(-1.0, 1.0, 1.0))]))
    sc.add("packed", Model.single("packed", P.torus(0.4, 0.15, 24, 12), mats["packed"]), transform((0.0, 1.2, -0.6), (60, 0, 0)))
    sc.add("mask", Model.single("mask", P.plane((1.2, 1.2)), mats["mask"]), transform((-0.8, 0.01, 0.9)))
    sc.add("dither", Model.single("dither", P.box((0.6, 0.6, 0.6)), mats["dither"]), transform((1.0, 0.3, 0.9), (0, 10, 0)))
    sc.camera = Camera(position=(0.5, 2.2, 3.0), target=(0.0, 0.4, 0.0), fov_y=50.0, near=0.1, far=20.0)
    return sc


def _material(r, mat, specular_aa: bool):
    """The GLSL uniforms and textures of a Material, as passes/gbuffer.wgsl reads u_material and the MAPS bits."""
    tex = {slot: mat.textures.get(slot) for slot in ("base_color", "normal", "emissive", "metallic", "roughness", "ao")}
    arm = [tex["ao"], tex["roughness"], tex["metallic"]]
    packed = all(arm) and [t.channel for t in arm] == [0, 1, 2] and len({t.key for t in arm}) == 1
    names = {"base_color": "diffuseMap", "normal": "normalMap", "emissive": "emissiveMap", "metallic": "metallicMap",
             "roughness": "roughnessMap", "ao": "aoMap"}
    textures = {names[slot]: r.textures.get(t.key, t.image, slot in SRGB_SLOTS) for slot, t in tex.items() if t is not None}
    u = {"baseColorFactor": mat.base_color, "emissiveFactor": np.asarray(mat.emissive) * mat.emissive_strength,
         "roughnessFactor": mat.roughness, "metallicFactor": mat.metallic, "aoFactor": mat.ao, "normalScale": mat.normal_scale,
         "uvTransform": (*mat.uv_scale, *mat.uv_offset), "alphaMode": ALPHA_MODE[mat.alpha_mode], "alphaCutoff": mat.alpha_cutoff,
         "opacity": mat.opacity, "useSpecularAA": specular_aa, "specularAAVariance": 0.15, "specularAAThreshold": 0.2,
         "useDiffuseMap": tex["base_color"] is not None, "useNormalMap": tex["normal"] is not None,
         "useEmissiveMap": tex["emissive"] is not None,
         "usePackedARM": packed, "useAOMap": tex["ao"] is not None, "useRoughnessMap": tex["roughness"] is not None,
         "useMetallicMap": tex["metallic"] is not None}
    return u, textures


def _frame_draws(r, draws, instance_buffer, uniforms_of):
    """EsDraws for every (batch, sub-mesh) of a draw list, from the renderer's GPU buffers."""
    out = []
    for b in draws.batches:
        if not b.instance_count:
            continue
        gm = r.models.get(b.model)
        inst = (instance_buffer, b.first_instance * 64, b.instance_count * 64)
        for sm in gm.submeshes:
            u, t = uniforms_of(b.model.materials[sm.material])
            out.append(es300.EsDraw([gm.vertex_buffer, inst], gm.index_buffer, sm.index_count, b.instance_count, sm.first_index,
                                    sm.base_vertex, u, t, front_face="cw" if b.mirrored else "ccw"))
    return out


@pytest.mark.parametrize("specular_aa", [False, True], ids=["plain", "specular_aa"])
def test_gbuffer_matches(renderer_factory, tools, specular_aa):
    sc = gbuffer_scene()
    r = renderer_factory(GB_SIZE, {"lighting.specular_aa": specular_aa, "ssao.enabled": False, "shadows.enabled": False})
    r.keep_resources = True
    r.render(sc, debug_view="normal")  # the G-buffer pass and nothing that needs more
    f = r.last_frame
    wgsl = {n: r.read_resource(n) for n in ("gb_normal", "gb_albedo", "gb_arm", "gb_emissive", "depth")}
    smp = Tx.repeat_sampler(r.device)
    samplers = {n: smp for n in ("diffuseMap", "normalMap", "emissiveMap", "metallicMap", "roughnessMap", "aoMap")}
    draws = _frame_draws(r, f.main_draws, f.instance_buffer, lambda m: _material(r, m, specular_aa))
    common = {"viewProj": (f.proj @ f.view_rot).astype(np.float32), "useInstancing": True}
    glsl = es("gbuffer").run(r.device, GB_SIZE, common, {}, samplers, draws=draws,
                             clear=[(0, 0, 1, 0), (0, 0, 0, 0), (1, 1, 0, 0), (0, 0, 0, 0)])
    depth_w, depth_g = wgsl["depth"][..., 0], glsl[4][..., 0]
    drawn = depth_w > 0
    assert drawn.mean() > 0.3 and np.array_equal(drawn, depth_g > 0), "coverage differs"
    assert np.abs(depth_w - depth_g).max() <= 1e-7
    compare("gbuffer normal", wgsl["gb_normal"], glsl[0], 3, relative=False)
    compare("gbuffer emissive", wgsl["gb_emissive"], glsl[3], 3)
    for name, g in (("gb_albedo", glsl[1]), ("gb_arm", glsl[2])):
        d = np.abs(wgsl[name][..., :3].astype(int) - g[..., :3].astype(int))
        print(f"gbuffer {name}: max {d.max()} LSB")  # shown with -s
        assert d.max() <= 1, f"{name}: {d.max()} LSB apart"
    # the permutations were exercised: maps, mirrored instance, mask and dither holes, widened roughness
    assert (wgsl["gb_emissive"][..., :3].max(axis=-1) > 0).sum() > 20
    holes = (~drawn[GB_SIZE[1] // 2:]).mean()
    assert holes > 0.01
    if specular_aa:
        assert wgsl["gb_arm"][..., 1][drawn].min() > 0  # roughness widened everywhere it is drawn


@pytest.mark.parametrize("kind", ["directional", "cascades", "point", "spot", "alpha"])
def test_shadow_depth_matches(renderer_factory, tools, kind):
    sc = gbuffer_scene()
    alpha = ("mask", "dither")  # alpha-tested casters: the fragment stage discards as the G-buffer does
    sc.objects = [o for o in sc.objects if (o.name in alpha) == (kind == "alpha")]
    sun = Light("directional", intensity=2.0, direction=(-0.4, -1.0, -0.3), cast_shadows=True)
    light = {"directional": sun, "cascades": sun, "alpha": sun,
             "point": Light("point", intensity=20.0, position=(0.3, 2.5, 0.4), range=8.0, cast_shadows=True),
             "spot": Light("spot", intensity=20.0, position=(1.5, 2.5, 1.5), direction=(-0.5, -1.0, -0.5), range=8.0,
                           outer_angle=40.0, inner_angle=20.0, cast_shadows=True)}[kind]
    sc.lights = [light]
    size = 128
    r = renderer_factory(GB_SIZE, {"ssao.enabled": False, "shadows.map_size": size, "shadows.cube_size": size, "shadows.spot_size": size,
                                   "shadows.cascades": 3 if kind == "cascades" else 1})
    r.keep_resources = True
    r.render(sc)
    f = r.last_frame
    sh = f.shadows
    res = {"point": "shadow_point_maps", "spot": "shadow_spot_maps"}.get(kind, "shadow_dir_map")
    tex = r.last_resources[res]
    views = geo.point_views(sh, 0) if kind == "point" else [geo.spot_view(sh, 0)] if kind == "spot" else geo.dir_views(sh)
    # every caster instance, unculled: what a correct per-view culling leaves out cannot reach the map
    def alpha_uniforms(m):
        if kind != "alpha":
            return {}, {}
        t = m.textures.get("base_color")
        tex = {"diffuseMap": r.textures.get(t.key, t.image, True)} if t is not None else {"diffuseMap": r.textures.default("base_color")}
        return {"baseColorFactor": m.base_color, "uvTransform": (*m.uv_scale, *m.uv_offset), "alphaMode": ALPHA_MODE[m.alpha_mode],
                "alphaCutoff": m.alpha_cutoff, "opacity": m.opacity}, tex

    prog = es("shadow_depth_linear" if kind in ("point", "spot", "alpha") else "shadow_depth")
    worst, coverage = 0.0, 0.0
    for v in views:
        # relative to the view's own origin, as the depth pass draws it (frame/shadows.ShadowView)
        casters = drawlist.build(sc.objects, v.origin, None, only_casters=True)
        inst = r.device.create_buffer_with_data(data=np.ascontiguousarray(casters.instances, np.float32).tobytes(),
                                                usage=wgpu.BufferUsage.VERTEX)
        draws = _frame_draws(r, casters, inst, alpha_uniforms)
        u = {"lightSpaceMatrix": geo.with_origin(v.view_proj, v.origin).astype(np.float32)}
        if kind != "directional" and kind != "cascades":  # the fragment stage: distance to the light over its range, or alpha tests
            u.update({"linearDepth": kind != "alpha", "light": (*(np.asarray(v.light_pos, np.float64) - v.origin), v.inv_range),
                      "alphaTest": kind == "alpha"})
        smp = {"diffuseMap": Tx.repeat_sampler(r.device)} if prog.frag else {}
        glsl = prog.run(r.device, (size, size), u, {}, smp, draws=draws, depth_clear=1.0)[-1][..., 0]
        wgsl = T.read(r.device, tex, layer=v.layer)[..., 0]
        covered = wgsl < 1.0
        assert np.array_equal(covered, glsl < 1.0), f"{kind} layer {v.layer}: coverage differs"
        worst = max(worst, float(np.abs(wgsl - glsl).max()))
        coverage += covered.mean() / len(views)
    print(f"shadow depth {kind}: {len(views)} views, {coverage:.1%} covered, max difference {worst:.3g}")  # shown with -s
    assert worst <= 1e-6 and coverage > 0.02


@pytest.mark.parametrize("cascades", [1, 3])
@pytest.mark.parametrize("filt", ["hard", "pcf", "poisson"])
def test_lighting_directional_shadow_lookup_matches(renderer_factory, tools, filt, cascades):
    """The sun's shadow lookup (common/shadow.wgsl: cascade choice and blend, normal offset, bias, the three filters)
    against deferred_lit.frag's, on a real frame's G-buffer and shadow map."""
    sc = Scene(name="shadow-lookup", ambient=(0.02, 0.02, 0.02))
    sc.add("ground", Model.single("ground", P.plane((14, 14)), Material(base_color=(0.7, 0.7, 0.7, 1), roughness=0.8)))
    sc.add("box", Model.single("box", P.box((1, 1, 1)), Material(base_color=(0.7, 0.3, 0.2, 1))),
           # boxes in every cascade (the one nearest the camera casts across the first split)
           np.stack([transform((x, 0.5, z), (0, 30 * x, 0)) for x, z in ((1.3, 1.6), (0, 0), (2.5, -3), (-2, -6))]))
    sc.add("ball", Model.single("ball", P.sphere(0.4, 16, 8), Material(roughness=0.3, metallic=1.0)), transform((1.2, 1.4, 0.8)))
    sc.lights = [Light("directional", intensity=3.0, direction=(0.6, -1.0, 0.35), cast_shadows=True),
                 Light("point", color=(0.5, 0.6, 1.0), intensity=4.0, position=(-1.5, 1.5, 1.0), range=6.0)]
    sc.camera = Camera(position=(3.0, 3.0, 5.0), target=(0.0, 0.0, -1.5), fov_y=55.0, near=0.1, far=40.0)
    settings = {"shadows.filter": filt, "shadows.cascades": cascades, "shadows.map_size": 512, "ssao.enabled": False}
    r = renderer_factory((48, 40), settings)
    r.keep_resources = True
    r.render(sc, debug_view="lighting_direct")
    res = {k: r.last_resources[k] for k in ("depth", "gb_normal", "gb_albedo", "gb_arm", "shadow_dir_map")}
    h = PassHarness((48, 40), sc, settings=settings, gpu=r.gpu)
    sh = h.frame.shadows
    assert len(sh.cascades) == cascades
    out = h.run(LightingPass, res)["hdr"]
    s = h.settings.shadows
    mats = [geo.with_origin(c.view_proj, h.frame.origin) for c in sh.cascades] + [np.eye(4)] * (4 - cascades)
    info = [(c.texel, c.depth_range, c.far if math.isfinite(c.far) else 1e30, 0.0) for c in sh.cascades] + [(0, 1, 0, 0)] * (4 - cascades)
    u = {**frame_uniforms(h), "useShadows": True, "shadowFilter": SHADOW_FILTERS[filt], "cascadeMatrices": mats, "cascadeInfo": info,
         "shadowParams": (s.bias, s.normal_bias, s.poisson_radius, s.cascade_blend), "cascadeCount": cascades,
         "shadowMapSize": float(s.map_size)}
    smap = res["shadow_dir_map"].create_view(dimension="2d-array")
    tex = {"gDepth": res["depth"], "gNormal": res["gb_normal"], "gAlbedo": res["gb_albedo"], "gARM": res["gb_arm"],
           "shadowMap": smap, "shadowMapHard": smap}
    glsl = es("lighting", "rgba32float", "rgba32float").run(h.device, (48, 40), u, tex, {"shadowMap": h.frame.samplers["shadow"],
                                                                                     "shadowMapHard": h.frame.samplers["shadow_hard"]},
                                                           depth=res["depth"], clear=[(*h.frame.background, 1.0), (0, 0, 0, 1)])[0]
    compare(f"lighting shadow lookup {filt} x{cascades}", out, glsl, 3)
    # the comparison covered shadow: the sun's visibility differs across the lit ground
    vis = r.render(sc, debug_view="shadow_factor")[..., 0]
    assert (vis < 40).mean() > 0.03 and (vis > 215).mean() > 0.3


# -- the deformed G-buffer vertex stage: skins and morph targets -------------------------------------------------------
#
# The WGSL side is a real frame of a hand-built glTF (a strip on 4 influences, one on 8 from JOINTS_1/WEIGHTS_1, a
# morphed grid with normal and tangent deltas under a normal map); the GLSL side (es300/gbuffer_skinned.vert, the form
# WebGL 2 renderers use: joints in a uniform array, deltas in a float texture, every target's weight) draws the same
# vertex, index and instance buffers with its own skin stream (8 influences, weights rounded to unorm16) and delta
# texture made here from the posed scene's SceneObject.deform, not from the renderer's GPU data.


def _deformed_file(tmp_path):
    g = Gltf()
    a0, a1, _ = bend_strip(g)
    b0, b1, _ = bend_strip(g, eight=True)
    g.json["nodes"][b0]["translation"] = [1.4, 0.0, 0.0]
    for j in (a1, b1):
        g.animate(j, "rotation", [0.0, 1.0], [quat_x(0.0), quat_x(-90.0)])
    node, pos, _ = morph_grid(g, n=4, weights=(0.6, 0.3))
    prim = g.json["meshes"][-1]["primitives"][0]
    rng = np.random.default_rng(9)
    prim["attributes"]["TANGENT"] = g.accessor(np.array([[1, 0, 0, 1]] * len(pos), np.float32))
    for t in prim["targets"]:
        t["TANGENT"] = g.accessor((rng.uniform(-1, 1, (len(pos), 3)) * [0, 0.4, 0.3]).astype(np.float32))
    img = rng.integers(0, 256, (8, 8, 4), dtype=np.uint8)
    img[..., 2] = 220
    prim["material"] = g.material(normalTexture={"index": g.texture(img)})
    g.json["nodes"][node]["translation"] = [-1.3, 0.2, 0.4]
    g.json["nodes"][node]["rotation"] = [-0.5, 0.0, 0.0, 0.866]
    return g.write(tmp_path / "deformed.gltf")


def _skin8(sv, n):
    """(N, 2, 8) uint16: the 8-influence stream es300/gbuffer_skinned.vert reads (weights rounded to unorm16)."""
    j = np.zeros((n, 8), np.uint16)
    w = np.zeros((n, 8), np.uint16)
    if sv is not None:
        j[:, :sv.influences] = sv.joints
        w[:, :sv.influences] = np.round(sv.weights * 65535.0)
    return np.ascontiguousarray(np.concatenate([j.reshape(n, 2, 4), w.reshape(n, 2, 4)], axis=2))


def _delta_texture(device, mt, n):
    """es300's morph layout: texel (t * N + v) * 3 + a (position, normal, tangent), 256 wide, rgba32float."""
    data = np.zeros((mt.count, n, 3, 4), np.float32)
    for a, arr in enumerate((mt.positions, None if mt.flat_normals else mt.normals, None if mt.computed_tangents else mt.tangents)):
        if arr is not None:
            data[:, :, a, :3] = arr
    flat = data.reshape(-1, 4)
    rows = -(-len(flat) // 256)
    img = np.zeros((rows * 256, 4), np.float32)
    img[: len(flat)] = flat
    return texture(device, img.reshape(rows, 256, 4), "rgba32float", "es300 morph deltas")


def test_gbuffer_skinned_and_morphed_vertex_stage_matches(renderer_factory, tools, tmp_path):
    sc = Scene(name="deformed-differential")
    sc.add("m", load_gltf(_deformed_file(tmp_path)), transform((0.1, 0.0, -0.2), (0.0, 15.0, 0.0)))
    sc.camera = Camera(position=(1.0, 3.0, 4.2), target=(0.4, 0.8, 0.0), fov_y=45.0, near=0.1, far=20.0)
    r = renderer_factory(GB_SIZE, {"lighting.specular_aa": False, "ssao.enabled": False, "shadows.enabled": False})
    r.keep_resources = True
    r.render(sc, debug_view="normal", time=0.6)
    f = r.last_frame
    posed = f.scene
    wgsl = {n: r.read_resource(n) for n in ("gb_normal", "depth")}
    variants = {f.deforms.variant(b.object_index) for b in f.main_draws.batches}
    assert {d.skin for d in variants} == {0, 4, 8} and any(d.morph for d in variants)  # every deformed path is drawn
    smp = Tx.repeat_sampler(r.device)
    samplers = {n: smp for n in ("diffuseMap", "normalMap", "emissiveMap", "metallicMap", "roughnessMap", "aoMap")}
    samplers["morphDeltas"] = "nearest"
    draws = []
    for b in f.main_draws.batches:
        gm = r.models.get(b.model)
        o = posed.objects[b.object_index]
        d = o.deform
        inst = (f.instance_buffer, b.first_instance * 64, b.instance_count * 64)
        for k, sm in enumerate(gm.submeshes):
            n = b.model.submeshes[k].mesh.vertex_count
            sv = d.skin_vertices[k] if d is not None and d.joint_matrices is not None else None
            skin = np.concatenate([_skin8(d.skin_vertices[i] if sv is not None else None, b.model.submeshes[i].mesh.vertex_count)
                                   for i in range(len(gm.submeshes))])
            skin_buf = r.device.create_buffer_with_data(data=skin.tobytes(), usage=wgpu.BufferUsage.VERTEX)
            u, t = _material(r, b.model.materials[sm.material], False)
            u.update({"useSkin": sv is not None, "vertexBase": sm.base_vertex, "morphVertexCount": n, "morphTargetCount": 0})
            if sv is not None:
                u["jointMatrices"] = list(np.asarray(d.joint_matrices, np.float32))
            mt = d.morph[k] if d is not None and d.weights is not None and k < len(d.morph) else None
            if mt is not None and mt.count:
                u.update({"morphTargetCount": mt.count, "morphWeights": list(np.asarray(d.weights, np.float32))})
                t["morphDeltas"] = _delta_texture(r.device, mt, n)
            draws.append(es300.EsDraw([gm.vertex_buffer, inst, skin_buf], gm.index_buffer, sm.index_count, b.instance_count,
                                      sm.first_index, sm.base_vertex, u, t, front_face="cw" if b.mirrored else "ccw"))
    common = {"viewProj": (f.proj @ f.view_rot).astype(np.float32)}
    glsl = es("gbuffer_skinned").run(r.device, GB_SIZE, common, {}, samplers, draws=draws,
                                     clear=[(0, 0, 1, 0), (0, 0, 0, 0), (1, 1, 0, 0), (0, 0, 0, 0)])
    depth_w, depth_g = wgsl["depth"][..., 0], glsl[4][..., 0]
    drawn = depth_w > 0
    assert drawn.mean() > 0.15, f"{drawn.mean():.0%} covered"
    edge = drawn != (depth_g > 0)
    assert edge.mean() < 0.005, f"coverage differs at {int(edge.sum())} pixels"  # unorm16 rounding can move an edge pixel
    both = drawn & (depth_g > 0)
    dd = np.abs(depth_w - depth_g)[both]
    print(f"deformed gbuffer: depth max {dd.max():.3g}")  # shown with -s
    assert dd.max() <= 2e-6
    compare("deformed gbuffer normal", np.where(both[..., None], wgsl["gb_normal"], 0), np.where(both[..., None], glsl[0], 0), 3,
            relative=False)
