"""Issue 21, vocabulary B: backspin, turtle, the 1990, the baby freeze, the headstand freeze
and the air chair (a freeze for a dancer above skill 1). Each is a state of the built-in
library, built from its key file, lint clean, requestable by name in a score that bakes
clean; the air chair's skill limit is data (``min_skill`` / ``skill_fallback``) that the
state machine honours."""
from __future__ import annotations

import numpy as np
import pytest
import bridge_checks as bc  # tests/ is on the path
from clip_lint import lint_clips

from sequencer.authoring.build import BUILT_DIR, KEYS_DIR
from sequencer.checks.lint import load_bands, load_expectations
from sequencer.core.clip import load_clip
from sequencer.core.errors import AssetError, ScoreError
from sequencer.core.kinematics import forward_kinematics
from sequencer.library.manifest import DEFAULT_LIBRARY_PATH, load_library


#: state -> its clip, and what the state needs around it to lint (the bridges' other ends)
STATES = ("backspin", "turtle", "handspin.1990", "freeze.baby", "freeze.headstand", "freeze.airchair")
LOOPS = ("backspin", "turtle", "handspin.1990")
FREEZES = ("freeze.baby", "freeze.headstand", "freeze.airchair")
#: the bridges of my own authoring (the freezes reuse the chair's bridge clips)
BRIDGES = ("windmill.to.backspin", "backspin.to.windmill", "footwork.to.turtle", "turtle.to.footwork",
           "footwork.to.1990", "1990.to.footwork")
#: bridges that still skate, held by the ratchet in tests/test_lint.py, not here: none now
#: (the windmill<->backspin bridges lint clean since bb928cc, 0 % skate), so skate <= 5 % is
#: asserted for every bridge above
SKATING_BRIDGES: set[str] = set()
OTHERS = ("windmill", "footwork.sixstep", "freeze.chair", "toprock", "footwork.to.freeze",
          "freeze.to.footwork", "getup")


@pytest.fixture(scope="module")
def report(sk, library):
    return lint_clips(library, sk, STATES + BRIDGES + OTHERS)


# ----------------------------------------------------------------------------- the library
def test_each_move_is_a_state_with_its_key_file_and_built_clip(library):
    for name in STATES:
        st = library.states[name]
        assert st.requestable and st.posture == "floor" and st.clip == name
        assert (KEYS_DIR / f"{name}.toml").is_file() and (BUILT_DIR / f"{name}.npz").is_file()
    for name in LOOPS:
        assert library.states[name].is_loop
    for name in FREEZES:
        st = library.states[name]
        assert not st.is_loop and st.hold_frame is not None and st.group == "freeze"
        assert name in library.groups["freeze"].variants


def test_each_move_can_be_entered_and_left(library):
    """Reachable from the entry state and back (the graph is strongly connected), by
    bridges of its own: windmill <-> backspin, footwork -> each freeze -> footwork / toprock."""
    ok, bad = library.is_strongly_connected()
    assert ok, bad
    edges = {(b.src, b.dst) for b in library.bridges}
    assert {("windmill", "backspin"), ("backspin", "windmill")} <= edges
    for loop in ("turtle", "handspin.1990"):
        assert {("footwork.sixstep", loop), (loop, "footwork.sixstep")} <= edges
    for f in FREEZES:
        assert {("footwork.sixstep", f), (f, "footwork.sixstep"), (f, "toprock")} <= edges


@pytest.mark.parametrize("name", STATES + BRIDGES)
def test_the_committed_clip_is_what_its_key_file_builds(name, sk, library, tmp_path):
    """Rebuilt from its key file it matches the committed clip (within build_compare's
    tolerance: builds differ in the last bit across CPUs), and two builds are the same bytes."""
    bc.assert_rebuilds(library, sk, [name], tmp_path)


# ----------------------------------------------------------------------------- the linter
def test_the_moves_lint_clean(report):
    """Seams, contacts, floor, joints, speed, acceleration, skating and the yaw band: no
    violation on any of the new states (the freezes' bridges are the chair's own)."""
    bad = [v.format() for v in report.violations if v.clip in STATES and v.check != "graph"]
    assert bad == []
    rows = {r.clip: r for r in report.rows}
    for n in STATES:
        assert rows[n].speed_m_s <= 12.0 and rows[n].accel_m_s2 <= 270.0 and rows[n].skate_pct <= 5.0


