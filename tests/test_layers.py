"""Weighted layers (issue 21, "Layers and looks"): `with LAYER [for D]` and `layer NAME` lines
are parsed, planned, baked per joint over the move, held off planted contacts, and exported."""
from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from sequencer.core.errors import AssetError, ScoreError, UnknownMoveError
from sequencer.pipeline import plan_for, timeline_for_plan
from sequencer.score import parse_score

from overlay_bake import LIB, NAMES, bake_both, parse  # noqa: E402

STANDING = """title "hype"
end 0:07
0:00 toprock with arms.hype for 3s
0:04 layer arms.wave for 2s
"""
FIGHT = """title "fight"
end 0:12
0:00 toprock
0:03 footwork.sixstep for 3s with arms.hype
0:07 freeze.chair hold 2s with arms.wave
"""


@pytest.fixture(scope="module")
def standing():
    return bake_both(STANDING)


@pytest.fixture(scope="module")
def fight():
    return bake_both(FIGHT)


# ---------------------------------------------------------------- parsing
def test_with_and_layer_lines_parse_into_overlays():
    s = parse("0:00 toprock for 4s with arms.hype for 2s\n0:05 footwork with arms.wave\n"
              "0:06 layer arms.flex\n")
    assert [r.index for r in s.requests] == [0, 1]          # a layer line is not a request
    assert s.requests[0].for_s == 4.0                        # 'for' before 'with': the move's
    a, b, c = s.overlays
    assert (a.kind, a.name, a.request, a.for_s, a.line, a.col) == ("layer", "arms.hype", 0, 2.0, 1, 26)
    assert (b.request, b.for_s) == (1, None)
    assert (c.name, c.request, c.time_s, c.frame) == ("arms.flex", None, 6.0, 180)
    assert type(s).from_json(json.loads(json.dumps(s.to_json()))) == s


def test_a_score_without_overlays_has_the_same_json_as_before():
    assert "overlays" not in parse("0:00 toprock\n").to_json()


@pytest.mark.parametrize("text, col, needle", [
    ("0:00 toprock with arms.hyp\n", 19, "unknown layer 'arms.hyp' (did you mean 'arms.hype'?)"),
    ("0:01 layer arms.wav for 2s\n", 12, "did you mean 'arms.wave'?"),
    ("0:00 toprock with\n", 18, "needs a layer name"),
    ("0:01 layer arms.wave speed 2\n", 22, "takes only 'for LENGTH'"),
    ("0:00 toprock with arms.hype with arms.wave\n", 29, "given twice"),
])
def test_bad_layers_are_located_errors(text, col, needle):
    with pytest.raises(ScoreError) as e:
        parse(text)
    d = e.value.diagnostics[0]
    assert (d.line, d.col) == (1, col) and needle in d.message


def sequence(*args):
    """The real command line (its error printer and exit status), from this checkout."""
    import subprocess
    import sys
    from pathlib import Path
    return subprocess.run([sys.executable, "-m", "sequencer.cli", *map(str, args)],
                          capture_output=True, text=True, cwd=Path(__file__).parents[1])


def test_unknown_layer_from_the_cli_is_file_line_col_exit_2(tmp_path):
    p = tmp_path / "s.txt"
    p.write_text("0:00 toprock\n0:02 footwork with arms.hyp\n")
    r = sequence("check", p, "--no-bake")
    assert r.returncode == 2
    assert f"{p}:2:20: error: unknown layer 'arms.hyp' (did you mean 'arms.hype'?)" in r.stderr + r.stdout
    assert "Traceback" not in r.stderr


def test_a_layer_the_library_lacks_is_located_at_plan_time():
    s = parse_score("0:00 toprock with arms.moon\n", "s.txt", LIB.requestable_names,
                    LIB.group_defaults, layer_names=["arms.moon"])
    with pytest.raises(UnknownMoveError) as e:
        plan_for(s, LIB)
    assert (e.value.diagnostics[0].line, e.value.diagnostics[0].col) == (1, 19)


@pytest.mark.parametrize("row, needle", [
    ({"weights": {"root": 0.5}}, "never moves the hips"),
    ({"weights": {"tail": 1.0}}, "unknown joint group"),
    ({"weights": {"arms": 1.5}}, "0..1"),
    ({"frames": 1}, "frames"),
])
def test_bad_layer_tables_are_asset_errors(tmp_path, row, needle):
    from sequencer.library.manifest import load_library
    user = tmp_path / "library.toml"
    fields = {"name": "arms.bad", "frames": 30, **row}
    body = "\n".join(f"{k} = {json.dumps(v) if not isinstance(v, dict) else '{ ' + ', '.join(f'{a} = {b}' for a, b in v.items()) + ' }'}"
                     for k, v in fields.items())
    user.write_text(f"[library]\nfps = 30\n\n[[layer]]\n{body}\n")
    with pytest.raises(AssetError) as e:
        load_library(extra=[user])
    assert needle in str(e.value) and str(user) in str(e.value)


