"""The driver: ``resolve(score, library) -> Plan``.

It builds the graph at the score's skill and fps, validates the requests, then runs the
pure ``step`` from the entry state until the plan is complete, collecting what each step
commits; at the end it cuts the plan at the score's ``end`` and reports, per request,
when it started and how late.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Sequence

from sequencer.core.errors import LimitError, ScoreError
from sequencer.core.plan import Plan, PlanWarning, RequestResult, Segment
from sequencer.core.rate import as_fps
from sequencer.fsm.graph import Graph
from sequencer.fsm.limits import apply_min_skill, check_skill
from sequencer.fsm.playback import Machine, Playback, StepResult, diagnostic, trace_entry
from sequencer.fsm.requests import Req, requests_from_score
from sequencer.fsm.step import begin_request, step
from sequencer.fsm.validate import validate
from sequencer.library.manifest import MoveLibrary
from sequencer.score.model import Score

__all__ = ["resolve", "resolve_requests"]


def resolve(score: Score, library: MoveLibrary, *, react: bool = False) -> Plan:
    """Resolve a parsed Score into a Plan (arrive mode, or react mode with ``react``).
    Raises UnknownMoveError / UnreachableMoveError with diagnostics at the request.

    ``on beat`` requests (all of them under ``sync beats``) are then moved so that their
    accents land on the beat grid (sequencer.fsm.beats); the plan carries the score's
    music (``Plan.music``) for the renderers, and the camera's shots (``Plan.shots``: the
    score's camera lines and automatic direction, sequencer.fsm.direct)."""
    # one graph for every run, so the beat search's hundreds of resolves share its routes
    graph = Graph(library, score.skill, as_fps(score.fps or library.fps))

    def run(reqs):
        return resolve_requests(reqs, library, fps=score.fps, skill=score.skill,
                                end_frame=score.end_frame, react=react, path=score.path,
                                title=score.title, graph=graph)

    reqs = requests_from_score(score)
    plan = run(reqs)
    if score.sync_beats or any(r.on_beat for r in score.requests):
        from sequencer.fsm.beats import grid_for, sync_to_beats
        plan = sync_to_beats(score, library, reqs, run, plan, graph)
        grid = grid_for(score)
        music = score.music_json() or {"path": None, "offset": 0.0, "tempo": grid.tempo,
                                       "tempo_auto": False, "sync_beats": score.sync_beats,
                                       "grid": grid.to_json()}
    else:
        music = score.music_json()
    plan = plan if music is None else replace(plan, music=music)
    from sequencer.fsm.direct import direct       # the camera's shots (core.shots)
    shots, warnings = direct(score, library, plan)
    plan = replace(plan, shots=shots, warnings=tuple(plan.warnings) + warnings)
    from sequencer.fsm.overlays import attach_overlays   # layers and looks (with, layer, look)
    return attach_overlays(score, library, plan)


class _Collected:
    """What the steps committed, in order."""

    def __init__(self):
        self.segments: list[Segment] = []
        self.starts: dict[int, int] = {}
        self.warnings: list[PlanWarning] = []
        self.fatigue: list[dict] = []
        self.trace: list[dict] = []

    def take(self, result: StepResult) -> Playback:
        self.segments.extend(result.segments)
        for position, frame in result.starts:
            self.starts[position] = frame
        self.warnings.extend(result.warnings)
        self.fatigue.extend(result.fatigue)
        if result.trace is not None:
            self.trace.append(result.trace)
        return result.playback


def resolve_requests(requests: Sequence[Req], library: MoveLibrary, *, fps: int | None = None,
                     skill: float = 1.0, end_frame: int | None = None, react: bool = False,
                     path: str = "<score>", title: str | None = None,
                     graph: Graph | None = None) -> Plan:
    """The machine on the machine's own requests (see ``resolve`` for a parsed Score).
    ``graph``: the library's Graph at this skill and fps, to share between runs (its route
    answers are kept on it); made here when not given."""
    fps = as_fps(fps or library.fps)  # an int, or an exact NTSC rate (core.rate)
    check_skill(library, skill)
    if graph is None:
        graph = Graph(library, skill, fps)
    elif graph.library is not library or graph.skill != float(skill) or graph.fps != fps:
        raise ValueError("resolve_requests: the graph is for another library, skill or fps")
    reqs, skill_warnings = apply_min_skill(library, tuple(requests), float(skill), path)
    order = tuple(sorted(range(len(reqs)), key=lambda i: (reqs[i].frame, reqs[i].index)))
    machine = Machine(graph, reqs, order, react, end_frame, path)
    if not reqs:
        raise LimitError("the score has no requests")
    validate(machine)

    collected = _Collected()
    entry = library.entry
    playback = Playback(entry, 0, 0.0, graph.default_rate(entry), None, "route", None,
                        f"{entry}, the entry state, before the first request")
    first = reqs[order[0]]
    if first.frame == 0:
        result = begin_request(machine, playback, order[0], 0, 0.0)
        playback = collected.take(replace(result, trace=trace_entry(
            machine, playback, "start", f"begins in {machine.target(first)}", 0)))
    guard = 64 * (len(reqs) + 8) + (4 * (end_frame or 0)) // max(1, fps) + 10_000
    while not playback.done:
        guard -= 1
        if guard < 0:
            raise LimitError("the state machine did not converge (a bug: please report it)")
        playback = collected.take(step(machine, playback))
        _check_length(machine, collected, playback)

    segments = collected.segments
    frames = segments[-1].end_frame if segments else 0
    if end_frame is not None:
        segments = _truncate(segments, end_frame)
        frames = end_frame
    results = _request_results(machine, collected, frames)
    warnings = skill_warnings + collected.warnings + _fatigue_warnings(machine, collected.fatigue, skill)
    return Plan(fps=fps, frames=frames, segments=tuple(segments), requests=tuple(results),
                warnings=tuple(warnings), fatigue=tuple(collected.fatigue),
                trace=tuple(collected.trace), mode="react" if react else "arrive",
                skill=float(skill), title=title)