def test_the_bridges_meet_their_ends_and_keep_to_the_speed_limits(report):
    """Endpoints within 2 cm and the step across each cut (checks 2, 2b); speed and
    acceleration within the real-breaking bounds. (Their skating is the ratchet's.)"""
    rows = {r.clip: r for r in report.rows}
    for n in BRIDGES:
        bad = [v.format() for v in report.violations if v.clip == n and v.check != "skate"]
        assert bad == [], n
        assert rows[n].bridge_cm <= 2.0 and rows[n].speed_m_s <= 12.0 and rows[n].accel_m_s2 <= 270.0
        if n not in SKATING_BRIDGES:
            assert rows[n].skate_pct <= 5.0
    for v in report.violations:          # the freezes' entries and exits (the chair's clips)
        assert not (v.check.startswith("bridge") and any(f in v.clip for f in FREEZES)), v.format()


def test_each_loop_spins_as_its_band_says_and_the_contact_turns_on_the_spot(report):
    bands = load_bands()
    rows = {r.clip: r for r in report.rows}
    for n in LOOPS:
        band = bands[n]
        assert band.lo is not None and band.lo <= abs(rows[n].yaw_rev_s) <= band.hi, n
    assert 1.0 <= abs(rows["backspin"].yaw_rev_s) <= 3.0
    assert 1 / 3.0 <= abs(rows["turtle"].yaw_rev_s) <= 1 / 1.2
    assert 1.0 <= abs(rows["handspin.1990"].yaw_rev_s) <= 3.0


def test_each_move_declares_its_contacts_as_data():
    exp = load_expectations()
    assert {e for g, _ in exp["backspin"].any for e in g} == {"spine_4", "spine_5"}
    baby = exp["freeze.baby"]
    assert {e for e, _ in baby.each} == {"palm_l", "palm_r"}
    assert dict(baby.near)["head"] <= 0.05
    assert {j for j, _, _ in baby.braced} == {"elbow_r", "knee_l"}    # knee on the elbow
    turtle = exp["turtle"]
    assert {e for e, _ in turtle.each} == {"palm_l", "palm_r"}
    assert [({*g}, f) for g, f in turtle.any] == [({"palm_l", "palm_r"}, 1.0)]     # walks on them
    assert {j for j, _, _ in turtle.braced} == {"elbow_l", "elbow_r"}             # in the belly
    assert {e for e, _ in exp["handspin.1990"].each} == {"palm_r"}                # one hand
    assert {e for e, _ in exp["freeze.headstand"].each} == {"crown", "palm_l", "palm_r"}  # a tripod
    air = exp["freeze.airchair"]
    assert {e for e, _ in air.each} == {"palm_r"}                      # one hand
    assert {j for j, _, _ in air.braced} == {"elbow_r"}


def _hold_pose(sk, name):
    c = load_clip(BUILT_DIR / f"{name}.npz")
    return forward_kinematics(sk, c.rotations, c.root_translation)[0][20]


def test_the_1990_turns_on_one_hand_upside_down_over_it(sk):
    """The support hand holds its spot all the way round (it pivots, it does not slide), the
    body is upside down (the hips above the head) and its weight is over the hand."""
    c = load_clip(BUILT_DIR / "handspin.1990.npz")
    pos = forward_kinematics(sk, c.rotations, c.root_translation)[0]
    palm, hips, head = (sk.index(j) for j in ("palm_r", "spine_1_base", "head"))
    assert np.ptp(pos[:, palm, [0, 2]], axis=0).max() <= 0.01
    assert (pos[:, hips, 1] - pos[:, head, 1] >= 0.4).all()
    w = sk.radius ** 3
    com = (pos * w[None, :, None]).sum(1) / w.sum()
    assert np.linalg.norm((com - pos[:, palm])[:, [0, 2]], axis=1).max() <= 0.05


