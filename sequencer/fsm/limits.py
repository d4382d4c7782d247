"""The physical limits the machine enforces: skill, drill fatigue, over-speed.

- **Skill** must lie in the library's range; it scales rates and fatigue limits (the
  scaling itself is in ``Graph``). A move with a ``min_skill`` above the dancer's is
  played as its ``skill_fallback`` instead, with a warning, or refused (a located error)
  when the library names none (``apply_min_skill``).
- **Fatigue**: a limited loop that would run past its (skill-scaled) continuous limit is
  left at the last exit point within the limit, for the rest state; after resting there
  the dancer goes back while the state is still wanted (``rest_return``).
- **Over-speed**: a request faster than the move's highest speed is attempted at the
  highest speed, then the dancer bails (a from_any state, entered without a bridge and
  crossfaded over ``FROM_ANY_CROSSFADE_S``), recovers, and the queue carries on from the
  resume state. A library without an over-speed limit plays the move capped instead.

Every function returns a ``StepResult`` (or None when the limit does not apply).
"""
from __future__ import annotations

from dataclasses import replace

from sequencer.core.errors import Diagnostic, LimitError, ScoreError, UnreachableMoveError
from sequencer.core.plan import PlanWarning
from sequencer.fsm.graph import EPS, Graph, exit_at_or_before, round_half_up
from sequencer.fsm.playback import (SETTLE_CYCLES, Machine, Playback, StepResult, close_segment,
                                    diagnostic, make_segment, phase_at, play_to_end, request_rate,
                                    resume_rate, route_segments, trace_entry)
from sequencer.fsm.requests import Req
from sequencer.fsm.route import find_route
from sequencer.library.manifest import MoveLibrary

__all__ = ["FROM_ANY_CROSSFADE_S", "check_skill", "apply_min_skill", "is_overspeed", "overspeed_warning",
           "clamp_warning",
           "overspeed", "fatigue", "rest_return"]

FROM_ANY_CROSSFADE_S = 0.25    # entering a from_any state (bail) blends over this long


# ------------------------------------------------------------------ skill
def check_skill(library: MoveLibrary, skill: float) -> None:
    """LimitError when ``skill`` is outside the library's range."""
    scaling = library.skill
    if not scaling.min_skill - EPS <= skill <= scaling.max_skill + EPS:
        raise LimitError(f"skill {skill:g} is outside the library's range "
                         f"{scaling.min_skill:g}..{scaling.max_skill:g}")


def apply_min_skill(library: MoveLibrary, requests, skill: float, path: str = "<score>"):
    """(requests, warnings): each request for a state whose ``min_skill`` is above
    ``skill`` asks for its ``skill_fallback`` instead (a PlanWarning at the request's
    line); without a fallback it is a located ScoreError (every such request listed)."""
    out, warnings, refused = [], [], []
    for request in requests:
        if request.move not in library.states and request.move not in library.groups:
            out.append(request)                 # unknown: validate() reports it
            continue
        state = library.states[library.resolve_name(request.move)]
        if state.min_skill is None or skill >= state.min_skill - EPS:
            out.append(request)
            continue
        why = f"{state.name} needs skill {state.min_skill:g} (the dancer's is {skill:g})"
        if state.skill_fallback is None:
            refused.append(Diagnostic(path, request.line, request.col, why + ": raise the "
                                      "score's skill or ask for another move",
                                      length=request.length, source_line=request.source_line))
            continue
        warnings.append(PlanWarning(f"{why}: plays {state.skill_fallback} instead", request.line))
        out.append(replace(request, move=state.skill_fallback))
    if refused:
        raise ScoreError(refused[0].message, refused)
    return tuple(out), warnings


# ------------------------------------------------------------------ over-speed
def is_overspeed(graph: Graph, request: Req, state: str) -> bool:
    """Does the request ask for more than the state's highest speed (at this skill)?"""
    return request.speed is not None and float(request.speed) > graph.ability_rate(state) + EPS


def overspeed_warning(graph: Graph, request: Req, state: str) -> PlanWarning:
    bails = graph.library.overspeed is not None
    return PlanWarning(f"{state}: speed {float(request.speed):g} is above its highest speed "
                       f"{graph.ability_rate(state):.2f} at skill {graph.skill:g}"
                       + ("; the dancer bails and recovers" if bails
                          else f"; capped at {graph.max_rate(state):.2f}"), request.line)


