"""Physical rate limits at resolve time (issue 15's open item): every state and bridge rate
the machine plays (a request's speed, sync-beats fits, skill scaling, bridge ramps) is
clamped to the state's or bridge's ``rate_limit`` (data in the manifest, with documented
defaults); lint check 11 holds those limits to the motion; the bake of a score at the
highest speeds, or at skill 2, has no speed or acceleration warning."""
from __future__ import annotations

import numpy as np
import pytest

from sequencer.checks import lint as L
from sequencer.core import quat as Q
from sequencer.core.clip import Clip
from sequencer.core.errors import AssetError
from sequencer.core.skeleton import load_skeleton
from sequencer.fsm import Req, resolve_requests
from sequencer.fsm.graph import Graph
from sequencer.library.manifest import load_library

SK = load_skeleton()

HEAD = '[library]\nfps = 30\nentry = "a"\n\n'


def state(name, speed_max=1.5, extra=""):
    return (f'[[state]]\nname = "{name}"\nkind = "loop"\nclip = "{name}"\nframes = 10\n'
            f'exit_frames = [0]\nspeed_default = 1.0\nspeed_max = {speed_max}\n{extra}\n')


def bridge(src, dst, extra=""):
    return (f'[[bridge]]\nfrom = "{src}"\nto = "{dst}"\nclip = "{src}.to.{dst}"\nframes = 10\n'
            f'{extra}\n')


def two_states(tmp_path, a_extra="", b_extra="", ab_extra="", b_max=1.2):
    p = tmp_path / "library.toml"
    p.write_text(HEAD + state("a", 1.5, a_extra) + state("b", b_max, b_extra)
                 + bridge("a", "b", ab_extra) + bridge("b", "a"))
    return load_library(p)


# ------------------------------------------------------------------ the data
def test_rate_limits_default_to_speed_max_and_the_lower_end(tmp_path):
    lib = two_states(tmp_path)
    assert lib.states["a"].rate_limit is None and lib.states["a"].rate_cap == 1.5
    ab = lib.bridge("a", "b")
    assert ab.rate_limit is None and lib.bridge_cap(ab) == 1.2          # min(1.5, 1.2)
    lib = two_states(tmp_path, a_extra="rate_limit = 2.5", ab_extra="rate_limit = 1.1")
    assert lib.states["a"].rate_cap == 2.5 and lib.bridge_cap(lib.bridge("a", "b")) == 1.1


@pytest.mark.parametrize("where, line, says", [
    ("a", 'rate_limit = "fast"', "rate_limit must be a finite number"),
    ("a", "rate_limit = 0.5", "rate_limit 0.5 is below its speed_default 1"),
    ("a", "rate_limit = 20", "outside 0.05..10"),
    ("ab", "rate_limit = true", "rate_limit must be a finite number"),
])
def test_a_bad_rate_limit_is_an_error_naming_the_file(tmp_path, where, line, says):
    with pytest.raises(AssetError) as e:
        two_states(tmp_path, **{f"{where}_extra": line})
    assert str(tmp_path / "library.toml") in str(e.value) and says in str(e.value)


def test_a_direct_edge_has_no_rate_limit(tmp_path):
    p = tmp_path / "library.toml"
    p.write_text(HEAD + state("a") + state("b") + '[[bridge]]\nfrom = "a"\nto = "b"\nframes = 0\n'
                 'rate_limit = 1.2\n\n' + bridge("b", "a"))
    with pytest.raises(AssetError, match="direct edge"):
        load_library(p)


# ------------------------------------------------------------------ lint check 11
def gliding(name, step_m=0.3, n=10):
    """A loop gliding along x at step_m per frame (9 m/s at 0.3 m), no acceleration."""
    rot = np.tile(Q.identity((1, SK.num_joints)), (n, 1, 1))
    tr = np.tile(SK.offsets[0], (n, 1)).astype(np.float64)
    tr[:, 0] = np.arange(n) * step_m
    return Clip(name, rot, tr, 30.0, loop=True, cycle_translation=np.array([n * step_m, 0, 0]))


def check_11(lib, bridge_step=0.3):
    clips = {"a": gliding("a", 0.1), "b": gliding("b", 0.1),
             "a.to.b": gliding("a.to.b", bridge_step), "b.to.a": gliding("b.to.a", 0.1)}
    rep = L.lint_library(lib, clips, SK, bands={}, expectations={}, airborne={}, exemptions={})
    return [v for v in rep.violations if v.check == "speed_max"]


def test_the_linter_fails_a_bridge_whose_default_limit_is_too_high(tmp_path):
    # a.to.b peaks at 9 m/s: its default limit, min(1.5, 1.4) = 1.4, plays it at 12.6 m/s
    (v,) = check_11(two_states(tmp_path, b_max=1.4))
    assert v.clip == "a->b" and v.figure == pytest.approx(12.6, rel=1e-4) and v.limit == 12.0
    assert "declare rate_limit = 1.33" in v.message and "lower of its ends" in v.message
    # declaring the limit it can take passes; declaring more fails again
    assert check_11(two_states(tmp_path, b_max=1.4, ab_extra="rate_limit = 1.33")) == []
    (v,) = check_11(two_states(tmp_path, b_max=1.4, ab_extra="rate_limit = 1.35"))
    assert v.clip == "a->b" and "rate_limit 1.35" in v.message


