"""Footskate cleanup of torso contacts (issue 15, item 3): a back resting on the floor while
a bridge carries the body across it is held by moving the body (authoring.cleanup
.pin_torso_contacts), and a crossfade's clip played on slows to a stop (bake.baker)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sequencer.authoring.cleanup import EASE_FRAMES, pin_torso_contacts
from sequencer.checks.motion import skating
from sequencer.core.clip import load_clip
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.skeleton import load_skeleton

BUILT = Path(__file__).resolve().parent.parent / "assets" / "clips" / "built"


def _lying_track(F=24, speed=1.5, turn_deg=0.0):
    """bail's last pose (flat on the back) held for F frames while the root slides along x
    at ``speed`` m/s; optionally turned about the vertical by ``turn_deg`` per frame."""
    sk = load_skeleton()
    c = load_clip(BUILT / "bail.npz")
    rot = np.repeat(c.rotations[-1:].astype(np.float64), F, axis=0)
    root = np.repeat(c.root_translation[-1:].astype(np.float64), F, axis=0)
    root[:, 0] += np.arange(F) * speed / 30.0
    return sk, rot, root


def _skate(sk, rot, root):
    pos, wrot = forward_kinematics(sk, rot, root)
    return skating(pos, wrot, sk, 30.0)


def test_a_back_dragged_across_the_floor_is_held_by_moving_the_body():
    sk, rot, root = _lying_track()
    before = _skate(sk, rot, root)
    assert before.ratio > 0.5                      # the back slides at 1.5 m/s
    out = pin_torso_contacts(sk, rot, root)
    after = _skate(sk, rot, out)
    assert after.ratio < before.ratio / 3
    # the body moves only over the floor, and the first and last steps are the track's own
    assert np.allclose(out[:, 1], root[:, 1])
    assert np.allclose(out[1] - out[0], root[1] - root[0])
    assert np.allclose(out[-1] - out[-2], root[-1] - root[-2])
    k = EASE_FRAMES + 1
    # in the middle the contact holds: the body hardly travels
    mid = slice(2 * k, len(out) - 2 * k)
    assert np.abs(np.diff(out[mid, 0])).max() * 30 < 0.45


def test_a_back_that_does_not_slide_is_left_alone():
    sk, rot, root = _lying_track(speed=0.0)
    assert np.array_equal(pin_torso_contacts(sk, rot, root), root)


def test_a_crossfade_played_on_slows_to_a_stop():
    from sequencer.bake.baker import _played_on

    class Ramp:                    # a "clip" whose root x is its clip frame
        def sample(self, u):
            u = np.asarray(u, float)
            t = np.zeros((len(u), 3))
            t[:, 0] = u
            return np.tile(np.array([1.0, 0, 0, 0]), (len(u), 1, 1)), t

    prev = (Ramp(), 10.0, 2.0, 0.0, np.zeros(3))
    _, full = _played_on(prev, 12)
    _, slow = _played_on(prev, 12, stop=8)
    assert np.allclose(np.diff(full[:, 0]), 2.0)
    steps = np.diff(slow[:, 0])
    assert abs(steps[0] - 2.0 * (1 - 1 / 16)) < 1e-9        # leaves at (nearly) its rate
    assert np.all(np.diff(steps[:8]) < 0) and np.allclose(steps[8:], 0.0)   # then stops
    assert abs(slow[-1, 0] - (10.0 + 2.0 * 8 / 2)) < 1e-9


def test_the_overspeed_bail_score_bakes_with_no_speed_or_acceleration_warning():
    # a headspin drill at its highest speed falls into the bail through a crossfade: the
    # drill played on at full rate ran away from the bail (feet 16 m/s, 337 m/s^2)
    from sequencer.checks.timeline import check_timeline
    from sequencer.pipeline import (library_for, plan_for, score_for, timeline_exemptions,
                                    timeline_for_plan)
    library = library_for()
    score = Path(__file__).resolve().parent.parent / "scores" / "overspeed_bail.txt"
    pl = plan_for(score_for(score, library), library)
    tl = timeline_for_plan(pl, library)
    issues = check_timeline(tl, exempt=timeline_exemptions(pl, library))
    assert not [i.message for i in issues if i.check in ("joint.speed", "joint.accel")]


def test_the_baker_holds_a_foot_caught_sliding_at_an_in_between_rate():
    # footwork.sixstep played at 1.024 shows in-between poses its linter never saw: a
    # foot leaving or reaching its spot near the floor is caught sliding there
    from sequencer.bake.baker import pin_sliding_contacts
    sk = load_skeleton()
    c = load_clip(BUILT / "footwork.sixstep.npz")
    r, t = c.sample(np.arange(160) * 1.037)
    pos, wrot = forward_kinematics(sk, r, t)
    before = skating(pos, wrot, sk, 30.0)
    out = pin_sliding_contacts(sk, r.astype(np.float32), t, 30.0)
    pos2, wrot2 = forward_kinematics(sk, out.astype(np.float64), t)
    after = skating(pos2, wrot2, sk, 30.0)
    assert before.skating_frames > 0
    assert after.skating_frames < before.skating_frames
    step = np.linalg.norm(np.diff(pos2, axis=0), axis=-1).max()
    assert step <= np.linalg.norm(np.diff(pos, axis=0), axis=-1).max() + 1e-6   # no faster
