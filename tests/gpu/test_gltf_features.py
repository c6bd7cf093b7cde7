"""What glTF (and classic OBJ/MTL) files bring is drawn: one small file per feature, assertions on pixels.

Each test builds its model (tests/fixtures/gltf_builder.py, or an MTL written here), renders the linear
HDR image at 64x64 with no environment, no SSAO and no bloom, and checks what the feature must do:
usually with unlit materials (KHR_materials_unlit: the base colour is the radiance) so the expected
value is exact, and against the numpy BRDF mirror (wgpu_cars/qa/reference/brdf.py) where light is involved.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fixtures.gltf_builder import Gltf
from PIL import Image

from wgpu_cars.frame import drawlist
from wgpu_cars.passes.transparent import sort_back_to_front
from wgpu_cars.qa.reference import brdf as RB
from wgpu_cars.scene import Camera, Light, Material, Model, Scene, load_model, procedural_sky
from wgpu_cars.scene import primitives as P
from wgpu_cars.scene.scene import transform

SIZE = 64
QUIET = {"ssao.enabled": False, "bloom.mode": "off", "ibl.enabled": False}
UNLIT = {"KHR_materials_unlit": {}}
# the quad of Gltf.quad() (x, y in [0, 1], z = 0, facing +Z) in glTF UV convention: v = 1 - y
QUAD_UV = [[0, 1], [1, 1], [1, 0], [0, 0]]
REPEAT, CLAMP, MIRROR, NEAREST = 10497, 33071, 33648, 9728


def scene_of(model, lights=(), ambient=(0.0, 0.0, 0.0), background=(0.0, 0.0, 0.0), camera=None, at=None) -> Scene:
    """``model`` (a Model) centred in front of a camera on +Z; no environment."""
    sc = Scene(ambient=ambient, background=background)
    sc.add("m", model, at if at is not None else transform((-0.5, -0.5, 0.0)))
    sc.lights = list(lights)
    sc.camera = camera or Camera(position=(0, 0, 2.0), target=(0, 0, 0), fov_y=30.0, near=0.05, far=50.0)
    return sc


def render(renderer_factory, sc, **settings):
    r = renderer_factory((SIZE, SIZE), {**QUIET, **settings})
    img = r.render_hdr(sc)[..., :3]
    return img, r


def gltf_model(g: Gltf, tmp_path, name="m.gltf") -> Model:
    return load_model(g.write(tmp_path / name))


def centre(img, half=8):
    c = SIZE // 2
    return img[c - half: c + half, c - half: c + half]


# ------------------------------------------------------------------ vertex colours


def pixel_x(i: int, distance: float, fov_y: float = 30.0) -> float:
    """World x at pixel column i's centre, on the plane z = 0, for the square views of these tests."""
    return (2.0 * (i + 0.5) / SIZE - 1.0) * distance * math.tan(math.radians(fov_y) / 2)


def test_vertex_colours_multiply_the_base_colour(renderer_factory, tmp_path):
    g = Gltf()
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [1.0, 0.5, 1.0, 1.0]}, extensions=UNLIT)
    # left edge red, right edge green (linear), interpolated across; blue 1 everywhere
    g.quad(mat, TEXCOORD_0=QUAD_UV, COLOR_0=[[1, 0, 1, 1], [0, 1, 1, 1], [0, 1, 1, 1], [1, 0, 1, 1]])
    model = gltf_model(g, tmp_path)
    assert model.submeshes[0].mesh.colors is not None
    img, _ = render(renderer_factory, scene_of(model))  # camera at 2: the quad spans x in [-0.5, 0.5]
    row = img[SIZE // 2]
    for i in range(SIZE):
        u = pixel_x(i, 2.0) + 0.5
        if 0.02 < u < 0.98:
            assert np.allclose(row[i], [(1.0 - u), u * 0.5, 1.0], atol=0.01), (i, u, row[i])  # colour x factor


# ------------------------------------------------------------------ double-sided


def facing_quad(tmp_path, double_sided: bool) -> Model:
    g = Gltf()
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
                     doubleSided=double_sided)
    g.quad(mat, TEXCOORD_0=QUAD_UV)
    return gltf_model(g, tmp_path, f"ds{int(double_sided)}.gltf")


BEHIND = Camera(position=(0, 0, -2.0), target=(0, 0, 0), fov_y=30.0, near=0.05, far=50.0)


@pytest.mark.parametrize("double_sided", [False, True])
def test_double_sided_is_seen_from_behind_and_lit_on_its_back(renderer_factory, tmp_path, double_sided):
    # a light from the camera's side (behind the quad): only a flipped normal faces it
    light = Light("directional", intensity=3.0, direction=(0.0, 0.0, 1.0))
    img, _ = render(renderer_factory, scene_of(facing_quad(tmp_path, double_sided), [light], camera=BEHIND))
    seen = centre(img)
    if not double_sided:
        assert np.all(seen == 0.0)  # culled: the black background
        return
    # Lambert with n.l = 1 from the back: 0.8 / pi x 3, plus the (small) specular of a rough dielectric
    s = RB.brdf_surface(np.array([0.0, 0.0, -1.0]), np.array([0.0, 0.0, -1.0]), np.full(3, 0.8), 1.0, 0.0)
    expected = RB.eval_cook_torrance(s, np.array([0.0, 0.0, -1.0])) * 3.0
    assert np.allclose(seen.mean(axis=(0, 1)), expected, rtol=0.03)


