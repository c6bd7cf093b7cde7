"""Differential tests: the GLSL ES 3.00 reference set against the WGSL port, on the same inputs.

The WGSL side is the real pass (wgpu_cars.testing.PassHarness); the GLSL side
is shaders_wgsl/es300 compiled by glslang, split by spirv-opt and run through
naga by wgpu_cars.es300.EsProgram, on the same GPU textures and samplers and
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
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import wgpu

from wgpu_cars import es300
from wgpu_cars.gpu import textures as T
from wgpu_cars.passes import post as post_mod
from wgpu_cars.passes import tonemap as tonemap_mod
from wgpu_cars.passes.bloom import BloomPass
from wgpu_cars.passes.lighting import LightingPass
from wgpu_cars.passes.post import PostFilterPass
from wgpu_cars.passes.ssao import SSAOBlurPass
from wgpu_cars.passes.tonemap import TonemapPass
from wgpu_cars.scene import Camera, Scene
from wgpu_cars.scene.lights import Light
from wgpu_cars.settings import RenderSettings
from wgpu_cars.testing import PassHarness
from fixtures.groups import skip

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
                                       {"offset": 0, "bytes_per_row": a.shape[1] * bpp, "rows_per_image": a.shape[0]}, (a.shape[1], a.shape[0], 1))
    return tex


def run_wgsl(h: PassHarness, prog, resources: dict, size) -> np.ndarray:
    """One full-screen draw of a WGSL program (group 1 = ``resources``) into its (swapped) targets."""
    dev = h.device
    views = {k: v.create_view() if isinstance(v, wgpu.GPUTexture) else v for k, v in resources.items()}
    bg = prog.groups[1].create(dev, views)
    out = T.create(dev, size, prog.targets[0][0], U.RENDER_ATTACHMENT | U.COPY_SRC, label="wgsl float target")
    enc = dev.create_command_encoder()
    rp = enc.begin_render_pass(color_attachments=[{"view": out.create_view(), "load_op": "clear", "store_op": "store", "clear_value": (0, 0, 0, 0)}])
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
    normals = rng.normal(size=(4, 4, 3)).repeat(N // 4, 0).repeat(N // 4, 1) + rng.normal(scale=0.5, size=(N, N, 3))  # cos 0.6-1 between neighbours
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    gb_normal = np.concatenate([normals, np.ones((N, N, 1))], axis=-1).astype(np.float16).astype(np.float32)
    t_raw = texture(h.device, raw, "rg16float", "ssao_raw")
    t_n = h.texture(gb_normal, "rgba16float", label="gb_normal")
    out = h.run(SSAOBlurPass, {"ssao_raw": t_raw, "gb_normal": t_n}, {"ssao": ("rg16float", (n_ao, n_ao))}, settings={"ssao.blur": blur})["ssao"]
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
    u = {"useBloom": bloom, "exposure": exposure, "bloomStrength": strength, "toneMapper": tonemap_mod.OPERATORS[op],
         "encoding": tonemap_mod.ENCODINGS[enc]}
    return es("tonemap", "rgba32float").run(h.device, (N, N), u, {"scene": t_hdr, "bloomBlur": t_bloom}, {"bloomBlur": h.frame.samplers["linear"]})[0]


@pytest.mark.parametrize("bloom", [False, True], ids=["no_bloom", "bloom"])
@pytest.mark.parametrize("encoding", list(tonemap_mod.ENCODINGS))
@pytest.mark.parametrize("operator", list(tonemap_mod.OPERATORS))
def test_tonemap_matches_before_quantisation(gpu, tools, tonemap_inputs, operator, encoding, bloom):
    h, t_hdr, t_bloom = tonemap_inputs
    exposure, strength = 0.7, 0.3
    prog = dataclasses.replace(tonemap_mod.program(operator, encoding, bloom), targets=(("rgba32float", None),))
    res = {"u_tonemap": h.device.create_buffer_with_data(data=tonemap_mod.TONEMAP.pack(exposure=exposure, bloom_strength=strength),
                                                          usage=wgpu.BufferUsage.UNIFORM), "t_hdr": t_hdr}
    if bloom:
        res.update({"t_bloom": t_bloom, "smp_linear": h.frame.samplers["linear"]})
    wgsl = run_wgsl(h, prog, res, (N, N))
    glsl = _tonemap_glsl(h, t_hdr, t_bloom, operator, encoding, bloom, exposure, strength)
    compare(f"tonemap {operator}/{encoding}/{'bloom' if bloom else '-'} (float)", wgsl, glsl, 3, relative=False)
    assert np.ptp(glsl[1, :, 0]) > 0.3  # the ramp spans the curve


@pytest.mark.parametrize("operator", list(tonemap_mod.OPERATORS))
def test_tonemap_pass_quantises_the_reference(gpu, tools, tonemap_inputs, operator):
    # the real pass (8-bit target): within half an LSB of the GLSL value, plus the 1e-3 budget
    h, t_hdr, t_bloom = tonemap_inputs
    out = h.run(TonemapPass, {"hdr": t_hdr}, settings={"tonemap.operator": operator, "output.encoding": "srgb", "tonemap.exposure": 0.7})["ldr"]
    glsl = _tonemap_glsl(h, t_hdr, t_bloom, operator, "srgb", False, 0.7, 1.0)
    lsb = np.abs(out[..., :3].astype(np.float64) - glsl[..., :3].astype(np.float64) * 255.0)
    print(f"tonemap pass {operator}: max {lsb.max():.3f} LSB from the GLSL value")  # shown with -s
    assert lsb.max() <= 0.5 + 255.0 * TOL


# -- post filters --------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(post_mod.FILTERS))
def test_post_filter_matches(gpu, tools, name):
    h = PassHarness((N, N), gpu=gpu)
    rng = np.random.default_rng(5)
    img = rng.integers(0, 256, (N, N, 4), dtype=np.uint8)
    img[:4, :4] = 255
    img[-4:, -4:] = 0  # clamped edges of the sharpen kernel
    t_ldr = h.texture(img, "rgba8unorm", label="ldr")
    prog = dataclasses.replace(post_mod.post_program(name), targets=(("rgba32float", None),))
    wgsl = run_wgsl(h, prog, {"t_ldr": t_ldr}, (N, N))
    glsl = es("post_filter", "rgba32float").run(h.device, (N, N), {"filterMode": post_mod.FILTERS[name]}, {"screenTexture": t_ldr})[0]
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
    from wgpu_cars.passes.ssao import SSAOPass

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
    from wgpu_cars.passes.skybox import SkyboxPass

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
    glsl = es("skybox", "rgba32float").run(h.device, (N, N), u, {"skybox": cube.create_view(dimension="cube")}, {"skybox": f.samplers["linear"]},
                                           depth=t_depth)[0]
    compare("skybox", out, glsl, 3)
    assert np.all(glsl[N // 2:, N // 2:, :3] == 0.0) and glsl[: N // 2, :, :3].min() > 0.0
