"""Property tests: random request sequences against the real built-in library."""
from __future__ import annotations

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sequencer.fsm import Req, resolve_requests
from sequencer.library.manifest import load_library

LIB = load_library()
MOVES = sorted(LIB.requestable_names)
FPS = 30


@st.composite
def scores(draw):
    n = draw(st.integers(1, 8))
    t = 0.0 if draw(st.booleans()) else draw(st.floats(0.1, 5.0))
    reqs = []
    for i in range(n):
        move = draw(st.sampled_from(MOVES))
        opt = draw(st.sampled_from(["none", "cycles", "for", "hold", "speed"]))
        kw = {}
        if opt == "cycles":
            kw["cycles"] = draw(st.integers(1, 4))
        elif opt == "for":
            kw["for_s"] = draw(st.floats(0.5, 8.0))
        elif opt == "hold":
            kw["hold_s"] = draw(st.floats(0.0, 3.0))
        elif opt == "speed":
            kw["speed"] = draw(st.floats(0.5, 2.2))
        reqs.append(Req(i, int(math.floor(t * FPS + 0.5)), move, line=i + 1, col=1, **kw))
        t += draw(st.floats(0.0, 9.0))
    end = None
    if draw(st.booleans()):
        end = reqs[-1].frame + draw(st.integers(1, 400))
    skill = draw(st.sampled_from([0.5, 1.0, 1.5]))
    react = draw(st.booleans())
    return reqs, end, skill, react


def _is_edge(a, b) -> bool:
    """Consecutive segments a -> b follow the library graph."""
    a_end = a.state.split("->")[1] if a.kind == "bridge" else a.state
    if b.kind == "bridge":
        src, dst = b.state.split("->")
        if LIB.bridge(src, dst) is None:
            return False
        if a_end == src:
            return True
        # through a state with no time of its own: entered by a direct edge, left at once
        e = LIB.bridge(a_end, src)
        return a.kind == "move" and e is not None and e.is_direct
    if a_end == b.state:  # a bridge into b, or b carrying on (hold, continuation)
        return True
    if LIB.states[b.state].from_any:
        return True
    # by direct edges (no clip), through states with no time of their own
    if a.kind == "move":
        return _direct_route(a_end, None, b.state)
    src, dst = a.state.split("->")
    return _direct_route(dst, LIB.bridge(src, dst).entry_frame, b.state)


def _direct_route(state, frame, target, hops: int = 3) -> bool:
    """``target`` is reached from ``state`` by direct edges in zero frames: each edge
    leaves on the frame the dancer arrived at (``frame``; None: a move that picks its
    exit frame), so its first pose is the pose already held (no jump)."""
    if state == target:
        return True
    if hops == 0:
        return False
    return any(_direct_route(e.dst, e.entry_frame, target, hops - 1)
               for e in LIB.bridges
               if e.src == state and e.is_direct and (frame is None or frame in e.exit_frames))


def _check(plan, reqs, end, skill):
    # contiguous from 0 to frames
    f = 0
    for s in plan.segments:
        assert s.start_frame == f and s.end_frame > s.start_frame
        f = s.end_frame
    assert f == plan.frames and plan.frames > 0
    if end is not None:
        assert plan.frames == end
    # every consecutive pair is an edge of the library graph
    for a, b in zip(plan.segments, plan.segments[1:]):
        assert _is_edge(a, b), (a, b)
    # no continuous drill run exceeds the fatigue limit by more than one cycle
    for lim in LIB.fatigue:
        st_ = LIB.states[lim.state]
        limit = lim.max_continuous_s * skill ** LIB.skill.fatigue_exp * FPS
        run, cyc = 0, 0.0
        for s in plan.segments + (None,):
            if s is not None and s.kind == "move" and s.state == lim.state:
                rate = s.play_rate if isinstance(s.play_rate, float) else min(s.play_rate)
                run += s.frames
                cyc = max(cyc, st_.frames * FPS / (st_.fps * max(rate, 1e-6)))
            else:
                assert run <= limit + cyc + 1, (run, limit, cyc)
                run, cyc = 0, 0.0
    # every request honoured (begins by its time) or reported late (or never reached)
    warned = {(w.line, w.message) for w in plan.warnings}
    for r, res in zip(reqs, plan.requests):
        assert res.requested_frame == r.frame
        if res.start_frame is None:
            assert any(line == r.line and "never reached" in m for line, m in warned)
            continue
        assert res.late_frames == res.start_frame - r.frame
        if res.late_frames > 0:
            assert any(line == r.line and "late" in m for line, m in warned)
        # it begins at start_frame: its own segment, or (no time of its own, the next
        # request being due at once) a bridge out of it
        here = [s for s in plan.segments if s.start_frame == res.start_frame]
        assert not here or here[0].state == res.move or here[0].state.startswith(res.move + "->")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scores())
def test_random_scores_give_valid_deterministic_plans(case):
    reqs, end, skill, react = case
    plan = resolve_requests(reqs, LIB, fps=FPS, skill=skill, end_frame=end, react=react)
    _check(plan, reqs, end, skill)
    again = resolve_requests(reqs, LIB, fps=FPS, skill=skill, end_frame=end, react=react)
    assert again.to_json() == plan.to_json()
