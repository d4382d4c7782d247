"""The director: the score's camera lines and automatic direction into the plan's shots.

    shots, warnings = direct(score, library, plan)      # -> Plan.shots (core.shots.Shot)

Automatic direction (where the score says nothing about the camera, and from each
``camera auto`` line up to the next camera line) reads the move library's data, not move
names, so moves added to the library are directed too:

    a freeze   (a state of the ``freeze`` group, or a floor one-shot with a held pose)
               -> ``close``, cut on the freeze's lock (its ``hold_frame``)
    footwork   (a state of the ``footwork`` group) -> ``low`` (a low, tight shot)
    power move (any other floor loop: windmill, flare, headspins, ...) -> ``orbit``
    standing   (a standing loop: toprock)           -> ``wide``
    bridges, bail and recover keep the shot they start in.

With a beat grid (``tempo`` or ``music``) a change of shot is moved to the nearest bar
line (from a quarter bar before to half a bar after, never past the next change), and a
long passage cuts between its class's two framings (``AUTO_SHOTS``) every
``VARIATION_BARS`` bars, on the bar. A new power move after another alternates the two
framings (with or without a grid). A freeze's close-up cuts on the lock itself. Of two
shots closer than ``MIN_SHOT_S`` the later is kept, and a shot framed like the one
before is dropped. Everything is a
function of the plan and the score: the same score gives the same shots.
"""
from __future__ import annotations

from sequencer.core.plan import Plan, PlanWarning
from sequencer.core.shots import Shot
from sequencer.score.times import time_to_frame

__all__ = ["direct", "move_class", "AUTO_SHOTS", "VARIATION_BARS", "MIN_SHOT_S"]

# class -> (shot, target) and its variation (a second framing for long passages)
AUTO_SHOTS = {
    "standing": (("wide", "body"), ("front", "body")),
    "footwork": (("low", "body"), ("close", "contact")),
    "power": (("orbit", "body"), ("low", "body")),
    "freeze": (("close", "body"), None),
}
VARIATION_BARS = 4
MIN_SHOT_S = 1.0


def move_class(state) -> str | None:
    """The direction class of a library state (manifest.State), or None (keep the shot)."""
    if state is None or state.from_any or not state.requestable:
        return None
    if state.group == "freeze" or (not state.is_loop and state.posture == "floor"
                                   and state.hold_frame is not None):
        return "freeze"
    if state.group == "footwork":
        return "footwork"
    if state.is_loop:
        return "power" if state.posture == "floor" else "standing"
    return None


def _lock_frame(segs, state) -> int:
    """The plan frame where a freeze locks: where its clip reaches ``hold_frame``."""
    hold = state.hold_frame
    for s in segs:
        if hold is None:
            return s.start_frame
        lo, hi = min(s.clip_start, s.clip_end), max(s.clip_start, s.clip_end)
        if lo - 1e-9 <= hold <= hi + 1e-9:
            if hi - lo < 1e-9:
                return s.start_frame
            u = (hold - s.clip_start) / (s.clip_end - s.clip_start)
            return int(round(s.start_frame + u * s.frames))
    return segs[0].start_frame


def _changes(plan: Plan, library) -> list[tuple[int, str, str, bool]]:
    """(frame, class, state, exact) where the direction class changes; exact: a freeze's
    lock, which is not moved to a bar."""
    out: list[tuple[int, str, str, bool]] = []
    segs = list(plan.segments)
    i = 0
    current = current_state = None
    while i < len(segs):
        s = segs[i]
        j = i + 1
        while j < len(segs) and segs[j].state == s.state and segs[j].kind == s.kind \
                and segs[j].request == s.request:
            j += 1
        state = library.states.get(s.state) if s.kind == "move" else None
        cls = move_class(state)
        if cls is not None and (cls != current or cls == "freeze"
                                or (cls == "power" and s.state != current_state)):
            if cls == "freeze":
                out.append((_lock_frame(segs[i:j], state), cls, s.state, True))
            else:
                out.append((s.start_frame, cls, s.state, False))
            current, current_state = cls, s.state
        i = j
    if not out or out[0][0] > 0:
        first = out[0][1] if out else "standing"
        out.insert(0, (0, "standing" if first == "freeze" else first, "", True))
    return out


def _bar_frames(score, plan: Plan) -> list[int]:
    from sequencer.fsm.beats import grid_for
    grid = grid_for(score)
    if grid is None:
        return []
    frames = sorted({time_to_frame(float(d) - grid.offset, plan.fps) for d in grid.downbeats
                     if float(d) - grid.offset >= -1e-9})
    return [f for f in frames if f < plan.frames]


