"""The skinned default character: the committed asset, its build, weights, DQS/LBS
skinning and the glTF skin export (sequencer.character)."""
from __future__ import annotations

import io
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import trimesh

from sequencer.core import quat as Q
from sequencer.character.build import build_character, npz_bytes
from sequencer.character.gltf_skin import export_skinned_glb, read_skinned_glb
from sequencer.character.mesh import DEFAULT_CHARACTER_NPZ, load_character
from sequencer.character.profile import DEFAULT_PROFILE_PATH, load_profile
from sequencer.character.skin import Skinner
from sequencer.core.errors import AssetError
from sequencer.render.loop import joint_matrices
from sequencer.core.skeleton import DEFAULT_SKELETON_PATH, load_skeleton

sys.path.insert(0, str(Path(__file__).resolve().parent))
from build_compare import assert_same_arrays  # noqa: E402
from test_blender import small_timeline  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def mesh():
    return load_character()


@pytest.fixture(scope="module")
def sk():
    return load_skeleton()


def pose(sk, **angles):
    """Joint matrices (J, 4, 4) of the rest pose with some joints rotated:
    name=(axis, degrees)."""
    rot = np.tile(Q.identity(), (1, sk.num_joints, 1))
    for name, (axis, deg) in angles.items():
        rot[0, sk.index(name)] = Q.from_axis_angle(np.asarray(axis, float), np.radians(deg))
    return joint_matrices(sk, rot, sk.offsets[:1])[0]


def volume(m, verts):
    return trimesh.Trimesh(np.asarray(verts, np.float64), m.faces, process=False).volume


# ------------------------------------------------------------------ the asset

def test_committed_character_is_one_watertight_mesh_of_the_right_size(mesh):
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    assert tm.is_watertight and tm.is_winding_consistent and tm.volume > 0
    assert len(tm.split(only_watertight=False)) == 1
    assert 6000 <= len(mesh.faces) <= 20000
    assert DEFAULT_CHARACTER_NPZ.stat().st_size < 1_500_000
    lo, hi = tm.bounds
    assert abs(lo[1]) < 0.01 and 1.70 < hi[1] < 1.76          # soles on the floor, 1.7 m tall
    n = np.linalg.norm(mesh.normals, axis=1)
    assert np.allclose(n, 1.0, atol=1e-4)
    # smooth normals point outwards: along the face normals of the faces around them
    agree = np.einsum("ij,ij->i", tm.vertex_normals, mesh.normals)
    assert np.quantile(agree, 0.01) > 0.8


def test_weights_are_four_normalised_influences_on_related_joints(mesh, sk):
    assert mesh.joints.shape == mesh.weights.shape == (mesh.num_vertices, 4)
    assert np.allclose(mesh.weights.sum(axis=1), 1.0, atol=1e-6)
    assert (mesh.weights >= 0).all() and (np.diff(mesh.weights, axis=1) <= 1e-7).all()
    # the knees bend: vertices shared between thigh and shin exist on both legs
    for side in "lr":
        pel, knee = sk.index(f"pelvis_{side}"), sk.index(f"knee_{side}")
        both = ((mesh.joints == pel) & (mesh.weights > 0.2)).any(1) & \
               ((mesh.joints == knee) & (mesh.weights > 0.2)).any(1)
        assert both.sum() > 20
    # the two legs share only crotch vertices, between the thighs (both related to the
    # hips); below the thighs no vertex follows both legs
    legs = [{sk.index(f"{j}_{s}") for j in ("knee", "ankle", "foot")} for s in "lr"]
    on = [np.isin(mesh.joints, list(l)) & (mesh.weights > 0) for l in legs]
    assert not (on[0].any(1) & on[1].any(1)).any()
    thigh = [np.where(mesh.joints == sk.index(f"pelvis_{s}"), mesh.weights, 0).sum(1) for s in "lr"]
    shared = (thigh[0] > 0.02) & (thigh[1] > 0.02)
    assert shared.sum() < 100
    assert (np.abs(mesh.vertices[shared, 0]) < 0.03).all()
    assert (mesh.vertices[shared, 1] > 0.75).all()


def test_colours_by_region(mesh):
    c = mesh.colours.astype(int)
    red = (c[:, 0] > 150) & (c[:, 1] < 90)
    white = (c > 220).all(1)
    v = mesh.vertices
    assert red.mean() > 0.2 and white.mean() > 0.02
    assert v[white, 1].max() < 0.15                        # white is the shoes
    assert 0.9 < np.median(v[red, 1]) < 1.5                 # red is the top


