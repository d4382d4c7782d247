"""Keyed loops spun about a pivot off the origin (sequencer.authoring.core.build_keyed): the
cycle delta keeps the pivot still, so a spin that is not whole turns joins at its seam."""
from __future__ import annotations

import numpy as np
import pytest

from sequencer.authoring.core import build_keyed, cycle_translation
from sequencer.checks import lint as L
from sequencer.core.errors import AssetError
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.skeleton import load_skeleton

SK = load_skeleton()
N = 20


def spun(spin_deg, pivot, **extra):
    spec = {"kind": "loop", "frames": N, "spin_deg": spin_deg, "pivot": list(pivot),
            "key": [{"frame": 0, "root": [0.0, float(SK.offsets[0][1]), 0.0]}], **extra}
    return build_keyed("spun", spec, SK, "test.toml")


def root_steps(clip):
    """Root displacement per frame over two cycles (the seam at step N - 1)."""
    _, t = clip.sample(np.arange(2 * N + 1, dtype=np.float64))
    return np.linalg.norm(np.diff(t, axis=0), axis=1)


@pytest.mark.parametrize("spin_deg", [90.0, -275.9, 30.0])
def test_a_spin_about_an_off_origin_pivot_joins_at_its_seam(spin_deg):
    clip = spun(spin_deg, (1.0, 0.5))
    steps = root_steps(clip)
    # the root circles the pivot at a constant speed: the seam step is like every other
    assert steps.max() - steps.min() < 1e-4, (steps[N - 2:N + 1], steps.min())
    row, recs = L.lint_clip(clip, SK)
    assert not [v for v in recs if v.check == "seam"], [v.format() for v in recs]


def test_the_pivot_stays_put_from_cycle_to_cycle():
    clip = spun(90.0, (1.0, 0.5))
    _, t = clip.sample(5.0 + np.arange(5) * N)      # frame 5 of five cycles running
    c = np.array([1.0, 0.5])
    r = np.linalg.norm(t[:, [0, 2]] - c, axis=1)
    assert np.ptp(r) < 1e-5                       # same distance from the pivot every cycle
    assert np.allclose(t[4], t[0], atol=1e-5)     # four quarter turns: back where it began


def test_cycle_translation_is_zero_for_whole_turns_and_spins_about_the_origin():
    assert np.array_equal(cycle_translation(np.radians(-360.0), (0.0, 0.30)), np.zeros(3))
    assert np.array_equal(cycle_translation(np.radians(720.0), (0.3, -0.2)), np.zeros(3))
    assert np.array_equal(cycle_translation(np.radians(-275.9), (0.0, 0.0)), np.zeros(3))
    ct = cycle_translation(np.radians(180.0), (1.0, 0.0))
    assert np.allclose(ct, [2.0, 0.0, 0.0])      # half a turn about x = 1: 2 m along x


def test_a_cycle_root_travel_is_carried_across_the_seam():
    clip = spun(90.0, (1.0, 0.5), cycle={"root": [0.6, 0.0, 0.0]})
    pos, _ = forward_kinematics(SK, *clip.sample(np.arange(2 * N + 1, dtype=np.float64)))
    step = np.linalg.norm(np.diff(pos[:, 0], axis=0), axis=1)
    # the seam step (N - 1) is no bigger than its neighbours' (without the travel in the
    # cycle delta it would be the whole 0.6 m, turned)
    assert step[N - 1] <= 1.1 * max(step[N - 2], step[N]), step[N - 3:N + 2]
    with pytest.raises(AssetError, match="test.toml"):
        spun(90.0, (1.0, 0.5), cycle={"root": [0.0, 0.1, 0.0]})
