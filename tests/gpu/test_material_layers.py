"""The glTF material extensions on the GPU: pixels against the numpy mirror (wgpu_cars/qa/reference/brdf.py, itself
checked against the extensions' formulas in tests/unit/test_reference_layers.py) and the structure that keeps an
unused feature free.

Each lit test renders the linear HDR image of a quad facing the camera at 64x64 (no SSAO, no bloom, no
environment unless said) and compares a block of pixels with the mirror evaluated at each pixel's own view
direction: the whole lobe, not one value. Transmission is checked against the backdrop it refracts (two unlit
panels behind the glass: the exact radiance that goes in).

``test_a_scene_without_layers_renders_as_main`` is a regression golden (tests/refs/layers_off.npz, made by main at
ffce987 with tools/layers_off_reference.py on this project's lavapipe: Mesa 22.3.6, LLVM 15). It is exact: the
promise is "byte-identical", and a CPU of another vendor may differ by a level, then the reference is remade from
main's checkout with that tool.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fixtures.layers_off import SETTINGS as REF_SETTINGS
from fixtures.layers_off import SIZE as REF_SIZE
from fixtures.layers_off import layers_off_scene

from wgpu_cars.qa.reference import brdf as RB
from wgpu_cars.qa.reference.ibl import brdf_lut
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, TextureRef
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.environment import Environment
from wgpu_cars.scene.material import Clearcoat, Sheen, SpecularColor, Transmission
from wgpu_cars.scene.scene import transform

SIZE = 64
FOV = 30.0
CAM_Z = 2.0
QUIET = {"ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False}
SUN_DIR = np.array([0.02, 0.01, -1.0]) / np.linalg.norm([0.02, 0.01, -1.0])  # where the light travels: its highlight in view
SUN = 3.0
REFS = Path(__file__).resolve().parents[1] / "refs"


def quad_scene(mat, lights=True, ambient=(0.0, 0.0, 0.0), environment=None, tilt=90.0, sun=SUN_DIR) -> Scene:
    """``mat`` on a 2 x 2 quad through the origin, turned ``tilt`` degrees about X from facing +Y (90: facing the camera)."""
    sc = Scene(ambient=ambient, background=(0.0, 0.0, 0.0))
    sc.add("q", Model.single("q", P.plane((2.0, 2.0)), mat), transform((0, 0, 0), (tilt, 0, 0)))
    sc.lights = [Light("directional", intensity=SUN, direction=tuple(sun))] if lights else []
    sc.camera = Camera(position=(0, 0, CAM_Z), target=(0, 0, 0), fov_y=FOV, near=0.05, far=50.0)
    sc.environment = environment
    return sc


def quad_normal(tilt=90.0) -> np.ndarray:
    t = math.radians(tilt)
    return np.array([0.0, math.cos(t), math.sin(t)])


def views(block=12, tilt=90.0):
    """(block, block, 3) unit view vectors of the central pixels: from where each pixel's ray meets the quad back to the
    camera."""
    t = math.tan(math.radians(FOV) / 2)
    c = np.arange(SIZE // 2 - block // 2, SIZE // 2 + block // 2) + 0.5
    x = (2 * c / SIZE - 1) * t
    y = (1 - 2 * c / SIZE) * t
    X, Y = np.meshgrid(x, y)
    d = np.stack([X, Y, -np.ones_like(X)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    eye = np.array([0.0, 0.0, CAM_Z])
    n = quad_normal(tilt)
    hit = eye + d * (-(eye @ n) / (d @ n))[..., None]
    v = eye - hit
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def block_of(img, block=12):
    lo = SIZE // 2 - block // 2
    return img[lo: lo + block, lo: lo + block, :3]


def mirror(albedo, roughness, metallic, layers: RB.Layers, specular=0.5, block=12, model="pbr", tilt=90.0, sun=SUN_DIR):
    """The mirror's radiance at each central pixel under the sun: f_r (n.l) x E."""
    v = views(block, tilt)
    n = np.broadcast_to(quad_normal(tilt), v.shape)
    b, g = RB.layered_surface(n, v, np.broadcast_to(albedo, v.shape), np.full(v.shape[:2], roughness),
                              np.full(v.shape[:2], metallic), specular, layers)
    sun = np.asarray(sun, float) / np.linalg.norm(sun)
    return RB.eval_layered(b, g, np.broadcast_to(-sun, v.shape), model) * SUN