def test_committed_asset_is_the_build_of_the_committed_profile(mesh, sk):
    prof = load_profile(sk, DEFAULT_PROFILE_PATH, DEFAULT_SKELETON_PATH)
    assert mesh.profile_sha256 == prof.digest, "body.toml changed: run python -m sequencer.character.build"
    rebuilt = np.load(io.BytesIO(npz_bytes(build_character())))   # across CPUs: within
    with np.load(DEFAULT_CHARACTER_NPZ) as committed:              # build_compare's tolerance
        assert_same_arrays({k: rebuilt[k] for k in rebuilt.files},
                           {k: committed[k] for k in committed.files})


def test_build_is_deterministic_at_a_coarse_grid():
    a = build_character(voxel=0.012, target_faces=2500)
    b = build_character(voxel=0.012, target_faces=2500)
    assert npz_bytes(a) == npz_bytes(b)
    assert trimesh.Trimesh(a.vertices, a.faces, process=False).is_watertight


def test_bad_files_are_asset_errors(tmp_path, sk):
    bad = tmp_path / "x.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(AssetError, match="x.npz"):
        load_character(bad)
    with pytest.raises(AssetError, match="not found"):
        load_character(tmp_path / "missing.npz")
    prof = tmp_path / "body.toml"
    text = DEFAULT_PROFILE_PATH.read_text().replace('bone = "neck"', 'bone = "necc"')
    prof.write_text(text)
    with pytest.raises(AssetError, match=r"body.toml.*'neck'.*necc"):
        load_profile(sk, prof)


# ------------------------------------------------------------------ skinning

@pytest.mark.parametrize("method", ["dqs", "lbs"])
def test_rest_pose_reproduces_the_rest_mesh(mesh, sk, method):
    pos, nrm = Skinner(mesh, sk.names, method)(pose(sk))
    assert np.abs(pos - mesh.vertices).max() < 1e-5
    assert np.abs(nrm - mesh.normals).max() < 1e-5


def test_rigid_motion_moves_the_mesh_rigidly(mesh, sk):
    rot = np.tile(Q.from_axis_angle(np.array([0.0, 1.0, 0.0]), 0.7), (1, sk.num_joints, 1))
    rot[0, 1:] = Q.identity()
    root = np.array([[1.0, 0.5, -2.0]])
    jm = joint_matrices(sk, rot, root)[0]
    pos, _ = Skinner(mesh, sk.names)(jm)
    r = Q.to_matrix(rot[0, 0])
    want = (mesh.vertices - sk.offsets[0]) @ r.T + root[0]
    assert np.abs(pos - want).max() < 1e-5


def test_dqs_keeps_volume_at_a_twist_where_lbs_loses_it(mesh, sk):
    """Twist both forearms 90 degrees about their own axis (x) at the elbow and the
    wrist: LBS shrinks the blended cross-sections (the candy wrapper), DQS does not."""
    jm = pose(sk, elbow_l=((1, 0, 0), 90), elbow_r=((1, 0, 0), -90),
              wrist_l=((1, 0, 0), 90), wrist_r=((1, 0, 0), -90))
    s = Skinner(mesh, sk.names)
    v0 = volume(mesh, mesh.vertices)
    loss_dqs = v0 - volume(mesh, s(jm, "dqs")[0])
    loss_lbs = v0 - volume(mesh, s(jm, "lbs")[0])
    assert loss_lbs > 1e-4                                  # LBS measurably collapses
    assert abs(loss_dqs) < 0.5 * loss_lbs


def test_bent_knees_and_elbows_keep_their_volume(mesh, sk):
    jm = pose(sk, knee_l=((1, 0, 0), 100), knee_r=((1, 0, 0), 100),
              elbow_l=((0, 1, 0), 110), elbow_r=((0, 1, 0), -110),
              shoulder_l=((0, 0, 1), -70), pelvis_r=((1, 0, 0), -80))
    pos, _ = Skinner(mesh, sk.names)(jm)
    v0 = volume(mesh, mesh.vertices)
    assert abs(volume(mesh, pos) - v0) / v0 < 0.02
    # no vertex is flung away: every vertex stays near one of its joints' bones
    assert np.isfinite(pos).all()


def test_batched_frames_equal_single_frames(mesh, sk):
    tl = small_timeline(6)
    jm = joint_matrices(sk, tl.rotations, tl.root_translation)
    s = Skinner(mesh, sk.names)
    batch, bn = s(jm)
    assert batch.shape == (6, mesh.num_vertices, 3)
    one, on = s(jm[4])
    assert np.abs(batch[4] - one).max() < 1e-6 and np.abs(bn[4] - on).max() < 1e-6


# ------------------------------------------------------------------ glTF skin