def test_double_sided_back_is_dark_when_the_light_is_on_the_front(renderer_factory, tmp_path):
    light = Light("directional", intensity=3.0, direction=(0.0, 0.0, -1.0))  # lights the +Z face only
    img, _ = render(renderer_factory, scene_of(facing_quad(tmp_path, True), [light], camera=BEHIND))
    assert centre(img).max() < 1e-4  # the back's (flipped) normal faces away from the light


# ------------------------------------------------------------------ blending


def blend_scene(front_materials, behind=(0.0, 1.0, 0.0)) -> Scene:
    """An unlit opaque plane of colour ``behind`` at z = -1, and blended quads in front of it (nearest last)."""
    sc = Scene(ambient=(0, 0, 0), background=(0, 0, 0))
    sc.add("back", Model.single("back", P.plane((6, 6)), Material(base_color=(*behind, 1.0), unlit=True)),
           transform((0, 0, -1), (90, 0, 0)))
    for i, mat in enumerate(front_materials):
        sc.add(f"q{i}", Model.single(f"q{i}", P.plane((1.2, 1.2)), mat), transform((0, 0, -0.5 + 0.25 * i), (90, 0, 0)))
    sc.camera = Camera(position=(0, 0, 3), target=(0, 0, 0), fov_y=30, near=0.1, far=100.0)
    return sc


def test_a_50_percent_red_blend_over_green_mixes_at_every_pixel(renderer_factory):
    sc = blend_scene([Material(base_color=(1, 0, 0, 0.5), alpha_mode="blend", unlit=True)])
    img, r = render(renderer_factory, sc)
    assert r.last_stats["passes"]["transparent"]["ran"]
    c = centre(img, 10).reshape(-1, 3)
    assert np.allclose(c.mean(axis=0), [0.5, 0.5, 0.0], atol=2e-3)
    assert c.std(axis=0).max() < 1e-3  # a mix everywhere, not an alternation
    # the cheap option: screen-door dither, alternate pixels red and green
    dith, r2 = render(renderer_factory, sc, **{"transparency.mode": "dither"})
    d = centre(dith, 10).reshape(-1, 3)
    assert "dither" in r2.last_stats["passes"]["transparent"]["reason"]
    assert np.allclose(d.mean(axis=0), [0.5, 0.5, 0.0], atol=0.05) and d.std(axis=0)[0] > 0.4


def test_a_mirrored_single_sided_blended_quad_is_drawn_like_the_plain_one(renderer_factory):
    # a scale of -1 turns the winding round on screen: the transparent pass draws that instance with the other
    # front face, so it is not culled as a back face (the quad is symmetric: the two images are the same)
    red = Material(base_color=(1, 0, 0, 0.5), alpha_mode="blend", unlit=True)
    plain, _ = render(renderer_factory, blend_scene([red]))
    sc = blend_scene([])
    sc.add("q", Model.single("q", P.plane((1.2, 1.2)), red), transform((0, 0, -0.5), (90, 0, 0), (-1, 1, 1)))
    mirrored, r = render(renderer_factory, sc)
    assert r.last_stats["passes"]["transparent"]["ran"]
    assert np.allclose(centre(mirrored, 10).reshape(-1, 3).mean(axis=0), [0.5, 0.5, 0.0], atol=2e-3)
    assert np.allclose(mirrored, plain, atol=1e-3)


def test_texture_alpha_and_vertex_alpha_are_coverage(renderer_factory, tmp_path):
    g = Gltf()
    rgba = np.zeros((2, 2, 4), np.uint8)
    rgba[..., 0], rgba[..., 3] = 255, 128  # red at alpha 128/255
    tex = g.texture(rgba)
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex}}, alphaMode="BLEND", extensions=UNLIT)
    g.quad(mat, TEXCOORD_0=QUAD_UV, COLOR_0=[[1, 1, 1, 0.5]] * 4)  # and vertex alpha 0.5
    model = gltf_model(g, tmp_path)
    sc = blend_scene([])
    sc.add("q", model, transform((-0.5, -0.5, 0.0)))
    img, _ = render(renderer_factory, sc)
    a = 128 / 255 * 0.5
    assert np.allclose(centre(img, 6).reshape(-1, 3), [a, 1.0 - a, 0.0], atol=3e-3)


