"""Issue 21 (routes of about 2 s at most) and issue 15 (the lint bar), helper HB's bridges
between the flare, the swipe and the hub: flare.to.footwork (18 frames: out of the flare's
right side the legs come down over the supporting hand into the six-step),
swipe.to.footwork (18 frames: from the crab the swipe lands in, the body pushes up onto
the feet, low, turns on the right foot and drops onto the hands) and footwork.to.swipe
(20 frames: the right leg kicks through, the hips turn over belly up and the body sits back
into the swipe's crab, pivoting on the left foot). Each is in the library within its length,
rebuilt from its key file it is the committed clip, it lints clean (check 11 included),
the machine routes through it, what its sheet shows is measured, and a small score
through it bakes with no speed, acceleration or skating warning."""
from __future__ import annotations

import bridge_checks as bc  # (tests/ is on the path)
from bridge_checks import report  # noqa: F401  (the lint report fixture)
import numpy as np
import pytest

from sequencer.authoring.build import BUILT_DIR
from sequencer.core.clip import load_clip
from sequencer.core.kinematics import forward_kinematics

# clip -> (from state, to state, the most frames it may have: issue 21's route table)
BRIDGES = {
    "flare.to.footwork": ("flare", "footwork.sixstep", 24),
    "swipe.to.footwork": ("swipe", "footwork.sixstep", 24),
    "footwork.to.swipe": ("footwork.sixstep", "swipe", 24),
}
ENDS = ("flare", "swipe", "footwork.sixstep")


# ----------------------------------------------------------------------------- the library
@pytest.mark.parametrize("name", BRIDGES)
def test_it_is_in_the_library_within_its_length(name, library):
    bc.assert_in_library(library, name, *BRIDGES[name])


def test_the_flare_is_left_on_its_side_and_the_six_step_entered_before_its_exit(library):
    """flare.to.footwork leaves the flare at its right side (f24, the legs coming down
    over the right hand) and enters the six-step at f50, so it waits 4 frames for the
    six-step's exit 0 and keeps the six-step's accents (10, 28, 46) in their place."""
    b = bc.bridge(library, "flare.to.footwork")
    assert b.exit_frames == (24,) and b.entry_frame == 50
    assert library.states["footwork.sixstep"].frames - b.entry_frame <= 4


def test_the_swipe_is_left_in_its_crab_and_the_six_step_entered_on_its_exit(library):
    """swipe.to.footwork leaves the swipe in the crab it lands in (f18: the feet down
    since f16, the swipe's accent) and enters the six-step at its frame 0."""
    b = bc.bridge(library, "swipe.to.footwork")
    assert b.exit_frames == (18,) and b.entry_frame == 0


def test_the_six_step_is_left_at_its_home_into_the_swipes_crab(library):
    """footwork.to.swipe leaves the six-step at its frame 0 (its accents keep their place)
    and enters the swipe at its f0, in the crab before its right hand plants (f5)."""
    b = bc.bridge(library, "footwork.to.swipe")
    assert b.exit_frames == (0,) and b.entry_frame == 0


def test_the_committed_clips_are_what_their_key_files_build(sk, library):
    """Rebuilt from their key files (at the manifest's lengths) they match the committed
    clips, within build_compare's tolerance (builds differ in the last bit across CPUs)."""
    bc.assert_rebuilds(library, sk, BRIDGES)


# ----------------------------------------------------------------------------- the linter
def test_they_lint_clean(report, library):
    """Bridge ends (2 cm) and the step across each cut, floor, joints, speed (12 m/s),
    acceleration (270 m/s^2), skating (5 %), and check 11 on their edges (the rate a
    bridge may play at times its fastest joint): no violation names them or their edges."""
    bc.assert_lint_clean(report, BRIDGES)


def test_nothing_is_dragged_over_the_floor(sk):
    """No part of the body (not only the hands and feet the skate check watches: knees,
    ankles, wrists, the head) lies on the floor while sliding faster than 2.5 m/s across
    it (the legs coming down are not swept along the floor)."""
    for name in BRIDGES:
        p = bc.track(sk, name)[1]
        low = p[:, :, 1] - sk.radius[None]
        slide = np.linalg.norm(np.diff(p[:, :, [0, 2]], axis=0), axis=-1) * 30.0
        dragged = (low[1:] < 0.02) & (slide > 2.5)
        assert not dragged.any(), (name, [(int(f) + 1, sk.names[j])
                                          for f, j in zip(*np.nonzero(dragged))])


