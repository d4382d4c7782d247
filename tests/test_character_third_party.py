"""Two third-party characters (tests/data/characters, licences in LICENSES.md): loading
through their joint maps, the rest pose brought to the generic frame, planted feet held
by IK, renders and MP4s through the CLI, the .glb export through bpy, and bad files
refused with exit status 2."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from sequencer.core import quat as Q
from sequencer.core.errors import AssetError
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.plan import Plan, Segment
from sequencer.core.skeleton import load_skeleton
from sequencer.core.timeline import Timeline

DATA = Path(__file__).resolve().parent / "data" / "characters"
CHARACTERS = {"male_base_mesh": DATA / "male_base_mesh.glb",
              "RiggedFigure": DATA / "RiggedFigure.gltf"}


def char_args(name):
    return ["--character", str(CHARACTERS[name]), "--map", str(DATA / f"{name}.map.toml")]


def run_cli(main, argv) -> None:
    try:
        main(argv)
    except SystemExit as e:
        assert e.code in (0, None), argv


def squat_timeline(F: int = 24, fps: int = 30, depth: float = 0.15) -> Timeline:
    """Standing, then a squat of ``depth`` m with both feet planted (the generic legs bend
    so the ankles stay put), the arms swinging."""
    sk = load_skeleton()
    rest = sk.rest_positions()
    thigh = float(np.linalg.norm(rest[sk.index("knee_l")] - rest[sk.index("pelvis_l")]))
    u = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, F))
    h = depth * u
    theta = np.arccos(np.clip((2 * thigh - h) / (2 * thigh), -1, 1))
    rot = np.tile(Q.identity(), (F, sk.num_joints, 1))
    x = np.array([1.0, 0.0, 0.0])
    for s in "lr":
        rot[:, sk.index(f"pelvis_{s}")] = Q.from_axis_angle(np.broadcast_to(x, (F, 3)), -theta)
        rot[:, sk.index(f"knee_{s}")] = Q.from_axis_angle(np.broadcast_to(x, (F, 3)), 2 * theta)
        rot[:, sk.index(f"ankle_{s}")] = Q.from_axis_angle(np.broadcast_to(x, (F, 3)), -theta)
    rot[:, sk.index("shoulder_l")] = Q.from_axis_angle(np.broadcast_to([0, 0, 1.0], (F, 3)), -1.2 * u)
    rot[:, sk.index("shoulder_r")] = Q.from_axis_angle(np.broadcast_to([0, 0, 1.0], (F, 3)), 1.2 * u)
    root = np.tile(rest[0], (F, 1))
    root[:, 1] -= h
    pos, _ = forward_kinematics(sk, rot, root)
    plan = Plan(fps, F, (Segment(0, F, "toprock", "toprock", "move", "request", None, 1.0, 0,
                                 "", 0.0, F),))
    return Timeline(fps, sk, rot.astype(np.float32), root.astype(np.float32),
                    pos.astype(np.float32), np.zeros(F, np.int32), plan)

def blender_gltf_import(glb, bones, fps=30):
    """Import ``glb`` with Blender's glTF importer (bpy in a subprocess) and report its
    armatures, bone names, actions and the world positions of ``bones`` at frames 0 and 11
    (``pos[frame][bone]``, Blender's Z-up)."""
    script = textwrap.dedent("""
        import sys, json, bpy
        path, fps, bones = sys.argv[-3], int(sys.argv[-2]), json.loads(sys.argv[-1])
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.context.scene.render.fps = fps
        bpy.ops.import_scene.gltf(filepath=path)
        arm = [o for o in bpy.data.objects if o.type == "ARMATURE"]
        sc = bpy.context.scene
        pos = []
        for f in (0, 11):
            sc.frame_set(f)
            pos.append([list(arm[0].matrix_world @ arm[0].pose.bones[b].head) for b in bones])
        print("RESULT " + json.dumps({"armatures": len(arm), "bones": [b.name for b in arm[0].data.bones],
                                      "actions": len(bpy.data.actions), "pos": pos}))
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(glb), str(fps), json.dumps(bones)],
                       capture_output=True, text=True, timeout=120)
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    return json.loads(line[0][7:])



@pytest.fixture(scope="module")
def chars():
    from sequencer.character.rig import load_user_character
    sk = load_skeleton()
    return {n: load_user_character(p, DATA / f"{n}.map.toml", sk) for n, p in CHARACTERS.items()}


def test_the_files_are_small_and_their_licences_are_beside_them():
    lic = (DATA / "LICENSES.md").read_text(encoding="utf-8")
    assert "CC0 1.0" in lic and "CC BY 4.0" in lic
    for p in list(CHARACTERS.values()) + [DATA / "RiggedFigure0.bin"]:
        assert p.stat().st_size < 2 << 20
        assert p.name.split(".")[0] in lic


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_rest_pose_faces_z_stands_on_the_floor_and_maps_every_limb(chars, name):
    ch = chars[name]
    v = ch.mesh.vertices
    assert abs(float(v[:, 1].min())) < 1e-5                   # on the floor
    bind = np.linalg.inv(ch.mesh.inverse_bind_matrices())[:, :3, 3]
    inv = {g: c for c, g in ch.joint_map.items()}
    at = lambda g: bind[list(ch.joint_names).index(inv[g])]  # noqa: E731
    assert at("pelvis_l")[0] > at("pelvis_r")[0]               # its left is +X
    assert at("head")[1] > at("spine_1_base")[1] > at("knee_l")[1] > at("ankle_l")[1]
    assert at("foot_l")[2] > at("ankle_l")[2]                  # toes forward (+Z)
    assert len(ch.align) >= 10                                 # A-pose bones to T-pose


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_without_a_map_the_names_are_not_humanoid_and_say_what_is_missing(name):
    from sequencer.character.rig import load_user_character
    with pytest.raises(AssetError, match=r"no humanoid joint map matches .*missing .*pass --map"):
        load_user_character(CHARACTERS[name])


@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_planted_feet_stay_on_the_floor_and_do_not_slide(chars, name):
    # the squat keeps the generic ankles planted; the character's own leg lengths would
    # put its feet through the floor or lift them: the contact IK holds them
    from sequencer.character.proportions import timeline_contacts
    from sequencer.character.skin import Skinner
    from sequencer.render.loop import joint_matrices
    ch = chars[name]
    tl = squat_timeline()
    contacts = timeline_contacts(tl)
    assert contacts[:, :2].all()                               # both legs planted throughout
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    fixed = ch.pose(tl.skeleton, gm, contacts)
    free = ch.pose(tl.skeleton, gm)                            # retarget alone
    names = list(ch.joint_names)
    inv = {g: c for c, g in ch.joint_map.items()}
    bind = np.linalg.inv(ch.mesh.inverse_bind_matrices())[:, :3, 3]
    for s in "lr":
        a = names.index(inv[f"ankle_{s}"])
        want_y = bind[a, 1]
        err = np.abs(fixed[:, a, 1, 3] - want_y).max()
        assert err < 0.01                                      # soft IK eases full reach
        drift = np.linalg.norm(fixed[:, a, [0, 2], 3] - fixed[0, a, [0, 2], 3], axis=-1)
        assert drift.max() < 0.005
        free_drift = np.linalg.norm(free[:, a, [0, 2], 3] - free[0, a, [0, 2], 3], axis=-1)
        # the IK did the work: retargeting alone lifts or sinks and slides the foot
        assert np.abs(free[:, a, 1, 3] - want_y).max() + free_drift.max() > 2 * (err + drift.max())
    skin = Skinner(ch.mesh)
    low = [float(skin(fixed[k])[0][:, 1].min()) for k in (0, len(fixed) // 2, len(fixed) - 1)]
    assert max(abs(y) for y in low) < 0.02                     # the soles meet the floor


def test_the_timeline_drives_the_character_limbs_the_right_way(chars):
    # the generic left arm swings down; so does the character's left hand (A-pose rigs
    # included), and its hips follow the squat
    from sequencer.render.loop import joint_matrices
    tl = squat_timeline()
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    for ch in chars.values():
        w = ch.pose(tl.skeleton, gm)
        names = list(ch.joint_names)
        inv = {g: c for c, g in ch.joint_map.items()}
        hand, sh = names.index(inv["wrist_l"]), names.index(inv["shoulder_l"])
        hips = names.index(inv["spine_1_base"])
        # frame 0: the arm out to the left (the generic T-pose), last: swung down
        d0 = w[0, hand, :3, 3] - w[0, sh, :3, 3]
        d1 = w[-1, hand, :3, 3] - w[-1, sh, :3, 3]
        assert d0[0] > 0.8 * np.linalg.norm(d0)
        assert d1[1] < d0[1] - 0.2 * np.linalg.norm(d0)
        assert w[-1, hips, 1, 3] < w[0, hips, 1, 3] - 0.05


@pytest.mark.render
@pytest.mark.parametrize("name", sorted(CHARACTERS))
def test_cli_renders_a_still_and_an_mp4_with_each_character(tmp_path, name):
    pytest.importorskip("pyrender")
    from PIL import Image
    from sequencer.cli import main
    from sequencer.core.timeline import save_timeline
    tlp = tmp_path / "squat.npz"
    save_timeline(squat_timeline(12), tlp)
    png = tmp_path / "still.png"
    run_cli(main, ["render", str(tlp), "--still", "11", "--size", "160x90", "-o", str(png),
                   *char_args(name)])
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    bright = (img.min(axis=-1) > 150).sum()                    # the light grey figure
    assert bright > 30
    mp4 = tmp_path / "take.mp4"
    run_cli(main, ["render", str(tlp), "--frames", "0-6", "--size", "160x90", "-o", str(mp4),
                   "--quiet", *char_args(name)])
    assert mp4.stat().st_size > 1000


def test_bad_character_files_exit_2_and_say_what_is_wrong(tmp_path, capsys):
    import trimesh
    from sequencer.cli import main
    from sequencer.core.timeline import save_timeline
    tlp = tmp_path / "squat.npz"
    save_timeline(squat_timeline(4), tlp)
    box = tmp_path / "box.glb"
    box.write_bytes(trimesh.creation.box().export(file_type="glb"))
    junk = tmp_path / "junk.vrm"
    junk.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    cases = [(["--character", str(box)], "no skin"),
             (["--character", str(junk)], "junk.vrm"),
             (["--character", str(CHARACTERS["RiggedFigure"])], "no humanoid joint map"),
             (["--character", str(CHARACTERS["RiggedFigure"]), "--map",
               str(DATA / "male_base_mesh.map.toml")], "is not a joint of the character")]
    for args, msg in cases:
        with pytest.raises(SystemExit) as e:
            main(["render", str(tlp), "--still", "0", "-o", str(tmp_path / "x.png"), *args])
        assert e.value.code == 2, args
        out = capsys.readouterr()
        assert msg in out.out + out.err, (args, out)
        assert "Traceback" not in out.out + out.err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.bpy
def test_export_character_glb_imports_into_blender_as_its_own_armature(tmp_path, chars):
    pytest.importorskip("bpy")
    from sequencer.formats.export import export_glb
    from sequencer.character.gltf_skin import read_skinned_glb
    ch = chars["RiggedFigure"]
    tl = squat_timeline(12)
    out = tmp_path / "figure.glb"
    export_glb(tl, out, ch)
    got = blender_gltf_import(out, ["leg_joint_L_3"])
    assert got["armatures"] == 1 and got["actions"] == 1
    assert set(ch.joint_names) <= set(got["bones"])
    j = list(ch.joint_names).index("leg_joint_L_3")
    want = np.stack([read_skinned_glb(out, k)["joint_world"][j, :3, 3] for k in (0, 11)])
    b = np.asarray(got["pos"])[:, 0]
    np.testing.assert_allclose(np.stack([b[:, 0], b[:, 2], -b[:, 1]], axis=1), want, atol=2e-3)


@pytest.mark.bpy
def test_an_fbx_of_a_third_party_character_loads_through_bpy_with_its_map(tmp_path, chars):
    # the CC0 base mesh written as FBX by Blender, then read back by --character's FBX
    # path (bpy in a subprocess -> glTF -> the glTF importer): the same rig, on the floor
    pytest.importorskip("bpy")
    from sequencer.character.rig import load_user_character
    fbx = tmp_path / "base.fbx"
    script = textwrap.dedent("""
        import sys, bpy
        src, out = sys.argv[-2], sys.argv[-1]
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_scene.gltf(filepath=src)
        bpy.ops.export_scene.fbx(filepath=out, add_leaf_bones=False)
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(CHARACTERS["male_base_mesh"]),
                        str(fbx)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and fbx.exists(), r.stdout[-1500:] + r.stderr[-1500:]
    ch = load_user_character(fbx, DATA / "male_base_mesh.map.toml")
    ref = chars["male_base_mesh"]
    assert set(ref.joint_map) <= set(ch.joint_names)
    assert ch.mesh.num_vertices > 0.9 * ref.mesh.num_vertices
    h = float(ch.mesh.vertices[:, 1].max())
    assert abs(h - float(ref.mesh.vertices[:, 1].max())) < 0.02     # same height, metres


@pytest.mark.render
def test_id_pass_and_reel_with_a_third_party_character(tmp_path):
    # the ID pass gives each pixel of the character the part of its dominant joint
    # (named by the character's own joints); a reel takes --character too
    pytest.importorskip("pyrender")
    from sequencer.cli import main
    from sequencer.core.timeline import save_timeline
    from sequencer.render import RenderOptions
    from sequencer.render.loop import TimelineFrames
    tl = squat_timeline(8)
    opts = RenderOptions(size=(160, 90), msaa=0, character_path=CHARACTERS["male_base_mesh"],
                         map_path=DATA / "male_base_mesh.map.toml")
    with TimelineFrames(tl, opts) as fr:
        (_, payload), = fr.render([4], ids=True)
        names = fr.id_names()
    ids = payload["ids"]
    parts = set(np.unique(ids[ids >= 2]).tolist())
    assert len(parts) >= 5 and parts <= set(names)
    assert {names[i] for i in parts} & {"thigh.L", "shin.L", "spine.003", "upper_arm.R"}
    tlp = tmp_path / "squat.npz"
    save_timeline(tl, tlp)
    out = tmp_path / "reel.mp4"
    run_cli(main, ["reel", str(tlp), "-o", str(out), "--size", "64x36", "--title-s", "0",
                   "--quiet", *char_args("RiggedFigure")])
    assert out.stat().st_size > 500


@pytest.mark.bpy
def test_blend_export_of_a_third_party_character_is_its_own_armature(tmp_path, chars):
    # export --character -o x.blend: the armature is the rig's own (its joints, bind
    # pose), its mesh bound with its weights, and the bones follow the retargeted motion
    pytest.importorskip("bpy")
    from sequencer.cli import main
    from sequencer.core.timeline import save_timeline
    from sequencer.character.proportions import timeline_contacts
    from sequencer.render.loop import joint_matrices
    tl = squat_timeline(12)
    tlp = tmp_path / "squat.npz"
    save_timeline(tl, tlp)
    out = tmp_path / "figure.blend"
    run_cli(main, ["export", str(tlp), "-o", str(out), *char_args("RiggedFigure")])
    script = textwrap.dedent("""
        import json, sys
        import bpy
        bpy.ops.wm.open_mainfile(filepath=sys.argv[-1])
        sc = bpy.context.scene
        arm = bpy.data.objects["dancer"]
        body = bpy.data.objects["dancer_body"]
        pos = []
        for f in (0, 11):
            sc.frame_set(f)
            pos.append(list(arm.matrix_world @ arm.pose.bones["leg_joint_L_3"].head))
        print("RESULT " + json.dumps({"bones": [b.name for b in arm.data.bones],
                                      "groups": len(body.vertex_groups), "pos": pos,
                                      "verts": len(body.data.vertices)}))
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(out)], capture_output=True,
                       text=True, timeout=120)
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    got = json.loads(line[0][7:])
    ch = chars["RiggedFigure"]
    assert set(got["bones"]) == set(ch.joint_names) and got["verts"] == ch.mesh.num_vertices
    assert got["groups"] >= 15
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    w = ch.pose(tl.skeleton, gm, timeline_contacts(tl))
    j = list(ch.joint_names).index("leg_joint_L_3")
    b = np.asarray(got["pos"])
    np.testing.assert_allclose(np.stack([b[:, 0], b[:, 2], -b[:, 1]], axis=1),
                               w[[0, 11], j, :3, 3], atol=2e-3)


# --- a third-party character with a Mixamo rig, through the built-in map (no --map) ---
# Quaternius's "Zombie Animated" (CC0, LICENSES.md): rigged with Mixamo's auto-rigger, its
# FBX carries Mixamo's skeleton (Hips, Spine..Spine2, HeadTop_End, LeftUpLeg, LeftToe_End,
# LeftHandThumb1..4) with the "mixamorig:" namespace stripped by the author's export.
# An FBX, so it loads through bpy in its subprocess.
ZOMBIE = DATA / "Zombie.fbx"
MIXAMO_JOINTS = ("Hips", "Spine", "Spine1", "Spine2", "Neck", "Head", "HeadTop_End",
                 "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftHandThumb1",
                 "LeftHandIndex1", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase",
                 "LeftToe_End", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase")


@pytest.fixture(scope="module")
def zombie():
    pytest.importorskip("bpy")
    from sequencer.character.rig import load_user_character
    return load_user_character(ZOMBIE)                         # no map: the built-in one


def test_the_mixamo_character_is_small_cc0_and_credited():
    lic = (DATA / "LICENSES.md").read_text(encoding="utf-8")
    assert ZOMBIE.stat().st_size < 2 << 20
    section = lic[lic.index("## Zombie.fbx"):]
    assert "CC0 1.0" in section and "Quaternius" in section and "sha256" in section


@pytest.mark.bpy
def test_a_mixamo_rig_loads_with_the_builtin_map_on_the_floor_facing_z(zombie):
    from sequencer.character.joint_maps import REQUIRED
    ch = zombie
    assert ch.map_name == "mixamo"
    assert set(MIXAMO_JOINTS) <= set(ch.joint_names)            # Mixamo's own skeleton
    assert set(REQUIRED) <= set(ch.joint_map.values())
    assert ch.joint_map["LeftUpLeg"] == "pelvis_l" and ch.joint_map["LeftLeg"] == "knee_l"
    v = ch.mesh.vertices
    assert abs(float(v[:, 1].min())) < 1e-5                   # on the floor
    bind = np.linalg.inv(ch.mesh.inverse_bind_matrices())[:, :3, 3]
    at = lambda n: bind[list(ch.joint_names).index(n)]         # noqa: E731
    assert at("LeftUpLeg")[0] > at("RightUpLeg")[0]           # its left is +X
    assert at("Head")[1] > at("Hips")[1] > at("LeftLeg")[1] > at("LeftFoot")[1]
    assert at("LeftToeBase")[2] > at("LeftFoot")[2]           # toes forward (+Z)
    assert at("LeftHand")[0] > at("LeftArm")[0] + 0.5 * (at("Head")[1] - at("Hips")[1])  # T-pose
    assert len(ch.align) >= 10


@pytest.mark.bpy
def test_the_mixamo_characters_planted_feet_stay_on_the_floor(zombie):
    from sequencer.character.proportions import timeline_contacts
    from sequencer.character.skin import Skinner
    from sequencer.render.loop import joint_matrices
    ch = zombie
    tl = squat_timeline()
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    fixed = ch.pose(tl.skeleton, gm, timeline_contacts(tl))
    names = list(ch.joint_names)
    bind = np.linalg.inv(ch.mesh.inverse_bind_matrices())[:, :3, 3]
    # the file is 8.2 units tall: brought to the dancer's height (bind.stature_scale)
    rest = tl.skeleton.rest_positions()
    size = bind[names.index("Hips"), 1] / rest[tl.skeleton.index("spine_1_base"), 1]
    assert 0.9 < size < 1.2
    for side in ("Left", "Right"):
        a = names.index(f"{side}Foot")
        assert np.abs(fixed[:, a, 1, 3] - bind[a, 1]).max() < 0.02
        drift = np.linalg.norm(fixed[:, a, [0, 2], 3] - fixed[0, a, [0, 2], 3], axis=-1)
        assert drift.max() < 0.005
    hips = names.index("Hips")
    assert fixed[-1, hips, 1, 3] < fixed[0, hips, 1, 3] - 0.05  # it squats
    skin = Skinner(ch.mesh)
    low = [float(skin(fixed[k])[0][:, 1].min()) for k in (0, len(fixed) // 2, len(fixed) - 1)]
    assert max(abs(y) for y in low) < 0.01                     # the soles meet the floor


@pytest.mark.bpy
@pytest.mark.render
def test_cli_renders_a_still_with_the_mixamo_character_without_a_map(tmp_path):
    pytest.importorskip("bpy")
    pytest.importorskip("pyrender")
    from PIL import Image
    from sequencer.cli import main
    from sequencer.core.timeline import save_timeline
    tlp = tmp_path / "squat.npz"
    save_timeline(squat_timeline(12), tlp)
    png = tmp_path / "still.png"
    run_cli(main, ["render", str(tlp), "--still", "11", "--size", "160x90", "-o", str(png),
                   "--character", str(ZOMBIE)])
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    assert (img.min(axis=-1) > 150).sum() > 30                 # the light grey figure


@pytest.mark.bpy
def test_export_glb_of_the_mixamo_character_round_trips_through_blender(tmp_path):
    # export --character Zombie.fbx -o x.glb (no --map): Blender's glTF importer gets one
    # armature with the rig's Mixamo bones and one action, and its feet where ours are
    pytest.importorskip("bpy")
    from sequencer.cli import main
    from sequencer.core.timeline import save_timeline
    from sequencer.character.gltf_skin import read_skinned_glb
    tl = squat_timeline(12)
    tlp = tmp_path / "squat.npz"
    save_timeline(tl, tlp)
    out = tmp_path / "zombie.glb"
    run_cli(main, ["export", str(tlp), "-o", str(out), "--character", str(ZOMBIE)])
    got = blender_gltf_import(out, ["LeftFoot", "Hips"])
    assert got["armatures"] == 1 and got["actions"] == 1
    assert set(MIXAMO_JOINTS) <= set(got["bones"])
    glb = {k: read_skinned_glb(out, k) for k in (0, 11)}
    names = list(glb[0]["joint_names"])
    for i, k in enumerate((0, 11)):
        for b, bone in enumerate(("LeftFoot", "Hips")):
            want = glb[k]["joint_world"][names.index(bone), :3, 3]
            p = np.asarray(got["pos"][i][b])
            np.testing.assert_allclose([p[0], p[2], -p[1]], want, atol=2e-3)
    # the squat reached the export: the hips drop, the planted foot stays
    hips0, hips1 = (np.asarray(got["pos"][i][1]) for i in (0, 1))
    assert hips1[2] < hips0[2] - 0.05
