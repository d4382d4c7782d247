"""A camera line and a layer / look on the same score (the camera and layers branches
together): the score parses with both, `check` prints both, the bake plays both, and the
director's track keeps the dancer, layer and all, in frame."""
from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sequencer.pipeline import library_for, plan_for, timeline_for_plan
from sequencer.score import parse_score

ROOT = Path(__file__).resolve().parent.parent
LIB = library_for()
NAMES = dict(move_names=LIB.requestable_names, group_defaults=LIB.group_defaults,
             one_shots=LIB.one_shots, max_speeds=LIB.max_speeds, layer_names=list(LIB.layers))

BOTH = """title "camera and layers"
end 0:07
0:00 toprock with arms.hype
0:01 camera close on head ease 0.5s
0:01 look at camera for 3s
0:04 windmill for 2s
0:04 camera auto
"""


@pytest.fixture(scope="module")
def both():
    score = parse_score(BOTH, "both.txt", **NAMES)
    tl = timeline_for_plan(plan_for(score, LIB), LIB)
    base = timeline_for_plan(plan_for(replace(score, overlays=()), LIB), LIB)
    return score, tl, base


def test_the_score_holds_the_camera_lines_and_the_overlays(both):
    score, _, _ = both
    assert [r.state for r in score.requests] == ["toprock", "windmill"]
    assert [(c.shot, c.target, c.transition, c.ease_s) for c in score.camera] == [
        ("close", "head", "ease", 0.5), ("auto", "body", "cut", 0.0)]
    assert [(o.kind, o.name, o.request) for o in score.overlays] == [
        ("layer", "arms.hype", 0), ("look", "camera", None)]
    again = type(score).from_json(score.to_json())
    assert again.camera == score.camera and again.overlays == score.overlays


def test_check_prints_the_shots_and_the_overlays(tmp_path):
    p = tmp_path / "both.txt"
    p.write_text(BOTH, encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "sequencer.cli", "check", str(p)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "close on head" in r.stdout and "camera line 4" in r.stdout
    assert "layer: arms.hype (line 3)" in r.stdout and "look: at camera (line 5)" in r.stdout


def test_the_bake_plays_the_layer_and_the_look_under_the_shots(both):
    _, tl, base = both
    plan = tl.plan
    labels = {s.label for s in plan.shots}
    assert "close on head" in labels
    assert [x["layer"] for x in plan.layers] == ["arms.hype"]
    assert [x["target"] for x in plan.looks] == ["camera"]
    assert all("held_off" in x for x in plan.layers + plan.looks)    # baked
    sk = tl.skeleton
    arm, head = sk.index("elbow_r"), sk.index("head")
    a, b = plan.layers[0]["start_frame"], plan.layers[0]["end_frame"]
    moved = np.abs(tl.rotations[a:b, arm] - base.rotations[a:b, arm]).max()
    assert moved > 0.05                                   # the hype moved the arm
    a, b = plan.looks[0]["start_frame"], plan.looks[0]["end_frame"]
    assert np.abs(tl.rotations[a:b, head] - base.rotations[a:b, head]).max() > 0.05
    assert plan.shots == base.plan.shots                  # overlays do not redirect


def test_the_director_keeps_the_layered_dancer_in_frame(both):
    from sequencer.render.camera_track import timeline_framing
    _, tl, _ = both
    for aspect in (16 / 9, 9 / 16):
        rep = timeline_framing(tl, aspect=aspect)
        assert rep.ok, rep.describe(tl.skeleton.names)


# ------------------------------------------------------- look at camera follows the shots

FRONT = """end 0:06
0:00 toprock
0:00 camera front
0:01 look at camera for 4s
"""


def _head_angles(tl, eyes):
    """Degrees between the head's forward axis and the way to ``eyes`` (F, 3), over the
    look's frames past its eases."""
    from sequencer.bake.look import FORWARD
    from sequencer.core import quat as Q
    from sequencer.core.kinematics import forward_kinematics
    lk = tl.plan.looks[0]
    a, b = lk["start_frame"] + lk["ease_in_frames"], lk["end_frame"] - lk["ease_out_frames"]
    sk = tl.skeleton
    pos, w = forward_kinematics(sk, tl.rotations[a:b], tl.root_translation[a:b])
    f = Q.rotate(w[:, sk.index("head")], np.broadcast_to(FORWARD, (b - a, 3)))
    d = eyes[a:b] - pos[:, sk.index("head")]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(f * d, axis=1), -1.0, 1.0)))


def _table_place(tl):
    """(F, 3) the [look] table's follow-camera place over the timeline's own joints."""
    from sequencer.bake.look import look_targets
    lk = dict(tl.plan.looks[0])
    return look_targets(lk, tl.skeleton, np.asarray(tl.positions, dtype=np.float64))


def test_look_at_camera_follows_the_directors_track():
    from sequencer.render.camera_track import camera_for
    score = parse_score(FRONT, "front.txt", **NAMES)
    tl = timeline_for_plan(plan_for(score, LIB), LIB)
    assert [s.label for s in tl.plan.shots] == ["front"]
    assert tl.plan.looks[0]["clamped_frames"] == 0          # within the neck's reach
    render_eye = camera_for("score", tl, 16 / 9).poses[:, :3, 3]
    assert _head_angles(tl, render_eye).max() < 1.0          # at the camera that renders
    assert np.median(_head_angles(tl, _table_place(tl))) > 10.0   # not the [look] place
    again = timeline_for_plan(plan_for(score, LIB), LIB)
    assert np.array_equal(again.rotations, tl.rotations)     # deterministic


def test_without_shots_look_at_camera_keeps_the_look_tables_place():
    score = parse_score(FRONT, "front.txt", **NAMES)
    plan = replace(plan_for(score, LIB), shots=())            # e.g. an old plan
    tl = timeline_for_plan(plan, LIB)
    assert _head_angles(tl, _table_place(tl)).max() < 1.0


def test_the_track_has_one_copy_in_core():
    # the bake follows core.shot_track (tests/test_package.py: bake may not import render);
    # the renderer re-uses that same function, so the head and the render see one camera
    import sequencer.core.shot_track as core_track
    import sequencer.render.camera_track as render_track
    assert render_track.shot_track is core_track.shot_track
