"""Checks 9 and 11 at the rate a score plays a clip: its motion resampled at the library's fps.

A clip whose fps differs from the library's (the built-in ``swipe``: 25 fps in a 30 fps
library) is never shown at its own frames. The baker samples it at the library's fps by
slerp between its frames (``sequencer.core.clip.Clip.sample``), so a joint's path is read
between clip frames, and a velocity change inside one clip frame shows as a larger
one-frame acceleration: a kink where the velocity changes by dv reads dv x fps, so a
25 fps clip that passes at 25 fps can read 30/25 = 1.2 times its figure at 30 fps. The
linter judges what a score will show: for such a clip it also measures the clip resampled
at the library's fps, by the baker's own sampler, over a few phases (where the first
sample falls in a step: ``PHASES``), with the same limits and the same declared impact
exemptions (a sample within one clip frame of an impact frame is exempt), and keeps the
worse figure of the two readings for checks 9 and 11 (the row's speed and acceleration,
its peaks). A record names the fps and the phase; its frame is the clip frame nearest the
sample. Rates other than 1 are check 11's r and r^2 scaling of these peaks.

Its own module (one concept): the resampling, its phases and the merge of the two
readings; checks.motion keeps the measurement kernels (used here unchanged).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sequencer.checks import motion as MO
from sequencer.checks.measures import Violation
from sequencer.checks.rates import Peak
from sequencer.core.kinematics import forward_kinematics

__all__ = ["PHASES", "ResampledPeak", "sample_times", "resampled_motion", "resampled_checks"]

PHASES = tuple(i / 10 for i in range(10))  # where the first sample falls, in steps at the play fps


@dataclass(frozen=True)
class ResampledPeak(Peak):
    """A peak read on the clip resampled at ``fps`` (``phase`` of a step), not its own."""
    fps: float = 0.0
    phase: float = 0.0


def sample_times(clip, fps: float, phase: float) -> np.ndarray:
    """Fractional clip frames a score samples at ``fps`` starting ``phase`` of a step in:
    a loop's whole cycle and two steps past it (its seam is judged like any frame), a
    one-shot up to its last frame (the baker holds it there)."""
    step = float(clip.fps) / float(fps)
    F = clip.num_frames
    end = F + 2 * step if clip.loop else F - 1
    n = int(np.floor((end - phase * step) / step + 1e-9)) + 1
    return (phase + np.arange(max(n, 0), dtype=np.float64)) * step


def resampled_motion(clip, skeleton, fps: float, exemptions: MO.Exemptions | None = None,
                     phases=PHASES) -> tuple[ResampledPeak, ResampledPeak, list[Violation]]:
    """(speed peak, acceleration peak, records) of ``clip`` played at ``fps``, the worst
    over ``phases``, outside declared impacts; records are check 9's ("joint.speed",
    "joint.accel"), one per joint and clip frame (the worst phase), naming the fps."""
    ex = exemptions or MO.Exemptions()
    F = clip.num_frames
    best = {"v": ResampledPeak(0.0, fps=fps), "a": ResampledPeak(0.0, fps=fps)}
    recs: dict[tuple, Violation] = {}
    for ph in phases:
        t = sample_times(clip, fps, ph)
        if len(t) < 3:
            continue
        r, tr = clip.sample(t)
        pos, _ = forward_kinematics(skeleton, r, tr)
        frames = np.rint(t).astype(np.int64) % F
        imp = _near_impact(t, ex, F, clip.loop)
        rd = MO.read_motion(pos, fps, frames, imp, skeleton.names, clip.name)
        for key, (value, joint, frame) in (("v", rd.speed_peak), ("a", rd.accel_peak)):
            if value > best[key].value:
                best[key] = ResampledPeak(value, joint, frame, fps, ph)
        for rec in rd.records:
            key = (rec.check, rec.joint, rec.frame)
            if key not in recs or rec.figure > recs[key].figure:
                recs[key] = replace(rec, message=f"{rec.message} (played at {fps:g} fps: the "
                                    f"{clip.fps:g} fps clip resampled as a score samples it, "
                                    f"phase {ph:g})")
    return best["v"], best["a"], sorted(recs.values(), key=lambda r: (r.check, r.joint, r.frame))


def _near_impact(t: np.ndarray, ex: MO.Exemptions, F: int, loop: bool) -> np.ndarray:
    """(T,) bool: samples less than one clip frame from a declared impact frame (a loop's
    frames repeat every cycle)."""
    if not ex.impact:
        return np.zeros(len(t), bool)
    d = t[:, None] - np.asarray(sorted(ex.impact), float)[None, :]
    if loop:
        d = (d + F / 2) % F - F / 2
    return (np.abs(d) < 1.0).any(axis=1)


def resampled_checks(clip, skeleton, row, fps: float | None,
                     exemptions: MO.Exemptions | None = None) -> list[Violation]:
    """For a clip whose fps is not ``fps`` (the library's): check 9 on it resampled at
    ``fps``; the row's speed, acceleration and peaks (check 11's input) become the worse
    of the two readings."""
    if fps is None or abs(float(clip.fps) - float(fps)) < 1e-9:
        return []
    sp, ac, recs = resampled_motion(clip, skeleton, fps, exemptions)
    row.speed_m_s = max(row.speed_m_s, sp.value)
    row.accel_m_s2 = max(row.accel_m_s2, ac.value)
    if row.speed_peak is None or sp.value > row.speed_peak.value:
        row.speed_peak = sp
    if row.accel_peak is None or ac.value > row.accel_peak.value:
        row.accel_peak = ac
    return recs
