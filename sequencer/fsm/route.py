"""The route search: Dijkstra by time (integer score frames) over the graph definition.

Costs, all from the data: the wait in each state from where it was entered to the next
exit point of the chosen bridge, at the state's rate, plus each bridge's duration with
its rate ramping from the state it leaves to the state it enters.

Tie-breaks, in order (pinned by tests/test_fsm.py):
 1. the least total time (integer score frames, so equal times are exactly equal);
 2. then the fewest edges;
 3. then the lexicographically smallest sequence of state names along the route.
"""
from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass
from typing import Callable

from sequencer.fsm.graph import EPS, Edge, Graph, next_exit

__all__ = ["Leg", "Route", "find_route", "route_after_leaving", "longest_route"]


@dataclass(frozen=True)
class Leg:
    """A piece of a route: time in a state up to an exit point, or a bridge.

    crossfade : bridges only, score frames over which the bridge blends in from the pose
                it leaves (the bridge's ``crossfade_frames``)
    """
    kind: str                 # "move" | "bridge"
    state: str                # state name, or "src->dst"
    clip: str
    clip_start: float
    clip_end: float
    frames: int
    rate: float | tuple[float, float]
    edge: Edge | None = None
    crossfade: int = 0


@dataclass(frozen=True)
class Route:
    """A route from ``src`` (at some phase) to ``dst``: legs[0] is the wait in the source."""
    src: str
    dst: str
    edges: tuple[Edge, ...]
    legs: tuple[Leg, ...]
    frames: int

    @property
    def states(self) -> tuple[str, ...]:
        return (self.src,) + tuple(e.dst for e in self.edges)

    @property
    def after_frames(self) -> int:
        """Frames from leaving the source to arriving in the target."""
        return self.frames - (self.legs[0].frames if self.legs else 0)

    @property
    def exit_clip_frame(self) -> float:
        return self.legs[0].clip_end

    @property
    def arrival_phase(self) -> float:
        """The target's clip frame on arrival (the last bridge's entry frame)."""
        return float(self.edges[-1].entry_frame)

    @property
    def via(self) -> str:
        """The states along the route, for traces: 'a -> b -> c'."""
        return " -> ".join(self.states)


def find_route(graph: Graph, src: str, phase: float, dst: str, src_rate: float, dst_rate: float,
               first_edge: Edge | None = None) -> Route | None:
    """Shortest route by time from ``src`` at clip frame ``phase`` to ``dst`` (see
    ``_find_route``). A pure function of its arguments on a graph that does not change
    after construction, and a Route is immutable, so the answers are kept on the graph:
    the beat search resolves a score hundreds of times with the same questions (the
    showreel asked 80,000, most of them repeats)."""
    key = (src, float(phase), dst, float(src_rate), float(dst_rate), first_edge)
    memo = graph.route_memo
    if key not in memo:
        memo[key] = _find_route(graph, src, phase, dst, src_rate, dst_rate, first_edge)
    return memo[key]


def _find_route(graph: Graph, src: str, phase: float, dst: str, src_rate: float, dst_rate: float,
                first_edge: Edge | None = None) -> Route | None:
    """Shortest route by time from ``src`` at clip frame ``phase`` to ``dst``.

    Costs, all from the data, in score frames: the wait in each state from where it was
    entered (the source: ``phase``) to the next exit point of the chosen bridge, at the
    state's rate (source: ``src_rate``; others: their default rate), plus each bridge's
    duration with its rate ramping from the source's to the target's (``dst_rate`` for the
    last). from_any states (bail) are never used by a route, nor a state whose
    ``min_skill`` is above the graph's skill (unless it is ``dst`` itself). ``first_edge`` forces the
    first bridge. A route from a state to itself has at least one edge. Tie-breaks: see
    the module docstring. None when ``dst`` cannot be reached.
    """
    src_group, dst_group = graph.group_of.get(src), graph.group_of.get(dst)

    def in_hierarchy(edge: Edge) -> bool:
        return graph.allowed(edge, src_group, dst_group)

    route = _dijkstra(graph, src, phase, dst, src_rate, dst_rate, first_edge, in_hierarchy)
    if route is None and src_group is not None and src_group == dst_group:
        # inside a group, the group's own edges; only when they cannot do it (a one-shot
        # variant requested again, or variants the group does not join) the top level
        # takes the dancer out of the group and back in
        route = _dijkstra(graph, src, phase, dst, src_rate, dst_rate, first_edge,
                          lambda edge: True)
    return route


