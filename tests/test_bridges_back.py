"""Issue 21 (routes of about 2 s at most) and issue 15 (the lint bar), helper HC's bridges
between the back moves and the hub: backspin.to.footwork (20 frames: a back shoulder roll
out of the spin onto the hands), footwork.to.backspin (20 frames: a dive over the hands
into a shoulder roll onto the back) and footwork.to.kipup (20 frames: up into a squat, a
sit-back and a roll onto the shoulders, the kip-up's start). Each is in the library within its length,
rebuilt from its key file it is the committed clip, it lints clean (check 11 included),
the machine routes through it, and a small score through it bakes with no speed,
acceleration or skating warning."""
from __future__ import annotations

import bridge_checks as bc  # (tests/ is on the path)
from bridge_checks import report  # noqa: F401  (the lint report fixture)
import numpy as np
import pytest

# clip -> (from state, to state, the most frames it may have: issue 21's route table)
BRIDGES = {
    "backspin.to.footwork": ("backspin", "footwork.sixstep", 20),
    "footwork.to.backspin": ("footwork.sixstep", "backspin", 20),
    "footwork.to.kipup": ("footwork.sixstep", "kipup", 20),
}
ENDS = ("backspin", "footwork.sixstep", "kipup")


# ----------------------------------------------------------------------------- the library
@pytest.mark.parametrize("name", BRIDGES)
def test_it_is_in_the_library_within_its_length(name, library):
    bc.assert_in_library(library, name, *BRIDGES[name])


def test_they_leave_and_enter_the_six_step_on_its_cycle(library):
    """The six-step is left at and entered on its frame 0, so its right-foot accents
    (10, 28, 46: assets/accents.toml) keep their place in the cycle."""
    assert bc.bridge(library, "footwork.to.backspin").exit_frames == (0,)
    assert bc.bridge(library, "footwork.to.kipup").exit_frames == (0,)
    assert bc.bridge(library, "backspin.to.footwork").entry_frame == 0


def test_the_committed_clips_are_what_their_key_files_build(sk, library):
    """Rebuilt from their key files (at the manifest's lengths) they match the committed
    clips, within build_compare's tolerance (builds differ in the last bit across CPUs)."""
    bc.assert_rebuilds(library, sk, BRIDGES)


# ----------------------------------------------------------------------------- the linter
def test_they_lint_clean(report):
    """Bridge ends (2 cm) and the step across each cut, floor, joints, speed (12 m/s),
    acceleration (270 m/s^2), skating (5 %), and check 11 on their edges (the rate a
    bridge plays at times its fastest joint): no violation names them or their edges."""
    bc.assert_lint_clean(report, BRIDGES)


def _track(sk, name):
    p = bc.track(sk, name)[1]
    return lambda joint: p[:, sk.index(joint)]


def test_out_of_the_backspin_it_rolls_back_over_a_shoulder_onto_the_hands(sk):
    """What the sheet shows, measured: it starts tucked on the upper back (the knees above
    the hips, the shoulders lowest), goes over backwards with the hips high over the head
    and a shoulder, not the crown alone, on the floor (f10), and ends crouched on both
    hands with the head above the hips."""
    j = _track(sk, "backspin.to.footwork")
    hips, head = j("spine_1_base")[:, 1], j("head")[:, 1]
    knees = np.maximum(j("knee_l")[:, 1], j("knee_r")[:, 1])
    shoulder = np.minimum(j("shoulder_l")[:, 1], j("shoulder_r")[:, 1])
    assert knees[0] > hips[0] + 0.15 and shoulder[0] < hips[0]           # the tuck
    assert hips[10] > head[10] + 0.3                                      # over the top
    assert shoulder[10] <= 0.08                                           # on the shoulder
    palms = np.minimum(j("palm_l")[:, 1], j("palm_r")[:, 1])
    assert palms[-1] < 0.05 and head[-1] > hips[-1] + 0.15                # the crouch


def test_into_the_backspin_it_dives_over_the_hands_into_a_shoulder_roll(sk):
    """What the sheet shows, measured: from the crouch (the head above the hips) the hips
    go up over the head with the left shoulder down (f10: a forward shoulder roll), and it
    lands tucked on the upper back, the knees above the hips."""
    j = _track(sk, "footwork.to.backspin")
    hips, head = j("spine_1_base")[:, 1], j("head")[:, 1]
    assert head[0] > hips[0] + 0.15
    assert hips[10] > head[10] + 0.3
    assert j("shoulder_l")[10, 1] <= 0.1
    knees = np.maximum(j("knee_l")[:, 1], j("knee_r")[:, 1])
    assert knees[-1] > hips[-1] + 0.15


def test_into_the_kip_up_it_squats_sits_back_and_rolls_onto_the_shoulders(sk):
    """What the sheet shows, measured: up from the crouch onto both feet in a squat (f8:
    the head well above the hips, the feet on the floor), down onto the seat (f12: the
    hips' surface on the floor), and rolled back onto the shoulders with the feet up over
    the body (the last frame: the head below the hips, the feet above both)."""
    j = _track(sk, "footwork.to.kipup")
    hips, head = j("spine_1_base")[:, 1], j("head")[:, 1]
    assert head[8] > hips[8] + 0.5
    assert j("foot_l")[8, 1] <= 0.05 and j("foot_r")[8, 1] <= 0.12
    assert hips[12] <= sk.radius[sk.index("spine_1_base")] + 0.03
    feet = np.minimum(j("foot_l")[:, 1], j("foot_r")[:, 1])
    assert head[-1] < hips[-1] and feet[-1] > hips[-1] + 0.3 and feet[-1] > head[-1] + 0.3


# ----------------------------------------------------------------------------- the machine
@pytest.mark.parametrize("name", BRIDGES)
def test_the_machine_routes_through_it(name, library):
    bc.assert_routes_through(library, name, *BRIDGES[name])


SCORES = {
    "backspin.to.footwork": "0:00 toprock\n0:02 footwork.sixstep\n0:04 backspin for 2s\n0:07 footwork.sixstep\n",
    "footwork.to.backspin": "0:00 toprock\n0:02 footwork.sixstep\n0:04 backspin for 2s\n0:07 footwork.sixstep\n",
    "footwork.to.kipup": "0:00 toprock\n0:02 footwork.sixstep\n0:04 kipup\n0:06 toprock\n",
}


@pytest.mark.parametrize("name", BRIDGES)
def test_a_score_through_it_bakes_clean(name, library):
    plan, _ = bc.resolve_through(library, SCORES[name], [name])
    bc.assert_bakes_clean(plan, library)