def test_blended_surfaces_are_sorted_back_to_front(renderer_factory):
    red = Material("red", base_color=(1, 0, 0, 0.5), alpha_mode="blend", unlit=True)
    blue = Material("blue", base_color=(0, 0, 1, 0.5), alpha_mode="blend", unlit=True)
    # the scene lists the far blue quad after the near red one: only a sort draws blue first
    sc = blend_scene([blue, red])
    sc.objects = [sc.objects[0], sc.objects[2], sc.objects[1]]
    img, r = render(renderer_factory, sc)
    # red over (blue over green)
    assert np.allclose(centre(img, 6).reshape(-1, 3).mean(axis=0), [0.5, 0.25, 0.25], atol=3e-3)
    assert r.last_stats["passes"]["transparent"]["draws"] == 2


def test_instances_of_one_batch_sort_on_their_own():
    model = Model.single("q", P.plane((1, 1)), Material(alpha_mode="blend"))
    opaque = Model.single("o", P.plane((1, 1)), Material())
    sc = Scene()
    zs = [-3.0, -1.0, -5.0, -2.0]
    sc.add("glass", model, np.array([transform((0, 0, z)) for z in zs]))
    sc.add("wall", opaque, transform((0, 0, -9)))
    dl = drawlist.build(sc.objects, np.zeros(3), None)
    todo = sort_back_to_front(dl, "blend", lambda m: np.array([[0.0, 0.0, 0.0]]))
    got_z = todo.instances.reshape(-1, 4, 4)[:, 3, 2]  # column 3 (translation), z
    assert list(got_z) == sorted(zs)  # farthest (most negative z) first
    assert [(d.first, d.count) for d in todo.draws] == [(0, 4)]  # one sub-mesh: one instanced draw
    assert sort_back_to_front(dl, "dither", lambda m: np.zeros((1, 3))).draws == []


def test_the_transparent_pass_does_not_run_when_nothing_transparent_is_in_view(renderer_factory):
    sc = blend_scene([])
    _, r = render(renderer_factory, sc)
    assert r.last_stats["passes"]["transparent"] == {"ran": False, "reason": "nothing transparent in view"}
    assert "light_tiles_front" not in r.last_resources  # nothing allocated for it
    # a blended quad behind the camera: in the scene, not in view
    sc2 = blend_scene([Material(base_color=(1, 0, 0, 0.5), alpha_mode="blend")])
    sc2.objects[1].set_transforms(transform((0, 0, 10), (90, 0, 0)))
    _, r2 = render(renderer_factory, sc2)
    assert r2.last_stats["passes"]["transparent"]["reason"] == "nothing transparent in view"


