"""TOML scene files: the full format, every error path, relative paths, no environment, instancing (no GPU)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from fixtures import blender_cube, solid, write_png, write_text

from wgpu_cars.scene import AssetError, builtin, load_scene, scene_file
from wgpu_cars.scene.hdr import write_hdr
from wgpu_cars.scene.scene import transform

REPO = Path(__file__).resolve().parents[2]
TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def scene(tmp_path, text, name="scene.toml"):
    return write_text(tmp_path / name, text)


def test_full_scene(tmp_path):
    (tmp_path / "env").mkdir()
    write_hdr(tmp_path / "env" / "sky.hdr", np.full((8, 16, 3), 0.5, np.float32))
    write_text(tmp_path / "models" / "tri.obj", TRI)
    p = scene(tmp_path, """
        name = "everything"
        ambient = [0.1, 0.2, 0.3]
        background = [0.01, 0.02, 0.03]

        [camera]
        position = [1, 2, 3]
        target = [0, 0.5, 0]
        up = [0, 1, 0]
        fov = 55
        near = 0.05
        far = 80

        [environment]
        hdr = "env/sky.hdr"

        [[lights]]
        type = "directional"
        direction = [0, -1, 0]
        intensity = 2.5
        cast_shadows = true
        [[lights]]
        type = "point"
        color = [1, 0.5, 0.25]
        position = [0, 3, 0]
        range = 7
        name = "bulb"
        [[lights]]
        type = "spot"
        position = [0, 5, 5]
        direction = [0, -1, -1]
        inner_angle = 10
        outer_angle = 20

        [[models]]
        path = "models/tri.obj"
        position = [1, 0, 0]
        rotation = [0, 90, 0]
        scale = 2
        cast_shadows = false
        [[models]]
        builtin = "sphere"
        name = "ball"
        segments = 12
        scale = [1, 2, 3]
        material = { base_color = [0.9, 0.1, 0.1], roughness = 0.2, metallic = 1.0, emissive = [1, 0, 0], emissive_strength = 4, name = "red" }
        [[models]]
        builtin = "cone"
        instances = [[0, 0, 0], [5, 0, 0, 90, 2]]
        [[models]]
        builtin = "cube"
        [models.grid]
        count = [3, 2]
        spacing = [2, 0, 4]
        [[models]]
        builtin = "traffic_cone"
        [models.scatter]
        count = 50
        size = [10, 0, 10]
        seed = 4

        [settings]
        tonemap.operator = "agx"
        "lighting.ambient" = 0.5
        [settings.post]
        filter = "grayscale"
    """)  # noqa: E501  (a TOML inline table, the material above, is one line)
    sc = load_scene(p)
    assert sc.name == "everything" and sc.ambient == (0.1, 0.2, 0.3) and sc.background == (0.01, 0.02, 0.03)
    cam = sc.camera
    assert cam.position == (1, 2, 3) and cam.target == (0, 0.5, 0) and cam.fov_y == 55 and cam.near == 0.05 and cam.far == 80
    assert sc.environment.kind == "equirect" and sc.environment.image.shape == (8, 16, 3)
    assert [l.kind for l in sc.lights] == ["directional", "point", "spot"]
    assert sc.lights[0].cast_shadows and sc.lights[0].intensity == 2.5
    assert sc.lights[1].name == "bulb" and sc.lights[1].color == (1.0, 0.5, 0.25) and sc.lights[1].range == 7
    assert sc.lights[2].inner_angle == 10 and np.allclose(sc.lights[2].direction, np.array([0, -1, -1]) / np.sqrt(2))
    names = [o.name for o in sc.objects]
    assert names == ["tri", "ball", "cone", "cube", "traffic_cone"]
    tri, ball, cones, cubes, scattered = sc.objects
    assert not tri.cast_shadows and ball.cast_shadows
    assert np.allclose(tri.transforms[0], transform((1, 0, 0), (0, 90, 0), 2))
    mat = ball.model.materials[0]
    assert mat.name == "red" and mat.base_color == (0.9, 0.1, 0.1, 1.0) and mat.roughness == 0.2 and mat.metallic == 1.0
    assert mat.emissive == (1, 0, 0) and mat.emissive_strength == 4
    assert ball.model.triangle_count < builtin.cone_model().triangle_count * 20  # segments = 12 took
    assert len(cones.transforms) == 2 and np.allclose(cones.transforms[1], transform((5, 0, 0), (0, 90, 0), 2))
    assert len(cubes.transforms) == 6
    assert np.allclose(sorted(set(np.round(cubes.transforms[:, 0, 3], 6))), [-2, 0, 2])
    assert np.allclose(sorted(set(np.round(cubes.transforms[:, 2, 3], 6))), [-2, 2])
    assert len(scattered.transforms) == 50 and len(scattered.model.materials) == 2
    assert sc.settings == {"tonemap.operator": "agx", "lighting.ambient": 0.5, "post.filter": "grayscale"}


def test_instance_placement_composes_batch_position_and_model_transform(tmp_path):
    p = scene(tmp_path, """
        [[models]]
        builtin = "cube"
        position = [10, 0, 0]
        rotation = [90, 0, 0]
        scale = [1, 2, 3]
        instances = [[1, 2, 3, 30, 0.5]]
    """)
    m = load_scene(p).objects[0].transforms[0]
    expect = transform((10, 0, 0)) @ transform((1, 2, 3), (0, 30, 0), 0.5) @ transform((0, 0, 0), (90, 0, 0), (1, 2, 3))
    assert np.allclose(m, expect)


def test_defaults_absent_tables(tmp_path):
    sc = load_scene(scene(tmp_path, '[[models]]\nbuiltin = "sphere"\n'))
    assert sc.name == "scene"
    assert sc.environment is not None and sc.environment.content_hash == builtin.default_environment().content_hash
    assert [(l.kind, l.name) for l in sc.lights] == [(l.kind, l.name) for l in builtin.default_lights()]
    assert sc.ambient == pytest.approx(builtin.sky_ambient(sc.environment))
    framed = sc.frame_camera()
    assert sc.camera.position == pytest.approx(framed.position) and sc.camera.far == pytest.approx(framed.far)
    assert sc.settings == {}


@pytest.mark.parametrize("text", ["environment = false\n", "[environment]\nnone = true\n"])
def test_no_environment_is_expressible(tmp_path, text):
    sc = load_scene(scene(tmp_path, text + '[[models]]\nbuiltin = "cube"\n'))
    assert sc.environment is None
    assert sc.ambient == (0.03, 0.03, 0.03)  # the Scene default: no sky to take it from


def test_empty_lights_means_no_lights(tmp_path):
    assert load_scene(scene(tmp_path, 'lights = []\n[[models]]\nbuiltin = "cube"\n')).lights == []


def test_procedural_sky_and_cubemap(tmp_path):
    sky = load_scene(scene(tmp_path, """
        [environment]
        sky = "procedural"
        sun_direction = [0, 1, 0]
        sun_radiance = 100
        width = 64
    """)).environment
    assert sky.image.shape == (32, 64, 3)
    assert np.unravel_index(np.argmax(sky.image[..., 0]), (32, 64))[0] == 0  # the sun, straight up: the top row
    assert "L=100" in sky.source
    for i, f in enumerate(("px", "nx", "py", "ny", "pz", "nz")):
        write_png(tmp_path / "cube" / f"{f}.png", solid(4, 4, (i * 40, 0, 0)))
    cube = load_scene(scene(tmp_path, """
        [environment]
        cubemap = ["cube/px.png", "cube/nx.png", "cube/py.png", "cube/ny.png", "cube/pz.png", "cube/nz.png"]
    """, "c.toml")).environment
    assert cube.kind == "cubemap" and len(cube.faces) == 6 and cube.faces[0].max() == 0 and cube.faces[5].max() > 0


def test_relative_paths_resolve_against_the_scene_file(tmp_path):
    obj = blender_cube(tmp_path / "assets" / "models")
    write_hdr(tmp_path / "assets" / "sky.hdr", np.ones((4, 8, 3), np.float32))  # blender_cube made the folder
    p = scene(tmp_path / "scenes" / "deep", """
        [environment]
        hdr = "../../assets/sky.hdr"
        [[models]]
        path = "../../assets/models/cube.obj"
    """)
    cwd = os.getcwd()
    os.chdir(tmp_path / "assets")  # the working directory must not matter
    try:
        sc = load_scene(p)
    finally:
        os.chdir(cwd)
    assert Path(sc.objects[0].model.source).resolve() == obj.resolve()
    assert sc.environment.image.shape == (4, 8, 3)
    assert "base_color" in {s for m in sc.objects[0].model.materials for s in m.textures}


def test_each_obj_is_loaded_once(tmp_path):
    write_text(tmp_path / "tri.obj", TRI)
    sc = load_scene(scene(tmp_path, """
        [[models]]
        path = "tri.obj"
        [[models]]
        path = "./tri.obj"
        position = [3, 0, 0]
    """))
    a, b = sc.objects
    assert a.model is b.model and a.name == "tri" and b.name == "tri#1"


def test_scatter_is_deterministic_and_stays_in_its_box(tmp_path):
    text = """
        [[models]]
        builtin = "traffic_cone"
        [models.scatter]
        count = 10000
        center = [5, 1, -5]
        size = [100, 0, 40]
        seed = {seed}
        scale = [0.5, 1.5]
    """
    a = load_scene(scene(tmp_path, text.format(seed=1), "a.toml")).objects[0]
    b = load_scene(scene(tmp_path, text.format(seed=1), "b.toml")).objects[0]
    c = load_scene(scene(tmp_path, text.format(seed=2), "c.toml")).objects[0]
    assert a.transforms.shape == (10000, 4, 4) and a.instanced
    assert np.array_equal(a.transforms, b.transforms) and not np.allclose(a.transforms, c.transforms)
    pos = a.transforms[:, :3, 3]
    assert np.all(np.abs(pos[:, 0] - 5) <= 50) and np.all(pos[:, 1] == 1) and np.all(np.abs(pos[:, 2] + 5) <= 20)
    scale = np.linalg.norm(a.transforms[:, :3, 1], axis=1)  # the y axis of each copy: the uniform scale
    assert scale.min() >= 0.5 and scale.max() <= 1.5 and scale.std() > 0.1
    yaw = np.degrees(np.arctan2(a.transforms[:, 0, 2], a.transforms[:, 0, 0])) % 360
    assert yaw.std() > 60  # spread over the full turn


def test_bare_obj_and_bad_scene_paths(tmp_path):
    write_text(tmp_path / "m.obj", TRI)
    sc = load_scene(tmp_path / "m.obj")
    assert len(sc.objects) == 1 and sc.environment is not None and sc.camera is not None
    (tmp_path / "m.fbx").write_text("{}")
    with pytest.raises(AssetError, match=r"m\.fbx: unsupported scene format '\.fbx'"):
        load_scene(tmp_path / "m.fbx")
    (tmp_path / "m.gltf").write_text("{}")  # a supported model format with nothing in it
    with pytest.raises(AssetError, match=r"m\.gltf: no triangle meshes found"):
        load_scene(tmp_path / "m.gltf")
    with pytest.raises(AssetError, match=r"gone\.toml: file not found"):
        load_scene(tmp_path / "gone.toml")
    with pytest.raises(AssetError, match="is a directory"):
        load_scene(tmp_path)


def test_example_showroom_loads():
    sc = load_scene(REPO / "assets" / "scenes" / "showroom.toml")
    assert sc.name == "showroom" and len(sc.lights) == 2 and len(sc.objects) == 9
    rough = [o.model.materials[0].roughness for o in sc.objects[1:6]]
    metal = [o.model.materials[0].metallic for o in sc.objects[6:]]
    assert rough == [0.0, 0.25, 0.5, 0.75, 1.0] and metal == [0.0, 0.5, 1.0]


# ---------------------------------------------------------------- errors


def error_of(tmp_path, text) -> str:
    p = scene(tmp_path, text)
    with pytest.raises(AssetError) as e:
        load_scene(p)
    msg = str(e.value)
    assert msg.startswith(str(p) + ":"), msg
    return msg[len(str(p)) + 2 :]


@pytest.mark.parametrize("text, expect", [
    ('[[models]]\nbuiltin = "cube"\n[[models]]\nbuiltin = "cube"\n[[models]]\nbuiltin = "cube"\nscale = "big"\n',
     'models[2].scale: expected a number or 3 numbers, got "big"'),
    ('[[models]]\nbuiltin = "cube"\nscale = [1, 2]\n', "models[0].scale: expected a number or 3 numbers, got [1, 2]"),
    ('[[models]]\nbuiltin = "cube"\nscale = 0\n', "models[0].scale: a scale of 0"),
    ('[[models]]\nbuiltin = "cube"\npostion = [1, 2, 3]\n',
     "models[0].postion: unknown key (did you mean 'position'?); valid keys: path, builtin"),
    ('nmae = "x"\n', "nmae: unknown key (did you mean 'name'?); valid keys: name, camera"),
    ('[camera]\nfov = "wide"\n', 'camera.fov: expected a number, got "wide"'),
    ("[camera]\nfov = 200\n", "camera.fov: must be in [0.1, 179.0], got 200"),
    ("[camera]\nposition = [0, 0, 0]\ntarget = [0, 0, 0]\n", "camera: position and target are the same point"),
    ("[camera]\nnear = 5\nfar = 1\n", "camera: needs 0 < near < far"),
    ("[camera]\nzoom = 2\n", "camera.zoom: unknown key; valid keys: position, target, up, fov, near, far"),
    ('[[lights]]\ncolor = [1, 1, 1]\n', "lights[0]: needs a type: one of directional, point, spot"),
    ('[[lights]]\ntype = "area"\n', 'lights[0].type: expected one of directional, point, spot, got "area"'),
    ('[[lights]]\ntype = "point"\ndirection = [0, -1, 0]\n',
     "lights[0].direction: unknown key; valid keys: type, color, intensity, position, range"),
    ('[[lights]]\ntype = "spot"\ninner_angle = 40\nouter_angle = 30\n', "lights[0]: spot angles need 0 <= inner <= outer"),
    ('[[lights]]\ntype = "point"\nintensity = -1\n', "lights[0].intensity: must be >= 0.0, got -1"),
    ('[[lights]]\ntype = "point"\ncolor = [1, 1]\n', "lights[0].color: expected 3 numbers, got [1, 1]"),
    ('[[lights]]\ntype = "directional"\ndirection = [0, 0, 0]\n', "lights[0].direction: must not be the zero vector"),
    ('[[lights]]\ntype = "point"\ncast_shadows = "yes"\n', 'lights[0].cast_shadows: expected true or false, got "yes"'),
    ('lights = 3\n', "lights: expected an array of tables ([[lights]]), got 3"),
    ('[[models]]\nname = "x"\n', "models[0]: give exactly one of path (an .obj file) or builtin"),
    ('[[models]]\nbuiltin = "cube"\npath = "a.obj"\n', "models[0]: give exactly one of path"),
    ('[[models]]\nbuiltin = "teapot"\n', 'models[0].builtin: expected one of cube, sphere, plane'),
    ('[[models]]\npath = "nothere.obj"\n', "models[0].path: file not found: "),
    ('[[models]]\nbuiltin = "cube"\nsegments = 8\n', "models[0].segments: only applies to builtin sphere"),
    ('[[models]]\nbuiltin = "sphere"\nsegments = 2.5\n', "models[0].segments: expected an integer, got 2.5"),
    ('[[models]]\nbuiltin = "sphere"\nmaterial = { roughness = 2 }\n', "models[0].material.roughness: must be in [0.0, 1.0], got 2"),
    ('[[models]]\nbuiltin = "sphere"\nmaterial = { colour = [1, 0, 0] }\n', "models[0].material.colour: unknown key"),
    ('[[models]]\nbuiltin = "traffic_cone"\nmaterial = { roughness = 0.5 }\n', "models[0].material: traffic_cone has its own materials"),
    ('[[models]]\nbuiltin = "cube"\ninstances = [[1, 2]]\n',
     "models[0].instances[0]: expected [x, y, z] or [x, y, z, yaw_degrees, scale], got [1, 2]"),
    ('[[models]]\nbuiltin = "cube"\ninstances = []\n', "models[0].instances: expected a non-empty array"),
    ('[[models]]\nbuiltin = "cube"\ninstances = [[0, 0, 0, 0, 0]]\n', "models[0].instances[0]: a scale of 0"),
    ('[[models]]\nbuiltin = "cube"\ninstances = [[0, 0, 0]]\n[models.scatter]\ncount = 3\n',
     "models[0]: give one of instances, scatter or grid, not instances and scatter"),
    ('[[models]]\nbuiltin = "cube"\n[models.scatter]\ncount = 0\n', "models[0].scatter.count: must be in [1, 1000000], got 0"),
    ('[[models]]\nbuiltin = "cube"\n[models.scatter]\nsize = [1, 1, 1]\n', "models[0].scatter: needs a count"),
    ('[[models]]\nbuiltin = "cube"\n[models.scatter]\ncount = 5\nseeds = 1\n',
     "models[0].scatter.seeds: unknown key (did you mean 'seed'?)"),
    ('[[models]]\nbuiltin = "cube"\n[models.scatter]\ncount = 5\nscale = [2, 1]\n',
     "models[0].scatter.scale: expected [min, max] with min <= max"),
    ('[[models]]\nbuiltin = "cube"\n[models.grid]\ncount = [2]\n', "models[0].grid.count: expected [nx, nz] or [nx, ny, nz], got [2]"),
    ('[[models]]\nbuiltin = "cube"\nposition = [1, true, 3]\n', "models[0].position: expected 3 numbers, got [1, true, 3]"),
    ('[[models]]\nbuiltin = "cube"\nposition = [1, inf, 3]\n', "models[0].position[1]: expected a finite number, got inf"),
    ('environment = "sky"\n', 'environment: expected a table or true/false, got "sky"'),
    ('[environment]\nhdr = "a.hdr"\nsky = "procedural"\n', "environment: give one of hdr, cubemap, sky, none, not hdr and sky"),
    ('[environment]\nsky = "physical"\n', 'environment.sky: expected one of procedural, got "physical"'),
    ('[environment]\nwidth = 33\n', "environment.width: must be even"),
    ('[environment]\nhdr = "nope.hdr"\n', "environment.hdr: file not found: "),
    ('[environment]\ncubemap = ["a.png", "b.png"]\n', "environment.cubemap: expected 6 file names (right, left, top, bottom, front, back)"),
    ('[environment]\nnone = true\nsun_radiance = 5\n', 'environment.sun_radiance: only applies to sky = "procedural", not to none'),
    ('[settings]\ntonemap.operater = "agx"\n', "settings: unknown setting 'tonemap.operater'"),
    ('[settings]\nrender_scale = "huge"\n', "settings: "),
    ('ambient = [0.1, -0.1, 0]\n', "ambient[1]: must be >= 0.0, got -0.1"),
    ('name = ""\n', "name: expected a non-empty string"),
])
def test_errors_name_the_file_and_the_key(tmp_path, text, expect):
    msg = error_of(tmp_path, text)
    assert msg.startswith(expect), msg


def test_toml_syntax_error_keeps_line_and_column(tmp_path):
    msg = error_of(tmp_path, 'name = "x"\n[camera]\nfov = = 3\n')
    assert msg.startswith("TOML syntax error:") and "line 3" in msg and "column" in msg


def test_not_text_is_an_error(tmp_path):
    p = tmp_path / "scene.toml"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(AssetError, match=r"scene\.toml: (not UTF-8 text|TOML syntax error)"):
        load_scene(p)


def test_errors_inside_an_obj_keep_its_line(tmp_path):
    write_text(tmp_path / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n")
    msg = error_of(tmp_path, '[[models]]\npath = "bad.obj"\n')
    assert msg.startswith("models[0].path: ") and "bad.obj:4: vertex index 9 is out of range" in msg


def test_model_path_must_be_an_obj(tmp_path):
    write_png(tmp_path / "pic.png", solid(2, 2, (0, 0, 0)))
    assert error_of(tmp_path, '[[models]]\npath = "pic.png"\n').startswith(
        "models[0].path: expected a model file (.obj, .glb, .gltf, .ply, .stl, .off), got pic.png")
    write_text(tmp_path / "tri.obj", TRI)
    assert error_of(tmp_path, '[[models]]\npath = "tri.obj"\nmaterial = { roughness = 0.1 }\n').startswith(
        "models[0].material: only applies to builtin primitives")


def test_environment_image_errors_keep_the_image_name(tmp_path):
    write_hdr(tmp_path / "square.hdr", np.ones((8, 8, 3), np.float32))
    msg = error_of(tmp_path, '[environment]\nhdr = "square.hdr"\n')
    assert msg.startswith("environment.hdr: ") and "square.hdr: an equirectangular environment must be twice as wide as high" in msg


def test_the_documented_example_loads(tmp_path):
    # the module docstring (docs/usage.md quotes part of it) must stay a working scene file
    block = scene_file.__doc__.split("::\n\n", 1)[1].split("\n\nBuilt-in", 1)[0]
    write_text(tmp_path / "example.toml", "\n".join(line[4:] for line in block.splitlines()))
    write_hdr(tmp_path / "studio.hdr", np.ones((8, 16, 3), np.float32))
    write_text(tmp_path / "car.obj", TRI)
    sc = load_scene(tmp_path / "example.toml")
    assert [(o.name, len(o.transforms)) for o in sc.objects] == [("car", 2), ("traffic_cone", 10000), ("sphere", 100)]
    assert sc.lights[0].kind == "spot" and sc.environment.kind == "equirect" and sc.settings["tonemap.operator"] == "agx"


def test_named_cameras_and_their_errors(tmp_path):
    sc = load_scene(scene(tmp_path, '[[models]]\nbuiltin = "cube"\n[cameras.side]\nposition = [6, 1, 0]\ntarget = [0, 0.5, 0]\nfov = 30\n'
                                    '[cameras.top]\nposition = [0, 8, 0.1]\n'))
    assert list(sc.cameras) == ["side", "top"] and sc.cameras["side"].fov_y == 30.0
    assert np.allclose(sc.cameras["top"].position, (0, 8, 0.1)) and np.allclose(sc.cameras["top"].target, (0, 0, 0))
    with pytest.raises(AssetError, match=r"scene\.toml: cameras\.side\.positon: unknown key \(did you mean 'position'\?\)"):
        load_scene(scene(tmp_path, '[cameras.side]\npositon = [1, 2, 3]\n'))
    with pytest.raises(AssetError, match=r"scene\.toml: cameras: expected tables \[cameras\.NAME\], got 3"):
        load_scene(scene(tmp_path, 'cameras = 3\n'))
    with pytest.raises(AssetError, match=r"scene\.toml: cameras\.a: position and target are the same point"):
        load_scene(scene(tmp_path, '[cameras.a]\nposition = [1, 1, 1]\ntarget = [1, 1, 1]\n'))
