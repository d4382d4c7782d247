"""A user character's size and its planted limbs (issue 16).

Every test character ends up a human height whatever its file's units (the Zombie's FBX
says 8.2 m); a rig given in centimetres or at an arbitrary size moves exactly like the
same rig in metres; and on the frames where the timeline has a foot or a hand planted,
the character's own sole or palm (measured on its skinned mesh) is on the floor and does
not slide, for a squat and for two library moves with hand plants."""
from __future__ import annotations

import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sequencer.core.errors import AssetError
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.plan import Plan, Segment
from sequencer.core.skeleton import load_skeleton
from sequencer.core.timeline import Timeline

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_character_third_party import CHARACTERS, DATA, ZOMBIE, squat_timeline  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLIPS = ROOT / "assets" / "clips" / "built"


def _load(name):
    from sequencer.character.rig import load_user_character
    if name == "Zombie":
        pytest.importorskip("bpy")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_user_character(ZOMBIE)
    return load_user_character(CHARACTERS[name], DATA / f"{name}.map.toml", load_skeleton())


NAMES = ["male_base_mesh", "RiggedFigure", pytest.param("Zombie", marks=pytest.mark.bpy)]


@pytest.fixture(scope="module", params=NAMES)
def character(request):
    return _load(request.param)


def clip_timeline(name: str) -> Timeline:
    """A built library clip played once as a timeline."""
    from sequencer.core.clip import load_clip
    sk = load_skeleton()
    c = load_clip(CLIPS / f"{name}.npz")
    F = c.rotations.shape[0]
    pos, _ = forward_kinematics(sk, c.rotations, c.root_translation)
    fps = int(round(c.fps))
    plan = Plan(fps, F, (Segment(0, F, name, name, "move", "request", None, 1.0, 0, "", 0.0, F),))
    return Timeline(fps, sk, np.asarray(c.rotations, np.float32),
                    np.asarray(c.root_translation, np.float32), pos.astype(np.float32),
                    np.zeros(F, np.int32), plan)


# --- size ---------------------------------------------------------------------------

def test_stature_scale_keeps_human_heights_and_reads_mislabelled_units():
    from sequencer.character.bind import HUMAN_HEIGHT_M, generic_stature, stature_scale
    g = generic_stature(load_skeleton())
    assert 1.6 < g < 1.8
    assert stature_scale(1.8, g) == (1.0, "")
    assert stature_scale(1.1, g) == (1.0, "")                 # a child
    k, why = stature_scale(175.0, g)
    assert k == 0.01 and "centimetres" in why
    k, why = stature_scale(1750.0, g)
    assert k == 0.001 and "millimetres" in why
    k, why = stature_scale(70.0, g)
    assert k == 0.0254 and "inches" in why
    k, why = stature_scale(8.2, g)                            # the Zombie: no usual unit
    assert k * 8.2 == pytest.approx(g) and "scaled to" in why
    k, why = stature_scale(0.09, g)                           # a figurine
    assert HUMAN_HEIGHT_M[0] <= k * 0.09 <= HUMAN_HEIGHT_M[1] and why


def test_every_test_character_is_a_human_height(character):
    from sequencer.character.bind import HUMAN_HEIGHT_M
    v = character.mesh.vertices
    h = float(v[:, 1].max() - v[:, 1].min())
    assert HUMAN_HEIGHT_M[0] <= h <= HUMAN_HEIGHT_M[1]
    assert 1.3 < h < 2.1                                      # these three are adults
    hips = np.linalg.inv(character.mesh.inverse_bind_matrices())[
        list(character.joint_names).index({g: c for c, g in character.joint_map.items()}
                                          ["spine_1_base"]), 1, 3]
    assert 0.4 * h < hips < 0.65 * h                           # hips at a human place


@pytest.mark.bpy
def test_the_zombie_is_scaled_to_the_dancer_with_a_warning():
    pytest.importorskip("bpy")
    from sequencer.character.bind import generic_stature
    from sequencer.character import rig
    rig._LOADED.clear()
    with pytest.warns(UserWarning, match=r"Zombie.*8\.\d+ units tall.*scaled to the dancer"):
        ch = rig.load_user_character(ZOMBIE)
    v = ch.mesh.vertices
    assert float(v[:, 1].max() - v[:, 1].min()) == pytest.approx(
        generic_stature(load_skeleton()), abs=1e-3)