def _dijkstra(graph: Graph, src: str, phase: float, dst: str, src_rate: float, dst_rate: float,
              first_edge: Edge | None, usable: Callable[[Edge], bool]) -> Route | None:
    tiebreak = itertools.count()
    # (cost, edge count, state names, insertion order, state, phase, is source, edges, legs)
    heap: list = [(0, 0, (src,), next(tiebreak), src, float(phase), True, (), ())]
    settled: set = set()
    while heap:
        cost, n_edges, names, _, state_name, state_phase, is_src, edges, legs = heapq.heappop(heap)
        if state_name == dst and not is_src:
            return Route(src, dst, edges, legs, cost)
        key = (state_name, round(state_phase, 6), is_src)
        if key in settled:
            continue
        settled.add(key)
        state = graph.states[state_name]
        rate = src_rate if is_src else graph.default_rate(state_name)
        for edge in graph.edges_from.get(state_name, ()):
            if is_src and first_edge is not None and edge != first_edge:
                continue
            if graph.states[edge.dst].from_any or not usable(edge):
                continue
            if edge.dst != dst and not _within_skill(graph, edge.dst):
                continue    # never through a move the dancer's skill does not allow
            exit_frame = next_exit(state, edge.exit_frames, state_phase)
            if exit_frame is None:
                continue
            wait = graph.frames_for(state_name, exit_frame - state_phase, rate)
            next_rate = dst_rate if edge.dst == dst else graph.default_rate(edge.dst)
            bridge_frames = graph.bridge_frames(edge, rate, next_rate)
            new_legs = legs + (Leg("move", state_name, state.clip, state_phase, exit_frame,
                                   wait, rate),)
            if not edge.direct:
                r0, r1 = graph.bridge_ramp(edge, rate, next_rate)
                ramp = r0 if abs(r0 - r1) < EPS else (r0, r1)
                new_legs += (Leg("bridge", edge.name, edge.bridge.clip, 0.0,
                                 float(edge.bridge.frames), bridge_frames, ramp, edge,
                                 graph.bridge_crossfade(edge, bridge_frames)),)
            heapq.heappush(heap, (cost + wait + bridge_frames, n_edges + 1,
                                  names + (edge.dst,), next(tiebreak), edge.dst,
                                  float(edge.entry_frame), False, edges + (edge,), new_legs))
    return None


def _within_skill(graph: Graph, name: str) -> bool:
    """Whether the dancer (``graph.skill``) may dance state ``name`` (its ``min_skill``)."""
    need = graph.states[name].min_skill
    return need is None or graph.skill >= need - EPS


def route_after_leaving(graph: Graph, src: str, dst: str) -> Route | None:
    """The quickest route the machine can take from leaving ``src`` to arriving in ``dst``,
    with both at their default rates: over every exit point of every bridge out of ``src``
    (a one-shot: from its start, so it leaves at its exit point), the route by
    (``after_frames``, edges, names), the order arrive mode ranks the source's bridges in.
    None when ``dst`` cannot be reached."""
    state = graph.states[src]
    rate, dst_rate = graph.default_rate(src), graph.default_rate(dst)
    starts = [(edge, float(f)) for edge in graph.edges_from.get(src, ())
              for f in (edge.exit_frames if state.is_loop else (0,))]
    best = None
    for edge, phase in starts:
        route = find_route(graph, src, phase, dst, rate, dst_rate, first_edge=edge)
        if route is None:
            continue
        key = (route.after_frames, len(route.edges), route.states)
        if best is None or key < best[0]:
            best = (key, route)
    return None if best is None else best[1]


def longest_route(graph: Graph) -> Route | None:
    """Over all ordered pairs of distinct requestable states, the one whose quickest route
    (``route_after_leaving``) takes longest from leaving one to arriving in the other
    (ties: the pair's names). None when there are fewer than two requestable states or a
    pair has no route (validation reports unreachable moves)."""
    names = sorted(n for n, s in graph.states.items() if s.requestable and not s.from_any)
    worst = None
    for src in names:
        for dst in names:
            if src == dst:
                continue
            route = route_after_leaving(graph, src, dst)
            if route is None:
                continue
            key = (-route.after_frames, src, dst)
            if worst is None or key < worst[0]:
                worst = (key, route)
    return None if worst is None else worst[1]