def test_the_flare_comes_down_over_its_supporting_hand(sk):
    """What the sheet shows, measured: the right hand that holds the flare's side holds
    its spot on the floor through the whole bridge (within 3.5 cm of it as the wrist rolls
    over the hand; the contact rule's gap is 5 cm) (the six-step is placed so its right
    hand's spot is that one); the legs start high (the feet over 1.1 m) and come down, the
    right foot landing on the floor by f15 and holding its spot to the end (the six-step's
    f46 step); the hips end low in the crouch (under 0.35 m)."""
    p = bc.track(sk, "flare.to.footwork")[1]
    palm = p[:, sk.index("palm_r")]
    assert np.abs(palm[:, 1] - sk.radius[sk.index("palm_r")]).max() <= 0.035
    assert np.linalg.norm(palm[:, [0, 2]] - palm[0, [0, 2]], axis=1).max() <= 0.02
    feet = p[:, sk.indices(["foot_l", "foot_r"])]
    assert feet[0, :, 1].min() > 1.1
    foot = p[15:, sk.index("foot_r")]
    assert np.abs(foot[:, 1] - sk.radius[sk.index("foot_r")]).max() <= 0.01
    assert np.linalg.norm(foot[:, [0, 2]] - foot[-1, [0, 2]], axis=1).max() <= 0.02
    assert p[-1, sk.index("spine_1_base"), 1] < 0.35


def test_the_swipe_turns_down_on_its_right_foot_low(sk):
    """What the sheet shows, measured: the right foot holds its crab spot on the floor
    the whole bridge (the six-step is placed so its right foot's step is that spot); the
    push up off the crab stays low (the hips under 0.75 m: a crouch, not standing up);
    the right hand comes down (within 3 cm of the floor from f16; the left is in the air
    as the six-step has it at its f0) and the bridge ends in the six-step's crouch (the
    hips under 0.35 m)."""
    p = bc.track(sk, "swipe.to.footwork")[1]
    foot = p[:, sk.index("foot_r")]
    assert np.abs(foot[:, 1] - sk.radius[sk.index("foot_r")]).max() <= 0.02
    assert np.linalg.norm(foot[:, [0, 2]] - foot[0, [0, 2]], axis=1).max() <= 0.02
    hips = p[:, sk.index("spine_1_base"), 1]
    assert hips.max() < 0.75 and hips[-1] < 0.35
    assert p[16:, sk.index("palm_r"), 1].max() - sk.radius[sk.index("palm_r")] <= 0.03


def test_the_six_step_sits_back_into_the_crab_on_its_left_foot(sk):
    """What the sheet shows, measured: the left foot holds its spot on the floor the whole
    bridge (it turns on it); the left hand takes the weight while the right leg kicks
    through (on the floor, still, over f8-11); the body turns over from belly down to belly
    up (the chest's forward axis from pointing at the floor to pointing up), low (the hips
    under 0.75 m)."""
    from sequencer.core import quat as Q
    c = load_clip(BUILT_DIR / "footwork.to.swipe.npz")
    p, w = forward_kinematics(sk, c.rotations, c.root_translation)
    foot = p[:, sk.index("foot_l")]
    assert np.abs(foot[:, 1] - sk.radius[sk.index("foot_l")]).max() <= 0.02
    assert np.linalg.norm(foot[:, [0, 2]] - foot[0, [0, 2]], axis=1).max() <= 0.02
    palm = p[8:12, sk.index("palm_l")]
    assert np.abs(palm[:, 1] - sk.radius[sk.index("palm_l")]).max() <= 0.02
    assert np.linalg.norm(palm[:, [0, 2]] - palm[0, [0, 2]], axis=1).max() <= 0.02
    belly = Q.rotate(w[:, 0], np.array([0.0, 0.0, 1.0]))[:, 1]   # the hips' forward axis, up
    assert belly[0] < -0.5 and belly[-1] > 0.5
    assert p[:, sk.index("spine_1_base"), 1].max() < 0.75


# ----------------------------------------------------------------------------- the machine
@pytest.mark.parametrize("name", BRIDGES)
def test_the_machine_routes_through_it(name, library):
    bc.assert_routes_through(library, name, *BRIDGES[name])


SCORES = {
    "flare.to.footwork": "0:00 toprock\n0:02 flare x2\n0:06 footwork.sixstep\n",
    # (the swipe's own feet bake past 270 m/s^2 when it plays at rate 1.00: its 25 fps
    # clip resampled at 30 fps, whatever bridge follows, HD's note in tests/test_bridges_misc
    # .py; the next requests are timed so the swipes play a little slower, as
    # scores/swipe.txt's do at 0.98)
    "swipe.to.footwork": ("0:00 toprock\n0:03 windmill for 2s\n0:05.5 swipe x2\n"
                          "0:09.5 footwork.sixstep\n"),
    "footwork.to.swipe": ("0:00 toprock\n0:02 footwork.sixstep x2\n0:06 swipe x2\n"
                          "0:10.2 footwork.sixstep\n"),
}


@pytest.mark.parametrize("name", BRIDGES)
def test_a_score_through_it_bakes_clean(name, library):
    plan, _ = bc.resolve_through(library, SCORES[name], [name])
    bc.assert_bakes_clean(plan, library)