# ---------------------------------------------------------------- plan
def test_the_plan_shows_frames_eases_and_weights():
    p = plan_for(parse(STANDING), LIB)
    hype, wave = p.layers
    assert (hype["start_frame"], hype["end_frame"], hype["request"]) == (0, 90, 0)   # for 3s
    assert (wave["start_frame"], wave["end_frame"], wave["request"]) == (120, 180, None)
    assert hype["ease_in_frames"] == hype["ease_out_frames"] == round(0.25 * 30)
    assert hype["weights"] == {"legs": 0.0, "spine": 0.3, "head": 0.5, "arms": 1.0}
    from sequencer.core.plan import Plan
    assert Plan.loads(p.dumps(stored=True)) == p


def test_with_ends_with_its_move_when_it_has_no_for():
    p = plan_for(parse("end 0:08\n0:00 toprock with arms.hype\n0:04 footwork\n"), LIB)
    start = next(r.start_frame for r in p.requests if r.index == 1)
    (hype,) = p.layers
    assert hype["start_frame"] == 0 and hype["end_frame"] <= start


# ---------------------------------------------------------------- bake
def test_legs_and_hips_are_untouched_bit_for_bit_arms_move(standing):
    tl, base = standing
    sk = tl.skeleton
    legs = [sk.index(n) for n in ("pelvis_l", "knee_l", "ankle_l", "foot_l", "toe_l",
                                  "pelvis_r", "knee_r", "ankle_r", "foot_r", "toe_r",
                                  "spine_1_base")]
    assert np.array_equal(tl.rotations[:, legs], base.rotations[:, legs])
    assert np.array_equal(tl.root_translation, base.root_translation)
    arm = sk.index("shoulder_r")
    assert np.abs(tl.rotations[20:70, arm] - base.rotations[20:70, arm]).max() > 0.2


def test_weights_per_joint_at_full_weight(standing):
    """On a frame at full weight, each joint is the slerp of the move's and the layer's
    rotation by its weight: arms 1 (the layer's), spine 0.3, head 0.5."""
    from sequencer.core import quat as Q
    tl, base = standing
    sk = tl.skeleton
    clip = LIB.load_clips()["arms.hype"]
    f = 45                                   # well inside [0, 90), past the 8-frame ease
    layer_rot = clip.sample(np.array([float(f)]))[0][0]
    for name, w in (("shoulder_l", 1.0), ("elbow_r", 1.0), ("spine_3", 0.3), ("neck", 0.5)):
        j = sk.index(name)
        want = Q.slerp(base.rotations[f, j], layer_rot[j], w)
        assert Q.angle_between(tl.rotations[f, j], want) < 1e-3, name


def test_eases_in_and_out_and_ends_after_for(standing):
    tl, base = standing
    sk = tl.skeleton
    arms = [sk.index(n) for n in ("shoulder_l", "elbow_l", "shoulder_r", "elbow_r")]
    diff = np.abs(tl.rotations[:, arms] - base.rotations[:, arms]).max(axis=(1, 2))
    assert np.all(diff[90:120] == 0) and np.all(diff[180:] == 0)   # after 'for 3s', between
    assert diff[0] < 0.25 * diff[45] and diff[89] < 0.25 * diff[45]  # eased at both ends
    step = np.linalg.norm(np.diff(tl.positions, axis=0), axis=-1).max(axis=1)
    assert step.max() * 30 < 12.0            # no jump at the layer's edges


def test_layered_takes_pass_the_timeline_checks(standing, fight):
    from sequencer.checks.timeline import check_timeline, timeline_figures
    for tl, _ in (standing, fight):
        assert check_timeline(tl) == []
        v, a, _ = timeline_figures(tl)
        assert v <= 12.0 and a <= 270.0


