"""Issue 21, vocabulary A: the knee drop, the coin drop, the stand-up, the kip-up, CCs and the suicide
(H5), and the route shortcuts footwork.to.toprock and tick.to.footwork. Each move is a
state of the built-in library (go-downs and stand-ups are one-shots a score can ask for by
name), built from its key file, lint clean, reachable, and requestable by name in a score
that bakes clean."""
from __future__ import annotations

import pytest
import bridge_checks as bc  # tests/ is on the path
from clip_lint import lint_clips

from sequencer.authoring.build import BUILT_DIR, KEYS_DIR
from sequencer.core.clip import load_clip

ONE_SHOTS = ("kneedrop", "coindrop", "standup", "kipup", "suicide")
LOOPS = ("footwork.cc",)
STATES = ONE_SHOTS + LOOPS
#: state -> (its way in, its way out): bridges of my own authoring
BRIDGES = ("toprock.to.kneedrop", "kneedrop.to.footwork", "footwork.to.standup",
           "standup.to.toprock", "windmill.to.kipup", "kipup.to.toprock", "sixstep.to.cc",
           "cc.to.sixstep", "toprock.to.suicide", "suicide.to.kipup", "footwork.to.toprock",
           "tick.to.footwork", "footwork.to.tick", "suicide.to.windmill",
           "footwork.to.flare")
OTHERS = ("toprock", "footwork.sixstep", "windmill", "headspin.tick")


@pytest.fixture(scope="module")
def report(sk, library):
    return lint_clips(library, sk, STATES + BRIDGES + OTHERS)


# ----------------------------------------------------------------------------- the library
def test_each_move_is_a_requestable_state_with_its_key_file_and_built_clip(library):
    for name in STATES:
        st = library.states[name]
        assert st.requestable and not st.from_any and st.clip == name
        assert (KEYS_DIR / f"{name}.toml").is_file() and (BUILT_DIR / f"{name}.npz").is_file()
    for name in ONE_SHOTS:
        assert not library.states[name].is_loop
    assert library.states["footwork.cc"].is_loop
    assert "footwork.cc" in library.groups["footwork"].variants
    assert library.states["suicide"].hold_frame is not None      # `suicide hold 2s`


def test_each_move_is_reachable_and_has_its_ways_in_and_out(library):
    ok, bad = library.is_strongly_connected()
    assert ok, bad
    edges = {(b.src, b.dst) for b in library.bridges}
    assert {("toprock", "kneedrop"), ("kneedrop", "footwork.sixstep"),
            ("footwork.sixstep", "standup"), ("standup", "toprock"),
            ("windmill", "kipup"), ("kipup", "toprock"),
            ("footwork.sixstep", "footwork.cc"), ("footwork.cc", "footwork.sixstep"),
            ("toprock", "suicide"), ("suicide", "kipup"),
            ("toprock", "coindrop"), ("coindrop", "footwork.sixstep")} <= edges
    # the coin drop is built on toprock's and footwork's own poses: its edges are direct
    assert library.bridge("toprock", "coindrop").is_direct
    assert library.bridge("coindrop", "footwork.sixstep").is_direct
    from sequencer.fsm.graph import Graph
    from sequencer.fsm.route import route_after_leaving
    graph = Graph(library)
    for name in STATES:
        for other in ("toprock", "footwork.sixstep", "windmill"):
            assert route_after_leaving(graph, other, name) is not None, (other, name)
            assert route_after_leaving(graph, name, other) is not None, (name, other)


@pytest.mark.parametrize("name", STATES + BRIDGES)
def test_the_committed_clip_is_what_its_key_file_builds(name, sk, library, tmp_path):
    bc.assert_rebuilds(library, sk, [name], tmp_path)   # across CPUs; bytes on one machine


# ----------------------------------------------------------------------------- the linter
def test_the_moves_and_their_bridges_lint_clean(report):
    """Seams, bridge ends (2 cm) and the step across each cut, contacts, floor, joints,
    speed (12 m/s), acceleration (270 m/s^2, but the suicide's declared landing) and
    skating (5 %): no violation on any of them."""
    mine = set(STATES + BRIDGES)
    bad = [v.format() for v in report.violations
           if v.check != "graph" and (v.clip in mine or any(f"{n}->" in v.clip or f"->{n}" in v.clip
                                                             for n in STATES))]
    assert bad == []
    rows = {r.clip: r for r in report.rows}
    for n in STATES + BRIDGES:
        assert rows[n].speed_m_s <= 12.0 and rows[n].skate_pct <= 5.0, n
        assert rows[n].accel_m_s2 <= 270.0 or n == "suicide", n


def test_the_moves_touch_the_floor_as_they_should(sk):
    """What the sheets show, measured: the knee drop's right knee and the suicide's upper
    back reach the floor; the kip-up leaves it (declared airborne) and lands on its feet;
    CCs keep both hands down (the hop-switch lifts them a centimetre)."""
    def pos(name):
        c = load_clip(BUILT_DIR / f"{name}.npz")
        from sequencer.core.kinematics import forward_kinematics
        return forward_kinematics(sk, c.rotations, c.root_translation)[0]
    r = sk.radius
    knee = sk.index("knee_r")
    p = pos("kneedrop")
    assert (p[8:17, knee, 1] - r[knee]).min() <= 0.03
    p = pos("suicide")
    back = [sk.index(j) for j in ("spine_4", "spine_5")]
    assert (p[20:, back, 1] - r[back]).min() <= 0.03
    p = pos("kipup")
    low = (p[:, :, 1] - r).min(axis=1)
    assert low[15:20].min() > 0.03 and low[-1] <= 0.03
    p = pos("footwork.cc")
    for j in ("palm_l", "palm_r"):     # on the floor; never more than 4 cm off it (the switch)
        h = p[:, sk.index(j), 1] - r[sk.index(j)]
        assert (h <= 0.03).mean() >= 0.8 and h.max() <= 0.04, j


# ----------------------------------------------------------------------------- in a score
@pytest.mark.parametrize("text, wants", [
    ("0:00 toprock\n0:02 kneedrop\n0:04 footwork.sixstep\n",
     ("toprock.to.kneedrop", "kneedrop", "kneedrop.to.footwork")),
    ("0:00 toprock\n0:02 coindrop\n0:04 footwork.sixstep\n", ("coindrop",)),
    ("0:00 footwork.sixstep\n0:02 standup\n0:04 toprock\n",
     ("footwork.to.standup", "standup", "standup.to.toprock")),
    ("0:00 windmill\n0:02 kipup\n0:04 toprock\n", ("windmill.to.kipup", "kipup", "kipup.to.toprock")),
    ("0:00 footwork.sixstep\n0:02 footwork.cc for 2s\n0:05 footwork.sixstep\n",
     ("sixstep.to.cc", "footwork.cc", "cc.to.sixstep")),
    ("0:00 toprock\n0:02 suicide hold 1s\n0:05 windmill\n",
     ("toprock.to.suicide", "suicide", "suicide.to.windmill")),
    ("0:00 toprock\n0:02 suicide hold 1s\n0:05 kipup\n0:07 toprock\n",
     ("toprock.to.suicide", "suicide", "suicide.to.kipup", "kipup", "kipup.to.toprock")),
])
def test_a_score_asking_for_the_move_by_name_bakes_clean(library, text, wants):
    plan, _ = bc.resolve_through(library, text, wants)
    bc.assert_bakes_clean(plan, library, every_bake_check=True)
