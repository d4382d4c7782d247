"""Accents on the beat: ``on beat`` requests (or every request under ``sync beats``) start
and play so that their accents land on the score's beat grid.

"Arrive on time" becomes "hit the beat". A move's accents are data
(``assets/accents.toml``: a step, a freeze's lock, a windmill's cycle start, a headspin
push; clip frames). The machine resolves the score once as written; then, request by
request in time order, every start frame within a beat of where that plan started it
(``_window``; only up to a beat later when it was late, since the routes cannot start it
sooner) is tried, each with the play rate ``sequencer.music.accents.fit_frames`` gives from there
(from the default less ``RETIME_TOLERANCE`` up to the state's highest speed; a ``speed``
the score gives is kept). The machine resolves each candidate (it runs in milliseconds,
so the routes, the retiming and the limits are all applied exactly instead of being
modelled) and the candidate whose whole plan lands the most accents within a frame of a
beat (then the least total error) is kept. Two sweeps (``SWEEPS``). A candidate that
starts any request more than a beat after its asked time (or after where the plan as
written started it, when its route alone makes it later), or not at all, is not kept
(``_bounds``): slowing a move to its beat never holds the next one back. The final plan
counts lateness from the score's time (``Req.asked``); on the beat, up to a beat of it is
no lateness (``Req.slack``).
After a one-shot (which cannot wait) a move begins where the one-shot ends, whatever
frame the search gives it: its rate is then fitted again from where it began. So a move
with no accents is moved too (at its own speed): where it begins decides where the next
lands.

While an on-beat loop plays, a departure's retime goes into its tail only
(sequencer.fsm.step), so the accents before it stay where the fit put them.

The result is measured, never assumed: each accent's landing time is read back from the
final plan's segments (start frame, clip frames, rate), and its error is the distance to
the nearest beat. ``Plan.accents`` holds one record per accent; a request whose accents
miss by more than ``MISS_TOLERANCE_FRAMES`` gets a warning saying by how much.
"""
from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from sequencer.core.errors import AssetError, SequencerError
from sequencer.core.files import read_toml
from sequencer.core.plan import Plan, PlanWarning
from sequencer.core.skeleton import ASSETS_DIR
from sequencer.fsm.graph import Graph
from sequencer.fsm.step import RETIME_TOLERANCE
from sequencer.music.accents import fit_frames
from sequencer.music.grid import BeatGrid

__all__ = ["ACCENTS_PATH", "MISS_TOLERANCE_FRAMES", "SWEEPS", "load_accents", "grid_for",
           "sync_to_beats", "measure_accents"]

ACCENTS_PATH = ASSETS_DIR / "accents.toml"
MISS_TOLERANCE_FRAMES = 1.0
SWEEPS = 2
WINDOW_BEATS = 1.0


@lru_cache(maxsize=8)
def _load(path: str, mtime_ns: int) -> dict[str, tuple[int, ...]]:
    data = read_toml(path, "accent table")
    out = {}
    for state, entry in data.items():
        frames = entry.get("accents") if isinstance(entry, dict) else None
        if not isinstance(frames, list) or not all(isinstance(f, int) and not isinstance(f, bool)
                                                   for f in frames):
            raise AssetError(f"{path}: [{state}] accents must be a list of whole clip frames")
        if sorted(set(frames)) != frames or any(f < 0 for f in frames):
            raise AssetError(f"{path}: [{state}] accents must be increasing, unique and >= 0")
        out[state] = tuple(frames)
    return out


def load_accents(library, path: str | Path = ACCENTS_PATH) -> dict[str, tuple[int, ...]]:
    """state -> accent clip frames, for the library's states (others are ignored: a user
    library's moves have none unless the table names them). A frame past the state's
    clip is an AssetError naming the file."""
    path = Path(path)
    if not path.exists():
        return {}
    table = _load(str(path), path.stat().st_mtime_ns)
    out = {}
    for state, frames in table.items():
        st = library.states.get(state)
        if st is None:
            continue
        if frames and frames[-1] >= st.frames + (0 if st.kind == "loop" else 1):
            raise AssetError(f"{path}: [{state}] accent frame {frames[-1]} is past the clip "
                             f"({st.frames} frames)")
        out[state] = frames
    return out


