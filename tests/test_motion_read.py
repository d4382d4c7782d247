"""Speed and acceleration read the same whatever frame rate a motion is baked at (issue 15:
"computed in seconds so the figures do not depend on fps").

The baker joins clip frames (30 fps) by slerp: at 60 fps the velocity changes at every
other frame, and a one-frame stencil read every clip frame's turn as twice the acceleration
(the windmill score: 268 m/s^2 at 30 fps, 610 at 60 fps, a warning on every score). The
checks now read over steps of 1/30 s (``motion_read_fps`` in assets/lint_bands.toml), the
yardstick's frame: see sequencer/checks/motion.py.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sequencer.checks import motion as MO

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("fps, step", [(24, 1), (25, 1), (30, 1), (30000 / 1001, 1),
                                       (50, 2), (60, 2), (60000 / 1001, 2)])
def test_the_read_step_is_one_thirtieth_of_a_second_in_whole_frames(fps, step):
    assert MO.read_step(fps) == step


def _path_at(fps: int, knots: np.ndarray) -> np.ndarray:
    """One joint moving through ``knots`` (30 fps samples), linearly between them, sampled
    at ``fps``: (N, 1, 3)."""
    t = np.arange(0, (len(knots) - 1) * fps // 30 + 1) * 30.0 / fps
    return np.stack([np.interp(t, np.arange(len(knots)), knots[:, c]) for c in range(3)],
                    axis=-1)[:, None, :]


def _kinked() -> np.ndarray:
    """A joint that turns a corner at 30 fps sample 5 at 6 m/s (0.2 m a 1/30 s step)."""
    k = np.zeros((11, 3))
    k[:6, 0] = np.arange(6) * 0.2
    k[6:, 0] = 1.0
    k[6:, 2] = np.arange(1, 6) * 0.2
    return k


def test_the_same_path_reads_the_same_figures_at_30_and_60_fps():
    knots = _kinked()
    v30, a30, _ = MO.speed_violations(_path_at(30, knots), 30)
    v60, a60, _ = MO.speed_violations(_path_at(60, knots), 60)
    assert v30 == pytest.approx(6.0) and v60 == pytest.approx(6.0)
    assert a30 == pytest.approx(0.2 * np.sqrt(2) * 900)         # |(0, 0, .2) - (.2, 0, 0)| x 30^2
    assert a60 == pytest.approx(a30)
    # the one-frame stencil at 60 fps read twice as much: what the change is about
    assert MO.joint_accel(_path_at(60, knots), 60).max() == pytest.approx(2 * a30)


def test_a_pop_fails_at_60_fps_as_it_does_at_30():
    """A joint that leaves its path by 30 cm for one 1/30 s and comes back."""
    knots = np.zeros((11, 3))
    knots[5, 1] = 0.3
    for fps in (30, 60):
        v, a, recs = MO.speed_violations(_path_at(fps, knots), fps, names=["wrist_l"], clip="c")
        assert a == pytest.approx(0.6 * 900) and a > MO.ACCEL_MAX, fps
        assert any(r.check == "joint.accel" and r.joint == "wrist_l" for r in recs), fps
        assert v == pytest.approx(9.0)


def test_records_name_the_frame_at_the_centre_of_the_read_at_60_fps():
    knots = np.zeros((11, 3))
    knots[5, 1] = 0.3
    _, _, recs = MO.speed_violations(_path_at(60, knots), 60, frames=np.arange(21) + 100,
                                     names=["wrist_l"])
    acc = [r for r in recs if r.check == "joint.accel"]
    assert [r.frame for r in acc] == [110]      # the top of the pop: 30 fps sample 5
    assert acc[0].frames[0] >= 109 and acc[0].frames[1] <= 111


def test_a_declared_impact_is_exempt_at_60_fps_where_it_is_at_30():
    """The impact's frame and the steps into and out of it, whatever the fps."""
    knots = np.zeros((11, 3))
    knots[:6, 1] = np.linspace(1.5, 0.0, 6)       # falls at 9 m/s and stops dead at sample 5
    for fps in (30, 60):
        pos = _path_at(fps, knots)
        n = len(pos)
        free = MO.speed_violations(pos, fps)
        assert free[1] > MO.ACCEL_MAX, fps
        impact = np.zeros(n, bool)
        s = 5 * fps // 30
        impact[s - (fps // 30 - 1): s + 1] = True   # the clip frame's timeline frames
        v, a, recs = MO.speed_violations(pos, fps, impact=impact)
        assert a <= MO.ACCEL_MAX and not [r for r in recs if r.check == "joint.accel"], fps


def test_every_short_score_bakes_at_60_fps_with_no_acceleration_warning(tmp_path):
    """The scores of scores/ (the showreel aside: its beat fit is made at 30 fps) at fps 60:
    no acceleration over the limit, and the largest within a few per cent of the 30 fps
    bake of the same score."""
    from sequencer import pipeline as P
    from sequencer.checks.timeline import timeline_figures
    for name in ("windmill", "swipe", "freeze_chair"):
        text = (ROOT / "scores" / f"{name}.txt").read_text()
        lines = [ln for ln in text.splitlines() if not ln.strip().startswith("fps ")]
        p60 = tmp_path / f"{name}.txt"
        p60.write_text("fps 60\n" + "\n".join(lines) + "\n")
        figures = {}
        for fps, path in ((30, ROOT / "scores" / f"{name}.txt"), (60, p60)):
            _, lib, plan = P.resolve_score(path)
            tl = P.timeline_for_plan(plan, lib)
            assert tl.fps == fps
            figures[fps] = timeline_figures(tl, P.timeline_exemptions(plan, lib))
        (v30, a30, _), (v60, a60, sk60) = figures[30], figures[60]
        assert a60 <= MO.ACCEL_MAX, (name, a60)
        assert a60 == pytest.approx(a30, rel=0.06), (name, a30, a60)
        assert v60 <= MO.SPEED_MAX + 1e-9, (name, v60)
        assert sk60.ratio <= MO.SKATE_RATIO_MAX, (name, sk60.ratio)


def test_the_peaks_are_read_as_the_records_are():
    """read_motion's peaks (the lint row's figures) come from the same reading as check 9's
    records: at 60 fps the same step and frame, and the raw figure counts the impacts."""
    knots = np.zeros((11, 3))
    knots[5, 1] = 0.3
    r = MO.read_motion(_path_at(60, knots), 60, frames=np.arange(21) + 100, names=["wrist_l"])
    rec = max((x for x in r.records if x.check == "joint.accel"), key=lambda x: x.figure)
    assert r.accel_peak == (pytest.approx(rec.figure), "wrist_l", rec.frame) and rec.frame == 110
    impact = np.zeros(21, bool)
    impact[9:11] = True
    e = MO.read_motion(_path_at(60, knots), 60, impact=impact)
    assert e.accel < r.accel and e.accel_raw == pytest.approx(r.accel)