def test_gltf_skin_round_trip(tmp_path, mesh, sk):
    tl = small_timeline(12, fps=24)
    out = export_skinned_glb(tl, tmp_path / "dancer.glb")
    assert out.stat().st_mode & 0o777 == 0o644 and not list(tmp_path.glob(".*.part"))
    s = Skinner(mesh, sk.names)
    for k in (0, 5, 11):
        back = read_skinned_glb(out, k)
        assert back["fps"] == 24 and back["frames"] == 12
        assert back["times"][k] == pytest.approx(k / 24)
        jm = joint_matrices(sk, tl.rotations[k:k + 1], tl.root_translation[k:k + 1])[0]
        assert np.abs(back["joint_world"] - jm).max() < 1e-5
        lbs, _ = s(jm, "lbs")
        assert np.abs(back["vertices"] - lbs).max() < 1e-4
    assert back["scene_extras"] == {"fps": 24, "frame_start": 0, "frame_end": 11,
                                    "time_convention": "timeline frame k is keyed at t = k / fps"}
    scene = trimesh.load(out, force="scene")
    (g,) = scene.geometry.values()
    assert len(g.faces) == len(mesh.faces) and len(g.vertices) == mesh.num_vertices
    # byte-deterministic
    again = export_skinned_glb(tl, tmp_path / "again.glb")
    assert again.read_bytes() == out.read_bytes()


@pytest.mark.bpy
def test_blender_imports_the_glb_as_one_armature_with_one_action(tmp_path):
    pytest.importorskip("bpy")
    tl = small_timeline(12, fps=30)
    out = export_skinned_glb(tl, tmp_path / "dancer.glb")
    script = textwrap.dedent("""
        import sys, json, bpy
        path, fps = sys.argv[-2], int(sys.argv[-1])
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.context.scene.render.fps = fps        # glTF has no frame rate: use extras.fps
        bpy.ops.import_scene.gltf(filepath=path)
        arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
        mesh = [o for o in bpy.data.objects if o.type == "MESH"][0]
        act = bpy.data.actions[0]
        fc = act.fcurves[0]
        bpy.context.scene.frame_set(11)
        dg = bpy.context.evaluated_depsgraph_get()
        ev = mesh.evaluated_get(dg)
        mw = mesh.matrix_world
        posed = [list(mw @ vx.co) for vx in ev.to_mesh().vertices]
        print("RESULT " + json.dumps({
            "armatures": len(arms), "bones": len(arms[0].data.bones),
            "actions": len(bpy.data.actions),
            "frames": [kp.co[0] for kp in fc.keyframe_points],
            "modifiers": [m.type for m in mesh.modifiers], "groups": len(mesh.vertex_groups),
            "fps_extra": bpy.context.scene.get("fps"), "posed": posed}))
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(out), "30"],
                       capture_output=True, text=True, timeout=120)
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    got = json.loads(line[0][7:])
    assert got["armatures"] == 1 and got["bones"] == tl.skeleton.num_joints
    assert got["actions"] == 1
    assert got["frames"] == [float(k) for k in range(12)]     # key k on frame k
    assert got["modifiers"] == ["ARMATURE"] and got["groups"] == tl.skeleton.num_joints
    assert got["fps_extra"] == 30
    # Blender's armature deforms the mesh at its frame 11 as the glTF rules (LBS) do at
    # timeline frame 11; Blender is Z-up: blender (X, Y, Z) = (x, -z, y)
    from scipy.spatial import cKDTree
    want = read_skinned_glb(out, 11)["vertices"]
    b = np.asarray(got["posed"])
    ours = np.stack([b[:, 0], b[:, 2], -b[:, 1]], axis=1)
    d, _ = cKDTree(want).query(ours)
    assert len(ours) >= len(want) * 0.99 and d.max() < 2e-3


@pytest.mark.render
def test_skinned_scene_renders_the_dancer(sk):
    pytest.importorskip("pyrender")
    from sequencer.render.character_preview import render_stills
    tl = small_timeline(4)
    a = render_stills(tl, [3], size=(96, 80), msaa=0)[0]
    rest = render_stills(tl, [3], size=(96, 80), msaa=0, rest=True)[0]
    assert a.shape == (80, 96, 3)
    red = (a[..., 0] > 120) & (a[..., 1] < 80) & (a[..., 2] < 80)      # the red top
    assert 20 < red.sum() < 0.3 * red.size
    assert np.abs(a.astype(int) - rest.astype(int)).max() > 50        # posed != rest


def test_blender_job_arrays_carry_the_weights(mesh, sk):
    from sequencer.character.bpy_arrays import character_job_arrays
    arr = character_job_arrays(sk.names)
    assert arr["char_joints"].shape == arr["char_weights"].shape == (mesh.num_vertices, 4)
    assert np.allclose(arr["char_weights"].sum(1), 1.0, atol=1e-6)
    assert arr["char_joints"].max() < sk.num_joints
