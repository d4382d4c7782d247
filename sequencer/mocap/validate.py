"""Validation on arrival: every import is measured, and refused or warned about when the
take, or what the retarget made of it, is implausible.

Each check gives a ``Measure`` (its figure, the limit, and a verdict: ok, warn or refuse).
The CLI prints every figure; any refusal is an AssetError (exit status 2) that says what
was measured and what to try. The checks, in metres and seconds:

==========  ==========================================================================
check       measured on / refused or warned when
==========  ==========================================================================
up          the up axis used against what the rest pose (when anatomical) and the motion
            (feet -> hips -> head over the take) say: a forced ``--up`` both contradict
            is refused; any disagreement over UP_WARN_DEG (60 deg) is warned about
height      standing height (legs x our height / our leg, in metres through the unit):
            outside HEIGHT_RANGE_M (1.2-2.2 m) is refused (try ``--scale``)
finite      NaN or infinite values in the result: refused; source joints sitting on
            their parent on every frame where we need a bone direction: warned
motion      the source's joints over the take: none moving more than FROZEN_M (1 cm)
            from its first position is refused (a frozen take); a source that moves
            while the retargeted body does not is refused (a wrong map: try ``--map``)
bones       every source bone below the body root: its length over the take varies by
            more than BONE_WARN (5 %, at least 1 cm): warned; more than BONE_REFUSE
            (25 %, at least 5 cm): refused (position channels that stretch the skeleton)
floor       the source's lowest point over the take (5th percentile of the per-frame
            lowest joint, along up, metres from the file's floor at 0): more than
            FLOOR_WARN_M (10 cm) off is warned (the take is moved onto our floor); after
            grounding, the retargeted body's lowest joint is more than FLOAT_REFUSE_M
            (25 cm) above the floor on the median frame: refused (try ``--up``)
speed       the linter's joint speed and acceleration limits (sequencer.checks.motion:
            12 m/s and 270 m/s^2, per second, on the retargeted clip): more than
            SPEED_REFUSE_FRACTION (5 %) of the frames failing is refused, fewer warned
==========  ==========================================================================
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sequencer.checks.motion import ACCEL_MAX, SPEED_MAX, joint_accel, joint_speed
from sequencer.core.skeleton import is_ancestor
from sequencer.mocap.bodyframe import HEIGHT_RANGE_M

__all__ = ["Measure", "measure_up", "measure_source", "measure_result", "refusal", "FROZEN_M", "BONE_WARN",
           "BONE_REFUSE", "FLOOR_WARN_M", "FLOAT_REFUSE_M", "SPEED_REFUSE_FRACTION"]

FROZEN_M = 0.01
BONE_WARN = 0.05
BONE_REFUSE = 0.25
FLOOR_WARN_M = 0.10
FLOAT_REFUSE_M = 0.25
SPEED_REFUSE_FRACTION = 0.05
UP_WARN_DEG = 60.0


@dataclass(frozen=True)
class Measure:
    """One check's figure. verdict: "ok" | "warn" | "refuse"; hint: what to try."""
    check: str
    text: str
    verdict: str = "ok"
    hint: str = ""

    def line(self) -> str:
        tag = {"ok": "ok", "warn": "WARN", "refuse": "REFUSED"}[self.verdict]
        return f"  {self.check:<7} {tag:<8} {self.text}"


def _angle(a, b) -> float:
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b), -1.0, 1.0))))


def _label(v) -> str:
    k = int(np.argmax(np.abs(v)))
    if abs(abs(v[k]) - 1) < 1e-9:
        return ("+" if v[k] > 0 else "-") + "XYZ"[k]
    return "(" + ", ".join(f"{x:+.2f}" for x in v) + ")"


