"""The graph definition: states, groups and edges at one skill and score fps.

``Graph`` wraps a ``MoveLibrary`` with what the machine asks of it: the edges out of each
state (a bridge clip, or a direct edge), the group each state belongs to, the rates and
fatigue limits that skill scales, and the frame arithmetic that turns clip frames at a
rate into score frames. The exit-point helpers find where a state may be left.
Everything here is immutable after construction and holds no motion data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from sequencer.core.rate import as_fps
from sequencer.library.manifest import Bridge, FatigueLimit, MoveLibrary, State

__all__ = ["Edge", "Graph", "EPS", "round_half_up", "exit_at_or_after", "exit_at_or_before",
           "next_exit"]

EPS = 1e-9


def round_half_up(value: float) -> int:
    """Round half up (deterministic, unlike banker's rounding)."""
    return int(math.floor(value + 0.5))


@dataclass(frozen=True)
class Edge:
    """A transition src -> dst: an authored bridge clip, or a direct edge (no clip)."""
    src: str
    dst: str
    bridge: Bridge

    @property
    def exit_frames(self) -> tuple[int, ...]:
        return self.bridge.exit_frames

    @property
    def entry_frame(self) -> int:
        return self.bridge.entry_frame

    @property
    def direct(self) -> bool:
        return self.bridge.is_direct

    @property
    def name(self) -> str:
        return f"{self.src}->{self.dst}"


class Graph:
    """The graph definition at one skill and score fps (immutable after construction).

    Rates are play-rate multipliers (1.0 = the clip's own speed), already scaled by skill.
    Frames returned by the methods are score frames at ``fps``.
    """

    def __init__(self, library: MoveLibrary, skill: float = 1.0, fps: int | None = None):
        self.library = library
        self.skill = float(skill)
        self.fps = as_fps(fps or library.fps)  # an int, or an exact NTSC rate
        self.states: dict[str, State] = dict(library.states)
        self.group_of: dict[str, str | None] = {name: state.group
                                                for name, state in self.states.items()}
        for group in library.groups.values():
            for variant in group.variants:
                self.group_of[variant] = group.name
        self.edges_from: dict[str, tuple[Edge, ...]] = {
            name: tuple(Edge(b.src, b.dst, b) for b in library.bridges_from.get(name, ()))
            for name in self.states}
        scaling = library.skill
        self._speed_scale = self.skill ** scaling.speed_exp
        self._fatigue_scale = self.skill ** scaling.fatigue_exp
        self.fatigue: dict[str, FatigueLimit] = {f.state: f for f in library.fatigue}
        # answers of fsm.route.find_route on this graph (a cache: the graph never changes)
        self.route_memo: dict = {}

    # rates and limits: skill scales a state's speeds, its physical rate limit caps them
    def rate_cap(self, state: str) -> float:
        """The state's physical rate limit (``State.rate_cap``; not scaled by skill)."""
        return self.states[state].rate_cap

    def default_rate(self, state: str) -> float:
        return min(self.states[state].speed_default * self._speed_scale, self.rate_cap(state))

    def max_rate(self, state: str) -> float:
        """The highest rate the state plays at: its skill-scaled speed_max, capped."""
        return min(self.ability_rate(state), self.rate_cap(state))

    def ability_rate(self, state: str) -> float:
        """The skill-scaled speed_max: a request above it is over-speed (the dancer bails);
        between the cap and it, the request is clamped to the cap (with a warning)."""
        return self.states[state].speed_max * self._speed_scale

    def bridge_cap(self, edge: Edge) -> float:
        """The bridge's physical rate limit (``MoveLibrary.bridge_cap``; inf when direct)."""
        return self.library.bridge_cap(edge.bridge)

    def bridge_ramp(self, edge: Edge, rate_from: float, rate_to: float) -> tuple[float, float]:
        """The bridge's rate ramp from the state it leaves to the one it enters, each end
        capped at the bridge's rate limit (a state playing faster than the cap steps down to
        it at the seam: no easing yet, docs/fsm.md)."""
        cap = self.bridge_cap(edge)
        return min(rate_from, cap), min(rate_to, cap)

    def fatigue_limit_s(self, state: str) -> float | None:
        limit = self.fatigue.get(state)
        return None if limit is None else limit.max_continuous_s * self._fatigue_scale

    def fatigue_limit_frames(self, state: str) -> int | None:
        seconds = self.fatigue_limit_s(state)
        return None if seconds is None else round_half_up(seconds * self.fps)

    # frame arithmetic
    def frames_for(self, state: str, clip_delta: float, rate: float) -> int:
        """Score frames to play ``clip_delta`` clip frames of ``state`` at ``rate``."""
        return round_half_up(clip_delta * self.fps / (self.states[state].fps * rate))

    def clip_per_frame(self, state: str, rate: float) -> float:
        return self.states[state].fps * rate / self.fps

    def bridge_frames(self, edge: Edge, rate_from: float, rate_to: float) -> int:
        """A bridge's duration with its rate ramping rate_from -> rate_to (mean rate), each
        capped at the bridge's rate limit; 0 for a direct edge."""
        if edge.direct:
            return 0
        bridge = edge.bridge
        r0, r1 = self.bridge_ramp(edge, rate_from, rate_to)
        return max(1, round_half_up(bridge.frames * self.fps / (bridge.fps * 0.5 * (r0 + r1))))

    def bridge_crossfade(self, edge: Edge, frames: int) -> int:
        """Score frames over which a bridge that lasts ``frames`` score frames blends in
        from the pose it leaves: its ``crossfade_frames`` (clip frames) scaled like the
        bridge itself, at most the whole bridge; 0 for a direct edge."""
        bridge = edge.bridge
        if edge.direct or bridge.crossfade_frames <= 0:
            return 0
        return min(frames, max(1, round_half_up(bridge.crossfade_frames * frames / bridge.frames)))

    def cycle_frames(self, state: str, rate: float) -> int:
        return max(1, self.frames_for(state, self.states[state].frames, rate))

    def allowed(self, edge: Edge, src_group: str | None, dst_group: str | None) -> bool:
        """The hierarchy: between two variants of one group, only the group's own edges;
        otherwise a route never leaves the target's group once inside it, and never comes
        back into the source's group once it has left."""
        edge_src_group, edge_dst_group = self.group_of.get(edge.src), self.group_of.get(edge.dst)
        if src_group is not None and src_group == dst_group:
            return edge_src_group == src_group and edge_dst_group == src_group
        if dst_group is not None and edge_src_group == dst_group and edge_dst_group != dst_group:
            return False
        if src_group is not None and edge_dst_group == src_group and edge_src_group != src_group:
            return False
        return True


def exit_at_or_after(exits: Sequence[int], cycle: int, clip_frame: float) -> float:
    """Smallest exit occurrence (unwrapped clip frame: exit + n * cycle) >= clip_frame, for a
    loop."""
    whole = math.floor(clip_frame / cycle)
    for cycles in (whole, whole + 1, whole + 2):
        for exit_frame in exits:
            occurrence = cycles * cycle + exit_frame
            if occurrence >= clip_frame - EPS:
                return float(occurrence)
    raise ValueError("no exit frames")


def exit_at_or_before(exits: Sequence[int], cycle: int, clip_frame: float) -> float:
    """Largest exit occurrence <= clip_frame, for a loop."""
    whole = math.floor(clip_frame / cycle)
    for cycles in (whole, whole - 1, whole - 2):
        for exit_frame in reversed(exits):
            occurrence = cycles * cycle + exit_frame
            if occurrence <= clip_frame + EPS:
                return float(occurrence)
    raise ValueError("no exit frames")


def next_exit(state: State, exits: Sequence[int], phase: float) -> float | None:
    """The next exit point at or after ``phase`` (one-shots: None if all are behind)."""
    if state.is_loop:
        return exit_at_or_after(exits, state.frames, phase)
    ahead = [f for f in exits if f >= phase - EPS]
    return float(min(ahead)) if ahead else None
