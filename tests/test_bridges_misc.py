"""Issue 21 (routes of about 2 s at most) and issue 15 (the lint bar), helper HD's bridges:
the re-timed 1990.to.footwork (32 -> 24 frames), the new suicide.to.footwork (20 frames:
up off the back into the six-step, the suicide's way out to the hub) and windmill.to.swipe
(30 frames, made lint clean: it was the library's last row in tests/data/lint_known.toml).
Each is in the library at its length, rebuilt from its key file it is the committed clip,
it lints clean (check 11 included), the machine routes through it, and a small score
through it bakes with no speed, acceleration or skating warning."""
from __future__ import annotations

import bridge_checks as bc  # (tests/ is on the path)
from bridge_checks import report  # noqa: F401  (the lint report fixture)
import numpy as np
import pytest

# clip -> (from state, to state, the most frames it may have: issue 21's route table)
BRIDGES = {
    "1990.to.footwork": ("handspin.1990", "footwork.sixstep", 24),
    "suicide.to.footwork": ("suicide", "footwork.sixstep", 20),
    "windmill.to.swipe": ("windmill", "swipe", 30),
}
ENDS = ("handspin.1990", "footwork.sixstep", "suicide", "windmill", "swipe")


# ----------------------------------------------------------------------------- the library
@pytest.mark.parametrize("name", BRIDGES)
def test_it_is_in_the_library_within_its_length(name, library):
    bc.assert_in_library(library, name, *BRIDGES[name])


def test_the_committed_clips_are_what_their_key_files_build(sk, library):
    """Rebuilt from their key files (at the manifest's lengths) they match the committed
    clips, within build_compare's tolerance (builds differ in the last bit across CPUs;
    the build's own determinism is the builder's tests')."""
    bc.assert_rebuilds(library, sk, BRIDGES)


# ----------------------------------------------------------------------------- the linter
def test_they_lint_clean(report, library):
    """Bridge ends (2 cm) and the step across each cut, floor, joints, speed (12 m/s),
    acceleration (270 m/s^2), skating (5 %), and check 11 on their edges (the rate a
    bridge plays at times its fastest joint): no violation names them or their edges."""
    bc.assert_lint_clean(report, BRIDGES)


def test_windmill_to_swipe_is_out_of_the_ratchet():
    """The lint ratchet's baseline no longer carries windmill.to.swipe (it skated 8.6 %)."""
    bc.assert_no_known_row(["windmill.to.swipe"])


def test_the_suicide_rolls_up_over_its_hips_into_the_crouch(sk):
    """What the sheet shows, measured: it starts flat on the back (the hips low, the head
    as low as the hips), sits up with the knees pulled in (f6: the knees over the hips,
    the head up), and ends crouched over the hands facing where the feet pointed (the
    head ahead of the hips, towards the suicide's feet), the right foot held still on the
    floor from f9."""
    p = bc.track(sk, "suicide.to.footwork")[1]
    hips, head = p[:, sk.index("spine_1_base")], p[:, sk.index("head")]
    knee_l, knee_r = p[:, sk.index("knee_l")], p[:, sk.index("knee_r")]
    feet = (p[0, sk.index("ankle_l")] + p[0, sk.index("ankle_r")]) / 2
    assert hips[0, 1] < 0.2 and head[0, 1] < 0.25                       # lying
    assert min(knee_l[6, 1], knee_r[6, 1]) > hips[6, 1] + 0.2            # knees pulled in
    assert head[6, 1] > hips[6, 1] + 0.3                                 # sitting up
    toward_feet = (feet - hips[0])[[0, 2]]
    toward_feet /= np.linalg.norm(toward_feet)
    assert np.dot((head[-1] - hips[-1])[[0, 2]], toward_feet) > 0.3      # leaning over the feet
    foot = p[9:, sk.index("foot_r")]
    assert np.abs(foot[:, 1] - sk.radius[sk.index("foot_r")]).max() <= 0.03
    assert np.linalg.norm(foot[:, [0, 2]] - foot[-1, [0, 2]], axis=1).max() <= 0.02


# ----------------------------------------------------------------------------- the machine
@pytest.mark.parametrize("name", BRIDGES)
def test_the_machine_routes_through_it(name, library):
    bc.assert_routes_through(library, name, *BRIDGES[name])


SCORES = {
    "1990.to.footwork": "0:00 footwork.sixstep\n0:02 handspin.1990 for 2s\n0:05 footwork.sixstep\n",
    "suicide.to.footwork": "0:00 toprock\n0:02 suicide\n0:04 footwork.sixstep\n",
    # (scores/swipe.txt's timing; until the swipe's landing was re-eased, a swipe played at
    # rate 1.00 read 290-310 m/s^2 resampled at 30 fps: tests/test_lint_resampled.py)
    "windmill.to.swipe": "0:00 toprock\n0:03 windmill for 2s\n0:05.5 swipe x3\n0:12.5 toprock\n",
}


@pytest.mark.parametrize("name", BRIDGES)
def test_a_score_through_it_bakes_clean(name, library):
    plan, _ = bc.resolve_through(library, SCORES[name], [name])
    bc.assert_bakes_clean(plan, library)
