"""Check 11 of the library linter: a state's highest play rate keeps its clip physical.

The machine may play a state at any rate up to its ``speed_max`` (a request's ``speed``,
the beat search of ``sync beats``): at rate r a joint moves r times as fast and
accelerates r^2 times as hard as in the clip. So, per state, with the clip's fastest
joint speed v and its largest one-frame acceleration a (both measured by check 9,
outside declared impact frames, a loop across its seam too):

    speed_max   x v  <= joint_speed_max_m_s
    speed_max^2 x a  <= joint_accel_max_m_s2

(the ``[thresholds]`` of assets/lint_bands.toml, the limits every clip and baked timeline
is held to). A violation names the state, the figure at speed_max, and the highest
speed_max that passes. The rule is at skill 1: the library's ``[skill]`` table scales
rates by skill**speed_exp, so a dancer above skill 1 may still ask for more; the baked
timeline's speed checks report that (sequencer.checks.timeline).

A state whose clip is over a limit already at rate 1 is check 9's violation (a clip to
fix), not this check's: it asks nothing of such a state's speed_max beyond 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from sequencer.checks.measures import Violation
from sequencer.checks.motion import ACCEL_MAX, SPEED_MAX

__all__ = ["Peak", "highest_rate", "rate_violations"]


@dataclass(frozen=True)
class Peak:
    """A clip's worst figure outside declared impacts: value, joint and frame."""
    value: float
    joint: str | None = None
    frame: int | None = None


def highest_rate(speed: float, accel: float, speed_max: float = SPEED_MAX,
                 accel_max: float = ACCEL_MAX) -> float:
    """The highest play rate at which a clip peaking at ``speed`` m/s and ``accel`` m/s^2
    stays within both limits (inf for a still clip), rounded down to 0.01."""
    hi = math.inf
    if speed > 0:
        hi = min(hi, speed_max / speed)
    if accel > 0:
        hi = min(hi, math.sqrt(accel_max / accel))
    return hi if math.isinf(hi) else math.floor(hi * 100 + 1e-9) / 100


def rate_violations(library, peaks: Mapping[str, tuple[Peak, Peak]],
                    speed_max: float = SPEED_MAX, accel_max: float = ACCEL_MAX,
                    ) -> list[Violation]:
    """Check 11 on every state of ``library`` whose clip has measured ``peaks``
    (clip -> (speed peak m/s, acceleration peak m/s^2)); records are named by state."""
    recs: list[Violation] = []
    for state in library.states.values():
        if state.clip not in peaks:
            continue                                  # missing clip: the graph check says so
        sp, ac = peaks[state.clip]
        r = float(state.speed_max)
        allowed = highest_rate(sp.value, ac.value, speed_max, accel_max)
        if sp.value > speed_max or ac.value > accel_max:
            allowed = 1.0                             # check 9's violation; no speeding it up
        hint = (f"; the highest speed_max that passes is {allowed:.2f}"
                if allowed >= state.speed_default else
                f"; the highest speed_max that passes ({allowed:.2f}) is below its "
                f"speed_default {state.speed_default:g}: slow the clip down")
        for peak, figure, limit, unit, what in (
                (sp, r * sp.value, speed_max, "m/s", f"x its fastest joint ({sp.value:.2f} m/s)"),
                (ac, r * r * ac.value, accel_max, "m/s²",
                 f"squared x its largest acceleration ({ac.value:.0f} m/s²)")):
            if r <= 1.0 + 1e-9 or figure <= limit * (1 + 1e-9):
                continue
            recs.append(Violation("speed_max", state.name, peak.frame, peak.joint, figure, limit,
                                  unit, f"speed_max {r:g} {what} plays the clip {state.clip!r} "
                                  f"faster than real breaking{hint}"))
    return recs
