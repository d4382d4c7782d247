"""The showreel score does what it promises: every move, bridges, a drill-fatigue rest and
an over-speed bail, all resolved by the machine itself, on time where the bridges allow."""
from __future__ import annotations

from pathlib import Path

from sequencer.pipeline import library_for, plan_for, score_for

SHOWREEL = Path(__file__).resolve().parent.parent / "scores" / "showreel.txt"


def plan():
    lib = library_for()
    return lib, plan_for(score_for(SHOWREEL, lib), lib)


def test_showreel_plan_plays_every_state_of_the_library():
    lib, p = plan()
    assert {s.state for s in p.segments if s.kind == "move"} == set(lib.states)


def test_showreel_plan_has_a_drill_fatigue_rest_and_an_over_speed_bail():
    _, p = plan()
    limits = {s.limit for s in p.segments if s.cause == "limit"}
    assert {"drill_fatigue", "overspeed"} <= limits
    assert any(s.state == "bail" for s in p.segments)


def test_showreel_uses_several_bridges_and_is_45_to_60_seconds():
    _, p = plan()
    assert len({s.state for s in p.segments if s.kind == "bridge"}) >= 8
    assert 45 <= p.frames / p.fps <= 60


def test_showreel_requests_start_on_time_except_after_the_bail():
    _, p = plan()
    late = [r for r in p.requests if r.late_frames > 0]
    # the only lateness allowed is the request right after the over-speed bail and recovery
    assert len(late) <= 1, [(r.move, r.late_frames) for r in late]