def test_blended_surfaces_are_lit_by_the_lighting_passes_lights_and_shadows(renderer_factory):
    """A lit (not unlit) 50% grey pane: its colour is the mirror's BRDF x the light, times alpha, over black.
    A point light whose range ends in front of the opaque wall also lights it (the pane's own light tiles)."""
    pane = Material("pane", base_color=(0.6, 0.6, 0.6, 0.5), roughness=0.7, alpha_mode="blend")
    sc = blend_scene([pane], behind=(0.0, 0.0, 0.0))
    sc.objects[0].model.materials[0].base_color = (0, 0, 0, 1)
    # lights the pane (z = -0.5) but not the wall at z = -1 (range 0.6 from z = 0)
    sc.lights = [Light("point", intensity=0.5, position=(0.0, 0.0, 0.0), range=0.6)]
    img, _ = render(renderer_factory, sc)
    p = np.array([0.0, 0.0, -0.5])
    n = np.array([0.0, 0.0, 1.0])
    v = RB.safe_normalize(np.array([0.0, 0.0, 3.0]) - p, n)
    to_l = -p
    l = to_l / np.linalg.norm(to_l)
    atten = RB.distance_attenuation(np.dot(to_l, to_l), 1 / 0.6)
    expected = RB.eval_cook_torrance(RB.brdf_surface(n, v, np.full(3, 0.6), 0.7, 0.0), l) * 0.5 * atten * 0.5
    assert np.allclose(img[SIZE // 2 - 1: SIZE // 2 + 1, SIZE // 2 - 1: SIZE // 2 + 1].reshape(-1, 3).mean(axis=0), expected, rtol=0.04)
    assert img[2, 2].max() < 1e-6  # outside the pane: the unlit black wall, which the light does not reach


# ------------------------------------------------------------------ UV sets, transforms, samplers


QUADRANTS = np.zeros((2, 2, 4), np.uint8)
QUADRANTS[..., 3] = 255
QUADRANTS[0, 0, :3] = (255, 0, 0)  # top-left red
QUADRANTS[0, 1, :3] = (0, 255, 0)  # top-right green
QUADRANTS[1, 0, :3] = (0, 0, 255)  # bottom-left blue
QUADRANTS[1, 1, :3] = (255, 255, 255)  # bottom-right white


def textured_quad(tmp_path, image, texinfo_extra=None, sampler=None, name="t.gltf", **attributes) -> Model:
    g = Gltf()
    tex = g.texture(image, sampler if sampler is not None else {"magFilter": NEAREST, "minFilter": NEAREST})
    info = {"index": tex, **(texinfo_extra or {})}
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": info}, extensions=UNLIT)
    attributes.setdefault("TEXCOORD_0", QUAD_UV)
    g.quad(mat, **attributes)
    return gltf_model(g, tmp_path, name)


CLOSE = Camera(position=(0, 0, 1.2), target=(0, 0, 0), fov_y=30.0, near=0.05, far=50.0)  # the quad fills the view


def quarters(img) -> dict:
    """Mean colour of the four quarters of the image, rounded: {"tl", "tr", "bl", "br"}."""
    h = SIZE // 2
    q = {"tl": img[4:h - 4, 4:h - 4], "tr": img[4:h - 4, h + 4:-4], "bl": img[h + 4:-4, 4:h - 4], "br": img[h + 4:-4, h + 4:-4]}
    return {k: tuple(np.round(v.reshape(-1, 3).mean(axis=0), 2)) for k, v in q.items()}


def test_the_second_uv_set_is_used_by_a_texture_that_asks_for_it(renderer_factory, tmp_path):
    # TEXCOORD_0 covers only the red texel's centre, TEXCOORD_1 the whole texture
    tiny = [[0.25, 0.25]] * 4
    first = textured_quad(tmp_path, QUADRANTS, {}, name="uv0.gltf", TEXCOORD_0=tiny, TEXCOORD_1=QUAD_UV)
    second = textured_quad(tmp_path, QUADRANTS, {"texCoord": 1}, name="uv1.gltf", TEXCOORD_0=tiny, TEXCOORD_1=QUAD_UV)
    a, _ = render(renderer_factory, scene_of(first, camera=CLOSE))
    b, _ = render(renderer_factory, scene_of(second, camera=CLOSE))
    assert set(quarters(a).values()) == {(1.0, 0.0, 0.0)}  # everything samples uv0: red
    assert quarters(b) == {"tl": (1.0, 0.0, 0.0), "tr": (0.0, 1.0, 0.0), "bl": (0.0, 0.0, 1.0), "br": (1.0, 1.0, 1.0)}


def test_two_maps_on_two_uv_sets_sample_each_their_own(renderer_factory, tmp_path):
    # base colour on TEXCOORD_0 (the red texel only), emission on TEXCOORD_1 (the whole texture): per-map coordinates
    g = Gltf()
    tex = g.texture(QUADRANTS, {"magFilter": NEAREST, "minFilter": NEAREST})
    mat = g.material(pbrMetallicRoughness={"baseColorTexture": {"index": tex, "texCoord": 0}, "metallicFactor": 0.0},
                     emissiveTexture={"index": tex, "texCoord": 1}, emissiveFactor=[1.0, 1.0, 1.0])
    g.quad(mat, TEXCOORD_0=[[0.25, 0.25]] * 4, TEXCOORD_1=QUAD_UV)
    model = gltf_model(g, tmp_path)
    img, _ = render(renderer_factory, scene_of(model, ambient=(1.0, 1.0, 1.0), camera=CLOSE))
    # ambient x red base colour (AO 1) + the emission of each quadrant
    assert quarters(img) == {"tl": (2.0, 0.0, 0.0), "tr": (1.0, 1.0, 0.0), "bl": (1.0, 0.0, 1.0), "br": (2.0, 1.0, 1.0)}


def test_a_rotated_texture_transform_is_applied_to_its_map(renderer_factory, tmp_path):
    # KHR_texture_transform rotation 90 degrees. The extension's prose: "Rotate the UVs by this many radians
    # counter-clockwise around the origin. This is equivalent to a similar rotation of the image clockwise",
    # counter-clockwise in glTF's UV space (u right, v down), as the sample models and viewers read it:
    # u' = cos u + sin v = v, v' = -sin u + cos v = -u (wrapped: 1 - u). On the quad (u = x, v = 1 - y) the texel
    # is (col = u' = 1 - y, row = v' = 1 - x): the picture turned a quarter clockwise, red from top-left to top-right.
    tt = {"extensions": {"KHR_texture_transform": {"rotation": math.pi / 2}}}
    plain, _ = render(renderer_factory, scene_of(textured_quad(tmp_path, QUADRANTS, name="p.gltf"), camera=CLOSE))
    rot, _ = render(renderer_factory, scene_of(textured_quad(tmp_path, QUADRANTS, tt, name="r.gltf"), camera=CLOSE))
    assert quarters(plain) == {"tl": (1.0, 0.0, 0.0), "tr": (0.0, 1.0, 0.0), "bl": (0.0, 0.0, 1.0), "br": (1.0, 1.0, 1.0)}
    assert quarters(rot) == {"tl": (0.0, 0.0, 1.0), "tr": (1.0, 0.0, 0.0), "bl": (1.0, 1.0, 1.0), "br": (0.0, 1.0, 0.0)}
    # 45 degrees turns the u axis (1, 0) towards -v: up the image, counter-clockwise as seen with v down
    half = {"extensions": {"KHR_texture_transform": {"rotation": math.pi / 4}}}
    back = textured_quad(tmp_path, QUADRANTS, half, name="h.gltf")
    assert np.allclose(back.materials[0].uv_matrix("base_color")[:, :2] @ [1.0, 0.0], [math.sqrt(0.5), -math.sqrt(0.5)])


def wrapped(u: float, wrap: int) -> float:
    """The texture coordinate a wrap mode makes of u (the WebGPU / glTF rules)."""
    if wrap == REPEAT:
        return u % 1.0
    if wrap == MIRROR:
        m = u % 2.0
        return 2.0 - m if m > 1.0 else m
    return min(max(u, 0.0), 1.0)


@pytest.mark.parametrize("wrap", [REPEAT, MIRROR, CLAMP])
def test_wrap_modes_at_uv_above_1(renderer_factory, tmp_path, wrap):
    two = np.zeros((1, 2, 4), np.uint8)
    two[..., 3] = 255
    two[0, 0, 0] = 255  # left texel red
    two[0, 1, 1] = 255  # right texel green
    uv2 = [[0, 0.5], [2, 0.5], [2, 0.5], [0, 0.5]]  # u from 0 to 2 across the quad
    model = textured_quad(tmp_path, two, sampler={"magFilter": NEAREST, "minFilter": NEAREST, "wrapS": wrap, "wrapT": CLAMP},
                          name=f"w{wrap}.gltf", TEXCOORD_0=uv2)
    img, _ = render(renderer_factory, scene_of(model))  # camera at 2: the whole quad in view
    row = img[SIZE // 2]
    checked = set()
    for i in range(SIZE):
        u = 2.0 * (pixel_x(i, 2.0) + 0.5)
        if not 0.0 < u < 2.0 or min(abs(u - k * 0.5) for k in range(5)) < 0.06:
            continue  # outside the quad, or at a texel edge
        red = wrapped(u, wrap) < 0.5
        assert np.allclose(row[i], [1.0, 0.0, 0.0] if red else [0.0, 1.0, 0.0], atol=1e-3), (i, u, row[i])
        checked.add((int(u // 0.5), red))
    # every half texel span was seen, and beyond u = 1 the modes differ: repeat r g, mirror g r, clamp g g
    assert {k for k, _ in checked} == {0, 1, 2, 3}
    assert sorted(checked)[2:] == {REPEAT: [(2, True), (3, False)], MIRROR: [(2, False), (3, True)], CLAMP: [(2, False), (3, False)]}[wrap]


def test_linear_and_nearest_filters_come_from_the_sampler(renderer_factory, tmp_path):
    two = np.zeros((1, 2, 4), np.uint8)
    two[..., 3] = 255
    two[0, 0, 0] = 255
    two[0, 1, 1] = 255
    near = textured_quad(tmp_path, two, sampler={"magFilter": NEAREST, "minFilter": NEAREST, "wrapS": CLAMP}, name="n.gltf")
    lin = textured_quad(tmp_path, two, sampler={"magFilter": 9729, "minFilter": 9729, "wrapS": CLAMP}, name="l.gltf")
    a, _ = render(renderer_factory, scene_of(near, camera=CLOSE))
    b, _ = render(renderer_factory, scene_of(lin, camera=CLOSE))
    mid_a, mid_b = a[SIZE // 2, SIZE // 2 - 2], b[SIZE // 2, SIZE // 2 - 2]
    assert mid_a[0] > 0.99 and mid_a[1] < 0.01  # nearest: a hard edge at the centre
    assert 0.2 < mid_b[0] < 0.8 and 0.2 < mid_b[1] < 0.8  # linear: a blend of the two texels (in linear light)


# ------------------------------------------------------------------ emission, lights, specular, unlit


def test_emissive_strength_scales_the_emission(renderer_factory, tmp_path):
    g = Gltf()
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0}, emissiveFactor=[1.0, 0.5, 0.25],
                     extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 4.0}})
    g.quad(mat, TEXCOORD_0=QUAD_UV)
    img, _ = render(renderer_factory, scene_of(gltf_model(g, tmp_path)))
    assert np.allclose(centre(img).reshape(-1, 3), [4.0, 2.0, 1.0], rtol=2e-3)  # rgba16float: 3 significant digits


def test_a_punctual_light_from_the_file_reaches_the_surface(renderer_factory, tmp_path):
    g = Gltf()
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [0.5, 0.5, 0.5, 1], "metallicFactor": 0.0, "roughnessFactor": 0.8})
    g.quad(mat, TEXCOORD_0=QUAD_UV)
    g.json["extensions"] = {"KHR_lights_punctual": {"lights": [{"type": "point", "intensity": 0.4, "color": [1.0, 0.5, 0.25],
                                                                "range": 3.0}]}}
    g.node(translation=[0.5, 0.5, 0.6], extensions={"KHR_lights_punctual": {"light": 0}})  # 0.6 above the quad's centre
    model = gltf_model(g, tmp_path)
    assert len(model.lights) == 1
    light = model.lights[0].transformed(transform((-0.5, -0.5, 0.0)))
    img, _ = render(renderer_factory, scene_of(model, [light], camera=Camera(position=(0, 0, 2.0), target=(0, 0, 0), fov_y=30.0)))
    p, n = np.zeros(3), np.array([0.0, 0.0, 1.0])
    to_l = np.asarray(light.position) - p
    l = to_l / np.linalg.norm(to_l)
    v = np.array([0.0, 0.0, 1.0])
    radiance = np.asarray(light.radiance) * RB.distance_attenuation(np.dot(to_l, to_l), 1.0 / light.range)
    expected = RB.eval_cook_torrance(RB.brdf_surface(n, v, np.full(3, 0.5), 0.8, 0.0), l) * radiance
    got = img[SIZE // 2 - 1: SIZE // 2 + 1, SIZE // 2 - 1: SIZE // 2 + 1].reshape(-1, 3).mean(axis=0)
    assert expected.min() > 0.01 and np.allclose(got, expected, rtol=0.03)
    # 0.4 cd at 0.6 m: E = 0.4 / 0.36 lux (times the range window); the Khronos sample viewer's radiance, computed by hand
    e = 0.4 / 0.36 * (1.0 - (0.6 / 3.0) ** 4) ** 2
    assert got[0] == pytest.approx(e * (0.96 * 0.5 / math.pi) + e * RB.eval_cook_torrance(
        RB.brdf_surface(n, v, np.zeros(3), 0.8, 0.0), l)[0], rel=0.05)
    unlit_by_it, _ = render(renderer_factory, scene_of(model, [], camera=Camera(position=(0, 0, 2.0), target=(0, 0, 0), fov_y=30.0)))
    assert centre(unlit_by_it).max() == 0.0


def specular_scene(specular: float, ibl: bool = False) -> Scene:
    # a black dielectric: all it shows is its specular reflection, F0 = 0.08 x specular
    mat = Material(base_color=(0.0, 0.0, 0.0, 1.0), roughness=0.3, metallic=0.0, specular=specular)
    sc = scene_of(Model.single("q", P.plane((1, 1)), mat), at=transform((0, 0, 0), (90, 0, 0)))
    if ibl:
        sc.environment = procedural_sky(64)
    else:
        sc.lights = [Light("directional", intensity=2.0, direction=(0.0, 0.0, -1.0))]  # from the camera: the peak
    return sc


def test_the_specular_level_sets_f0_against_the_mirror(renderer_factory):
    n = v = l = np.array([0.0, 0.0, 1.0])
    got = {}
    for level in (0.5, 1.0, 0.0):
        img, _ = render(renderer_factory, specular_scene(level))
        got[level] = img[SIZE // 2 - 1: SIZE // 2 + 1, SIZE // 2 - 1: SIZE // 2 + 1].reshape(-1, 3).mean(axis=0)
        expected = RB.eval_cook_torrance(RB.brdf_surface(n, v, np.zeros(3), 0.3, 0.0, specular=level), l) * 2.0
        assert np.allclose(got[level], expected, rtol=0.03, atol=1e-6), (level, got[level], expected)
    assert got[1.0][0] / got[0.5][0] == pytest.approx(2.0, rel=0.01)  # F0 0.08 against 0.04
    assert got[0.0].max() < 1e-6  # F0 = 0 (Schlick's grazing term is about 0 at normal incidence)


def test_the_specular_level_reaches_the_image_based_light(renderer_factory):
    small = {"ibl.enabled": True, "ibl.prefilter_size": 16, "ibl.irradiance_size": 8, "ibl.lut_size": 32, "environment.cube_size": 32}
    lo, _ = render(renderer_factory, specular_scene(0.5, ibl=True), **small)
    hi, _ = render(renderer_factory, specular_scene(1.0, ibl=True), **small)
    ratio = centre(hi).mean() / centre(lo).mean()
    assert 1.4 < ratio < 2.05  # split sum: (0.08 A + B) / (0.04 A + B), B small at normal incidence


def test_occlusion_strength_scales_the_ambient_occlusion(renderer_factory, tmp_path):
    def ambient_of(strength):
        g = Gltf()
        black = np.zeros((2, 2, 3), np.uint8)  # AO map 0: fully occluded
        tex = g.texture(black)
        mat = g.material(pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0},
                         occlusionTexture={"index": tex, "strength": strength})
        g.quad(mat, TEXCOORD_0=QUAD_UV)
        img, _ = render(renderer_factory, scene_of(gltf_model(g, tmp_path, f"ao{strength}.gltf"), ambient=(1.0, 1.0, 1.0)))
        return centre(img).mean()

    full, half, none = ambient_of(1.0), ambient_of(0.5), ambient_of(0.0)
    assert full == 0.0  # ao = 1 + 1 (0 - 1)
    assert half == pytest.approx(none * 0.5, rel=0.01) and none > 0.5


def test_unlit_shows_the_base_colour_whatever_the_light(renderer_factory, tmp_path):
    g = Gltf()
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [0.2, 0.4, 0.6, 1.0]}, extensions=UNLIT)
    g.quad(mat, TEXCOORD_0=QUAD_UV)
    model = gltf_model(g, tmp_path)
    assert model.materials[0].unlit
    lights = [Light("directional", intensity=50.0, direction=(0.0, 0.0, -1.0)),
              Light("point", intensity=100.0, position=(0, 0, 0.3), range=5)]
    img, _ = render(renderer_factory, scene_of(model, lights, ambient=(3.0, 3.0, 3.0)))
    assert np.allclose(centre(img).reshape(-1, 3), [0.2, 0.4, 0.6], atol=5e-3)  # through the 8-bit sRGB albedo target