def render(renderer_factory, sc, **settings):
    r = renderer_factory((SIZE, SIZE), {**QUIET, **settings})
    return r.render_hdr(sc), r


# ---------------------------------------------------------------- KHR_materials_clearcoat


@pytest.mark.parametrize("cc, rough, tilt, sun", [(1.0, 0.05, 90.0, SUN_DIR), (0.6, 0.3, 90.0, SUN_DIR),
                                                  (1.0, 0.2, 20.0, (0.0, -0.94, -0.34))])  # the last seen at a grazing 20 degrees
def test_clearcoat_pixels_are_the_mirrors(renderer_factory, cc, rough, tilt, sun):
    sun = np.asarray(sun) / np.linalg.norm(sun)
    mat = Material(base_color=(0.5, 0.1, 0.05, 1.0), roughness=0.45, metallic=0.2, clearcoat=Clearcoat(cc, rough))
    img, r = render(renderer_factory, quad_scene(mat, tilt=tilt, sun=sun), **{"lighting.specular_aa": False})
    want = mirror((0.5, 0.1, 0.05), 0.45, 0.2, RB.Layers(clearcoat=cc, clearcoat_roughness=rough), tilt=tilt, sun=sun)
    got = block_of(img)
    assert np.allclose(got, want, rtol=0.02, atol=2e-3), np.abs(got - want).max()
    # and it is not the uncoated material (the test can fail): the coat's highlight and the base's loss
    bare = mirror((0.5, 0.1, 0.05), 0.45, 0.2, RB.Layers(), tilt=tilt, sun=sun)
    assert np.abs(got - bare).max() > 0.05
    assert "gb_clearcoat" in r.last_graph.describe()["resources"]


def test_a_clearcoat_normal_map_tilts_the_coat_and_not_the_base(renderer_factory):
    # a flat map tilted about +Y by 20 degrees: tangent-space (sin, 0, cos), encoded 0..255
    tilt = math.radians(20.0)
    px = np.array([(math.sin(tilt) + 1) * 127.5, 127.5, (math.cos(tilt) + 1) * 127.5, 255], np.float64)
    nmap = np.tile(np.round(px).astype(np.uint8), (4, 4, 1))
    mat = Material(base_color=(0.2, 0.2, 0.2, 1.0), roughness=0.6, clearcoat=Clearcoat(1.0, 0.1),
                   textures={"clearcoat_normal": TextureRef("tilt", nmap)})
    img, _ = render(renderer_factory, quad_scene(mat), **{"lighting.specular_aa": False})
    enc = np.round(px[:3]) / 255.0 * 2 - 1
    # the quad's tangent frame: u along +X (the plane's), v along -Y in sampling space, n = +Z
    nc = np.array([enc[0], -enc[1], enc[2]])
    nc /= np.linalg.norm(nc)
    v = views()
    tilted = mirror((0.2, 0.2, 0.2), 0.6, 0.0, RB.Layers(clearcoat=1.0, clearcoat_roughness=0.1, clearcoat_n=np.broadcast_to(nc, v.shape)))
    flat = mirror((0.2, 0.2, 0.2), 0.6, 0.0, RB.Layers(clearcoat=1.0, clearcoat_roughness=0.1))
    got = block_of(img)
    assert np.abs(tilted - flat).max() > 0.05  # the tilt matters here
    assert np.allclose(got, tilted, rtol=0.03, atol=3e-3), (np.abs(got - tilted).max(), np.abs(got - flat).max())


@pytest.mark.parametrize("tilt", [90.0, 20.0])
def test_emission_is_darkened_by_the_coat(renderer_factory, tilt):
    mat = Material(base_color=(0.0, 0.0, 0.0, 1.0), emissive=(1.0, 1.0, 1.0), emissive_strength=2.0, specular=0.0,
                   clearcoat=Clearcoat(1.0, 0.5), specular_color=SpecularColor(factor=0.0))
    img, _ = render(renderer_factory, quad_scene(mat, lights=False, tilt=tilt))
    v = views(tilt=tilt)
    f = RB.F_Schlick1(np.clip(v @ quad_normal(tilt), RB.MIN_N_DOT_V, 1.0), 0.04)
    assert np.allclose(block_of(img), (2.0 * (1.0 - f))[..., None], rtol=1e-3)  # coated_emission = emission (1 - c F_c)


