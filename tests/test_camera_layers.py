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
