"""The pure step function: one decision from a playback state.

``step(machine, playback)`` returns the next playback and what it committed to (segments,
request starts, warnings, fatigue events, a trace entry). The decisions:
``rest-return`` (back to a fatigued state after resting), ``fatigue`` (leave it for the
rest state), ``depart`` (route to the next queued request), ``continue`` (a new request
for the state already playing), ``settle`` (after a one-shot, back to the entry state),
``finish`` (play to the end), ``end`` (the score's ``end`` is reached).

Arrive mode leaves the current state so that the next move begins on time, retiming the
segment it leaves by up to ``RETIME_TOLERANCE``; react mode notices a request at its time
and leaves at the next exit point. The limits (fatigue, over-speed) are in
sequencer.fsm.limits.
"""
from __future__ import annotations

import math
from dataclasses import replace

from sequencer.core.errors import UnreachableMoveError
from sequencer.core.plan import PlanWarning, Segment
from sequencer.fsm.graph import EPS, Edge, exit_at_or_after, exit_at_or_before, round_half_up
from sequencer.fsm.limits import (clamp_warning, fatigue, is_overspeed, overspeed,
                                  overspeed_warning, rest_return)
from sequencer.fsm.playback import (SETTLE_CYCLES, Machine, Playback, StepResult, close_segment,
                                    diagnostic, make_segment, phase_at, play_to_end, request_rate,
                                    route_segments, trace_entry, unreachable)
from sequencer.fsm.requests import Req
from sequencer.fsm.route import Route, find_route

__all__ = ["step", "begin_request", "DEFAULT_HOLD_S", "RETIME_TOLERANCE", "FINAL_LOOP_CYCLES",
           "MIN_DWELL_CYCLES"]

DEFAULT_HOLD_S = 1.0            # a freeze with no ``hold`` holds this long
RETIME_TOLERANCE = 0.25         # arrive mode may stretch/squeeze the segment it leaves by this
FINAL_LOOP_CYCLES = 2           # a last bare loop request plays this many cycles (no ``end``)
MIN_DWELL_CYCLES = 1            # a loop request without x/for plays at least this many cycles


def step(machine: Machine, playback: Playback) -> StepResult:
    """Take one decision from ``playback``; return the next playback and what was committed.

    Pure: the same machine and playback give the same result (see the module docstring
    for the decisions).
    """
    graph = machine.graph
    if playback.done:
        return StepResult(playback)
    if machine.past_end(playback.frame):
        return StepResult(replace(playback, done=True),
                          trace=trace_entry(machine, playback, "end", "reached the end"))
    state = graph.states[playback.state]
    upcoming = machine.next_request(playback)
    stop = playback.until if playback.until is not None else machine.end_frame
    if upcoming is None and stop is None:  # defensive: nothing more is asked
        stop = playback.frame + (graph.cycle_frames(playback.state, playback.rate)
                                 if state.is_loop else 0)

    if playback.wanted is not None:  # resting after fatigue
        back = rest_return(machine, playback, upcoming, stop)
        if back is not None:
            return back
        playback = replace(playback, wanted=None)

    if not state.is_loop:  # a one-shot cannot wait: leave at its exit point
        return _leave_one_shot(machine, playback, upcoming)

    if upcoming is None:
        if _runs_past_fatigue(machine, playback, stop):
            return fatigue(machine, playback)
        return StepResult(replace(playback, done=True),
                          close_segment(graph, playback, stop, phase_at(graph, playback, stop)),
                          trace=trace_entry(machine, playback, "finish",
                                            f"{playback.state} until frame {stop}"))
    if machine.target(upcoming) == playback.state:
        return _continue(machine, playback, upcoming)
    return _depart(machine, playback, upcoming)


def _runs_past_fatigue(machine: Machine, playback: Playback, frame: int) -> bool:
    """Would the fatigue-limited loop now playing run past its limit by ``frame``?"""
    limit_frames = machine.graph.fatigue_limit_frames(playback.state)
    return (limit_frames is not None and playback.run_start is not None
            and frame > playback.run_start + limit_frames)