def test_the_coat_reflects_a_uniform_environment_by_its_albedo(renderer_factory):
    # a black base with no specular of its own (F0 = F90 = 0) under a white sky of radiance 1: all the pixel shows is
    # the coat, c F_c(n.v) x (A + B)(n.v, r) x 1 (its lobe's directional albedo, the split-sum LUT's with F0 = 1)
    env = Environment("equirect", "white", image=np.ones((16, 32, 3), np.float32))
    mat = Material(base_color=(0.0, 0.0, 0.0, 1.0), specular=0.0, clearcoat=Clearcoat(1.0, 0.3), specular_color=SpecularColor(factor=0.0))
    small = {"ibl.enabled": True, "ibl.prefilter_size": 16, "ibl.irradiance_size": 8, "ibl.lut_size": 32, "ibl.lut_samples": 512,
             "environment.cube_size": 16, "lighting.specular_aa": False}
    img, _ = render(renderer_factory, quad_scene(mat, lights=False, environment=env), **small)
    lut = brdf_lut(32, 1024)  # [roughness row, n.v column, (A, B)]
    v = views()
    nv = np.clip(v[..., 2], RB.MIN_N_DOT_V, 1.0)
    col = np.clip(nv * 32 - 0.5, 0, 31)
    row = 0.3 * 32 - 0.5
    e = lut[int(row)].sum(axis=1) * (1 - (row - int(row))) + lut[int(row) + 1].sum(axis=1) * (row - int(row))
    want = RB.F_Schlick1(nv, 0.04) * np.interp(col, np.arange(32), e)
    assert np.allclose(block_of(img), want[..., None], rtol=0.03)


# ---------------------------------------------------------------- KHR_materials_sheen


@pytest.mark.parametrize("rough", [0.3, 0.8])
def test_sheen_pixels_are_the_mirrors(renderer_factory, rough):
    # the quad seen at a grazing 20 degrees and lit from above it: where fibres shine
    sheen, tilt, sun = (0.9, 0.6, 0.3), 20.0, (0.0, -0.3, -1.0)
    mat = Material(base_color=(0.1, 0.3, 0.6, 1.0), roughness=0.7, sheen=Sheen(sheen, rough))
    img, r = render(renderer_factory, quad_scene(mat, tilt=tilt, sun=np.array(sun) / np.linalg.norm(sun)))
    want = mirror((0.1, 0.3, 0.6), 0.7, 0.0, RB.Layers(sheen_color=sheen, sheen_roughness=rough), tilt=tilt, sun=sun)
    bare = mirror((0.1, 0.3, 0.6), 0.7, 0.0, RB.Layers(), tilt=tilt, sun=sun)
    got = block_of(img)
    assert np.abs(want - bare).max() > 0.01
    assert np.allclose(got, want, rtol=0.02, atol=2e-3), np.abs(got - want).max()
    assert "gb_sheen" in r.last_graph.describe()["resources"]


# ---------------------------------------------------------------- KHR_materials_specular


@pytest.mark.parametrize("tint, factor", [((1.0, 0.25, 0.25), 1.0), ((2.0, 2.0, 2.0), 0.5), ((1.0, 1.0, 1.0), 0.0)])
def test_specular_colour_and_factor_pixels_are_the_mirrors(renderer_factory, tint, factor):
    # roughness 0.4 = 102 / 255: the G-buffer's 8 bits hold it exactly (0.3 would be 0.5% off, 2% at the GGX peak)
    mat = Material(base_color=(0.2, 0.5, 0.3, 1.0), roughness=0.4, specular_color=SpecularColor(tint, factor))
    img, _ = render(renderer_factory, quad_scene(mat), **{"lighting.specular_aa": False})
    want = mirror((0.2, 0.5, 0.3), 0.4, 0.0, RB.Layers(specular_tint=tint, specular_weight=factor))
    assert np.allclose(block_of(img), want, rtol=0.02, atol=2e-3), np.abs(block_of(img) - want).max()
    if factor == 0.0:  # a pure diffuse material (KHR_materials_specular)
        lam = np.array([0.2, 0.5, 0.3]) / np.pi * float(-SUN_DIR[2]) * SUN
        assert np.allclose(block_of(img), lam, rtol=0.02)  # (the albedo goes through an 8-bit sRGB target)