def test_the_headstand_holds_its_crown_on_one_spot_with_the_legs_straight_up(sk):
    """While the crown is down (f10-42) it does not move; in the hold the hips are over
    the head, the feet over the hips, and the weight over the tripod of crown and hands."""
    c = load_clip(BUILT_DIR / "freeze.headstand.npz")
    pos = forward_kinematics(sk, c.rotations, c.root_translation)[0]
    crown, hips, head, foot = (sk.index(j) for j in ("crown", "spine_1_base", "head", "foot_l"))
    assert np.ptp(pos[10:43, crown], axis=0).max() <= 0.005
    assert (pos[10:43, crown, 1] - sk.radius[crown] <= 0.01).all()
    p = pos[26]
    assert p[foot, 1] > p[hips, 1] + 0.7 > p[head, 1] + 1.2
    w = sk.radius ** 3
    com = (p * w[:, None]).sum(0) / w.sum()
    base = p[[crown, sk.index("palm_l"), sk.index("palm_r")]].mean(0)
    assert np.linalg.norm((com - base)[[0, 2]]) <= 0.05


def test_the_air_chair_is_held_high_on_one_hand_over_its_centre_of_mass(sk):
    """Its head well off the floor (the chair's is by it), the left hand up in the air,
    and the body's centre of mass (joints weighted by their volume) over the one hand."""
    p, chair = _hold_pose(sk, "freeze.airchair"), _hold_pose(sk, "freeze.chair")
    r = sk.radius
    head, palm_l, palm_r = (sk.index(j) for j in ("head", "palm_l", "palm_r"))
    assert p[head, 1] - r[head] >= 0.25 and chair[head, 1] - r[head] <= 0.15
    assert p[palm_l, 1] >= 0.5 and p[palm_r, 1] - r[palm_r] <= 0.03
    w = r ** 3
    com = (p * w[:, None]).sum(0) / w.sum()
    assert np.linalg.norm((com - p[palm_r])[[0, 2]]) <= 0.05


# ----------------------------------------------------------------------------- in a score
def _bake_clean(library, text):
    from sequencer.api import bake, parse_score, resolve
    from sequencer.pipeline import with_bake_checks
    plan = resolve(parse_score(text, library=library), library)
    figures: dict = {}
    checked = with_bake_checks(plan, library, figures)
    bad = [w.message for w in checked.warnings if w.message.startswith("bake check")]
    return plan, checked, figures, bad


@pytest.mark.parametrize("text, wants", [
    ("0:00 windmill\n0:02 backspin for 2s\n0:05 windmill\n",
     ("backspin", "windmill.to.backspin", "backspin.to.windmill")),
    ("0:00 footwork.sixstep\n0:02 freeze.baby hold 1s\n0:05 footwork.sixstep\n", ("freeze.baby",)),
    ("0:00 footwork.sixstep\n0:02 freeze.headstand hold 1s\n0:06 footwork.sixstep\n",
     ("freeze.headstand",)),
    ("0:00 footwork.sixstep\n0:02 handspin.1990 for 2s\n0:06 footwork.sixstep\n",
     ("handspin.1990", "footwork.to.1990", "1990.to.footwork")),
    ("0:00 footwork.sixstep\n0:02 handspin for 1s\n", ("handspin.1990",)),   # the group name
    ("0:00 footwork.sixstep\n0:02 turtle for 2s\n", ("turtle", "footwork.to.turtle")),
    # a skilled dancer plays every move faster (skill scales the default speeds), so the
    # score asks for speed 1 to keep the footwork within the real-breaking bounds
    ("skill 1.2\n0:00 footwork.sixstep speed 1\n0:02 freeze.airchair hold 1s speed 1\n"
     "0:05 footwork.sixstep speed 1\n", ("freeze.airchair",)),
])
def test_a_score_asking_for_the_move_by_name_bakes_clean(library, text, wants):
    from sequencer.api import bake
    plan, checked, figures, bad = _bake_clean(library, text)
    clips = [s.clip for s in plan.segments]
    for name in wants:
        assert name in clips, (name, clips)
    assert bad == []
    assert figures["speed_m_s"] <= 12.0 and figures["accel_m_s2"] <= 270.0
    assert figures["skate_ratio"] <= 0.05
    assert not [w for w in plan.warnings if "skill" in w.message]
    a, b = bake(plan, library), bake(plan, library)
    assert np.array_equal(a.rotations, b.rotations)