def _continue(machine: Machine, playback: Playback, upcoming: Req) -> StepResult:
    """A new request for the loop already playing: it carries on, from the request's time."""
    graph = machine.graph
    start = max(upcoming.frame, playback.frame, playback.min_end)
    if machine.past_end(start):
        return play_to_end(machine, playback)
    if _runs_past_fatigue(machine, playback, start):
        return fatigue(machine, playback)
    segments = close_segment(graph, playback, start, phase_at(graph, playback, start))
    phase = phase_at(graph, playback, start) % graph.states[playback.state].frames
    carried = replace(playback, frame=start, phase=phase, crossfade=0)
    result = begin_request(machine, carried, machine.order[playback.served], start, phase,
                           continuing=True)
    return replace(result, segments=segments + result.segments,
                   trace=trace_entry(machine, playback, "continue",
                                     f"{playback.state} carries on for request {upcoming.index}",
                                     start))


def _depart(machine: Machine, playback: Playback, upcoming: Req) -> StepResult:
    """Route from the loop now playing to the next request's state."""
    graph = machine.graph
    target = machine.target(upcoming)
    earliest = max(playback.frame, playback.min_end)
    departure = _plan_departure(machine, playback, target, upcoming.frame,
                                request_rate(graph, upcoming, target), earliest)
    if departure is None:
        raise unreachable(machine, upcoming, playback.state, target)
    route, exit_frame, depart, effective_rate = departure
    if _runs_past_fatigue(machine, playback, depart):
        return fatigue(machine, playback)
    if machine.past_end(depart):
        return play_to_end(machine, playback)
    segments = list(_close_for_departure(machine, playback, depart, exit_frame, effective_rate))
    how = "react: next exit point" if machine.react else "arrive: leave so it starts on time"
    return _arrive_by(machine, playback, upcoming, route, depart, segments,
                      f"leaving at frame {depart} ({how})")


def _close_for_departure(machine: Machine, playback: Playback, depart: int, exit_frame: float,
                         effective_rate: float) -> tuple[Segment, ...]:
    """The open segment closed for a departure at ``depart``. Retimed as a whole, except
    for an ``on beat`` request (sequencer.fsm.beats): its rate was fitted to the beat, so
    only its tail absorbs the retime (long enough to stay within RETIME_TOLERANCE), and
    the accents before the tail stay where the fit put them."""
    graph = machine.graph
    request = machine.request_at(playback.request)
    rate = playback.rate
    if request is None or not request.on_beat or abs(effective_rate - rate) < 1e-9 \
            or playback.cause != "request":
        return close_segment(graph, playback, depart, exit_frame, effective_rate)
    per_frame = graph.clip_per_frame(playback.state, rate)
    natural = (exit_frame - playback.phase) / per_frame          # frames at the fitted rate
    delta = (depart - playback.frame) - natural
    tail = math.ceil(abs(delta) / RETIME_TOLERANCE) + 1           # natural frames retimed
    split = playback.frame + int(math.floor(natural - tail))
    if split <= playback.frame:
        return close_segment(graph, playback, depart, exit_frame, effective_rate)
    split_clip = playback.phase + (split - playback.frame) * per_frame
    tail_rate = (exit_frame - split_clip) / ((depart - split) / graph.clip_per_frame(
        playback.state, 1.0))
    if not (rate * (1 - RETIME_TOLERANCE) - EPS <= tail_rate <= graph.max_rate(playback.state)
            + EPS):
        return close_segment(graph, playback, depart, exit_frame, effective_rate)
    head = close_segment(graph, playback, split, split_clip, rate)
    rest = replace(playback, frame=split, phase=split_clip, crossfade=0)
    return head + close_segment(graph, rest, depart, exit_frame, tail_rate)


def _arrive_by(machine: Machine, playback: Playback, upcoming: Req, route: Route, depart: int,
               segments: list[Segment], how: str = "") -> StepResult:
    """Lay out ``route`` from ``depart`` after ``segments`` and begin the next request."""
    target = machine.target(upcoming)
    more, arrival = route_segments(route.legs[1:], depart, "route", None, upcoming.index,
                                   f"on the way to {target}")
    segments += more
    result = begin_request(machine, playback, machine.order[playback.served], arrival,
                           route.arrival_phase)
    detail = f"to {target} via {route.via}" + (f" {how}" if how else "")
    return replace(result, segments=tuple(segments) + result.segments,
                   trace=trace_entry(machine, playback, "depart", detail, depart))


