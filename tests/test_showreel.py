"""The showreel score does what it promises: every move the dancer's skill allows, bridges,
a drill-fatigue rest and an over-speed bail, all resolved by the machine itself, on time
where the bridges allow, with a layer, a look and the director's camera (issue 21). Its
baked motion and framing are checked with every score's in tests/test_scores_quality.py."""
from __future__ import annotations

from pathlib import Path

from score_cache import resolved  # tests/score_cache.py

SHOWREEL = Path(__file__).resolve().parent.parent / "scores" / "showreel.txt"


def plan():
    """(library, plan): the beat search (sync beats) resolves the score many times, so it is
    resolved once per session, shared with tests/test_scores_quality.py."""
    _, lib, p = resolved(SHOWREEL)
    return lib, p


def test_showreel_plan_plays_every_state_of_the_library_its_skill_allows():
    lib, p = plan()
    skill = resolved(SHOWREEL)[0].skill
    allowed = {n for n, st in lib.states.items() if (st.min_skill or 0) <= skill}
    assert len(allowed) >= 20
    assert {s.state for s in p.segments if s.kind == "move"} == allowed


def test_showreel_has_a_layer_a_look_and_directed_shots():
    _, p = plan()
    assert p.layers and p.looks
    kinds = {sh.shot for sh in p.shots}
    assert {"wide", "low", "orbit", "close"} <= kinds, kinds
    assert any(sh.source == "score" for sh in p.shots)
    assert any(sh.source == "auto" for sh in p.shots)


def test_showreel_plan_has_a_drill_fatigue_rest_and_an_over_speed_bail():
    _, p = plan()
    limits = {s.limit for s in p.segments if s.cause == "limit"}
    assert {"drill_fatigue", "overspeed"} <= limits
    assert any(s.state == "bail" for s in p.segments)


def test_showreel_uses_many_bridges_and_is_under_two_minutes():
    _, p = plan()
    assert len({s.state for s in p.segments if s.kind == "bridge"}) >= 15
    assert 60 <= p.frames / p.fps <= 120


def test_showreel_requests_start_on_time_except_after_the_bail():
    """Lateness is counted from the score's own time (sequencer/fsm/beats.py): a request
    asked `on beat` may start up to one beat later, where the search moved it onto the
    beat (docs/score-format.md); any other lateness is a fault of the fitting, except the
    request right after the over-speed bail and recovery."""
    score, _, p = resolved(SHOWREEL)
    beat = p.fps * 60.0 / p.music["grid"]["tempo"]
    on_beat = {r.line: r.on_beat for r in score.requests}
    late = [r for r in p.requests
            if r.late_frames is None or r.late_frames > (beat if on_beat.get(r.line) else 0)]
    assert len(late) <= 1, [(r.line, r.move, r.late_frames) for r in late]


def test_showreel_music_lasts_the_whole_showreel():
    """The reel is never silent at its end: its track is at least as long as the plan."""
    import soundfile as sf
    _, p = plan()
    path = Path(p.music["path"])
    track_s = sf.info(str(path)).duration
    assert track_s - p.music["offset"] >= p.frames / p.fps, (track_s, p.frames / p.fps)


def test_showreel_is_danced_to_its_track_on_the_beat():
    """The showreel's music (the synthesised breakbeat) travels in the plan, and the moves
    it asks `on beat` land their accents on the beat. Measured: the share of accents within
    one frame of their beat (docs/benchmarks.md): 100 % (46 of 46, the largest +0.9 frames)
    with the times fitted to the loops' natural exits (2026-12-23); issue 17's bar is 90 %.
    It had fallen to 81 % with issue 21's vocabulary (a request right after an on-beat loop
    that did not fall on its exit made the machine squeeze the loop's tail)."""
    import numpy as np
    _, p = plan()
    assert p.music["path"].endswith("assets/music/showreel.ogg")
    assert p.music["grid"]["tempo"] == 95 and p.music["offset"] == 0.12
    err = np.array([a["error_frames"] for a in p.accents])
    assert len(err) >= 40
    assert np.mean(np.abs(err) <= 1.0) >= 0.9, np.round(err, 1)