def test_a_specular_colour_map_tints_f0(renderer_factory):
    red = np.tile(np.array([255, 0, 0, 255], np.uint8), (4, 4, 1))  # sRGB (1, 0, 0): the tint's G and B go to 0
    mat = Material(base_color=(0.0, 0.0, 0.0, 1.0), roughness=0.4, specular_color=SpecularColor((1.0, 1.0, 1.0), 1.0),
                   textures={"specular_color": TextureRef("red", red)})
    img, _ = render(renderer_factory, quad_scene(mat), **{"lighting.specular_aa": False})
    want = mirror((0.0, 0.0, 0.0), 0.4, 0.0, RB.Layers(specular_tint=(1.0, 0.0, 0.0)))
    assert np.allclose(block_of(img), want, rtol=0.02, atol=2e-4)
    assert block_of(img)[..., 1:].max() < 1e-3 < block_of(img)[..., 0].max()


# ---------------------------------------------------------------- costs nothing unless used


def test_layer_targets_and_the_backdrop_exist_only_when_a_material_in_view_uses_them(renderer_factory):
    r = renderer_factory((32, 18), QUIET)
    plain = quad_scene(Material(base_color=(0.5, 0.5, 0.5, 1.0)))
    r.render_hdr(plain)
    d = r.last_graph.describe()
    for rid in ("gb_clearcoat", "gb_sheen", "gb_specular", "backdrop"):
        assert rid not in d["resources"]
    assert d["notes"]["gb_clearcoat"].startswith("folded away: no clearcoat material in view")
    assert d["culled"]["backdrop"] == "nothing transmissive in view"
    layered = quad_scene(Material(base_color=(0.5, 0.5, 0.5, 1.0), clearcoat=Clearcoat(), sheen=Sheen((0.5, 0.5, 0.5)),
                                  specular_color=SpecularColor((1.0, 0.5, 0.5))))
    r.render_hdr(layered)
    d = r.last_graph.describe()
    assert {"gb_clearcoat", "gb_sheen", "gb_specular"} <= set(d["resources"])
    assert d["culled"]["backdrop"] == "nothing transmissive in view"


def test_a_scene_without_layers_renders_as_main(renderer_factory):
    """Regression golden, exact (module docstring): the layers' code is not in a frame that has none."""
    ref = np.load(REFS / "layers_off.npz")
    r = renderer_factory(REF_SIZE, REF_SETTINGS)
    sc = layers_off_scene()
    ldr = r.render(sc)
    hdr = r.render_hdr(sc)
    assert np.array_equal(ldr, ref["ldr"]), f"display image: {np.abs(ldr.astype(int) - ref['ldr']).max()} levels off main"
    assert np.array_equal(hdr.astype(np.float16), ref["hdr"]), "linear image differs from main's"


# ---------------------------------------------------------------- KHR_materials_transmission / _volume


def glass_scene(glass: Material, backdrop=True) -> Scene:
    """``glass`` on a quad at z = 0 in front of two unlit panels at z = -1 (left red 1, right green 1)."""
    sc = Scene(ambient=(0.0, 0.0, 0.0), background=(0.0, 0.0, 0.0))
    if backdrop:
        for i, c in enumerate([(1.0, 0.0, 0.0, 1.0), (0.0, 1.0, 0.0, 1.0)]):
            panel = Model.single("bg", P.plane((2.0, 4.0)), Material(base_color=c, unlit=True))
            sc.add(f"bg{i}", panel, transform((2.0 * i - 1.0, 0, -1.0), (90, 0, 0)))
    sc.add("glass", Model.single("g", P.plane((1.0, 1.0)), glass), transform((0, 0, 0), (90, 0, 0)))
    sc.camera = Camera(position=(0, 0, CAM_Z), target=(0, 0, 0), fov_y=FOV, near=0.05, far=50.0)
    return sc