def _snap(frame: int, bars: list[int], lo: int, hi: int) -> int:
    """The bar line nearest ``frame``, at most a quarter bar before it or half a bar
    after it, and inside (lo, hi)."""
    if len(bars) < 2:
        return frame
    bar = bars[1] - bars[0]
    best = None
    for b in bars:
        if -bar / 4.0 <= b - frame <= bar / 2.0 and lo < b < hi and (best is None or abs(b - frame) < abs(best - frame)):
            best = b
    return frame if best is None else best


def auto_shots(score, library, plan: Plan) -> list[Shot]:
    """Automatic direction over the whole plan (see the module docstring)."""
    fps = float(plan.fps)
    changes = _changes(plan, library)
    bars = _bar_frames(score, plan)
    shots: list[Shot] = []
    prev_cls, toggle = None, 0
    for n, (frame, cls, state, exact) in enumerate(changes):
        nxt = changes[n + 1][0] if n + 1 < len(changes) else plan.frames
        lo = shots[-1].frame if shots else -1
        f = frame if exact or frame == 0 else _snap(frame, bars, lo, nxt)
        main, alt = AUTO_SHOTS[cls]
        toggle = toggle + 1 if cls == prev_cls and alt is not None else 0
        prev_cls = cls
        if toggle % 2:                       # the next power move: the other framing
            main, alt = alt, main
        what = state or "the start"
        why = (f"auto: {cls} ({what})" + ("" if f == frame else ", cut on the bar")
               + (", on the lock" if cls == "freeze" else ""))
        shots.append(Shot(f, main[0], main[1], source="auto", reason=why))
        if alt is not None and len(bars) >= 2:
            step = VARIATION_BARS * (bars[1] - bars[0])
            later = [b for b in bars if f + step <= b < nxt - step // 2]
            flip = 1
            last = f
            for b in later:
                if b - last >= step - 1:
                    kind, target = (alt if flip else main)
                    shots.append(Shot(b, kind, target, source="auto",
                                      reason=f"auto: {cls} ({state}), a new framing every "
                                             f"{VARIATION_BARS} bars"))
                    flip ^= 1
                    last = b
    shots.sort(key=lambda s: s.frame)
    min_gap = int(round(MIN_SHOT_S * fps))
    kept: list[Shot] = []
    for s in shots:
        while kept and s.frame - kept[-1].frame < min_gap and kept[-1].frame != 0:
            kept.pop()
        if kept and (s.frame - kept[-1].frame < min_gap
                     or (s.shot, s.target) == (kept[-1].shot, kept[-1].target)):
            continue                                   # too soon, or the same framing
        kept.append(s)
    return kept


def direct(score, library, plan: Plan) -> tuple[tuple[Shot, ...], tuple[PlanWarning, ...]]:
    """The plan's shots: the score's camera lines where it has them, automatic direction
    elsewhere (see the module docstring); and warnings for camera lines past the plan."""
    auto = auto_shots(score, library, plan)
    warnings: list[PlanWarning] = []
    lines = sorted(getattr(score, "camera", ()), key=lambda c: c.frame)   # stable: file order
    by_frame: dict[int, object] = {}
    for c in lines:
        if c.frame >= plan.frames:
            warnings.append(PlanWarning(f"camera line at {c.time_text} is after the plan's "
                                        f"end (frame {plan.frames}); it shows nothing", c.line))
            continue
        by_frame[c.frame] = c                       # two at one frame: the later line wins
    marks = sorted(by_frame.items())
    spans = [(0, None)] + marks if not marks or marks[0][0] > 0 else marks
    shots: list[Shot] = []
    for n, (f0, c) in enumerate(spans):
        f1 = spans[n + 1][0] if n + 1 < len(spans) else plan.frames
        ease = 0 if c is None else max(0, min(int(round(c.ease_s * float(plan.fps))), f1 - f0))
        transition = "ease" if ease > 0 else "cut"
        if c is not None and c.shot != "auto":
            shots.append(Shot(f0, c.shot, c.target, transition, ease, "score", c.line,
                              f"camera line {c.line}"))
            continue
        live = [s for s in auto if s.frame <= f0]
        start = live[-1] if live else auto[0]
        shots.append(Shot(f0, start.shot, start.target, transition, ease, "auto",
                          None if c is None else c.line,
                          start.reason if c is None else f"camera auto (line {c.line}): "
                          + start.reason.removeprefix("auto: ")))
        shots.extend(s for s in auto if f0 + max(ease, 1) <= s.frame < f1)
    if shots and shots[0].transition == "ease":            # nothing to ease from
        s = shots[0]
        shots[0] = Shot(s.frame, s.shot, s.target, "cut", 0, s.source, s.line, s.reason)
    return tuple(shots), tuple(warnings)