def _plan_departure(machine: Machine, playback: Playback, target: str, wanted_start: int,
                    target_rate: float, earliest: int):
    """(route, exit clip frame, departure frame, rate of the segment left) or None.

    react : notice the request at max(wanted_start, earliest); leave at the next exit point.
    arrive: over the source's bridges by (time after leaving, edges, names), take the
            latest exit point from which the move still begins by wanted_start; stretch or
            squeeze the segment left (within RETIME_TOLERANCE) so it begins exactly then.
            If no exit point is early enough, leave as soon as possible (the request is late).
    """
    graph = machine.graph
    state = graph.states[playback.state]
    phase, rate = playback.phase, playback.rate

    def departure_at(exit_frame: float) -> int:
        return playback.frame + graph.frames_for(playback.state, exit_frame - phase, rate)

    def soonest(notice: int):
        route = find_route(graph, playback.state, phase_at(graph, playback, notice), target,
                           rate, target_rate)
        if route is None:
            return None
        exit_frame = route.exit_clip_frame
        return route, exit_frame, max(notice, departure_at(exit_frame)), rate

    if machine.react:
        return soonest(max(wanted_start, earliest))
    candidates = []
    for edge in graph.edges_from.get(playback.state, ()):
        route = find_route(graph, playback.state, phase, target, rate, target_rate,
                           first_edge=edge)
        if route is not None:
            candidates.append(((route.after_frames, len(route.edges), route.states), route))
    candidates.sort(key=lambda candidate: candidate[0])
    clip_per_frame = graph.clip_per_frame(playback.state, rate)
    for _, route in candidates:
        edge = route.edges[0]
        leave_by = wanted_start - route.after_frames
        if leave_by < earliest:
            continue
        exit_frame = exit_at_or_before(edge.exit_frames, state.frames,
                                       phase + (leave_by - playback.frame + 0.5) * clip_per_frame)
        while exit_frame >= phase - EPS and departure_at(exit_frame) > leave_by:
            exit_frame = exit_at_or_before(edge.exit_frames, state.frames, exit_frame - 0.5)
        if exit_frame < phase - EPS or departure_at(exit_frame) < earliest:
            continue
        return (route,) + _retime(machine, playback, edge, exit_frame, leave_by, earliest)
    return soonest(earliest)


def _retime(machine: Machine, playback: Playback, edge: Edge, exit_frame: float, leave_at: int,
            earliest: int) -> tuple[float, int, float]:
    """(exit clip frame, departure frame, effective rate): leave exactly at ``leave_at`` by
    playing the open segment slower (to ``exit_frame``) or faster (to the next exit),
    whichever changes the rate least, within RETIME_TOLERANCE and the state's highest speed."""
    graph = machine.graph
    state = graph.states[playback.state]
    phase, start, rate = playback.phase, playback.frame, playback.rate
    natural = start + graph.frames_for(playback.state, exit_frame - phase, rate)
    if natural == leave_at or leave_at <= start:
        return exit_frame, natural, rate
    options = []
    slower = (exit_frame - phase) / ((leave_at - start) * state.fps / graph.fps)
    if slower > 0 and slower / rate >= 1 - RETIME_TOLERANCE:
        options.append((abs(math.log(slower / rate)), 0, exit_frame, slower))
    later_exit = exit_at_or_after(edge.exit_frames, state.frames, exit_frame + 0.5)
    faster = (later_exit - phase) / ((leave_at - start) * state.fps / graph.fps)
    if leave_at >= earliest and faster / rate <= 1 + RETIME_TOLERANCE \
            and faster <= graph.max_rate(playback.state) + EPS:
        options.append((abs(math.log(faster / rate)), 1, later_exit, faster))
    if not options:
        return exit_frame, natural, rate
    _, _, chosen_exit, chosen_rate = min(options)
    return chosen_exit, leave_at, chosen_rate


