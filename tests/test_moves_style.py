"""Issue 15, item 4: the re-authored flare, toprock and swipe read as the real moves.
Each test measures a defining feature of the move on its built clip (world joint
positions, metres, Y up), so a regression in the keys fails here and not only on screen.
The linter (tests/test_library_clips.py) separately holds them to the speed,
acceleration, floor and skating limits."""
from pathlib import Path

import numpy as np
import pytest

from sequencer.core.clip import load_clip
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.skeleton import load_skeleton
from sequencer.library.manifest import load_library

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def skel():
    return load_skeleton(ROOT / "assets" / "skeleton.toml")


@pytest.fixture(scope="module")
def lib():
    return load_library(ROOT / "assets" / "library.toml")


@pytest.fixture(scope="module")
def clips(lib):
    """The built clips measured here (only these: the tests do not need the rest of
    the library built)."""
    return {n: load_clip(Path(lib.clip_dir) / f"{n}.npz") for n in ("flare", "toprock", "swipe")}


def _posed(clip, skel):
    pos, _ = forward_kinematics(skel, clip.rotations.astype(np.float64),
                                clip.root_translation.astype(np.float64))
    return pos


def _j(skel, pos, name):
    return pos[:, skel.index(name)]


def _angle_deg(u, v):
    c = np.sum(u * v, axis=-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _bend_deg(skel, pos, upper, mid, end):
    """How far a hinge is from straight: 0 = a straight limb."""
    a, b, c = (_j(skel, pos, n) for n in (upper, mid, end))
    return 180.0 - _angle_deg(a - b, c - b)


# ------------------------------------------------------------------ flare
def test_flare_supports_on_straight_arms_shoulder_wide(clips, skel):
    c = clips["flare"]
    pos = _posed(c, skel)
    for side in "lr":
        down = np.asarray(c.contacts[f"palm_{side}"], bool)
        assert down.sum() >= 8, f"palm_{side} supports on {down.sum()} frames"
        bend = _bend_deg(skel, pos, f"shoulder_{side}", f"elbow_{side}", f"wrist_{side}")
        assert bend[down].max() <= 25.0, \
            f"supporting {side} elbow bent {bend[down].max():.0f} degrees (straight arms: <= 25)"
    both = np.asarray(c.contacts["palm_l"], bool) & np.asarray(c.contacts["palm_r"], bool)
    assert both.any(), "the hands take turns: both are down at the changeovers"
    apart = np.linalg.norm(_j(skel, pos, "palm_l") - _j(skel, pos, "palm_r"), axis=1)
    shoulders = np.linalg.norm(_j(skel, pos, "shoulder_l") - _j(skel, pos, "shoulder_r"), axis=1)
    assert np.all(apart[both] >= shoulders[both]), "hands at least shoulder-width apart"


def test_flare_hips_high_legs_wide_and_circling(clips, skel):
    c = clips["flare"]
    pos = _posed(c, skel)
    hips = _j(skel, pos, "spine_1_base")
    assert hips[:, 1].min() >= 0.50, f"hips down to {hips[:, 1].min():.2f} m (high: >= 0.5 m)"
    spread = _angle_deg(_j(skel, pos, "ankle_l") - _j(skel, pos, "pelvis_l"),
                        _j(skel, pos, "ankle_r") - _j(skel, pos, "pelvis_r"))
    assert spread.min() >= 70.0, f"legs' V closes to {spread.min():.0f} degrees (wide: >= 70)"
    # the legs circle round the hands: the feet's centre, seen from the hands' centre,
    # goes once round per rev; and they stay off the floor
    hands = 0.5 * (_j(skel, pos, "palm_l") + _j(skel, pos, "palm_r"))
    feet = 0.5 * (_j(skel, pos, "foot_l") + _j(skel, pos, "foot_r"))
    d = feet - hands
    turn = np.unwrap(np.arctan2(d[:, 0], d[:, 2]))
    step = np.diff(turn)
    assert np.all(np.sign(step) == np.sign(step[0])), "the legs circle one way"
    full = abs(turn[-1] - turn[0] + step.mean())
    assert full >= np.radians(330), f"the legs circle {np.degrees(full):.0f} degrees per rev"
    assert min(_j(skel, pos, "foot_l")[:, 1].min(), _j(skel, pos, "foot_r")[:, 1].min()) >= 0.2


# ------------------------------------------------------------------ toprock
def test_toprock_keeps_its_bar_and_exits(lib, clips):
    s = lib.states["toprock"]
    assert s.frames == 60 and list(s.exit_frames) == [0, 30]
    assert clips["toprock"].num_frames == 60


def test_toprock_bounces_on_every_beat(clips, skel):
    """The knees dip into each step: within every beat (15 frames) the hips drop at least
    6 cm and come back, and the lowest point is just after the step lands (accents 9, 24,
    39, 54)."""
    c = clips["toprock"]
    pos = _posed(c, skel)
    y = _j(skel, pos, "spine_1_base")[:, 1]
    for land in (9, 24, 39, 54):
        win = (np.arange(land - 6, land + 9)) % 60
        seg = y[win]
        assert seg.max() - seg.min() >= 0.06, f"beat at {land}: hips move {seg.max() - seg.min():.3f} m"
        low = int(win[np.argmin(seg)])
        assert (low - land) % 60 <= 4, f"beat at {land}: the dip bottoms at frame {low}"


def test_toprock_shifts_its_weight_and_crosses_its_steps(clips, skel):
    c = clips["toprock"]
    pos = _posed(c, skel)
    hip_x = _j(skel, pos, "spine_1_base")[:, 0]
    fl, fr = _j(skel, pos, "foot_l"), _j(skel, pos, "foot_r")
    dl, dr = np.asarray(c.contacts["foot_l"], bool), np.asarray(c.contacts["foot_r"], bool)
    # the hips ride over the supporting foot: left (+x) while only the left is down
    only_l, only_r = dl & ~dr, dr & ~dl
    assert only_l.sum() >= 5 and only_r.sum() >= 5
    assert hip_x[only_l].mean() >= 0.04 and hip_x[only_r].mean() <= -0.04, \
        f"weight shift: hips at {hip_x[only_l].mean():.3f} / {hip_x[only_r].mean():.3f} m"
    assert hip_x.max() - hip_x.min() >= 0.10
    # the Indian step: each foot lands across the midline, in front of the other foot
    cross_r = dr & dl & (fr[:, 0] >= 0.05) & (fr[:, 2] >= fl[:, 2] + 0.10)
    cross_l = dl & dr & (fl[:, 0] <= -0.05) & (fl[:, 2] >= fr[:, 2] + 0.10)
    assert cross_r.sum() >= 3 and cross_l.sum() >= 3, (cross_r.sum(), cross_l.sum())


def test_toprock_arms_are_styled_not_stiff(clips, skel):
    c = clips["toprock"]
    pos = _posed(c, skel)
    for side in "lr":
        bend = _bend_deg(skel, pos, f"shoulder_{side}", f"elbow_{side}", f"wrist_{side}")
        assert bend.mean() >= 40.0, f"{side} elbow bent {bend.mean():.0f} degrees on average"
        assert bend.max() - bend.min() >= 30.0, f"{side} elbow works {bend.max() - bend.min():.0f} degrees"
        wrist = _j(skel, pos, f"wrist_{side}") - _j(skel, pos, "spine_5")
        travel = np.linalg.norm(wrist.max(axis=0) - wrist.min(axis=0))
        assert travel >= 0.25, f"{side} hand swings {travel:.2f} m about the chest"


def test_toprock_knees_bend_forwards(clips, skel):
    """The knees point the way the dancer faces: each knee stays in front of the line from
    its hip to its ankle (a knee that turns in or bends back reads as broken)."""
    c = clips["toprock"]
    pos = _posed(c, skel)
    for side in "lr":
        hip, knee, ankle = (_j(skel, pos, f"{n}_{side}") for n in ("pelvis", "knee", "ankle"))
        mid = 0.5 * (hip + ankle)
        assert np.all(knee[:, 2] - mid[:, 2] >= 0.02), \
            f"{side} knee behind its leg's line by {-(knee[:, 2] - mid[:, 2]).min():.2f} m"


# ------------------------------------------------------------------ swipe
def _torso_from_up_deg(skel, pos):
    """(F,) degrees between world up and the torso (hips to neck): 0 upright, 90 lying
    (the crab, belly up), 180 upside down."""
    return _angle_deg(_j(skel, pos, "neck") - pos[:, 0], np.array([0.0, 1.0, 0.0]))


def _surface(skel, pos, name):
    return _j(skel, pos, name)[:, 1] - skel.radius[skel.index(name)]


def test_swipe_torso_nearly_inverted_at_the_top(clips, skel):
    pos = _posed(clips["swipe"], skel)
    tilt = _torso_from_up_deg(skel, pos)
    assert tilt.max() >= 165.0, f"the torso turns over only {tilt.max():.0f} deg from up"
    # ... and it really goes round: from the crab (lying, belly up) to upside down
    assert tilt.min() <= 100.0, f"the crab is never lying back ({tilt.min():.0f} deg)"


def test_swipe_legs_whip_high_over_the_hips(clips, skel):
    pos = _posed(clips["swipe"], skel)
    hips = 0.5 * (_j(skel, pos, "pelvis_l") + _j(skel, pos, "pelvis_r"))[:, 1]
    lower_foot = np.minimum(_j(skel, pos, "foot_l")[:, 1], _j(skel, pos, "foot_r")[:, 1])
    over = lower_foot - hips
    assert over.max() >= 0.12, f"both feet are at most {over.max():.2f} m over the hips"
    high = np.maximum(_j(skel, pos, "foot_l")[:, 1], _j(skel, pos, "foot_r")[:, 1])
    assert high.max() >= 1.0, f"the feet reach only {high.max():.2f} m off the floor"
    # the feet are over the hips while the torso is upside down, not in some other pose
    top = int(np.argmax(over))
    assert _torso_from_up_deg(skel, pos)[top] >= 150.0


def test_swipe_top_is_on_both_hands_and_lands_on_the_feet(clips, skel):
    pos = _posed(clips["swipe"], skel)
    tilt = _torso_from_up_deg(skel, pos)
    top = tilt >= 160.0
    assert top.any()
    for side in "lr":
        s = _surface(skel, pos, f"palm_{side}")[top]
        assert s.max() <= 0.02, f"palm_{side} is {s.max():.3f} m off the floor at the top"
    feet = np.maximum(_surface(skel, pos, "foot_l"), _surface(skel, pos, "foot_r")) <= 0.02
    assert feet.sum() >= 8, f"both feet are down on only {feet.sum()} frames"
    assert np.all(tilt[feet] <= 125.0), "the feet are down only when the body is not over"


def _foot_heading_deg(skel, pos, side):
    d = _j(skel, pos, f"toe_{side}") - _j(skel, pos, f"foot_{side}")
    return np.degrees(np.arctan2(d[:, 0], d[:, 2]))


def test_swipe_feet_land_over_their_spot_without_a_slam(clips, skel):
    """Read as a 30 fps score reads the 25 fps clip (Clip.sample between its frames): from
    the whip's top to the crab, a foot near the floor does not slide into its plant, and it
    turns onto its landing heading in the air, not in the frame it lands (the clip once
    turned each foot ~150 deg between f15 and f16: sampled between them it swung 9 cm off
    its path and slid 2-4 m/s over the floor)."""
    from sequencer.checks.thresholds import THRESHOLDS
    from sequencer.core.contacts import contact_rule
    c = clips["swipe"]
    gap, vmax = contact_rule("skate").gap_m, THRESHOLDS["skate_speed_max_m_s"]
    for phase in np.arange(10) / 10:                  # where the 30 fps samples fall
        t = 11.0 + (phase + np.arange(10)) * c.fps / 30.0
        rot, tr = c.sample(t)
        pos, _ = forward_kinematics(skel, rot, tr)
        for side in "lr":
            low = _surface(skel, pos, f"foot_{side}") <= gap
            h = _j(skel, pos, f"foot_{side}")[:, [0, 2]]
            v = np.linalg.norm(np.diff(h, axis=0), axis=1) * 30.0
            slide = v[low[1:] & low[:-1]]
            assert slide.size and slide.max() <= vmax, \
                f"foot_{side} slides {slide.max():.2f} m/s near the floor at the landing"
    pos = _posed(c, skel)
    for side in "lr":
        turn = np.abs((np.diff(_foot_heading_deg(skel, pos, side)[11:18]) + 180) % 360 - 180)
        assert turn.max() <= 60.0, f"foot_{side} turns {turn.max():.0f} deg in one clip frame"
