"""Issue 21: the three-step (H14), a footwork loop in the footwork group beside the six-step
and the CCs, with its two bridges to and from the six-step. It is a state of the built-in
library, built from its key file, lint clean (check 11's speed_max included), keeps both
hands on the floor while the feet step in turn, and a score asking for it by name bakes
clean."""
from __future__ import annotations

import numpy as np
import pytest
import bridge_checks as bc  # tests/ is on the path
from clip_lint import lint_clips

from sequencer.authoring.build import BUILT_DIR, KEYS_DIR
from sequencer.core.clip import load_clip
from sequencer.core.kinematics import forward_kinematics


STATE = "footwork.threestep"
BRIDGES = ("sixstep.to.threestep", "threestep.to.sixstep")
OTHERS = ("footwork.sixstep",)


@pytest.fixture(scope="module")
def report(sk, library):
    return lint_clips(library, sk, (STATE,) + BRIDGES + OTHERS)


# ----------------------------------------------------------------------------- the library
def test_it_is_a_requestable_loop_in_the_footwork_group(library):
    st = library.states[STATE]
    assert st.requestable and not st.from_any and st.clip == STATE and st.is_loop
    assert STATE in library.groups["footwork"].variants
    assert (KEYS_DIR / f"{STATE}.toml").is_file() and (BUILT_DIR / f"{STATE}.npz").is_file()
    edges = {(b.src, b.dst): b.clip for b in library.bridges}
    assert edges[("footwork.sixstep", STATE)] == "sixstep.to.threestep"
    assert edges[(STATE, "footwork.sixstep")] == "threestep.to.sixstep"
    ok, bad = library.is_strongly_connected()
    assert ok, bad


def test_it_is_reachable_from_and_to_the_other_moves(library):
    from sequencer.fsm.graph import Graph
    from sequencer.fsm.route import route_after_leaving
    graph = Graph(library)
    for other in ("toprock", "footwork.sixstep", "footwork.cc", "windmill"):
        assert route_after_leaving(graph, other, STATE) is not None, other
        assert route_after_leaving(graph, STATE, other) is not None, other


@pytest.mark.parametrize("name", (STATE,) + BRIDGES)
def test_the_committed_clip_is_what_its_key_file_builds(name, sk, library, tmp_path):
    """Rebuilt from its key file it matches the committed clip (within build_compare's
    tolerance: builds differ in the last bit across CPUs), and two builds are the same bytes."""
    bc.assert_rebuilds(library, sk, [name], tmp_path)


# ----------------------------------------------------------------------------- the linter
def test_it_and_its_bridges_lint_clean(report, library):
    """Seams, bridge ends (2 cm) and the step across each cut, contacts ([expect]), floor,
    joints, speed (12 m/s), acceleration (270 m/s^2), skating (5 %), and check 11: its
    speed_max times its fastest joint stays within 12 m/s (and 270 m/s^2)."""
    mine = {STATE, *BRIDGES}
    bad = [v.format() for v in report.violations
           if v.check != "graph" and (v.clip in mine or STATE in v.clip)]
    assert bad == []
    rows = {r.clip: r for r in report.rows}
    for n in mine:
        assert rows[n].speed_m_s <= 12.0 and rows[n].skate_pct <= 5.0, n
        assert rows[n].accel_m_s2 <= 270.0, n
    row, smax = rows[STATE], library.states[STATE].speed_max
    assert smax * row.speed_m_s <= 12.0 and smax ** 2 * row.accel_m_s2 <= 270.0
    assert row.seam_cm is not None and row.seam_cm <= 2.0
    for b in BRIDGES:
        assert rows[b].bridge_cm is not None and rows[b].bridge_cm <= 2.0, b


def test_hands_hold_the_floor_and_the_feet_walk_a_triangle(sk):
    """What the sheet shows, measured: both palms down on every frame and still; one foot
    always down; the right foot steps through to the left side (past the body's middle),
    the left leg kicks out wide to the left, then both come home behind; mirrored."""
    c = load_clip(BUILT_DIR / f"{STATE}.npz")
    p = forward_kinematics(sk, c.rotations, c.root_translation)[0]
    r = sk.radius
    h = {j: p[:, sk.index(j), 1] - r[sk.index(j)] for j in ("palm_l", "palm_r", "foot_l", "foot_r")}
    for j in ("palm_l", "palm_r"):
        assert h[j].max() <= 0.03, j
        xz = p[:, sk.index(j)][:, [0, 2]]
        assert np.linalg.norm(xz - xz[0], axis=1).max() <= 0.02, j
    assert (np.minimum(h["foot_l"], h["foot_r"]) <= 0.02).all()
    fl, fr = p[:, sk.index("foot_l")], p[:, sk.index("foot_r")]
    assert fr[12, 0] > 0.2 and fr[12, 2] > 0.0             # stepped through, to the left
    assert fl[17, 0] > 0.6 and h["foot_l"][17] > 0.05      # kicked out wide, off the floor
    assert fl[42, 0] < -0.2 and fl[42, 2] > 0.0            # mirrored: the left steps through
    assert fr[47, 0] < -0.6 and h["foot_r"][47] > 0.05     # ... and the right kicks out
    for f in (0, 30):                                      # home: both feet behind, down
        assert fl[f, 2] < -0.2 and fr[f, 2] < -0.2 and max(h["foot_l"][f], h["foot_r"][f]) <= 0.02
    assert np.ptp(c.root_translation[:, [0, 2]], axis=0).max() < 0.25   # no travel: on its spot


# ----------------------------------------------------------------------------- in a score
def test_a_score_asking_for_it_by_name_bakes_clean(library):
    text = "0:00 footwork.sixstep\n0:02 footwork.threestep for 3s\n0:06 footwork.sixstep\n"
    plan, _ = bc.resolve_through(library, text, ("sixstep.to.threestep", STATE,
                                                 "threestep.to.sixstep"))
    bc.assert_bakes_clean(plan, library, every_bake_check=True)
