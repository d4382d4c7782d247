"""Check 11 of the library linter: the physical rate limits keep every clip physical.

The machine plays a state at rates up to its physical rate limit (``State.rate_cap``:
its ``rate_limit``, default its speed_max), whatever asks for the rate (a request's
``speed``, the beat search of ``sync beats``, skill scaling), and a bridge at a rate
ramping between its ends' rates, each end capped at the bridge's own limit
(``MoveLibrary.bridge_cap``: its ``rate_limit``, default the lower of its ends').
At rate r a joint moves r times as fast and accelerates r^2 times as hard as in the
clip. So, for every state and every bridge with a clip, with the clip's fastest joint
speed v and its largest one-frame acceleration a (both measured by check 9, outside
declared impact frames, a loop across its seam too), and its limit r:

    r   x v  <= joint_speed_max_m_s
    r^2 x a  <= joint_accel_max_m_s2

(the ``[thresholds]`` of assets/lint_bands.toml, the limits every clip and baked timeline
is held to). A violation names the state or bridge (``src->dst``), the figure at its
limit, and the highest limit that passes. The machine clamps to these limits at every
skill (sequencer.fsm.graph), so they hold for a skilled dancer too.

A clip over a limit already at rate 1 is check 9's violation (a clip to fix), not this
check's: it asks nothing of such a limit beyond 1.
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
    """Check 11 on every state and bridge of ``library`` whose clip has measured ``peaks``
    (clip -> (speed peak m/s, acceleration peak m/s^2)); records are named by state, or
    by bridge (``src->dst``)."""
    entries = [(s.name, s.clip, s.rate_cap, s.speed_default, "state", s.rate_limit is None)
               for s in library.states.values()]
    entries += [(b.name, b.clip, library.bridge_cap(b), None, "bridge", b.rate_limit is None)
                for b in library.bridges if b.clip]
    recs: list[Violation] = []
    for name, clip, r, floor, kind, defaulted in entries:
        if clip not in peaks:
            continue                                  # missing clip: the graph check says so
        sp, ac = peaks[clip]
        for peak, figure, limit, unit, what in (
                (sp, r * sp.value, speed_max, "m/s", f"x its fastest joint ({sp.value:.2f} m/s)"),
                (ac, r * r * ac.value, accel_max, "m/s²",
                 f"squared x its largest acceleration ({ac.value:.0f} m/s²)")):
            if r <= 1.0 + 1e-9 or figure <= limit * (1 + 1e-9):
                continue
            recs.append(Violation("speed_max", name, peak.frame, peak.joint, figure, limit, unit,
                                  f"{_said(kind, r, defaulted)} {what} plays the clip {clip!r} "
                                  f"faster than real breaking"
                                  + _hint(sp, ac, floor, kind, defaulted, speed_max, accel_max)))
    return recs


def _said(kind: str, r: float, defaulted: bool) -> str:
    """How the limit was given: 'rate_limit 1.3', 'speed_max 1.3 (no rate_limit)', ..."""
    if not defaulted:
        return f"rate_limit {r:g}"
    return (f"speed_max {r:g} (its rate_limit by default)" if kind == "state" else
            f"the rate limit {r:g} (no rate_limit: the lower of its ends')")


def _hint(sp: Peak, ac: Peak, floor: float | None, kind: str, defaulted: bool,
          speed_max: float, accel_max: float) -> str:
    allowed = highest_rate(sp.value, ac.value, speed_max, accel_max)
    if sp.value > speed_max or ac.value > accel_max:
        allowed = 1.0                                 # check 9's violation; no speeding it up
    field = "speed_max" if kind == "state" and defaulted else "rate_limit"
    if floor is not None and allowed < floor:
        return (f"; the highest {field} that passes ({allowed:.2f}) is below its "
                f"speed_default {floor:g}: slow the clip down")
    if kind == "bridge":
        return f"; declare rate_limit = {allowed:.2f} (the highest that passes) or less"
    return f"; the highest {field} that passes is {allowed:.2f}"