# ------------------------------------------------------------------ starting a request
def begin_request(machine: Machine, playback: Playback, position: int, start: int, entry: float,
                  continuing: bool = False) -> StepResult:
    """Request ``machine.requests[position]`` begins at ``start``, entering its state at
    clip frame ``entry``: as asked (a ``speed`` above the state's physical rate limit
    clamped to it, with a warning), or, above the move's highest speed, through the
    over-speed limit (capped when the library declares none)."""
    if machine.past_end(start):
        return StepResult(replace(playback, done=True), starts=())
    request = machine.requests[position]
    target = machine.target(request)
    if not is_overspeed(machine.graph, request, target):
        arrived = _arrive(machine, playback, position, start, entry, continuing)
        clamped = clamp_warning(machine.graph, request, target)
        return arrived if clamped is None else replace(arrived, warnings=arrived.warnings
                                                       + (clamped,))
    if machine.graph.library.overspeed is not None:
        return overspeed(machine, playback, position, start, entry)
    capped = _arrive(machine, playback, position, start, entry, continuing)
    return replace(capped, warnings=capped.warnings
                   + (overspeed_warning(machine.graph, request, target),))


def _arrive(machine: Machine, playback: Playback, position: int, start: int, entry: float,
            continuing: bool) -> StepResult:
    """The request's state begins at ``start`` (its rate capped at the highest speed)."""
    graph = machine.graph
    request = machine.requests[position]
    target = machine.target(request)
    rate = request_rate(graph, request, target)
    reason = f"{target} as requested" + (f" (line {request.line})" if request.line is not None
                                         else "")
    if graph.states[target].is_loop:
        return _arrive_in_loop(machine, playback, position, start, entry, rate, reason,
                               continuing)
    return _arrive_in_one_shot(machine, playback, position, start, entry, rate, reason)


def _arrive_in_loop(machine: Machine, playback: Playback, position: int, start: int,
                    entry: float, rate: float, reason: str, continuing: bool) -> StepResult:
    """A loop request: it plays at least its ``x N`` / ``for`` (else MIN_DWELL_CYCLES)."""
    graph = machine.graph
    request = machine.requests[position]
    target = machine.target(request)
    state = graph.states[target]
    if request.cycles:
        dwell = graph.frames_for(target, int(request.cycles) * state.frames, rate)
    elif request.for_s is not None:
        dwell = round_half_up(float(request.for_s) * graph.fps)
    else:
        # a bare loop request plays at least MIN_DWELL_CYCLES: leaving a requested move
        # the moment it starts would honour the clock but not the choreographer
        dwell = MIN_DWELL_CYCLES * graph.cycle_frames(target, rate)
    until = None
    if machine.is_last(playback) and machine.end_frame is None:
        explicit = bool(request.cycles) or request.for_s is not None
        until = start + (dwell if explicit and dwell > 0
                         else FINAL_LOOP_CYCLES * graph.cycle_frames(target, rate))
    run_start = None
    if target in graph.fatigue:
        run_start = (playback.run_start if continuing and playback.run_start is not None
                     else start)
    playing = Playback(target, start, entry, rate, request.index, "request", None, reason,
                       min_end=start + dwell, run_start=run_start, served=playback.served + 1,
                       req_min_end=start + dwell, until=until)
    return StepResult(playing, starts=((position, start),))


def _arrive_in_one_shot(machine: Machine, playback: Playback, position: int, start: int,
                        entry: float, rate: float, reason: str) -> StepResult:
    """A one-shot request: enter, hold (freezes); the rest plays when it is left."""
    graph = machine.graph
    request = machine.requests[position]
    target = machine.target(request)
    state = graph.states[target]
    segments: list[Segment] = []
    frame, phase = start, entry
    if state.hold_frame is not None and state.hold_frame >= entry:
        entering = graph.frames_for(target, state.hold_frame - entry, rate)
        if entering > 0:
            segments.append(make_segment(target, frame, frame + entering, state.clip, "move",
                                         "request", None, rate, request.index,
                                         reason + ": enters", entry, float(state.hold_frame)))
        frame += entering
        phase = float(state.hold_frame)
        hold_s = (request.hold_s if request.hold_s is not None
                  else request.for_s if request.for_s is not None else DEFAULT_HOLD_S)
        held = round_half_up(float(hold_s) * graph.fps)
        if held > 0:
            segments.append(make_segment(target, frame, frame + held, state.clip, "move",
                                         "request", None, 0.0, request.index,
                                         reason + f": holds {hold_s:g} s", phase, phase))
        frame += held
    playing = Playback(target, frame, phase, rate, request.index, "request", None,
                       reason + ": exits", min_end=frame, served=playback.served + 1, until=None)
    warnings = ()
    if request.cycles and request.cycles > 1:
        warnings = (PlanWarning(f"{target} is a one-shot: x {request.cycles} plays it once",
                                request.line),)
    return StepResult(playing, tuple(segments), starts=((position, start),), warnings=warnings)