def clamp_warning(graph: Graph, request: Req, state: str) -> PlanWarning | None:
    """A request's ``speed`` within the dancer's ability but above the state's physical
    rate limit is played at the limit: this warning (at its line) says so; None otherwise."""
    if request.speed is None or float(request.speed) <= graph.max_rate(state) + EPS \
            or is_overspeed(graph, request, state):
        return None
    return PlanWarning(f"{state}: speed {float(request.speed):g} is above its physical rate "
                       f"limit {graph.rate_cap(state):.2f} (real breaking's joint speed and "
                       f"acceleration): plays at {graph.max_rate(state):.2f}", request.line)


def overspeed(machine: Machine, playback: Playback, position: int, start: int,
              entry: float) -> StepResult:
    """Over-speed with the library's limit: attempt the move at its highest speed for one
    cycle (one-shots: up to their hold frame or first exit), then bail (from any pose,
    crossfaded), recover, and carry on from the resume state."""
    graph = machine.graph
    request = machine.requests[position]
    target = machine.target(request)
    state = graph.states[target]
    highest = graph.max_rate(target)
    limit = graph.library.overspeed
    if state.is_loop:
        attempt_end = entry + state.frames
    else:
        ahead = [f for f in state.exit_frames if f >= entry]
        if state.hold_frame is not None and state.hold_frame > entry:
            attempt_end = float(state.hold_frame)
        else:
            attempt_end = float(min(ahead) if ahead else state.frames)
    attempt_frames = graph.frames_for(target, attempt_end - entry, highest)
    why = (f"overspeed: speed {float(request.speed):g} is above {target}'s highest "
           f"{graph.ability_rate(target):.2f} at skill {graph.skill:g}")
    segments = []
    if attempt_frames > 0:
        segments.append(make_segment(target, start, start + attempt_frames, state.clip, "move",
                                     "request", None, highest, request.index,
                                     f"{target} attempted at its highest speed ({why})",
                                     entry, attempt_end))
    bail_start = start + attempt_frames
    bail = graph.states[limit.bail_state]
    # from floor work the fall starts already on its way down (data: floor_entry_frame)
    bail_phase = (float(bail.floor_entry_frame)
                  if state.posture == "floor" and bail.floor_entry_frame is not None else 0.0)
    bailing = Playback(limit.bail_state, bail_start, bail_phase,
                       graph.default_rate(limit.bail_state), request.index, "limit", limit.name,
                       f"{why}: loses balance",
                       crossfade=max(1, round_half_up(FROM_ANY_CROSSFADE_S * graph.fps)))
    resume = limit.resume_state
    route = find_route(graph, limit.bail_state, bail_phase, resume, bailing.rate,
                       graph.default_rate(resume))
    if route is None:
        raise UnreachableMoveError("overspeed: no way from bail to the resume state", [
            diagnostic(machine, request,
                       f"overspeed: cannot reach {resume!r} from {limit.bail_state!r}")])
    depart = bail_start + route.legs[0].frames
    segments += close_segment(graph, bailing, depart, route.exit_clip_frame)
    more, arrival = route_segments(route.legs[1:], depart, "limit", limit.name, request.index,
                                   f"{why}: recovers")
    segments += more
    until = None
    if machine.is_last(playback) and machine.end_frame is None:
        until = arrival + SETTLE_CYCLES * graph.cycle_frames(resume, graph.default_rate(resume))
    resumed = Playback(resume, arrival, route.arrival_phase if route.edges else 0.0,
                       graph.default_rate(resume), request.index, "limit", limit.name,
                       f"{why}: back in {resume}; the queue carries on", min_end=arrival,
                       served=playback.served + 1, until=until)
    return StepResult(resumed, tuple(segments), starts=((position, start),),
                      warnings=(overspeed_warning(graph, request, target),),
                      trace=trace_entry(machine, playback, "overspeed", why, start))