# ------------------------------------------------------------------ shadows of alpha-tested casters


@pytest.mark.parametrize("operator", ["aces", "agx"])
def test_an_unlit_material_keeps_its_authored_colour_through_the_tone_mapper(renderer_factory, tmp_path, operator):
    """#FF7F00 unlit comes out #FF7F00 in the display image, as the Khronos sample viewer shows it (linearTosRGB of the
    base colour, no tone mapping), with bloom on and whatever the exposure; a lit surface in the same frame is tone-mapped."""
    srgb = np.array([255, 127, 0]) / 255.0
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    g = Gltf()
    g.quad(g.material(pbrMetallicRoughness={"baseColorFactor": [*linear, 1.0]}, extensions=UNLIT), TEXCOORD_0=QUAD_UV)
    unlit = gltf_model(g, tmp_path, f"u{operator}.gltf")
    sc = scene_of(unlit, [Light("directional", intensity=3.0, direction=(0.0, 0.0, -1.0))])
    lit_quad = Model.single("lit", P.plane((1, 1)), Material(base_color=(*linear, 1.0), roughness=0.6))
    sc.add("lit", lit_quad, transform((0.0, 0.0, -0.01), (90, 0, 0), 4.0))  # behind it, filling the frame's edges
    r = renderer_factory((SIZE, SIZE), {"ssao.enabled": False, "ibl.enabled": False, "bloom.mode": "gaussian",
                                        "tonemap.operator": operator, "tonemap.exposure": 1.7})
    ldr = r.render(sc)
    assert np.array_equal(np.unique(centre(ldr)[..., :3].reshape(-1, 3), axis=0), [[255, 127, 0]])
    edge = ldr[1, 1, :3].astype(int)  # the lit quad around it: tone-mapped, not the authored colour
    assert np.abs(edge - [255, 127, 0]).max() > 10


