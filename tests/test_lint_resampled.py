"""Checks 9 and 11 judge a clip as a score plays it (sequencer.checks.resampled): a clip whose
fps is not the library's is also measured resampled at the library's fps by the baker's own
sampler (Clip.sample), over a few phases, and the worse reading counts.

A velocity jump of dv inside a clip reads dv x fps as a one-frame acceleration, so a 25 fps
clip's kink that passes at its own rate (dv x 25) fails when a 30 fps score samples it
(dv x 30). The built-in swipe (25 fps) was such a clip: 253 m/s^2 at 25 fps, 309 at 30."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sequencer.checks import lint as L
from sequencer.checks import motion as MO
from sequencer.checks import resampled as RS
from sequencer.checks.thresholds import THRESHOLDS
from sequencer.core import quat as Q
from sequencer.core.clip import Clip, load_clip
from sequencer.core.skeleton import load_skeleton

REPO = Path(__file__).resolve().parent.parent
SK = load_skeleton()
ACCEL_MAX = THRESHOLDS["joint_accel_max_m_s2"]
MOTION = ("joint.speed", "joint.accel")


def kinked(fps: float = 25.0, dv: float = 10.0, at: int = 10, n: int = 21) -> Clip:
    """The rest pose, still until frame ``at``, then sliding along +X at ``dv`` m/s: one
    velocity jump of dv at that frame (every joint alike)."""
    rot = np.tile(Q.identity((1, SK.num_joints)), (n, 1, 1))
    tr = np.tile(SK.offsets[0], (n, 1)).astype(float)
    tr[:, 0] += np.maximum(np.arange(n) - at, 0) * dv / fps
    return Clip("kinked", rot, tr, fps)


def motion_recs(recs):
    return [r for r in recs if r.check in MOTION]


def test_a_25_fps_kink_that_passes_at_25_fails_when_played_at_30():
    c = kinked()
    row, recs = L.lint_clip(c, SK)                       # its own rate only: 10 x 25 = 250
    assert not motion_recs(recs)
    assert row.accel_m_s2 == pytest.approx(250.0, rel=1e-3)
    row, recs = L.lint_clip(c, SK, play_fps=30)          # as a 30 fps score plays it: 300
    bad = motion_recs(recs)
    assert bad and {r.check for r in bad} == {"joint.accel"}
    worst = max(bad, key=lambda r: r.figure)
    assert worst.figure == pytest.approx(300.0, rel=1e-3)
    assert worst.frame == 10
    assert "30 fps" in worst.message and "25 fps" in worst.message
    # the row (and so check 11, which scales the row's peaks) carries the worse reading
    assert row.accel_m_s2 == pytest.approx(300.0, rel=1e-3)
    assert isinstance(row.accel_peak, RS.ResampledPeak) and row.accel_peak.fps == 30
    assert row.accel_peak.value == pytest.approx(300.0, rel=1e-3)


def test_the_worse_reading_is_found_over_the_phases():
    """Where the first 30 fps sample falls decides whether it lands on the kink: some
    phases read the full 300, others less; the check keeps the worst of PHASES."""
    c = kinked()
    per_phase = [RS.resampled_motion(c, SK, 30, phases=(p,))[1].value for p in RS.PHASES]
    assert min(per_phase) < 0.9 * max(per_phase)
    assert RS.resampled_motion(c, SK, 30)[1].value == pytest.approx(max(per_phase))


def test_a_clip_at_the_library_fps_is_read_once():
    c = kinked(fps=30.0, dv=8.0)                         # 8 x 30 = 240 either way
    row, recs = L.lint_clip(c, SK, play_fps=30)
    assert not motion_recs(recs)
    assert not isinstance(row.accel_peak, RS.ResampledPeak)
    assert RS.resampled_checks(c, SK, row, 30) == []


def test_a_declared_impact_is_exempt_in_the_resampled_reading_too():
    c = kinked(dv=11.0)                                  # 275 at 25 fps, 330 at 30
    ex = MO.Exemptions(impact={10: "the body hits the floor"})
    _, recs = L.lint_clip(c, SK, exemptions=ex, play_fps=30)
    assert not motion_recs(recs)
    _, recs = L.lint_clip(c, SK, play_fps=30)
    assert {r.frame for r in motion_recs(recs)} == {10}


def test_sample_times_cover_what_a_score_plays():
    loop = Clip("l", np.tile(Q.identity((1, SK.num_joints)), (22, 1, 1)),
                np.tile(SK.offsets[0], (22, 1)), 25.0, loop=True)
    t = RS.sample_times(loop, 30, 0.5)
    assert np.allclose(np.diff(t), 25 / 30) and t[0] == pytest.approx(0.5 * 25 / 30)
    assert t[-1] >= 22 + 25 / 30                          # a cycle and the seam's steps past it
    t = RS.sample_times(kinked(), 30, 0.0)
    assert t[-1] <= 20 + 1e-9 and t[-1] > 20 - 25 / 30    # a one-shot stops at its last frame


# ------------------------------------------------------------------ the built-in swipe
@pytest.fixture(scope="module")
def swipe():
    return load_clip(REPO / "assets" / "clips" / "built" / "swipe.npz")


def test_the_swipe_is_judged_at_30_fps_and_passes(swipe):
    assert swipe.fps == 25                               # the one built-in clip not at 30 fps
    row, recs = L.lint_clip(swipe, SK, "loop", play_fps=30)
    assert not motion_recs(recs), [r.format() for r in motion_recs(recs)]
    assert isinstance(row.accel_peak, RS.ResampledPeak)  # 30 fps reads worse than 25
    # the swipe's state may be played up to speed_max 1.03 (check 11: r^2 x its peak)
    assert row.accel_m_s2 * 1.03 ** 2 <= ACCEL_MAX


def test_ten_phases_find_the_swipe_worst_reading(swipe):
    """A finer scan of where the samples fall finds no worse figure than lint's PHASES."""
    fine = RS.resampled_motion(swipe, SK, 30, phases=tuple(i / 40 for i in range(40)))
    coarse = RS.resampled_motion(swipe, SK, 30)
    assert fine[1].value <= coarse[1].value * 1.02
    assert fine[0].value <= coarse[0].value * 1.02


def test_a_score_of_swipes_after_a_windmill_bakes_within_the_limits(tmp_path):
    """The score that found the fault: swipes at rate 1.0 (its 30 fps phases all met)."""
    from sequencer.pipeline import resolve_score, with_bake_checks
    score = tmp_path / "sw2.txt"
    score.write_text("tempo 120\n0:00 windmill\n0:02 swipe x4\n")
    _, lib, plan = resolve_score(score)
    figures: dict = {}
    checked = with_bake_checks(plan, lib, figures)
    motion = [w.message for w in checked.warnings if w.message.startswith("bake check:")
              and ("m/s" in w.message or "skating" in w.message)]
    assert not motion, motion[:5]
    assert figures["accel_m_s2"] <= ACCEL_MAX
    assert figures["skate_ratio"] <= THRESHOLDS["skate_ratio_max"], figures