def measure_up(used, forced: bool, rest_up, motion_up) -> Measure:
    """Does the evidence agree with the up axis used? (source axes, unit vectors or None)

    A forced ``--up`` that contradicts an anatomical rest pose *and* the motion (both of
    which agree with each other) is refused; any other disagreement of more than UP_WARN_DEG
    is warned about (floor work lies along the floor for long stretches, so the motion
    alone never refuses)."""
    said = []
    if rest_up is not None:
        said.append(("the rest pose", rest_up))
    if motion_up is not None:
        said.append(("the motion (feet -> hips -> head)", motion_up))
    off = [(w, v) for w, v in said if _angle(used, v) > UP_WARN_DEG]
    if not off:
        return Measure("up", f"up {_label(used)} agrees with "
                       + (" and ".join(w for w, _ in said) if said else "nothing measurable"))
    text = f"up {_label(used)}{' (given)' if forced else ''} disagrees with " + "; ".join(
        f"{w}, which gives {_label(v)} ({_angle(used, v):.0f} deg off)" for w, v in off)
    if forced and rest_up is not None and motion_up is not None and len(off) == 2 \
            and _angle(rest_up, motion_up) <= UP_WARN_DEG:
        return Measure("up", text, "refuse", f"--up {_label(rest_up)} (or leave --up out)")
    return Measure("up", text, "warn", "--up")


def _height(height_m: float, unit: str, given: bool) -> Measure:
    lo, hi = HEIGHT_RANGE_M
    if not np.isfinite(height_m) or not lo <= height_m <= hi:
        how = "with --scale" if given else "in every unit tried (m, cm, mm, inch, CMU)"
        return Measure("height", f"standing height {height_m:.2f} m {how} is outside "
                       f"{lo:g}-{hi:g} m", "refuse", "--scale METRES_PER_UNIT (0.01 for cm)")
    return Measure("height", f"standing height {height_m:.2f} m (unit: {unit})")


def measure_source(pos_m: np.ndarray, names, parents, body_root: int,
                   height_m: float, unit: str, unit_given: bool) -> list[Measure]:
    """Checks on the source take: ``pos_m`` (F, J, 3) its world positions in metres, in our
    axes (up is +Y after the body frame), ``body_root`` the mapped root joint."""
    out = [_height(height_m, unit, unit_given)]
    move = float(np.linalg.norm(pos_m - pos_m[:1], axis=-1).max()) if len(pos_m) else 0.0
    if move <= FROZEN_M:
        out.append(Measure("motion", f"no source joint moves more than {move * 100:.2f} cm over "
                           f"{len(pos_m)} frames: a frozen take", "refuse",
                           "check the file; a take must move"))
    else:
        out.append(Measure("motion", f"source joints move up to {move:.2f} m"))
    out.append(_bones(pos_m, names, parents, body_root))
    low = float(np.percentile(pos_m[..., 1].min(axis=1), 5))
    if abs(low) > FLOOR_WARN_M:
        out.append(Measure("floor", f"the take's lowest point is {low:+.2f} m from its floor "
                           "(y = 0); moved onto ours", "warn", "--up if the body lies down"))
    else:
        out.append(Measure("floor", f"the take's lowest point is {low:+.3f} m from its floor"))
    return out


def _bones(pos_m, names, parents, body_root: int) -> Measure:
    """Bone lengths below the body root, constant over the take?"""
    below = [j for j in range(len(parents)) if is_ancestor(parents, body_root, j)]
    worst, worst_j, worst_spread, worst_len = 0.0, None, 0.0, 0.0
    for j in below:
        p = int(parents[j])
        d = np.linalg.norm(pos_m[:, j] - pos_m[:, p], axis=-1)
        med = float(np.median(d))
        spread = float(d.max() - d.min())
        rel = spread / med if med > 1e-6 else (np.inf if spread > 1e-6 else 0.0)
        if spread > 0.01 and rel > worst:
            worst, worst_j, worst_spread, worst_len = rel, j, spread, med
    if worst_j is None or worst <= BONE_WARN:
        return Measure("bones", "bone lengths constant over the take (within 1 cm or 5 %)")
    text = (f"bone {names[int(parents[worst_j])]} -> {names[worst_j]} changes length by {worst_spread * 100:.1f} cm "
            f"({worst * 100:.0f} % of {worst_len * 100:.1f} cm) over the take")
    if worst > BONE_REFUSE and worst_spread > 0.05:
        return Measure("bones", text + ": not a rigid skeleton", "refuse",
                       "export the take without stretch (position channels on the joints)")
    return Measure("bones", text, "warn")


