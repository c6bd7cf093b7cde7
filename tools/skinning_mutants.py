"""Skins and morph targets: break each feature in turn, run the tests that must catch it, expect a failure, restore.

    .venv/bin/python tools/skinning_mutants.py [NAME ...]     # all, or the mutations whose name contains NAME

Each line says CAUGHT (the tests failed, as they must) or MISSED. The source file is restored after each run,
also on Ctrl-C. docs/animation.md ("Tests") lists the mutations; every one was CAUGHT when it was written.
"""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
T = "tests/gpu/test_skinning.py"
U = "tests/unit/test_animation.py"
E = "tests/gpu/test_es300_differential.py::test_gbuffer_skinned_and_morphed_vertex_stage_matches"
# (name, file, text, its replacement, the tests that must fail)
MUTS = [
    ('J: big skins through the uniform block', 'wgpu_cars/gpu/deform.py',
     '            out.big = len(d.joint_matrices) > UNIFORM_JOINTS',
     '            out.big = False',
     [f"{T}::test_a_skin_of_more_joints_than_the_uniform_block_holds_reads_them_from_storage"]),
    ('J: one uniform offset for all', 'wgpu_cars/gpu/deform.py',
     '            offsets.append(self.joint_offsets.get(i, 0))',
     '            offsets.append(0)',
     [f"{T}::test_skinned_objects_of_different_poses_in_one_frame_read_their_own_joints"]),
    ('J: storage joint base ignored', 'shaders_wgsl/common/deform.wgsl',
     '    return sb_joints[u_deform.joint_base + j];',
     '    return sb_joints[j];',
     [f"{T}::test_a_skin_of_more_joints_than_the_uniform_block_holds_reads_them_from_storage"]),
    ('ES: normals not morphed', 'shaders_wgsl/common/deform.wgsl',
     'o.normal = v.normal + morph_delta(local, u_deform.normal_slot);',
     'o.normal = v.normal;',
     [E]),
    ('ES: tangents not morphed', 'shaders_wgsl/common/deform.wgsl',
     'o.tangent = v.tangent + morph_delta(local, u_deform.tangent_slot);',
     'o.tangent = v.tangent;',
     [E]),
    ('ES: second influence set ignored', 'shaders_wgsl/common/deform.wgsl',
     '    m += joint(v.joints1.x) * v.weights1.x',
     '    m += joint(v.joints1.x) * 0.0',
     [E]),
    ('ES: skin weights ignored', 'shaders_wgsl/common/deform.wgsl',
     'var m = joint(v.joints0.x) * v.weights0.x + joint(v.joints0.y) * v.weights0.y',
     'var m = joint(v.joints0.x) + joint(v.joints0.y) * 0.0',
     [E]),
    ('transparent undeformed', 'wgpu_cars/passes/transparent.py',
     'dv = f.deforms.variant(d.batch.object_index) if f.deforms is not None else STATIC',
     'dv = STATIC',
     [f"{T}::test_a_blended_skinned_surface_in_the_transparent_pass"]),
    ('cap ignored', 'wgpu_cars/gpu/deform.py',
     '        if used + size > limit_bytes:',
     '        if False:',
     [f"{T}::test_morph_targets_beyond_the_devices_binding_are_drawn_as_the_base_shape_with_one_warning"]),
    ('skin weights ignored', 'shaders_wgsl/common/deform.wgsl',
     'var m = joint(v.joints0.x) * v.weights0.x + joint(v.joints0.y) * v.weights0.y',
     'var m = joint(v.joints0.x) + joint(v.joints0.y) * 0.0',
     [f"{T}::test_a_strip_bent_90_degrees_by_one_joint_lands_where_the_joint_matrices_put_it"]),
    ('skin x instance order', 'shaders_wgsl/common/deform.wgsl',
     'let m = instance_matrix(v) * skin_matrix(v);',
     'let m = skin_matrix(v) * instance_matrix(v);',
     [f"{T}::test_a_strip_bent_90_degrees_by_one_joint_lands_where_the_joint_matrices_put_it"]),
    ('mesh node placed', 'wgpu_cars/scene/animation.py',
     'placed = np.stack([eye if p.skinned else pose.world[p.node] for p in rig_parts])',
     'placed = np.stack([_rest_pose(rig).world[p.node] if p.skinned else pose.world[p.node] for p in rig_parts])',
     [f"{T}::test_a_strip_bent_90_degrees_by_one_joint_lands_where_the_joint_matrices_put_it",
      f"{U}::test_a_skinned_part_is_placed_by_the_object_alone_not_by_its_mesh_node"]),
    ('second influence set ignored', 'shaders_wgsl/common/deform.wgsl',
     '    m += joint(v.joints1.x) * v.weights1.x',
     '    m += joint(v.joints1.x) * 0.0',
     [f"{T}::test_eight_influences_from_joints_1_and_weights_1"]),
    ('morph weight ignored', 'shaders_wgsl/common/deform.wgsl',
     's += w.x * sb_morph[',
     's += sb_morph[',
     [f"{T}::test_a_morph_target_at_weight_half_moves_every_vertex_half_way"]),
    ('flat normals not rebuilt', 'shaders_wgsl/common/deform.wgsl',
     'if (u_deform.flat_base != DEFORM_NONE) {',
     'if (false) {',
     [f"{T}::test_flat_normals_of_a_morphed_primitive_are_its_morphed_faces_normals"]),
    ('normals not morphed', 'shaders_wgsl/common/deform.wgsl',
     'o.normal = v.normal + morph_delta(local, u_deform.normal_slot);',
     'o.normal = v.normal;',
     [f"{T}::test_a_morph_target_at_weight_half_moves_every_vertex_half_way"]),
    ('skin then morph', 'shaders_wgsl/common/deform.wgsl',
     '    let m = instance_matrix(v) * skin_matrix(v);\n    o.m0 = m[0];',
     '    let sk = skin_matrix(v);\n    o.position = (sk * vec4f(v.position, 1.0)).xyz + (o.position - v.position);\n'
     '    let m = instance_matrix(v);\n    o.m0 = m[0];',
     [f"{T}::test_morph_then_skin_in_the_specs_order"]),
    ('culling by the rest box', 'wgpu_cars/frame/drawlist.py',
     'lo, hi = obj.local_aabb',
     'lo, hi = obj.model.aabb',
     [f"{T}::test_skinned_part_is_culled_by_its_posed_box"]),
    ('shadow key without the pose', 'wgpu_cars/frame/shadows.py',
     '                h.update(o.deform.key())',
     '                pass',
     [f"{T}::test_a_bending_skin_casts_the_shadow_of_its_pose_and_redraws_the_map_only_while_it_moves",
      f"{U}::test_a_bending_skin_redraws_the_shadow_maps_and_a_held_one_keeps_them"]),
    ('shadow casters unskinned', 'wgpu_cars/passes/shadow.py',
     '**deform.flags(normals=False)},',
     '**Deformation(0, deform.morph).flags(normals=False)},',
     [f"{T}::test_a_bending_skin_casts_the_shadow_of_its_pose_and_redraws_the_map_only_while_it_moves"]),
    ('no rest pose', 'wgpu_cars/renderer.py',
     '            scene = rest_scene(scene)',
     '            pass',
     [f"{T}::test_a_morph_target_at_weight_half_moves_every_vertex_half_way"]),
    ('posed box not grown by morphs', 'wgpu_cars/scene/animation.py',
     'grow_hi = np.maximum(w * b.morph_lo, w * b.morph_hi).sum(axis=0)',
     'grow_hi = np.zeros(3)',
     [f"{U}::test_a_scene_without_a_time_draws_skins_and_morph_targets_at_their_rest_pose"]),
    ('posed box: rest box', 'wgpu_cars/scene/animation.py',
     '            d.aabb = _posed_box(_part_bounds(rig, k, m), m, joints, w)',
     '            d.aabb = m.aabb',
     [f"{U}::test_skinned_strip_bent_90_degrees_by_one_joint_lands_where_the_joint_matrices_put_it"]),
]
only = sys.argv[1:]
missed = 0
for name, path, old, new, tests in MUTS:
    if only and not any(o in name for o in only):
        continue
    f = ROOT / path
    src = f.read_text()
    assert src.count(old) == 1, (name, src.count(old))
    f.write_text(src.replace(old, new))
    try:
        r = subprocess.run([str(ROOT / ".venv/bin/python"), "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                           cwd=ROOT, capture_output=True, text=True, timeout=900)
        last = [l for l in r.stdout.splitlines() if l.strip()][-1:]
        err = [l for l in r.stdout.splitlines() if l.startswith("E ")][:1]
        print(f"{'CAUGHT' if r.returncode else 'MISSED'}  {name}: {last} {err}", flush=True)
        missed += r.returncode == 0
    finally:
        f.write_text(src)
sys.exit(1 if missed else 0)