def test_the_linter_fails_a_state_whose_rate_limit_is_too_high(tmp_path):
    # a glides at 3 m/s: rate_limit 4.1 plays it at 12.3 m/s; 3.9 passes
    (v,) = check_11(two_states(tmp_path, a_extra="rate_limit = 4.1"), bridge_step=0.1)
    assert v.clip == "a" and v.figure == pytest.approx(12.3, rel=1e-4)
    assert "rate_limit 4.1" in v.message and "passes is 3.99" in v.message
    assert check_11(two_states(tmp_path, a_extra="rate_limit = 3.9"), bridge_step=0.1) == []


# ------------------------------------------------------------------ the machine clamps
def rates_of(segment):
    r = segment.play_rate
    return r if isinstance(r, tuple) else (r,)


def assert_within_limits(lib, plan):
    for seg in plan.segments:
        if seg.kind == "bridge":
            src, dst = seg.state.split("->")
            cap = lib.bridge_cap(lib.bridge(src, dst))
        else:
            cap = lib.states[seg.state].rate_cap
        assert max(rates_of(seg)) <= cap + 1e-6, (seg.state, seg.play_rate, cap)


TOUR = ["toprock", "windmill", "backspin", "windmill", "footwork.sixstep", "windmill",
        "headspin.tick", "windmill", "swipe", "windmill", "flare", "windmill"]


def tour(speed=None, step_s=4.0, fps=30):
    return [Req(i, int(i * step_s * fps), move, for_s=2.0 if i else None, speed=speed, line=i + 1)
            for i, move in enumerate(TOUR)]


@pytest.mark.parametrize("skill", [1.0, 1.5, 2.0])
def test_every_rate_of_a_skilled_dancer_is_within_the_limits(skill):
    lib = load_library()
    plan = resolve_requests(tour(), lib, skill=skill)
    assert_within_limits(lib, plan)
    graph = Graph(lib, skill)
    for name in lib.states:
        assert graph.default_rate(name) <= lib.states[name].rate_cap + 1e-9
        assert graph.max_rate(name) <= lib.states[name].rate_cap + 1e-9
    if skill == 2.0:       # the skill still speeds up the moves, up to their limits
        assert graph.default_rate("toprock") == lib.states["toprock"].rate_cap


def test_a_speed_above_the_limit_is_clamped_with_a_located_warning():
    lib = load_library()
    cap = lib.states["windmill"].rate_cap
    reqs = [Req(0, 0, "toprock", line=1), Req(1, 90, "windmill", for_s=3.0, speed=cap + 0.3,
                                               line=2)]
    plan = resolve_requests(reqs, lib, skill=2.0)           # within a skill-2 dancer's ability
    (w,) = [w for w in plan.warnings if "physical rate limit" in w.message]
    assert w.line == 2 and f"plays at {cap:.2f}" in w.message
    assert not any("bails" in w.message for w in plan.warnings)
    assert_within_limits(lib, plan)
    assert [s.play_rate for s in plan.segments if s.request == 1 and s.state == "windmill"
            and s.cause == "request"][0] == pytest.approx(cap, abs=1e-6)
    # at skill 1 the same speed is beyond the dancer: the over-speed limit, not a clamp
    plan = resolve_requests(reqs, lib, skill=1.0)
    assert any("bails" in w.message for w in plan.warnings)
    assert not any("physical rate limit" in w.message for w in plan.warnings)
    # a speed within the limit is not clamped, and says nothing
    ok = [reqs[0], Req(1, 90, "windmill", for_s=3.0, speed=cap, line=2)]
    assert not any("rate limit" in w.message for w in resolve_requests(ok, lib).warnings)


# ------------------------------------------------------------------ the bake measures it
FAST = """title "at the highest speeds"
end 0:16

0:00 toprock
0:03 windmill for 2s speed {w}
0:07 backspin for 2s speed {b}
0:11 windmill for 2s speed {w}
"""

SKILLED = """title "skill 2 tour"
skill 2
end 0:40

0:00 toprock
0:03 windmill for 2s
0:07 backspin for 2s
0:11 windmill for 2s
0:15 footwork.sixstep for 2s
0:19 windmill for 2s
0:23 headspin.tick for 2s
0:27 windmill for 2s
0:31 swipe for 2s
0:35 windmill for 2s
"""


def bake_warnings(tmp_path, text):
    from sequencer import pipeline as P
    path = tmp_path / "score.txt"
    path.write_text(text)
    lib = P.library_for()
    plan = P.with_bake_checks(P.plan_for(P.score_for(path, lib), lib), lib)
    assert_within_limits(lib, plan)
    return [w.message for w in plan.warnings
            if "m/s" in w.message or "acceleration" in w.message or "skating" in w.message]


@pytest.mark.parametrize("text", ["fast", "skilled"])
def test_scores_at_the_highest_speeds_and_at_skill_2_bake_within_real_breaking(tmp_path, text):
    lib = load_library()
    text = (FAST.format(w=lib.states["windmill"].speed_max, b=lib.states["backspin"].speed_max)
            if text == "fast" else SKILLED)
    assert bake_warnings(tmp_path, text) == []


def test_sequence_moves_shows_the_rate_limits(tmp_path):
    from rich.console import Console

    from sequencer.cli.moves import library_tables
    lib = two_states(tmp_path, ab_extra="rate_limit = 1.1")
    console = Console(width=400, record=True)
    for table in library_tables(lib):
        console.print(table)
    text = console.export_text()
    assert "rate limit" in text and "1.5 (=max)" in text           # a's default: speed_max
    assert "1.1" in text and "1.2 (ends)" in text                  # a->b declared, b->a default
    (rule,) = [line for line in text.splitlines() if "rate limits" in line]
    assert "physical" in rule and "0/2 states" in rule and "1/2 bridges" in rule