@pytest.mark.parametrize("factor, unit", [(100.0, "centimetres"), (8.0, "scaled to")])
def test_a_rig_in_other_units_moves_exactly_like_the_rig_in_metres(factor, unit):
    # the base mesh blown up 100x (a centimetre file) or 8x (no unit fits): loaded, it
    # is brought back to a human size, and the squat with contact IK skins it to the
    # same vertices as the metre file (up to the size the normalisation chose): the
    # scale carried in its bind matrices changes nothing
    from sequencer.character.bind import canonical_rest, rest_alignment
    from sequencer.character.import_gltf import load_gltf_character
    from sequencer.character.joint_maps import load_map
    from sequencer.character.proportions import timeline_contacts
    from sequencer.character.rig import Character
    from sequencer.character.skin import Skinner
    from sequencer.render.loop import joint_matrices
    sk = load_skeleton()
    raw = load_gltf_character(CHARACTERS["male_base_mesh"])
    jmap = load_map(DATA / "male_base_mesh.map.toml", raw.joint_names, sk.names)
    s = np.diag([factor, factor, factor, 1.0])
    big = replace(raw, vertices=(raw.vertices * factor).astype(np.float32),
                  inverse_bind=np.linalg.inv(s @ np.linalg.inv(raw.inverse_bind_matrices())),
                  bind_positions=raw.bind_positions * factor)
    tl = squat_timeline()
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    got = []
    for mesh in (raw, big):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            m = canonical_rest(mesh, jmap, sk)
        assert (mesh is big) == any(unit in str(x.message) for x in w)
        ch = Character(m, jmap, "x", "file", rest_alignment(m, jmap, sk))
        world = ch.pose(sk, gm, timeline_contacts(tl))
        got.append(Skinner(ch.mesh)(world[-1])[0])
    k = 1.0 if factor == 100.0 else float(np.ptp(got[1][:, 1]) / np.ptp(got[0][:, 1]))
    np.testing.assert_allclose(got[1], got[0] * k, atol=2e-4)


def test_a_character_with_no_height_is_refused():
    from sequencer.character.bind import canonical_rest
    from sequencer.character.import_gltf import load_gltf_character
    from sequencer.character.joint_maps import load_map
    sk = load_skeleton()
    raw = load_gltf_character(CHARACTERS["male_base_mesh"])
    jmap = load_map(DATA / "male_base_mesh.map.toml", raw.joint_names, sk.names)
    flat = raw.vertices.copy()
    flat[:] = flat[:1]
    with pytest.raises(AssetError, match="no height"):
        canonical_rest(replace(raw, vertices=flat), jmap, sk)


# --- planted feet and hands -----------------------------------------------------------

def _limb_vertices(ch, joint):
    from sequencer.character.proportions import _subtree
    sub = _subtree(np.asarray(ch.mesh.joint_parents), joint)
    return np.isin(np.asarray(ch.mesh.joints[:, 0]), sub)


def _planted_report(ch, tl):
    """Per planted chain: the worst distance (m) of the limb's lowest skinned vertex from
    where it should be on the planted frames (the generic limb's surface height above the
    floor, scaled by the hip heights' ratio: on the floor where the generic one touches),
    the end joint's total slide (m) across the floor within the contact runs, and the
    number of planted frames."""
    from sequencer.character.proportions import CHAIN_ORDER, timeline_contacts, _SURFACE
    from sequencer.character.skin import Skinner
    from sequencer.core.ik import CHAINS
    from sequencer.render.loop import joint_matrices
    sk = tl.skeleton
    gm = joint_matrices(sk, tl.rotations, tl.root_translation)
    contacts = timeline_contacts(tl)
    world = ch.pose(sk, gm, contacts)
    verts = Skinner(ch.mesh)(world)[0]                         # (F, V, 3) DQS, all frames
    inv = {g: c for c, g in ch.joint_map.items()}
    names = list(ch.joint_names)
    bind = np.linalg.inv(ch.mesh.inverse_bind_matrices())
    size = bind[names.index(inv["spine_1_base"]), 1, 3] / sk.rest_positions()[0, 1]
    out = {}
    for ci, chain in enumerate(CHAIN_ORDER):
        mask = contacts[:, ci]
        if not mask.any():
            continue
        e = names.index(inv[CHAINS[chain][2]])
        sole = verts[:, _limb_vertices(ch, e), 1].min(axis=1)
        ends = [sk.index(g) for g in _SURFACE[chain]]
        gen = np.maximum((gm[:, ends, 1, 3] - np.asarray(sk.radius)[ends]).min(axis=1), 0.0)
        err = float(np.abs(sole - gen * size)[mask].max())
        p = world[:, e, :3, 3][:, [0, 2]]
        both = mask[1:] & mask[:-1]
        slide = float(np.linalg.norm(np.diff(p, axis=0), axis=1)[both].sum()) if both.any() else 0.0
        out[chain] = (err, slide, int(mask.sum()))
    return out


