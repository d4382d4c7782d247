"""`look at camera|audience|JOINT [for D]` (issue 21, "Layers and looks"): the head and neck
turn to the target over whatever plays, eased, within the neck limits, off a planted crown."""
from __future__ import annotations


import numpy as np
import pytest

from sequencer.bake.look import FORWARD, look_targets
from sequencer.core import quat as Q
from sequencer.core.errors import ScoreError
from sequencer.core.kinematics import forward_kinematics
from sequencer.pipeline import plan_for, timeline_for_plan

from overlay_bake import LIB, NAMES, bake_both, parse  # noqa: E402

LOOKS = """title "looks"
end 0:09
0:00 toprock
0:00.5 look at audience for 2.5s
0:04 look at palm_r for 2s
0:06.5 look at camera
"""
HEADSPIN = """title "spot"
end 0:11
0:00 toprock
0:03 windmill for 2s
0:06 headspin for 3s
0:06 look at camera for 3s
"""


@pytest.fixture(scope="module")
def looks():
    return bake_both(LOOKS)


def head_frames(tl, a, b):
    """(forward axes (n, 3), chest rotations (n, 4), head positions (n, 3), positions)."""
    pos, w = forward_kinematics(tl.skeleton, tl.rotations[a:b], tl.root_translation[a:b])
    sk = tl.skeleton
    f = Q.rotate(w[:, sk.index("head")], np.broadcast_to(FORWARD, (b - a, 3)))
    return f, w[:, sk.index("spine_5")], pos[:, sk.index("head")], pos


def angle(u, v):
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(u * v, axis=-1), -1, 1)))


# ---------------------------------------------------------------- parsing
def test_look_lines_parse():
    s = parse(LOOKS)
    assert [(o.kind, o.name, o.for_s) for o in s.overlays] == [
        ("look", "audience", 2.5), ("look", "palm_r", 2.0), ("look", "camera", None)]
    assert len(s.requests) == 1 and s.overlays[0].frame == 15


@pytest.mark.parametrize("text, col, needle", [
    ("0:00 toprock\n0:01 look camera\n", 11, "'look' needs 'at'"),
    ("0:00 toprock\n0:01 look at\n", 13, "needs a target"),
    ("0:00 toprock\n0:01 look at palm_x\n", 14, "(did you mean 'palm_"),
    ("0:00 toprock\n0:01 look at head\n", 14, "unknown look target 'head'"),
    ("0:00 toprock\n0:01 look at camera for 0s\n", 25, "above zero"),
])
def test_bad_looks_are_located_errors(text, col, needle):
    with pytest.raises(ScoreError) as e:
        parse(text)
    d = e.value.diagnostics[0]
    assert (d.line, d.col) == (2, col) and needle in d.message, d.message


def test_the_plan_shows_the_looks():
    p = plan_for(parse(LOOKS), LIB)
    aud, palm, cam = p.looks
    assert (aud["start_frame"], aud["end_frame"]) == (15, 90)
    assert (palm["start_frame"], palm["end_frame"]) == (120, 180)
    assert cam["end_frame"] == p.frames                       # no 'for': to the end
    assert aud["point"] == [0.0, 1.5, 6.0] and "camera" in cam
    assert aud["limits"]["yaw_deg"] == 70.0


# ---------------------------------------------------------------- bake
def within_limits(row, chest, d, margin=5.0):
    """(n,) bool: frames whose target direction lies inside the neck limits by ``margin``."""
    dc = Q.rotate(Q.inverse(chest), d)
    yaw = np.degrees(np.arctan2(dc[:, 0], dc[:, 2]))
    pitch = np.degrees(np.arctan2(dc[:, 1], np.hypot(dc[:, 0], dc[:, 2])))
    lim = row["limits"]
    return ((np.abs(yaw) < lim["yaw_deg"] - margin) & (pitch < lim["pitch_up_deg"] - margin)
            & (pitch > -lim["pitch_down_deg"] + margin))


