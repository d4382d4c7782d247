"""Route length (issue 21): `sequence moves` prints the longest route between two
requestable moves, as the state machine would route it (sequencer.fsm.route.longest_route,
the resolver's own find_route), and the built-in library's bridges keep it short."""
from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from sequencer.fsm.graph import Graph
from sequencer.fsm.route import find_route, longest_route, route_after_leaving
from sequencer.library.manifest import DEFAULT_LIBRARY_PATH, load_library

from tests.test_fsm import make_library

#: issue 21: "no route between two moves takes longer than about 2 s"; "about" is one
#: score frame at 30 fps of rounding per leg on a route of up to 3 legs (0.1 s)
ROUTE_LIMIT_S = 2.0
ROUTE_TOLERANCE_S = 0.1


@pytest.fixture(scope="module")
def library():
    return load_library(DEFAULT_LIBRARY_PATH)


def _brute_force_after_leaving(graph, src, dst):
    """The least time from leaving src to arriving in dst, over every bridge out of src and
    every exit point of it, by the resolver's find_route (what arrive mode ranks)."""
    state = graph.states[src]
    best = None
    for edge in graph.edges_from[src]:
        for f in (edge.exit_frames if state.is_loop else (0,)):
            r = find_route(graph, src, float(f), dst, graph.default_rate(src),
                           graph.default_rate(dst), first_edge=edge)
            if r is not None and (best is None or r.after_frames < best):
                best = r.after_frames
    return best


def test_route_after_leaving_is_the_quickest_over_the_sources_exit_points():
    graph = Graph(make_library())
    names = [n for n, s in graph.states.items() if s.requestable]
    for a in names:
        for b in names:
            if a != b:
                r = route_after_leaving(graph, a, b)
                assert r is not None and r.src == a and r.dst == b
                assert r.after_frames == _brute_force_after_leaving(graph, a, b), (a, b)


def test_longest_route_is_the_worst_pair():
    graph = Graph(make_library())
    names = [n for n, s in graph.states.items() if s.requestable and not s.from_any]
    worst = max(route_after_leaving(graph, a, b).after_frames
                for a in names for b in names if a != b)
    r = longest_route(graph)
    assert r.after_frames == worst
    # the fixture's slowest pair: from the freeze back through rock into the drill
    assert (r.src, r.dst) == ("frz", "hs.drill")
    assert r.states == ("frz", "rock", "a", "hs.tick", "hs.glide", "hs.drill")


def test_a_longer_bridge_makes_a_longer_longest_route():
    spec = [("rock", "a", 5), ("a", "rock", 25), ("a", "hs.tick", 4), ("hs.tick", "a", 4),
            ("hs.tick", "hs.glide", 2), ("hs.glide", "hs.drill", 2), ("hs.drill", "hs.glide", 2),
            ("hs.glide", "hs.tick", 2), ("a", "frz", 2), ("frz", "rock", 3),
            ("bail", "recover", 0), ("recover", "rock", 0)]
    short, long_ = Graph(make_library()), Graph(make_library(bridges_override=spec))
    assert longest_route(long_).after_frames > longest_route(short).after_frames
    assert longest_route(long_).dst == "rock"


def test_moves_prints_the_longest_route(library):
    from sequencer.cli.moves import moves
    r = longest_route(Graph(library))
    out = CliRunner().invoke(moves, [], terminal_width=400)
    assert out.exit_code == 0, out.output
    assert "longest route" in out.output
    assert f"{r.after_frames / 30:.2f}" in out.output and " -> ".join(r.states) in out.output
    assert f"{len(library.states)} moves" in out.output
    js = CliRunner().invoke(moves, ["--json"])
    assert js.exit_code == 0
    got = json.loads(js.stdout)["longest_route"]
    assert got == {"from": r.src, "to": r.dst, "frames": r.after_frames,
                   "seconds": round(r.after_frames / 30, 6), "via": list(r.states)}


def test_the_shortcuts_are_taken(library):
    """footwork.to.toprock and tick.to.footwork: out of footwork to toprock in under 0.7 s
    (the standup move takes 1.5 s), and out of the headspin straight into footwork."""
    graph = Graph(library)
    up = route_after_leaving(graph, "footwork.sixstep", "toprock")
    assert up.states == ("footwork.sixstep", "toprock") and up.after_frames <= 21
    down = route_after_leaving(graph, "headspin.tick", "footwork.sixstep")
    assert down.states == ("headspin.tick", "footwork.sixstep")
    assert route_after_leaving(graph, "headspin.tick", "toprock").after_frames / 30 <= 1.7


def test_no_route_between_two_moves_takes_much_over_two_seconds(library):
    """Issue 21's bound over all 506 ordered pairs of requestable moves. Today's worst is
    62 frames (2.07 s: four pairs from the stand-up or kip-up through toprock and the
    six-step into the 1990 or the drill); the bridges that brought it down from 2.87 s are
    the hub's ways in and out of the headspin, flare, swipe, backspin, kip-up, suicide and
    1990 (docs/fsm.md, 'Route length')."""
    r = longest_route(Graph(library))
    assert r.after_frames / 30 <= ROUTE_LIMIT_S + ROUTE_TOLERANCE_S, r.via


def test_a_route_never_passes_through_a_move_the_dancers_skill_does_not_allow():
    """A skill-gated state (min_skill, like the air chair) is a short cut from rock to frz
    here; at skill 1 the machine cannot dance it, so the route goes the long way round; at
    the state's skill it takes the short cut; asked for itself, the gated state is still a
    target (the resolver swaps the request for its fallback before routing)."""
    from dataclasses import replace as _replace
    from tests.test_fsm import FPS, bridge, loop
    gate = _replace(loop("gate", 10, (0,)), min_skill=1.5)
    base = make_library(extra_states=(gate,))
    extra = tuple(bridge(s, d, f, states=base.states) for s, d, f in
                  [("rock", "gate", 1), ("gate", "frz", 1), ("gate", "rock", 1)])
    library = make_library(extra_states=(gate,), extra_bridges=extra)
    assert FPS == 10
    low, high = Graph(library, skill=1.0), Graph(library, skill=1.5)
    r_low = find_route(low, "rock", 0.0, "frz", 1.0, 1.0)
    r_high = find_route(high, "rock", 0.0, "frz", 1.5, 1.5)
    assert "gate" not in r_low.states and r_low.states == ("rock", "a", "frz")
    assert r_high.states == ("rock", "gate", "frz")
    assert find_route(low, "rock", 0.0, "gate", 1.0, 1.0).states == ("rock", "gate")


def test_route_answers_are_kept_on_the_graph_and_a_graph_is_only_shared_when_it_fits():
    """find_route's memo gives the same (immutable) answer again, and a fresh graph's answer
    equals it; resolve_requests refuses a graph made for another skill."""
    from sequencer.fsm import Req, resolve_requests
    library = make_library()
    graph = Graph(library)
    first = find_route(graph, "rock", 0.0, "hs.drill", 1.0, 1.0)
    assert find_route(graph, "rock", 0.0, "hs.drill", 1.0, 1.0) is first
    assert find_route(Graph(library), "rock", 0.0, "hs.drill", 1.0, 1.0) == first
    reqs = [Req(0, 0, "a")]
    shared = resolve_requests(reqs, library, graph=graph)
    assert shared == resolve_requests(reqs, library)
    with pytest.raises(ValueError):
        resolve_requests(reqs, library, skill=1.5, graph=graph)