@pytest.mark.parametrize("vertex_alpha", [0.0, 1.0])
def test_alpha_tested_casters_use_vertex_alpha_in_the_shadow_map(renderer_factory, tmp_path, vertex_alpha):
    g = Gltf()
    mat = g.material(pbrMetallicRoughness={"baseColorFactor": [1, 1, 1, 1]}, alphaMode="MASK", doubleSided=True)
    g.quad(mat, TEXCOORD_0=QUAD_UV, COLOR_0=[[1, 1, 1, vertex_alpha]] * 4)
    caster = gltf_model(g, tmp_path, f"c{vertex_alpha}.gltf")
    assert caster.submeshes[0].mesh.colors is not None  # drawn with the second vertex stream
    sc = Scene(ambient=(0, 0, 0), background=(0, 0, 0))
    ground = Model.single("g", P.plane((8, 8)), Material(base_color=(0.8, 0.8, 0.8, 1), roughness=1.0))
    sc.add("ground", ground, transform((0, 0, 0)))
    # the quad ([0, 1]^2 in XY, facing +Z) turned to face up and scaled: a 2 x 2 card over x, z in [-1, 1], 1 above the ground
    sc.add("caster", caster, transform((-1.0, 1.0, 1.0), (-90, 0, 0), 2.0))
    sc.lights = [Light("directional", intensity=2.0, direction=(0.0, -1.0, 0.0), cast_shadows=True)]
    sc.camera = Camera(position=(3.5, 0.5, 0.0), target=(0, 0, 0), fov_y=30, near=0.1, far=50)  # under the card's edge
    img, _ = render(renderer_factory, sc)
    under = img[SIZE // 2 - 2: SIZE // 2 + 2, SIZE // 2 - 2: SIZE // 2 + 2].mean()  # the ground below the card's centre
    lit_ground = 0.8 / math.pi * 2.0
    if vertex_alpha == 0.0:
        assert under > 0.8 * lit_ground  # the card is cut away (coverage 0 < cutoff): no shadow
    else:
        assert under < 0.2 * lit_ground  # the card's shadow


# ------------------------------------------------------------------ classic OBJ/MTL


def write_obj(tmp_path, mtl_body: str, name="m", image=None) -> Model:
    (tmp_path / f"{name}.mtl").write_text(f"newmtl mat\n{mtl_body}\n")
    (tmp_path / f"{name}.obj").write_text(
        f"mtllib {name}.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
        "usemtl mat\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
    if image is not None:
        Image.fromarray(image).save(tmp_path / "photo.png")
    return load_model(tmp_path / f"{name}.obj")


def test_classic_mtl_ks_gives_the_highlight_of_three_js_phong(renderer_factory, tmp_path):
    """Phong-era MTL on a black dielectric: Ks is the F0 of the normalised Blinn-Phong lobe, as three.js's MeshPhongMaterial
    draws it. Its BRDF_BlinnPhong at the mirror peak (n = l = v) is F0 x 1/4 x D_BlinnPhong, D = (Ns / 2 + 1) / pi: the
    oracle, written out by hand. A dielectric holds F0 up to 0.08, so Ks 0.5 draws as 0.08."""
    ns = 60
    for ks in (0.02, 0.06, 0.5):
        d = tmp_path / f"ks{ks}"
        d.mkdir()
        model = write_obj(d, f"Kd 0 0 0\nKs {ks} {ks} {ks}\nNs {ns}\nillum 2")
        mat = model.materials[0]
        assert mat.metallic == 0.0
        sc = scene_of(model, [Light("directional", intensity=2.0, direction=(0.0, 0.0, -1.0))])
        img, _ = render(renderer_factory, sc)
        got = img[SIZE // 2 - 1: SIZE // 2 + 1, SIZE // 2 - 1: SIZE // 2 + 1].reshape(-1, 3).mean(axis=0)
        f0 = min(ks, 0.08)
        three_js = 2.0 * f0 * 0.25 * (ns / 2 + 1) / math.pi  # E x BRDF_BlinnPhong(n = l = v)
        assert np.allclose(got, three_js, rtol=0.03), (ks, got, three_js)


def test_an_mtl_colour_maps_alpha_is_not_a_cut_out(renderer_factory, tmp_path):
    # a map_Kd whose alpha is mostly below 0.5 (as in old packs), no map_d, d 1: the whole quad is drawn, in the map's colour
    rgba = np.zeros((8, 8, 4), np.uint8)
    rgba[..., 0], rgba[..., 3] = 255, 30
    rgba[0, 0, 3] = 255
    model = write_obj(tmp_path, "Kd 1 1 1\nd 1.0\nillum 0\nmap_Kd photo.png", image=rgba)
    assert model.materials[0].alpha_mode == "opaque"
    img, _ = render(renderer_factory, scene_of(model, camera=CLOSE))
    assert np.allclose(img[2:-2, 2:-2], (1.0, 0.0, 0.0), atol=1e-3)  # every pixel of the quad: red, nothing cut away


def test_a_colour_photo_given_as_map_bump_is_drawn_as_the_base_colour(renderer_factory, tmp_path):
    photo = np.zeros((8, 8, 3), np.uint8)
    photo[..., 0], photo[..., 1], photo[..., 2] = 200, 60, 20  # a warm colour: neither grey nor a normal map
    with pytest.warns(Warning, match="bump map .* used as the base colour"):
        model = write_obj(tmp_path, "Kd 1 1 1\nillum 0\nmap_Bump photo.png", image=photo)
    mat = model.materials[0]
    assert "base_color" in mat.textures and "normal" not in mat.textures and mat.unlit
    img, _ = render(renderer_factory, scene_of(model, [Light("directional", intensity=5.0, direction=(0, 0, -1))], camera=CLOSE))
    srgb = np.array([200, 60, 20]) / 255.0
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    assert np.allclose(centre(img).reshape(-1, 3), linear, atol=4e-3)  # illum 0: the colour itself


def test_a_gamma_encoded_normal_map_tilts_the_shading_normal(renderer_factory, tmp_path):
    # every texel the normal n tilted 20 degrees towards +u (= +x), its v = n / 2 + 1/2 saved through the sRGB curve
    # as older OBJ packs have it; a light from 45 degrees on the +x side
    n = np.array([math.sin(math.radians(20)), 0.0, math.cos(math.radians(20))])
    v = n * 0.5 + 0.5
    enc = np.where(v <= 0.0031308, v * 12.92, 1.055 * v ** (1 / 2.4) - 0.055)
    img8 = np.broadcast_to(np.clip(np.rint(enc * 255), 0, 255).astype(np.uint8), (8, 8, 3)).copy()
    model = write_obj(tmp_path, "Kd 0.8 0.8 0.8\nKs 0 0 0\nNs 0\nillum 1\nmap_Bump photo.png", image=img8)
    assert "normal" in model.materials[0].textures and "base_color" not in model.materials[0].textures
    l = np.array([1.0, 0.0, 1.0]) / math.sqrt(2.0)
    img, _ = render(renderer_factory, scene_of(model, [Light("directional", intensity=2.0, direction=tuple(-l))], camera=CLOSE))
    got = centre(img).reshape(-1, 3).mean(axis=0)
    lambert = 0.8 / math.pi * 2.0
    assert np.allclose(got, lambert * float(n @ l), rtol=0.02)  # n.l = cos 25 = 0.906; the flat quad would give 0.707