def measure_result(pos: np.ndarray, fps: float, source_moves: bool, grounded: bool,
                   degenerate: list[str]) -> list[Measure]:
    """Checks on the retargeted clip: ``pos`` (F, J, 3) our joints' world positions, metres."""
    out = []
    if not np.isfinite(pos).all():
        bad = int(np.argwhere(~np.isfinite(pos).all(axis=(1, 2)))[0, 0])
        return [Measure("finite", f"NaN or infinite joint positions from frame {bad}", "refuse",
                        "--map (a joint mapped onto a degenerate source joint)")]
    if degenerate:
        out.append(Measure("finite", "source joints on top of their mapped parent (no bone "
                           "direction; kept at rest): " + ", ".join(degenerate), "warn"))
    else:
        out.append(Measure("finite", "every joint finite; every mapped bone measurable"))
    move = float(np.linalg.norm(pos - pos[:1], axis=-1).max())
    if source_moves and move <= FROZEN_M:
        out.append(Measure("motion", f"the source moves but the retargeted body moves at most "
                           f"{move * 100:.2f} cm", "refuse", "--map (the body root and limbs)"))
    if grounded:
        low = pos[..., 1].min(axis=1)
        med = float(np.median(low))
        if med > FLOAT_REFUSE_M:
            out.append(Measure("floor", f"after grounding, the lowest joint is {med:.2f} m above "
                               "the floor on the median frame: the body floats", "refuse",
                               "--up (the take's up axis), --map"))
        else:
            out.append(Measure("floor", f"after grounding, the lowest joint is {med * 100:.1f} cm "
                               "above the floor on the median frame"))
    out.append(_speed(pos, fps))
    return out


def _speed(pos, fps: float) -> Measure:
    F = len(pos)
    if F < 3:
        return Measure("speed", f"{F} frames: too short to measure speed")
    v = joint_speed(pos, fps).max(axis=1)          # (F-1,) into frame k+1
    a = joint_accel(pos, fps).max(axis=1)          # (F-2,) at frame k+1
    bad = np.zeros(F, dtype=bool)
    bad[1:] |= v > SPEED_MAX
    bad[1:-1] |= a > ACCEL_MAX
    frac = float(bad.mean())
    text = (f"fastest joint {v.max():.1f} m/s (limit {SPEED_MAX:g}), largest acceleration "
            f"{a.max():.0f} m/s^2 (limit {ACCEL_MAX:g}): {int(bad.sum())} of {F} frames "
            f"({frac * 100:.1f} %) over")
    if frac > SPEED_REFUSE_FRACTION:
        return Measure("speed", text + f", more than {SPEED_REFUSE_FRACTION * 100:g} %", "refuse",
                       "--scale (units), --up, --map (a swapped limb jumps)")
    return Measure("speed", text, "warn" if bad.any() else "ok")


def refusal(path, measures: list[Measure]) -> str | None:
    """The refusal message for the measures, or None when none refuses."""
    bad = [m for m in measures if m.verdict == "refuse"]
    if not bad:
        return None
    hints = []
    for m in bad:
        if m.hint and m.hint not in hints:
            hints.append(m.hint)
    lines = [f"{path}: import refused: the take, as retargeted, is implausible"]
    lines += [m.line() for m in measures]
    lines.append("try: " + "; ".join(hints))
    return "\n".join(lines)