def test_the_head_points_at_the_target_after_easing(looks):
    """At the audience and at the camera (both inside the neck limits here): within 3
    degrees on every frame at full weight, where the move alone is well off."""
    tl, base = looks
    for row in (tl.plan.looks[0], tl.plan.looks[2]):
        a, b = row["start_frame"], row["end_frame"]
        e = row["ease_in_frames"]
        f, chest, head, pos = head_frames(tl, a, b)
        d = look_targets(row, tl.skeleton, pos) - head
        full = slice(e + 1, b - a - e - 1)
        assert within_limits(row, chest, d)[full].all(), row["target"]
        assert row["clamped_frames"] == 0
        err = angle(f, d)[full]
        assert err.max() < 3.0, (row["target"], err.max())
        f0 = head_frames(base, a, b)[0]
        assert angle(f0, d)[full].mean() > 5.0                   # it did turn the head


def test_a_joint_target_is_followed_as_far_as_the_neck_goes(looks):
    """The dancer's own right hand hangs below the neck's reach in toprock: the head turns
    down to it as far as the limits allow (clamped frames counted), much closer than the
    move alone."""
    tl, base = looks
    row = tl.plan.looks[1]
    a, b = row["start_frame"], row["end_frame"]
    e = row["ease_in_frames"]
    f, chest, head, pos = head_frames(tl, a, b)
    d = look_targets(row, tl.skeleton, pos) - head
    f0 = head_frames(base, a, b)[0]
    full = slice(e + 1, b - a - e - 1)
    assert row["clamped_frames"] > 0
    assert angle(f0, d)[full].mean() - angle(f, d)[full].mean() > 15.0


def test_the_head_stays_within_the_neck_limits(looks):
    tl, _ = looks
    for row in tl.plan.looks:
        a, b = row["start_frame"], row["end_frame"]
        f, chest, _, _ = head_frames(tl, a, b)
        fc = Q.rotate(Q.inverse(chest), f)
        yaw = np.degrees(np.arctan2(fc[:, 0], fc[:, 2]))
        pitch = np.degrees(np.arctan2(fc[:, 1], np.hypot(fc[:, 0], fc[:, 2])))
        lim = row["limits"]
        assert np.abs(yaw).max() <= lim["yaw_deg"] + 0.5
        assert pitch.max() <= lim["pitch_up_deg"] + 0.5
        assert pitch.min() >= -lim["pitch_down_deg"] - 0.5 - 10.0   # the base's own nod


def test_ease_in_out_and_for_end(looks):
    tl, base = looks
    sk = tl.skeleton
    hn = [sk.index("neck"), sk.index("head")]
    diff = np.abs(tl.rotations[:, hn] - base.rotations[:, hn]).max(axis=(1, 2))
    assert np.all(diff[:15] == 0) and np.all(diff[90:120] == 0)    # before, and after 'for'
    body = [j for j in range(sk.num_joints) if j not in hn]
    assert np.array_equal(tl.rotations[:, body], base.rotations[:, body])
    assert diff[15] < 0.3 * diff[50] and diff[89] < 0.3 * diff[50]
    from sequencer.checks.timeline import check_timeline, timeline_figures
    assert check_timeline(tl) == []
    v, acc, _ = timeline_figures(tl)
    assert v <= 12.0 and acc <= 270.0


def test_a_planted_crown_holds_the_look_off():
    """A look during a headspin: the crown is on the floor, so the head and neck keep the
    move's rotation (recorded and warned); the crown does not move, and the take passes."""
    from sequencer.bake.overlays import held_off_warnings, low_frames
    from sequencer.checks.timeline import check_timeline, timeline_figures
    tl, base = bake_both(HEADSPIN)
    (row,) = tl.plan.looks
    assert "crown" in {h["effector"] for h in row["held_off"]}
    crown = tl.skeleton.index("crown")
    low = low_frames(tl.skeleton, base.positions)[:, crown]
    assert low[180:270].sum() > 30
    np.testing.assert_array_equal(tl.positions[low, crown], base.positions[low, crown])
    assert any("look at 'camera' fights the planted crown" in w.message
               for w in held_off_warnings(tl.plan))
    assert [i.check for i in check_timeline(tl)] == [i.check for i in check_timeline(base)]
    assert timeline_figures(tl)[2].ratio <= timeline_figures(base)[2].ratio + 1e-9


def test_look_is_deterministic(looks):
    tl, _ = looks
    again = timeline_for_plan(plan_for(parse(LOOKS), LIB), LIB)
    assert again.rotations.tobytes() == tl.rotations.tobytes()