@pytest.mark.parametrize("take", ["squat", "footwork.sixstep", "freeze.chair"])
def test_planted_soles_and_palms_meet_the_floor_and_stay(character, take):
    tl = squat_timeline() if take == "squat" else clip_timeline(take)
    rep = _planted_report(character, tl)
    assert {"leg_l", "leg_r"} <= set(rep)
    if take != "squat":
        assert {"arm_l", "arm_r"} & set(rep)                  # a hand is planted too
    for chain, (err, slide, planted) in rep.items():
        # within 1 cm of the floor (a hand: 1.5 cm; the Zombie's long fingers sit 1.2 cm
        # off it on the first frame of one plant of the six-step)
        assert err < (0.01 if chain.startswith("leg") else 0.015), (chain, err, planted)
        assert slide < 0.01, (chain, slide, planted)          # held where it landed


# --- the Blender engines and a rig with several roots ---------------------------------

def _two_root_figure():
    """RiggedFigure with its legs as roots of their own (as a glTF skin whose joints
    leave out the node joining them): three root joints."""
    from sequencer.character.bind import rest_alignment
    from sequencer.character.rig import Character
    ch = _load("RiggedFigure")
    par = np.array(ch.mesh.joint_parents)
    for n in ("leg_joint_L_1", "leg_joint_R_1"):
        par[list(ch.joint_names).index(n)] = -1
    mesh = replace(ch.mesh, joint_parents=par)
    sk = load_skeleton()
    return Character(mesh, ch.joint_map, ch.source, ch.map_name,
                     rest_alignment(mesh, ch.joint_map, sk))


def _worker_fk(job):
    """Joint world positions (F, J, 3) as the Blender worker poses its armature: the
    root bone at its rest plus the root translation's motion, every bone rotated by its
    local rotation and placed at its rest offset from its parent."""
    from sequencer.core import quat as Q
    rest, par = np.asarray(job["rest_positions"]), np.asarray(job["parents"])
    rot = Q.to_matrix(np.asarray(job["rotations"]))
    F, J = rot.shape[:2]
    R = np.zeros((F, J, 3, 3))
    P = np.zeros((F, J, 3))
    for j in range(J):                                       # parents come first
        if par[j] < 0:
            R[:, j] = rot[:, j]
            P[:, j] = np.asarray(job["root_translation"]) if j == 0 else rest[j]
        else:
            R[:, j] = R[:, par[j]] @ rot[:, j]
            P[:, j] = P[:, par[j]] + (R[:, par[j]] @ (rest[j] - rest[par[j]]))
    return P


def test_a_rig_with_several_roots_gets_one_shared_root_bone_for_blender():
    from sequencer.character.bpy_arrays import SHARED_ROOT, user_rig_job_arrays
    from sequencer.character.proportions import timeline_contacts
    from sequencer.render.loop import joint_matrices
    ch = _two_root_figure()
    assert (np.asarray(ch.mesh.joint_parents) < 0).sum() == 3
    tl = squat_timeline(12)
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    contacts = timeline_contacts(tl)
    job = user_rig_job_arrays(ch, tl.skeleton, gm, contacts)
    names = job["joint_names"]
    assert names[0] == SHARED_ROOT and set(names[1:]) == set(ch.joint_names)
    assert (np.asarray(job["parents"]) < 0).sum() == 1        # one root for the armature
    want = ch.pose(tl.skeleton, gm, contacts)[..., :3, 3]
    got = _worker_fk(job)
    idx = [list(ch.joint_names).index(n) for n in names[1:]]
    np.testing.assert_allclose(got[:, 1:], want[:, idx], atol=1e-6)
    # the mesh's weights follow the joints' new order
    j = np.asarray(job["char_joints"])
    assert [names[k] for k in j[:50, 0]] == [ch.joint_names[k] for k in ch.mesh.joints[:50, 0]]