# ------------------------------------------------------------------ fatigue
def fatigue(machine: Machine, playback: Playback) -> StepResult:
    """The fatigue limit fires: leave at the last exit point within the limit (or the
    first after it), route to the rest state and rest there for rest_s."""
    graph = machine.graph
    limit = graph.fatigue[playback.state]
    state = graph.states[playback.state]
    deadline = playback.run_start + graph.fatigue_limit_frames(playback.state)
    rest_rate = graph.default_rate(limit.rest_state)
    clip_per_frame = graph.clip_per_frame(playback.state, playback.rate)

    def departure(exit_frame: float) -> int:
        return playback.frame + graph.frames_for(playback.state, exit_frame - playback.phase,
                                                 playback.rate)

    best = None
    for edge in graph.edges_from.get(playback.state, ()):
        route = find_route(graph, playback.state, playback.phase, limit.rest_state,
                           playback.rate, rest_rate, first_edge=edge)
        if route is None:
            continue
        exit_frame = exit_at_or_before(edge.exit_frames, state.frames, playback.phase
                                       + (deadline - playback.frame + 0.5) * clip_per_frame)
        while exit_frame >= playback.phase - EPS and departure(exit_frame) > deadline:
            exit_frame = exit_at_or_before(edge.exit_frames, state.frames, exit_frame - 0.5)
        if exit_frame < playback.phase - EPS:
            exit_frame = route.exit_clip_frame
        key = (route.after_frames, len(route.edges), route.states)
        if best is None or key < best[0]:
            best = (key, route, exit_frame)
    if best is None:
        raise UnreachableMoveError(
            f"fatigue: {limit.rest_state!r} unreachable from {playback.state!r}",
            [diagnostic(machine, machine.request_at(playback.request),
                        f"{limit.name}: cannot reach the rest state {limit.rest_state!r} "
                        f"from {playback.state!r}")])
    _, route, exit_frame = best
    depart = departure(exit_frame)
    if machine.past_end(depart):
        return play_to_end(machine, playback)
    run_s = (depart - playback.run_start) / graph.fps
    limit_s = graph.fatigue_limit_s(playback.state)
    why = (f"{limit.name}: {playback.state} ran {run_s:.2f} s, past its {limit_s:.2f} s "
           f"limit at skill {graph.skill:g}")
    segments = list(close_segment(graph, playback, depart, exit_frame))
    more, arrival = route_segments(route.legs[1:], depart, "limit", limit.name, playback.request,
                                   why)
    segments += more
    rest_frames = round_half_up(limit.rest_s * graph.fps)
    resting = Playback(limit.rest_state, arrival, route.arrival_phase, rest_rate,
                       playback.request, "limit", limit.name,
                       f"{why}: rests in {limit.rest_state} for {limit.rest_s:g} s",
                       min_end=arrival + rest_frames, served=playback.served,
                       wanted=playback.state, req_min_end=playback.req_min_end,
                       until=playback.until)
    event = {"limit": limit.name, "state": playback.state, "request": playback.request,
             "run_start_frame": playback.run_start, "left_frame": depart,
             "run_s": round(run_s, 4), "limit_s": round(limit_s, 4),
             "rest_state": limit.rest_state, "rest_frames": rest_frames}
    return StepResult(resting, tuple(segments), fatigue=(event,),
                      trace=trace_entry(machine, playback, "fatigue", why, depart))


def rest_return(machine: Machine, playback: Playback, upcoming: Req | None,
                stop: int | None) -> StepResult | None:
    """Resting after fatigue: back to the fatigued state, if it is still wanted (there is
    time for a cycle of it before the next request, or before the end). None otherwise."""
    graph = machine.graph
    wanted = playback.wanted
    earliest = max(playback.frame, playback.min_end)
    back = find_route(graph, playback.state, phase_at(graph, playback, earliest), wanted,
                      playback.rate, resume_rate(machine, playback))
    if back is None:
        return None
    exit_frame = back.exit_clip_frame
    depart = max(earliest, playback.frame + graph.frames_for(
        playback.state, exit_frame - playback.phase, playback.rate))
    arrival = depart + back.after_frames
    rate = resume_rate(machine, playback)
    if upcoming is None:
        still_wanted = arrival < stop
    else:
        target = machine.target(upcoming)
        onward = find_route(graph, wanted, back.arrival_phase, target, rate,
                            request_rate(graph, upcoming, target))
        still_wanted = (not machine.past_end(arrival) and onward is not None
                        and arrival + graph.cycle_frames(wanted, rate) + onward.frames
                        <= upcoming.frame)
    if not still_wanted:
        return None
    limit = graph.fatigue[wanted]
    segments = list(close_segment(graph, playback, depart, exit_frame))
    more, arrival = route_segments(back.legs[1:], depart, "limit", limit.name, playback.request,
                                   f"{limit.name}: rested, back to {wanted}")
    segments += more
    again = Playback(wanted, arrival, back.arrival_phase, rate, playback.request, "request", None,
                     f"{wanted} again after resting ({limit.name})",
                     min_end=playback.req_min_end, run_start=arrival, served=playback.served,
                     req_min_end=playback.req_min_end, until=playback.until)
    return StepResult(again, tuple(segments),
                      trace=trace_entry(machine, playback, "rest-return",
                                        f"back to {wanted} via {back.via}", earliest))