def test_a_layer_never_makes_a_planted_hand_slide(fight):
    """footwork and the chair freeze have their hands planted: the layers are held off
    those joints (recorded, warned at the line), the palms sit exactly where the move
    puts them whenever they are on the floor, and the skating check measures the same."""
    from sequencer.bake.overlays import low_frames
    from sequencer.checks.timeline import timeline_figures
    tl, base = fight
    hype, wave = tl.plan.layers
    assert {h["effector"] for h in hype["held_off"]} == {"palm_l", "palm_r"}
    assert "palm_r" in {h["effector"] for h in wave["held_off"]}
    sk = tl.skeleton
    low = low_frames(sk, base.positions)
    for name in ("palm_l", "palm_r"):
        j = sk.index(name)
        assert low[90:200, j].sum() > 40
        np.testing.assert_array_equal(tl.positions[low[:, j], j], base.positions[low[:, j], j])
    sk_l, sk_b = timeline_figures(tl)[2], timeline_figures(base)[2]
    assert sk_l.per_effector["palm_l"] == sk_b.per_effector["palm_l"]
    assert sk_l.per_effector["palm_r"] == sk_b.per_effector["palm_r"]
    assert sk_l.ratio <= sk_b.ratio
    # in the chair freeze (right hand planted) the free left arm still takes the layer
    left = tl.skeleton.index("palm_l")
    assert np.linalg.norm(tl.positions[220:300, left] - base.positions[220:300, left], axis=-1).max() > 0.2


