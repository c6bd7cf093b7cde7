"""glTF, PLY and STL models through trimesh."""

import numpy as np
import pytest
import trimesh
from PIL import Image

from wgpu_cars.scene import AssetError, load_model, load_scene


def textured_box_glb(tmp_path):
    box = trimesh.creation.box((1.0, 2.0, 3.0))
    tex = Image.fromarray(np.tile(np.array([[[255, 0, 0, 255], [0, 255, 0, 255]]], np.uint8), (4, 2, 1)))
    mr = Image.fromarray(np.dstack([np.zeros((4, 4), np.uint8), np.full((4, 4), 200, np.uint8), np.full((4, 4), 50, np.uint8),
                                    np.full((4, 4), 255, np.uint8)]))
    mat = trimesh.visual.material.PBRMaterial(name="paint", baseColorFactor=[255, 255, 255, 255], metallicFactor=0.8, roughnessFactor=0.4,
                                               emissiveFactor=[0.0, 0.0, 2.0], baseColorTexture=tex, metallicRoughnessTexture=mr)
    uv = np.random.default_rng(0).uniform(0, 1, (len(box.vertices), 2))
    box.visual = trimesh.visual.TextureVisuals(uv=uv, material=mat)
    scene = trimesh.Scene()
    scene.add_geometry(box, node_name="body", transform=trimesh.transformations.translation_matrix([5.0, 0.0, 0.0]))
    p = tmp_path / "box.glb"
    p.write_bytes(scene.export(file_type="glb"))
    return p


def test_gltf_materials_textures_and_node_transforms(tmp_path):
    m = load_model(textured_box_glb(tmp_path))
    assert len(m.submeshes) == 1 and len(m.materials) == 1
    mat = m.materials[0]
    assert mat.metallic == pytest.approx(0.8) and mat.roughness == pytest.approx(0.4)
    assert mat.emissive[2] == pytest.approx(2.0)
    assert set(mat.textures) == {"base_color", "metallic", "roughness"}
    # metallicRoughness: G is roughness, B is metallic; our single-channel slots read R
    assert mat.textures["roughness"].image[0, 0, 0] == 200 and mat.textures["metallic"].image[0, 0, 0] == 50
    lo, hi = m.aabb
    assert np.allclose(lo, [4.5, -1.0, -1.5], atol=1e-5) and np.allclose(hi, [5.5, 1.0, 1.5], atol=1e-5)  # node transform baked in
    assert m.triangle_count == 12


@pytest.mark.parametrize("suffix", [".ply", ".stl", ".off"])
def test_geometry_formats_load_with_a_default_material(tmp_path, suffix):
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=2.0)
    p = tmp_path / f"ball{suffix}"
    mesh.export(p)
    m = load_model(p)
    assert m.triangle_count == len(mesh.faces)
    assert np.allclose(np.linalg.norm(m.submeshes[0].mesh.normals, axis=1), 1.0, atol=1e-5)
    sc = load_scene(p)  # a bare model is framed with the default sky and sun
    assert sc.camera is not None and sc.environment is not None


def test_unsupported_and_broken_files_name_the_file(tmp_path):
    p = tmp_path / "model.fbx"
    p.write_text("x")
    with pytest.raises(AssetError, match="model.fbx: unsupported model format '.fbx'"):
        load_model(p)
    q = tmp_path / "broken.glb"
    q.write_bytes(b"glTF garbage")
    with pytest.raises(AssetError, match="broken.glb"):
        load_model(q)
