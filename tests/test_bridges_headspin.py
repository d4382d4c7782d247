"""Issue 21 (routes of about 2 s at most): the headspin's bridges to and from the hub (HA).
`drill.to.footwork` and `glide.to.footwork` are drop-outs (the spin stops on the hands,
the legs come down and the crown lifts into the six-step's crouch), `footwork.to.glide`
the way in (the head goes down by the hands, the legs kick up into the glide's V). Each
is in the built-in library within the route table's length, built from its key file, lint
clean (check 11 included, no known-violation row), shaped as its sheet shows (measured
here), used by the machine's quickest routes, and a score through all three bakes within
real breaking's limits."""
from __future__ import annotations

import bridge_checks as bc  # (tests/ is on the path)
from bridge_checks import report  # noqa: F401  (the lint report fixture)
import numpy as np
import pytest

from sequencer.core import quat as Q

# clip -> (from, to, most frames the route table allows: /work/notes/phase.md, issue 21)
BRIDGES = {
    "drill.to.footwork": ("headspin.drill", "footwork.sixstep", 24),
    "glide.to.footwork": ("headspin.glide", "footwork.sixstep", 24),
    "footwork.to.glide": ("footwork.sixstep", "headspin.glide", 20),
}
ENDS = ("headspin.drill", "headspin.glide", "footwork.sixstep")


# ----------------------------------------------------------------------------- the library
def test_they_are_bridges_of_the_library_within_the_route_table(library):
    for clip, (src, dst, most) in BRIDGES.items():
        b = bc.assert_in_library(library, clip, src, dst, most)
        assert b.entry_frame == 0, clip        # footwork's accents (10/28/46) stay where they are


@pytest.mark.parametrize("name", sorted(BRIDGES))
def test_the_committed_clip_is_what_its_key_file_builds(name, sk, library, tmp_path):
    """Rebuilt from its key file it matches the committed clip (within build_compare's
    tolerance: builds differ in the last bit across CPUs), and two builds are the same bytes."""
    bc.assert_rebuilds(library, sk, [name], tmp_path)


# ----------------------------------------------------------------------------- the linter
def test_they_lint_clean(report, library):
    """Bridge ends (2 cm) and the step across each cut, contacts, floor, joints, speed
    (12 m/s), acceleration (270 m/s^2), skating (5 %), and check 11: the rate the machine
    may play each at (its rate_limit, else the lower of its ends' speed_max) times its
    fastest joint stays within 12 m/s and 270 m/s^2. None has a known-violation row."""
    bc.assert_lint_clean(report, BRIDGES, cuts=False)
    bc.assert_within_check_11(report, library, BRIDGES)
    bc.assert_no_known_row(BRIDGES)


# ----------------------------------------------------------------------------- the shapes
@pytest.mark.parametrize("name,spin", [("drill.to.footwork", 36.0), ("glide.to.footwork", 18.0)])
def test_a_drop_out_stops_the_spin_on_the_hands_and_lands_in_the_crouch(name, spin, sk):
    """What the sheet shows, measured: on the crown, which pivots on its spot (still to
    2 cm), the spin (36 / 18 degrees a frame) slows to a stop by frame 10 while both hands
    come down and hold the floor; the legs come down from overhead (feet over 1.3 m) to the
    floor; the crown lifts off and the hands take the weight (the crouch's head 0.5 m up)."""
    c, p = bc.track(sk, name)
    J = sk.index
    crown = p[:, J("crown")]
    yaw = np.degrees(np.unwrap(Q.yaw_angle(c.rotations[:, 0].astype(np.float64))))
    rate = np.diff(yaw)
    assert rate[0] == pytest.approx(spin, abs=1.0)                   # leaves at the spin's rate
    assert rate[:10].max() <= rate[0] + 0.5                          # ... never faster
    assert rate[5:10].mean() <= 0.4 * spin                           # ... slowing
    assert abs(rate[9]) < 3.0 and abs(rate[10]) < 3.0                # stopped by frame 10
    down = slice(0, 12)
    assert crown[down, 1].max() <= 0.03                              # the crown bears weight
    assert np.linalg.norm(crown[down][:, [0, 2]] - crown[0, [0, 2]], axis=1).max() <= 0.02
    palms = p[:, [J("palm_l"), J("palm_r")], 1]
    assert palms[10:18].max() <= 0.04                                # both hands on the floor
    assert palms[:3].min() > 0.05                                    # ... that came down to it
    feet = p[:, [J("foot_l"), J("foot_r")], 1]
    assert feet[0].min() > 1.3 and feet[-1].max() <= 0.04
    assert crown[-1, 1] >= 0.5


def test_the_way_in_puts_the_head_down_by_the_hands_and_kicks_up(sk):
    """From the crouch (head 0.6 m up, feet down) the crown comes down by frame 10 and holds
    its spot to the end (within 3 cm: over the last frames it creeps onto the glide's pivot,
    under 1.5 cm a frame, slower than a skate's 0.45 m/s), the hands hold the floor while it lands (a palm down on
    frames 0-9, both on 6-9), the feet rise over 1.5 m into the V, and the spin builds to the
    glide's 18 degrees a frame."""
    c, p = bc.track(sk, "footwork.to.glide")
    J = sk.index
    crown = p[:, J("crown")]
    assert crown[0, 1] >= 0.55 and p[0, [J("foot_l"), J("foot_r")], 1].max() <= 0.04
    held = crown[10:]
    assert held[:, 1].max() <= 0.03
    assert np.linalg.norm(held[:, [0, 2]] - held[0, [0, 2]], axis=1).max() <= 0.03
    assert np.linalg.norm(np.diff(held[:, [0, 2]], axis=0), axis=1).max() <= 0.45 / 30
    palms = p[:, [J("palm_l"), J("palm_r")], 1]
    assert palms[:10].min(axis=1).max() <= 0.04 and palms[6:10].max() <= 0.04
    assert p[-1, [J("foot_l"), J("foot_r")], 1].min() >= 1.5
    yaw = np.degrees(np.unwrap(Q.yaw_angle(c.rotations[:, 0].astype(np.float64))))
    assert np.diff(yaw)[-1] == pytest.approx(18.0, abs=1.5)


# ----------------------------------------------------------------------------- the machine
def test_the_quickest_routes_go_through_them(library):
    for clip, (src, dst, _) in BRIDGES.items():
        bc.assert_routes_through(library, clip, src, dst)


SCORE = ("0:00 toprock\n0:04 headspin.drill\n0:06 footwork.sixstep\n0:09 headspin.glide\n"
         "0:11 footwork.sixstep\n")


def test_a_score_through_them_bakes_within_the_limits(library):
    """The plan goes toprock -> footwork -> glide (footwork.to.glide) -> drill, drops out
    to footwork (drill.to.footwork), goes back in (footwork.to.glide) and drops out of the
    glide (glide.to.footwork); baked with the bake checks `sequence check` runs: no joint
    over 12 m/s or 270 m/s^2, skating on at most 5 % of contact frames; deterministic."""
    plan, clips = bc.resolve_through(library, SCORE, BRIDGES)
    assert clips.index("drill.to.footwork") < clips.index("glide.to.footwork")
    warnings, figures = bc.assert_bakes_clean(plan, library, every_bake_check=True)
    assert not [w.message for w in warnings if "late" in w.message]
    assert figures["accel_m_s2"] <= 270.0