# ----------------------------------------------------------------------------- skill
def test_the_air_chair_declares_its_skill_in_the_library(library):
    st = library.states["freeze.airchair"]
    assert st.min_skill is not None and st.min_skill > 1.0
    assert st.skill_fallback == "freeze.chair"
    assert library.states["freeze.chair"].min_skill is None


@pytest.mark.parametrize("skill", [0.5, 1.0])
def test_below_its_skill_the_air_chair_is_played_as_the_chair_with_a_warning(library, skill):
    from sequencer.api import parse_score, resolve
    text = f"skill {skill}\n0:00 footwork.sixstep\n0:02 freeze.airchair hold 1s\n0:05 footwork.sixstep\n"
    plan = resolve(parse_score(text, library=library), library)
    states = [s.state for s in plan.segments]
    assert "freeze.airchair" not in states and "freeze.chair" in states
    warn = [w for w in plan.warnings if "freeze.airchair needs skill" in w.message]
    assert len(warn) == 1 and warn[0].line == 3 and "plays freeze.chair instead" in warn[0].message


def test_at_its_skill_the_air_chair_plays(library):
    from sequencer.api import parse_score, resolve
    need = library.states["freeze.airchair"].min_skill
    text = f"skill {need:g}\n0:00 footwork.sixstep\n0:02 freeze.airchair hold 1s\n"
    plan = resolve(parse_score(text, library=library), library)
    assert "freeze.airchair" in [s.state for s in plan.segments]
    assert not [w for w in plan.warnings if "needs skill" in w.message]


def _library_with(tmp_path, extra: str):
    """The built-in manifest with ``extra`` appended (clips from the built-in folder)."""
    p = tmp_path / "library.toml"
    p.write_text(DEFAULT_LIBRARY_PATH.read_text(encoding="utf-8") + extra, encoding="utf-8")
    return p


def test_without_a_fallback_the_move_is_refused_at_the_request(tmp_path):
    from sequencer.api import parse_score, resolve
    extra = ('\n[[state]]\nname = "hard.freeze"\nkind = "oneshot"\nclip = "freeze.airchair"\n'
             'frames = 40\nhold_frame = 20\nexit_frames = [40]\nposture = "floor"\nmin_skill = 1.5\n'
             '\n[[bridge]]\nfrom = "footwork.sixstep"\nto = "hard.freeze"\nclip = "footwork.to.freeze"\n'
             'frames = 12\nexit_frames = [0]\n'
             '\n[[bridge]]\nfrom = "hard.freeze"\nto = "footwork.sixstep"\nclip = "freeze.to.footwork"\n'
             'frames = 12\n')
    lib = load_library(_library_with(tmp_path, extra), clip_dir=BUILT_DIR)
    text = "skill 1\n0:00 footwork.sixstep\n0:02 hard.freeze hold 1s\n"
    with pytest.raises(ScoreError) as e:
        resolve(parse_score(text, library=lib), lib)
    d = e.value.diagnostics[0]
    assert d.line == 3 and "hard.freeze needs skill 1.5" in d.message
    plan = resolve(parse_score("skill 1.5\n" + text.split("\n", 1)[1], library=lib), lib)
    assert "hard.freeze" in [s.state for s in plan.segments]


@pytest.mark.parametrize("fields, says", [
    ('min_skill = 5.0', "outside the [skill] range"),
    ('min_skill = "high"', "must be a finite number"),
    ('min_skill = 1.5\nskill_fallback = "freeze.nope"', "is not another state"),
    ('skill_fallback = "freeze.chair"', "skill_fallback without a min_skill"),
])
def test_a_wrong_skill_limit_in_a_manifest_is_a_located_error(tmp_path, fields, says):
    extra = ('\n[[state]]\nname = "odd.freeze"\nkind = "oneshot"\nclip = "freeze.chair"\n'
             f'frames = 40\nexit_frames = [40]\n{fields}\n')
    path = _library_with(tmp_path, extra)
    with pytest.raises(AssetError) as e:
        load_library(path, clip_dir=BUILT_DIR)
    assert str(path) in str(e.value) and says in str(e.value)