def test_check_warns_at_the_line_and_json_shows_held_off(tmp_path):
    from sequencer.cli import cli
    p = tmp_path / "fight.txt"
    p.write_text(FIGHT)
    r = CliRunner().invoke(cli, ["check", str(p), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert [x["layer"] for x in d["layers"]] == ["arms.hype", "arms.wave"]
    assert d["layers"][0]["held_off"][0]["effector"] in ("palm_l", "palm_r")
    w = [x for x in d["warnings"] if "fights the planted" in x["message"]]
    assert w and w[0]["line"] == 4 and w[0]["message"].startswith("col 35: layer 'arms.hype'")
    r = CliRunner().invoke(cli, ["check", str(p)])
    assert "layer: arms.hype (line 4)" in r.output and "warning: line 4: col 35" in r.output
    r = sequence("check", p, "--strict")
    assert r.returncode == 2 and "fights the planted" in r.stderr


def test_bake_is_deterministic():
    a, _ = bake_both(STANDING)
    b = timeline_for_plan(plan_for(parse(STANDING), LIB), LIB)
    assert a.rotations.tobytes() == b.rotations.tobytes()
    assert a.plan.dumps(stored=True) == b.plan.dumps(stored=True)


def test_exports_carry_the_layer(standing, tmp_path):
    from sequencer.core.kinematics import forward_kinematics
    from sequencer.formats.bvh import read_generic_bvh
    from sequencer.formats.export import export_bvh, export_glb, read_glb_positions
    from sequencer.core.timeline import load_timeline, save_timeline
    tl, base = standing
    export_bvh(tl, tmp_path / "t.bvh")
    sk2, rot, root, _ = read_generic_bvh(tmp_path / "t.bvh")
    pos = forward_kinematics(sk2, rot, root)[0]
    np.testing.assert_allclose(pos[45], tl.positions[45], atol=1e-3)
    export_glb(tl, tmp_path / "t.glb")
    names, gpos, _ = read_glb_positions(tmp_path / "t.glb")
    j = list(names).index("palm_r")
    np.testing.assert_allclose(gpos[45, j], tl.positions[45, tl.skeleton.index("palm_r")], atol=1e-3)
    assert np.linalg.norm(tl.positions[45, tl.skeleton.index("palm_r")]
                          - base.positions[45, tl.skeleton.index("palm_r")]) > 0.2
    save_timeline(tl, tmp_path / "t.npz")             # the .npz (and so .blend) keeps it too
    back = load_timeline(tmp_path / "t.npz")
    assert np.array_equal(back.rotations, tl.rotations) and back.plan.layers == tl.plan.layers


def test_layer_clips_pass_the_linter():
    """Each layer's clip is a clip like any other: the linter's checks (seam, floor,
    speed, acceleration, skating) find nothing in it."""
    from sequencer.checks.lint import lint_clip
    clips = LIB.load_clips()
    for layer in LIB.layers.values():
        row, recs = lint_clip(clips[layer.clip], load_skel())
        assert recs == [], (layer.name, [r.message for r in recs])
        assert clips[layer.clip].loop and clips[layer.clip].num_frames == layer.frames


def load_skel():
    from sequencer.core.skeleton import load_skeleton
    return load_skeleton()


OVER_EVERYTHING = """title "a layer over every kind of move"
end 0:20
0:00   toprock
0:03   windmill for 2s
0:06   headspin for 2s
0:10   footwork for 2s
0:13   freeze.chair hold 1s
0:16   toprock
0:00   layer arms.hype for 20s
0:00.5 look at camera for 19s
"""


def test_a_layer_and_a_look_over_every_kind_of_move_add_no_timeline_issue():
    """Standing, power, headspin, footwork, freeze and the bridges between them, under one
    layer and one look all the way: the timeline checks report exactly what they report
    without them (no new speed, acceleration, floor, continuity or skating record), and
    the skating figures are the same."""
    from sequencer.checks.timeline import check_timeline, timeline_figures
    from sequencer.pipeline import timeline_exemptions
    tl, base = bake_both(OVER_EVERYTHING)
    ex = timeline_exemptions(tl.plan, LIB)
    key = (lambda i: (i.check, i.frame, i.joint))
    assert {key(i) for i in check_timeline(tl, exempt=ex)} == \
        {key(i) for i in check_timeline(base, exempt=ex)}
    (v, a, sk), (v0, a0, sk0) = timeline_figures(tl, ex), timeline_figures(base, ex)
    assert v <= max(v0, 12.0) and a <= max(a0, 270.0)
    assert (sk.contact_frames, sk.skating_frames) == (sk0.contact_frames, sk0.skating_frames)
    assert np.abs(tl.positions - base.positions).max() > 0.3      # and it does show


@pytest.mark.bpy
def test_the_blend_export_carries_the_layer(standing, tmp_path):
    """The .blend's armature, read back by Blender, has the layered arm (not the move's)."""
    pytest.importorskip("bpy")
    import subprocess
    import sys
    import textwrap
    from sequencer.render.blender import export_blend
    tl, base = standing
    export_blend(tl, tmp_path / "t.blend")
    script = textwrap.dedent("""
        import json, sys
        import bpy
        bpy.ops.wm.open_mainfile(filepath=sys.argv[-1])
        sc = bpy.context.scene
        arm = [o for o in bpy.data.objects if o.type == "ARMATURE"][0]
        pos = []
        for f in (20, 45, 70):
            sc.frame_set(f)
            pos.append(list(arm.matrix_world @ arm.pose.bones["palm_r"].head))
        print("RESULT " + json.dumps(pos))
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(tmp_path / "t.blend")],
                       capture_output=True, text=True, timeout=180)
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    axis = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])   # Z-up to Y-up
    got = np.asarray(json.loads(line[0][len("RESULT "):])) @ axis
    j = tl.skeleton.index("palm_r")
    np.testing.assert_allclose(got, tl.positions[[20, 45, 70], j], atol=2e-3)
    assert np.linalg.norm(got - base.positions[[20, 45, 70], j], axis=-1).min() > 0.1


def test_on_a_beat_grid_a_layer_pumps_on_the_beat():
    """arms.hype declares 2 beats a cycle, its top at frame 7 (and 22): under `sync beats`
    at 95 bpm every beat the layer covers shows the hands at the top."""
    from sequencer.bake.layers import layer_clip_frames
    text = "tempo 95 offset 0.3s\nsync beats\nend 0:06\n0:00 toprock with arms.hype for 5s\n"
    plan = plan_for(parse(text), LIB)
    (hype,) = plan.layers
    assert (hype["beats"], hype["beat_frame"]) == (2.0, 7) and "on the beat" in hype["reason"]
    grid = plan.music["grid"]
    beats = np.asarray(grid["beats"]) - grid["offset"]
    clip = LIB.load_clips()["arms.hype"]
    n = hype["end_frame"] - hype["start_frame"]
    u = layer_clip_frames(hype, clip, n, 30.0, beats)
    t = np.arange(n) / 30.0
    on = [b for b in beats if 0 <= b < t[-1]]
    assert len(on) >= 6
    for b in on:
        assert abs(np.interp(b, t, np.unwrap(u, period=30)) % 15 - 7) < 1e-6
    assert np.all(np.abs(np.diff(np.unwrap(u, period=30))) < 1.0)    # smooth: ~0.79 x speed
    # without a grid it plays as authored
    (plain,) = plan_for(parse("end 0:06\n0:00 toprock with arms.hype for 5s\n"), LIB).layers
    assert "beats" not in plain
    np.testing.assert_allclose(layer_clip_frames(plain, clip, 10, 30.0, None), np.arange(10))
    tl = timeline_for_plan(plan, LIB)
    from sequencer.checks.timeline import check_timeline
    assert check_timeline(tl) == []