def schlick_albedo(v):
    nv = np.clip(v[..., 2], RB.MIN_N_DOT_V, 1.0)
    return RB.F_Schlick1(nv, 0.04)  # F0 0.04: no environment, so the specular albedo is Schlick's F at n.v


def test_clear_glass_transmits_the_frame_behind_tinted_by_its_base_colour(renderer_factory):
    tint = (0.5, 0.8, 1.0)
    img, r = render(renderer_factory, glass_scene(Material(base_color=(*tint, 1.0), roughness=0.0, transmission=Transmission(1.0))))
    v = views(8)
    f = schlick_albedo(v)[..., None]
    left = img[SIZE // 2 - 4: SIZE // 2 + 4, SIZE // 2 - 12: SIZE // 2 - 4, :3]  # behind: red
    right = img[SIZE // 2 - 4: SIZE // 2 + 4, SIZE // 2 + 4: SIZE // 2 + 12, :3]  # behind: green
    assert np.allclose(left, (1.0 - f.mean()) * np.array([1.0, 0.0, 0.0]) * tint, atol=4e-3)
    assert np.allclose(right, (1.0 - f.mean()) * np.array([0.0, 1.0, 0.0]) * tint, atol=4e-3)
    st = r.last_stats["passes"]
    assert st["backdrop"]["ran"] and st["transparent"]["ran"]


def test_roughness_blurs_what_is_seen_through_and_ior_1_does_not(renderer_factory):
    def edge(mat):
        img, _ = render(renderer_factory, glass_scene(mat))
        row = img[SIZE // 2, SIZE // 2 - 8: SIZE // 2 + 8, :3]
        return row[:, 0]  # red across the red/green edge behind

    sharp = edge(Material(base_color=(1, 1, 1, 1), roughness=0.0, transmission=Transmission(1.0)))
    rough = edge(Material(base_color=(1, 1, 1, 1), roughness=0.6, transmission=Transmission(1.0)))
    rough_ior1 = edge(Material(base_color=(1, 1, 1, 1), roughness=0.6, transmission=Transmission(1.0, ior=1.0)))
    # a sharp edge goes from red to none within two pixels; the rough one spreads over many
    assert (sharp > 0.1).sum() - (sharp > 0.85).sum() <= 2
    assert (rough > 0.1).sum() - (rough > 0.85).sum() >= 5
    assert (rough_ior1 > 0.1).sum() - (rough_ior1 > 0.85).sum() <= 2  # ior 1: no microfacet refraction, no blur


def test_a_volume_attenuates_by_beers_law(renderer_factory):
    c, d, x = (0.5, 0.7, 0.9), 0.2, 0.1
    thin = Material(base_color=(1, 1, 1, 1), roughness=0.0, transmission=Transmission(1.0, 1.0))
    thick = Material(base_color=(1, 1, 1, 1), roughness=0.0, transmission=Transmission(1.0, 1.0, x, c, d))
    a, _ = render(renderer_factory, glass_scene(thin))
    b, _ = render(renderer_factory, glass_scene(thick))
    # ior 1: the ray goes straight through, the same panel behind; only the attenuation differs
    lo = (SIZE // 2 - 4, SIZE // 2 - 12)
    ra = a[lo[0]: lo[0] + 8, lo[1]: lo[1] + 8, 0].mean()
    rb = b[lo[0]: lo[0] + 8, lo[1]: lo[1] + 8, 0].mean()
    assert rb / ra == pytest.approx(RB.beer_transmittance(c, x, d)[0], rel=0.01)


def test_transmission_factor_mixes_the_diffuse_and_the_transmitted(renderer_factory):
    # t = 0.5 on a white rough base lit from the camera: (1 - t) of its diffuse, its specular whole, and t of the red
    # behind (less the specular albedo); ior 1 keeps the view straight and unblurred
    t = 0.5
    glass = Material(base_color=(1, 1, 1, 1), roughness=1.0, transmission=Transmission(t, ior=1.0))
    sc = glass_scene(glass)
    sc.lights = [Light("directional", intensity=1.0, direction=(0.0, 0.0, -1.0))]
    img, _ = render(renderer_factory, sc)
    v = views(8)
    n = np.broadcast_to([0.0, 0.0, 1.0], v.shape)
    b = RB.brdf_surface(n, v, np.ones(v.shape), np.ones(v.shape[:2]), np.zeros(v.shape[:2]))
    b.diffuse = b.diffuse * (1.0 - t)
    direct = RB.eval_cook_torrance(b, np.broadcast_to([0.0, 0.0, 1.0], v.shape))
    want = direct + t * (1.0 - schlick_albedo(v))[..., None] * np.array([1.0, 0.0, 0.0])
    got = img[SIZE // 2 - 4: SIZE // 2 + 4, SIZE // 2 - 12: SIZE // 2 - 4, :3]
    assert np.allclose(got, want[:, :, :] if want.shape == got.shape else want.mean(axis=(0, 1)), atol=6e-3), (got.mean(axis=(0, 1)),
                                                                                                             want.mean(axis=(0, 1)))


def test_under_dither_a_transmissive_surface_falls_back_to_its_coverage(renderer_factory):
    glass = Material(base_color=(0.4, 0.4, 0.4, 1.0), roughness=0.0, transmission=Transmission(1.0))
    img, r = render(renderer_factory, glass_scene(glass), **{"transparency.mode": "dither"})
    assert "backdrop" in r.last_graph.describe()["culled"]
    lo = (SIZE // 2 - 8, SIZE // 2 - 12)
    red = img[lo[0]: lo[0] + 16, lo[1]: lo[1] + 8, 0]
    # covered by the glass where the screen door's threshold is below 1 - mean(base colour) = 0.6: 40% of the red shows
    assert glass.fallback_opacity == pytest.approx(0.6)
    assert (red > 0.9).mean() == pytest.approx(1.0 - glass.fallback_opacity, abs=0.08)


# ---------------------------------------------------------------- with skins and morph targets (gpu/deform.py)


@pytest.mark.parametrize("transparent", [False, True])
def test_a_skinned_part_samples_its_extension_maps_after_the_deform_group(tmp_path, renderer_factory, transparent):
    """A deformed draw binds the deform group at 3, so its extension maps go to group 4 (materials.ext_index): a clear
    coat whose factor map is 0 draws as no coat, one whose map is 1 does not (G-buffer and transparent pass)."""
    from fixtures.animated_gltf import bend_strip, quat_x  # noqa: PLC0415
    from fixtures.gltf_builder import Gltf  # noqa: PLC0415

    from wgpu_cars.scene.gltf import load_gltf  # noqa: PLC0415

    def strip(coat_map):
        g = Gltf()
        _, j1, _ = bend_strip(g)
        g.animate(j1, "rotation", [0.0, 1.0], [quat_x(0.0), quat_x(-40.0)])
        model = load_gltf(g.write(tmp_path / f"s{coat_map}.gltf"))
        m = model.materials[0]
        m.base_color, m.roughness, m.double_sided = (0.3, 0.05, 0.05, 0.6 if transparent else 1.0), 0.6, True
        m.alpha_mode = "blend" if transparent else "opaque"
        if coat_map is not None:
            m.clearcoat = Clearcoat(1.0, 0.1)
            m.textures["clearcoat"] = TextureRef(f"coat{coat_map}", np.full((2, 2, 4), (coat_map, 0, 0, 255), np.uint8))
        sc = Scene(ambient=(0.05, 0.05, 0.05), camera=Camera(position=(0.5, 1.0, 3.5), target=(0.5, 1.0, 0.0), fov_y=50.0))
        sc.lights = [Light("directional", direction=(0.0, -0.3, -1.0), intensity=3.0)]
        sc.add("strip", model)
        return sc.at(1.0) if hasattr(sc, "at") else sc

    r = renderer_factory((48, 32), QUIET)
    plain, off, on = (r.render_hdr(strip(c)) for c in (None, 0, 255))
    assert r.last_frame.deforms is not None
    assert np.abs(plain - off).max() < 2e-3, "a coat map of 0 is no coat"
    assert np.abs(on - plain).max() > 0.05, "the coat map of 1 was not sampled"