# ------------------------------------------------------------------ leaving a one-shot
def _leave_one_shot(machine: Machine, playback: Playback, upcoming: Req | None) -> StepResult:
    """Leave a one-shot at its exit point: to the next request, or to the entry state when
    there is none (or when going there first still lets the next request begin on time)."""
    graph = machine.graph
    entry = graph.library.entry
    if upcoming is not None:
        target = machine.target(upcoming)
        target_rate = request_rate(graph, upcoming, target)
        direct = find_route(graph, playback.state, playback.phase, target, playback.rate,
                            target_rate)
        if direct is None:
            raise unreachable(machine, upcoming, playback.state, target)
        depart = playback.frame + direct.legs[0].frames
        if not _time_for_entry_first(machine, playback, upcoming, target, target_rate,
                                     depart, direct):
            if machine.past_end(depart):
                return play_to_end(machine, playback)
            segments = list(close_segment(graph, playback, depart, direct.exit_clip_frame))
            return _arrive_by(machine, playback, upcoming, direct, depart, segments)
    return _settle(machine, playback, upcoming)


def _time_for_entry_first(machine: Machine, playback: Playback, upcoming: Req, target: str,
                          target_rate: float, depart: int, direct: Route) -> bool:
    """Leaving the one-shot at ``depart``, would the direct route arrive early, and is
    there time to go back to the entry state first with the next request still on time?"""
    graph = machine.graph
    entry = graph.library.entry
    if not (depart + direct.after_frames < upcoming.frame and target != entry
            and playback.state != entry):
        return False
    entry_rate = graph.default_rate(entry)
    via = find_route(graph, playback.state, playback.phase, entry, playback.rate, entry_rate)
    if via is None:
        return False
    onward = find_route(graph, entry, via.arrival_phase, target, entry_rate, target_rate)
    return onward is not None and depart + via.after_frames + onward.frames <= upcoming.frame


def _settle(machine: Machine, playback: Playback, upcoming: Req | None) -> StepResult:
    """After a one-shot, back to the entry state (to wait there, or to finish)."""
    graph = machine.graph
    entry = graph.library.entry
    entry_rate = graph.default_rate(entry)
    route = find_route(graph, playback.state, playback.phase, entry, playback.rate, entry_rate)
    if route is None:
        raise UnreachableMoveError(f"cannot get back to {entry!r} from {playback.state!r}", [
            diagnostic(machine, machine.request_at(playback.request),
                       f"cannot get back to the entry state {entry!r} "
                       f"from {playback.state!r} through the library's bridges")])
    depart = playback.frame + route.legs[0].frames
    if machine.past_end(depart):
        return play_to_end(machine, playback)
    segments = list(close_segment(graph, playback, depart, route.exit_clip_frame))
    cause, limit = ("limit", playback.limit) if playback.cause == "limit" else ("route", None)
    more, arrival = route_segments(route.legs[1:], depart, cause, limit, playback.request,
                                   f"back to {entry}")
    segments += more
    until = playback.until
    if upcoming is None and machine.end_frame is None:
        until = arrival + SETTLE_CYCLES * graph.cycle_frames(entry, entry_rate)
    waiting = Playback(entry, arrival, route.arrival_phase, entry_rate, playback.request, cause,
                       limit, f"in {entry} after {playback.state}"
                       + ("" if upcoming is None else ", until the next request"),
                       min_end=arrival, served=playback.served, until=until)
    return StepResult(waiting, tuple(segments),
                      trace=trace_entry(machine, playback, "settle",
                                        f"{playback.state} done: back to {entry}", depart))