def _check_length(machine: Machine, collected: _Collected, playback: Playback) -> None:
    """The plan's true length (after speeds, repeats and holds) against the 2-hour limit,
    checked as each step commits its segments, before any frame array exists: a located
    error on the request whose segment passes it (issue 22: ``speed 0.00001`` or two
    ``for 7200s`` are refused here, not by a MemoryError in the bake)."""
    if not collected.segments:
        return
    from sequencer.core.validate import MAX_DURATION_S, max_frames
    fps = machine.graph.fps
    limit = max_frames(fps) - 1                 # frames 0..limit-1: exactly MAX_DURATION_S
    last = collected.segments[-1]
    end = last.end_frame if machine.end_frame is None else min(last.end_frame, machine.end_frame)
    if end <= limit:
        return
    request = machine.request_at(last.request if last.request is not None else playback.request)
    message = (f"this request makes the plan {_hms(end / fps)} long ({end} frames at {fps:g} "
               f"fps, after speeds, repeats and holds); a plan may last at most "
               f"{_hms(MAX_DURATION_S)} ({limit} frames)")
    raise ScoreError(message, [diagnostic(machine, request, message)])


def _hms(seconds: float) -> str:
    """7200.9 -> '2:00:00.90'."""
    s = float(seconds)
    h, m = int(s // 3600), int(s % 3600 // 60)
    return f"{h}:{m:02d}:{s - 3600 * h - 60 * m:05.2f}"


def _request_results(machine: Machine, collected: _Collected, frames: int) -> list[RequestResult]:
    """Each request's start and lateness from the frame the score asked (``Req.asked_frame``:
    the beat search may have moved the frame the machine aimed at); a warning for each
    request later than its ``slack`` (on beat: a beat), or unreached (added to
    ``collected.warnings``)."""
    fps = machine.graph.fps
    results = []
    for position, request in enumerate(machine.requests):
        target = machine.target(request)
        start = collected.starts.get(position)
        if start is not None and start >= frames:
            start = None
        asked = request.asked_frame
        late = None if start is None else start - asked
        results.append(RequestResult(request.index, request.line, target, asked, start,
                                     late, None if late is None else round(late / fps, 4)))
        if start is None:
            collected.warnings.append(PlanWarning(
                f"{target} is never reached: the plan ends first", request.line))
        elif late > request.slack:
            collected.warnings.append(PlanWarning(
                f"{target} starts {late / fps:.2f} s ({late} frames) late"
                + (f" ({request.late_why})" if request.late_why else ""),
                request.line))
    return results


def _fatigue_warnings(machine: Machine, events: list[dict], skill: float) -> list[PlanWarning]:
    """One warning per request whose move had to rest, with how many times."""
    by_request: dict = {}
    for event in events:
        by_request.setdefault(event["request"], []).append(event)
    warnings = []
    for index, request_events in by_request.items():
        first = request_events[0]
        request = machine.request_at(index)
        warnings.append(PlanWarning(
            f"{first['limit']}: {first['state']} rests in {first['rest_state']} "
            f"{len(request_events)} time(s) (limit {first['limit_s']:g} s at skill {skill:g})",
            None if request is None else request.line))
    return warnings


def _truncate(segments: list[Segment], end: int) -> list[Segment]:
    """The segments cut at frame ``end``; a cut ramp keeps its rate at the cut."""
    out = []
    for segment in segments:
        if segment.start_frame >= end:
            break
        if segment.end_frame > end:
            fraction = (end - segment.start_frame) / segment.frames
            rate = segment.play_rate
            if isinstance(rate, tuple) and rate[0] + rate[1] > 0:
                # clip progress under a linear ramp: integral of the rate, normalised
                progress = ((rate[0] * fraction + 0.5 * (rate[1] - rate[0]) * fraction * fraction)
                            / (0.5 * (rate[0] + rate[1])))
                rate = (rate[0], round(rate[0] + (rate[1] - rate[0]) * fraction, 6))
            else:
                progress = fraction
            segment = replace(segment, end_frame=end, play_rate=rate,
                              clip_end=round(segment.clip_start
                                             + (segment.clip_end - segment.clip_start) * progress,
                                             6))
        out.append(segment)
    return out