def grid_for(score) -> BeatGrid | None:
    """The grid accents aim at: the score's (music), else its constant ``tempo``."""
    if score.grid is not None:
        return score.grid
    if score.tempo_bpm is None:
        return None
    end = score.end_s if score.end_s is not None else max(r.time_s for r in score.requests) + 60
    return BeatGrid.from_tempo(score.tempo_bpm, score.tempo_offset, duration=end + 30)


def _mean_rate(rate) -> float:
    return 0.5 * (rate[0] + rate[1]) if isinstance(rate, tuple) else float(rate)


def _segments(plan: Plan, index: int, state: str):
    return [s for s in plan.segments
            if s.request == index and s.state == state and s.kind == "move"]


def _offsets(st, accents, segs) -> list[float]:
    """Accent clip frames counted from the request's first clip frame (loops: every cycle
    the request plays)."""
    entry = segs[0].clip_start
    if st.kind != "loop":
        return [a - entry for a in accents if a >= entry - 1e-9]
    span = sum(s.clip_end - s.clip_start for s in segs)
    cyc = st.frames
    out = sorted({round((a - entry) % cyc + k * cyc, 9) for a in accents
                  for k in range(int(span // cyc) + 2)})
    inside = [o for o in out if o < span - 1e-9]
    return inside or out[:1]


def _window(graph: Graph, grid: BeatGrid, target: str, first, fps: int) -> tuple[int, int]:
    """The start frames a request may take: within a beat of where the unsynced plan
    started it; only up to a beat later when it was late there (the routes cannot start it
    sooner); only that frame when it continues a state already playing from frame 0."""
    centre = first.start_frame
    period = 60.0 / grid.local_tempo(centre / fps + grid.offset)
    w = max(1, int(round(WINDOW_BEATS * period * fps)))
    if centre == 0 and target == graph.library.entry:
        return 0, 0                      # the dancer begins in it: its phase is fixed
    if (first.late_frames or 0) > 0:
        return centre, centre + w        # (``_bounds``: no later than a beat past it)
    return max(0, centre - w), centre + w


def _speed_for(graph: Graph, grid: BeatGrid, plan: Plan, req, original, target, accents,
               start: int) -> float | None:
    """The play rate that best lands the request's accents from ``start`` (its entry
    phase and length as the plan plays it now); None when it cannot say."""
    if original.speed is not None:
        return None                      # the score set the speed: keep it
    segs = _segments(plan, req.index, target)
    if not segs:
        return None
    st = graph.library.states[target]
    offs = _offsets(st, accents, segs)
    if not offs:
        return None
    fps = plan.fps
    lo = max(graph.default_rate(target) * (1 - RETIME_TOLERANCE), 1e-3)
    hi = graph.max_rate(target)
    period = 60.0 / grid.local_tempo(start / fps + grid.offset)
    beats = grid.beats_between(start / fps - 2 * period,
                               start / fps + offs[-1] / (st.fps * lo) + 2 * period)
    if len(beats) < 2:
        return None
    return round(float(fit_frames(offs, st.fps, beats, start, start, fps, (lo, hi)).speed), 6)


def sync_to_beats(score, library, reqs, run, plan: Plan, graph: Graph | None = None) -> Plan:
    """The plan with its ``on beat`` requests moved onto the beat (see the module
    docstring). ``reqs`` are the machine's requests (score order); ``run(reqs)`` resolves
    them; ``plan`` is ``run(reqs)``'s result; ``graph``: the one ``run`` routes on (its
    route memo is shared; default: a new one for the score's skill and the plan's fps).

    Search: request by request in time order, every start frame of its window
    (``_window``), each with the rate ``fit_frames`` gives from there; the machine
    resolves each candidate and the one whose whole plan hits the most beats (then the
    least total error) is kept, among those that start no request later than its bound
    (``_bounds``: a beat after its asked time, or after the unsynced plan's start when the
    routes make it later). Two sweeps. The machine runs in milliseconds, so the search is
    exact about routes, retiming and limits instead of modelling them."""
    grid = grid_for(score)
    on = {r.index for r in score.requests if r.on_beat or score.sync_beats}
    if grid is None or not on:
        return plan
    table = load_accents(library)
    if graph is None:
        graph = Graph(library, score.skill, plan.fps)
    originals = {r.index: r for r in reqs}
    explicit = {r.index for r in score.requests if r.on_beat}
    beat_frames = 60.0 / grid.tempo * plan.fps
    unsynced = plan.requests
    # lateness is counted from the score's time; on the beat, up to a beat is no lateness
    reqs = [replace(r, asked=r.frame, slack=int(beat_frames), late_why=_late_why(u, plan.fps))
            if r.index in on else r for r, u in zip(reqs, unsynced)]
    bounds = _bounds(reqs, unsynced, beat_frames)
    order = sorted(range(len(reqs)), key=lambda i: (reqs[i].frame, reqs[i].index))

    def scored(rs):
        p = run(rs)
        if any(r.index in bounds and (r.start_frame is None or r.start_frame > bounds[r.index])
               for r in p.requests):
            return None, p               # it holds a request back: not a candidate
        return _score(measure_accents(p, library, rs, on, table, grid)[0]), p

    best_key, plan = scored(reqs)
    best_key = best_key or (-math.inf,)      # (the plan as written is always within bounds)
    for _ in range(SWEEPS):
        improved = False
        for pos in order:
            req = reqs[pos]
            target = library.resolve_name(req.move)
            if req.index not in on or unsynced[pos].start_frame is None:
                continue                 # (one without accents still moves: what follows it
                #                          lands where it ends, after a one-shot)
            lo, hi = _window(graph, grid, target, unsynced[pos], plan.fps)
            refitted: set[int] = set()
            for frame in range(lo, hi + 1):
                fit_at = frame
                while fit_at is not None:
                    speed = _speed_for(graph, grid, plan, req, originals[req.index], target,
                                       table.get(target, ()), fit_at)
                    trial = list(reqs)
                    trial[pos] = replace(req, frame=frame,
                                         speed=req.speed if speed is None else speed)
                    try:
                        key, p = scored(trial)
                    except SequencerError:
                        break                # that start cannot be routed: not a candidate
                    if key is not None and key > best_key:
                        best_key, plan, reqs, improved = key, p, trial, True
                    # the move began elsewhere (after a one-shot, which cannot wait): fit
                    # the rate to where it began, once per such start
                    began = p.requests[pos].start_frame
                    fit_at = None
                    if began is not None and began != frame and began not in refitted \
                            and speed is not None and fit_at != began:
                        refitted.add(began)
                        fit_at = began
        if not improved:
            break
    records, warnings = measure_accents(plan, library, reqs, on, table, grid, explicit)
    return replace(plan, accents=tuple(records), warnings=tuple(plan.warnings) + tuple(warnings))


def _late_why(first, fps) -> str:
    """What an on-beat request's lateness warning says: the beat search starts it at most a
    beat after its time, or after where the routes alone start it (``_bounds``), so past a
    beat it is late because of its route, as the unsynced plan was."""
    late = first.late_frames or 0
    why = "more than the beat it may wait on the beat"
    return f"{why}: its route alone starts it {late / fps:.2f} s late" if late > 0 else why


def _bounds(reqs, unsynced, beat_frames: float) -> dict[int, float]:
    """request index -> the latest frame the beat search may start it at: a beat after
    the score's time, or after where the unsynced plan started it when that is later (the
    routes cannot start it sooner). A candidate that starts any request later (an earlier
    move slowed to its beat pushing it back), or not at all, is not kept."""
    out = {}
    for req, first in zip(reqs, unsynced):
        if first.start_frame is not None:
            out[req.index] = max(req.asked_frame, first.start_frame) + beat_frames + 1e-9
    return out


def _score(records) -> tuple:
    """How well a plan hits the beat: accents within a frame, then least total error."""
    err = [abs(r["error_frames"]) for r in records]
    return (sum(e <= MISS_TOLERANCE_FRAMES for e in err), -round(sum(err), 6))


def measure_accents(plan: Plan, library, reqs, on, table, grid: BeatGrid, explicit=()):
    """(records, warnings): each accent of each on-beat request as the plan plays it."""
    fps = plan.fps
    records, warnings = [], []
    beats = _Beats(grid, plan.frames / fps)
    for req in reqs:
        if req.index not in on:
            continue
        target = library.resolve_name(req.move)
        accents = table.get(target)
        if not accents:
            if req.index in explicit:
                warnings.append(PlanWarning(f"{target} declares no accents "
                                            "(assets/accents.toml): 'on beat' cannot place it",
                                            req.line))
            continue
        st = library.states[target]
        worst = 0.0
        for frame, clip_frame in _landings(st, accents, _segments(plan, req.index, target), fps):
            t = frame / fps
            beat = beats.nearest(t)
            if beat is None:
                continue
            err = t - beat
            worst = max(worst, abs(err) * fps)
            records.append({"request": req.index, "line": req.line, "state": target,
                            "accent_frame": clip_frame, "frame": round(frame, 3),
                            "accent_s": round(t, 6), "beat_s": round(beat, 6),
                            "error_s": round(err, 6), "error_frames": round(err * fps, 3)})
        if worst > MISS_TOLERANCE_FRAMES:
            warnings.append(PlanWarning(f"{target}: accents miss the beat by up to "
                                        f"{worst:.1f} frames ({worst / fps * 1000:.0f} ms)",
                                        req.line))
    return records, warnings


class _Beats:
    """The grid's beats over a plan (and NEAR_S either side), once: ``nearest(t)`` is
    the beat nearest score time t among those within NEAR_S of it (the earlier on a
    tie), or None. The same answer as ``grid.beats_between(t - NEAR_S, t + NEAR_S)`` and
    an argmin, per accent, which was most of the beat search's own time (the search
    measures every candidate plan): the beats come from the same ``time_at`` of the
    same whole beat positions, so they are the same numbers."""

    NEAR_S = 4.0

    def __init__(self, grid: BeatGrid, end_s: float):
        self.grid = grid
        self.lo, self.hi = -2 * self.NEAR_S, end_s + 2 * self.NEAR_S
        self.b = grid.beats_between(self.lo, self.hi)

    def nearest(self, t: float) -> float | None:
        b = self.b
        if not (self.lo + self.NEAR_S <= t <= self.hi - self.NEAR_S) or len(b) == 0:
            near = self.grid.beats_between(t - self.NEAR_S, t + self.NEAR_S)   # off the plan
            return float(near[int(np.argmin(np.abs(near - t)))]) if len(near) else None
        i = int(np.searchsorted(b, t))
        cands = [b[j] for j in (i - 1, i) if 0 <= j < len(b)
                 and abs(b[j] - t) <= self.NEAR_S]
        if not cands:
            return None
        return float(min(cands, key=lambda x: abs(x - t)))


def _landings(st, accents, segs, fps):
    """(score frame, clip frame) of each accent the segments play (fractional frames)."""
    out, seen = [], set()
    for s in segs:
        rate = _mean_rate(s.play_rate)
        cs, ce = s.clip_start, s.clip_end
        if rate <= 0 or ce <= cs:
            continue
        per_frame = st.fps * rate / fps          # clip frames per score frame
        if st.kind == "loop":
            k0 = math.floor(cs / st.frames) - 1
            k1 = math.ceil(ce / st.frames) + 1
            cands = [a + k * st.frames for k in range(k0, k1 + 1) for a in accents]
            hits = [c for c in cands if cs - 1e-9 <= c < ce - 1e-9]
        else:
            hits = [a for a in accents if cs - 1e-9 <= a <= ce + 1e-9 and a not in seen]
            seen.update(hits)
        for c in sorted(hits):
            out.append((s.start_frame + (c - cs) / per_frame, int(round(c % st.frames))
                        if st.kind == "loop" else int(c)))
    return out