def test_roots_that_move_apart_are_refused_by_name():
    from sequencer.character.bpy_arrays import user_rig_job_arrays
    from sequencer.render.loop import joint_matrices
    ch = _two_root_figure()
    tl = squat_timeline(4)
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)

    class Apart:                      # a pose in which one leg's root slides away
        source, mesh, joint_names = ch.source, ch.mesh, ch.joint_names

        def pose(self, sk, mats, contacts=None):
            w = ch.pose(sk, mats, contacts)
            w[:, list(ch.joint_names).index("leg_joint_L_1"), 0, 3] += 0.1
            return w
    with pytest.raises(AssetError, match=r"RiggedFigure.*root joints to move together.*leg_joint_L_1"):
        user_rig_job_arrays(Apart(), tl.skeleton, gm)


@pytest.mark.bpy
def test_a_rig_with_several_roots_exports_to_blender_and_its_bones_follow(tmp_path):
    # export_blend with the three-root figure: Blender's armature has the shared root
    # bone above the rig's own joints, and the bones' heads are where the retarget (with
    # contact IK) puts the joints, on the first and the last frame
    pytest.importorskip("bpy")
    import json
    import subprocess
    import textwrap
    from sequencer.character.bpy_arrays import SHARED_ROOT
    from sequencer.character.proportions import timeline_contacts
    from sequencer.render.blender import export_blend
    from sequencer.render.loop import joint_matrices
    ch = _two_root_figure()
    tl = squat_timeline(12)
    out = tmp_path / "figure.blend"
    export_blend(tl, out, size=(64, 36), samples=1, rig=ch)
    bones = ["leg_joint_L_1", "leg_joint_L_3", "neck_joint_2"]
    script = textwrap.dedent("""
        import json, sys
        import bpy
        bpy.ops.wm.open_mainfile(filepath=sys.argv[-2])
        sc = bpy.context.scene
        arm = bpy.data.objects["dancer"]
        pos = []
        for f in (0, 11):
            sc.frame_set(f)
            pos.append([list(arm.matrix_world @ arm.pose.bones[b].head)
                        for b in json.loads(sys.argv[-1])])
        print("RESULT " + json.dumps({"bones": [b.name for b in arm.data.bones],
                                      "roots": [b.name for b in arm.data.bones if b.parent is None],
                                      "pos": pos}))
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(out), json.dumps(bones)],
                       capture_output=True, text=True, timeout=120)
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    got = json.loads(line[0][7:])
    assert got["roots"] == [SHARED_ROOT]
    assert set(got["bones"]) == set(ch.joint_names) | {SHARED_ROOT}
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    w = ch.pose(tl.skeleton, gm, timeline_contacts(tl))
    b = np.asarray(got["pos"])                                  # (2, bones, 3), Z-up
    for i, name in enumerate(bones):
        j = list(ch.joint_names).index(name)
        np.testing.assert_allclose(np.stack([b[:, i, 0], b[:, i, 2], -b[:, i, 1]], axis=1),
                                   w[[0, 11], j, :3, 3], atol=2e-3)


@pytest.mark.parametrize("take", ["footwork.sixstep", "freeze.chair"])
def test_the_contact_ik_adds_no_speed_or_acceleration_over_the_limits(character, take):
    # the plants are eased in and out (a correction carried on the free motion, faded
    # over EASE_FRAMES) and the body shift is smooth, so the IK makes no joint faster
    # than the project's limits where the plain retarget is within them
    from sequencer.checks.thresholds import THRESHOLDS
    from sequencer.character.proportions import timeline_contacts
    from sequencer.render.loop import joint_matrices
    tl = clip_timeline(take)
    gm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
    got = []
    for contacts in (None, timeline_contacts(tl)):
        p = character.pose(tl.skeleton, gm, contacts)[..., :3, 3]
        v = np.linalg.norm(np.diff(p, axis=0), axis=-1).max() * tl.fps
        a = np.linalg.norm(np.diff(p, 2, axis=0), axis=-1).max() * tl.fps ** 2
        got.append((v, a))
    (v0, a0), (v1, a1) = got
    assert v1 <= max(THRESHOLDS["joint_speed_max_m_s"], v0 + 1e-6), (v0, v1)
    assert a1 <= max(THRESHOLDS["joint_accel_max_m_s2"], a0 + 1e-6), (a0, a1)
