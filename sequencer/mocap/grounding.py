"""Put the floor under a retargeted take from the lowest body surface, frame by frame.

A retargeted body has our proportions, not the performer's: its shins, feet and arms are
not the source's, so one height offset for the whole take cannot put it on the floor
everywhere. One offset chosen from the take's lowest frames (the hands of a floor move,
which the source's finger joints push into its floor) left the standing frames of the
CMU helicopter (85_08) floating 14 cm.

Here the floor is found where the body touches it, and it may drift slowly: on each frame
the lowest body surface (``core.floor.lowest_surface``: joint height minus its radius)
is taken, its running minimum over ``WINDOW_S`` around the frame is the contact level
there (the body touches the floor at least once in that time; the source is in the air
only where its lowest joint is more than ``AIRBORNE_M`` above its floor level, and those
frames do not count), and the root height is moved so that level sits on y = 0. The
correction is smoothed (a Gaussian of a quarter window), so it changes only over about
a second: the motion within it (a step, a bounce, a hop) keeps its own heights, and the
root never jumps where the lowest body part changes. Then the body is lifted out of the
floor wherever it still goes under by more than ``SINK_M`` (``core.floor.lift_above_floor``).
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d, minimum_filter1d

from sequencer.core.floor import lift_above_floor, lowest_surface
from sequencer.core.kinematics import forward_kinematics

__all__ = ["ground_take", "airborne_frames", "AIRBORNE_M", "WINDOW_S", "SINK_M"]

#: the source's lowest joint this far above its floor level: the source is in the air
AIRBORNE_M = 0.25
#: the contact level is the lowest body surface over this long a window around each frame
WINDOW_S = 1.0
#: after smoothing, a body surface may stay this far under the floor before the root rises
SINK_M = 0.005


def airborne_frames(source_low_m: np.ndarray) -> np.ndarray:
    """(F,) bool: frames on which the source's lowest joint (metres, along its up axis) is
    more than AIRBORNE_M above its floor level (the 5th percentile over the take)."""
    low = np.asarray(source_low_m, dtype=np.float64)
    return low > np.percentile(low, 5) + AIRBORNE_M


def ground_take(skeleton, rotations: np.ndarray, root: np.ndarray, airborne: np.ndarray,
                fps: float = 30.0) -> np.ndarray:
    """The root track (F, 3), a new array, its height moved so the contact level (see the
    module docstring) is on the floor; ``airborne`` (F,) marks frames that do not count."""
    root = np.array(root, dtype=np.float64, copy=True)
    pos, _ = forward_kinematics(skeleton, rotations, root)
    low = lowest_surface(pos, skeleton.radius)
    air = np.asarray(airborne, bool)
    if air.all():                        # never on the floor: the lowest frame touches
        air = np.zeros_like(air)
    f = np.arange(len(low))
    low = np.where(air, np.interp(f, f[~air], low[~air]) if air.any() else low, low)
    w = max(1, int(round(WINDOW_S * float(fps))))
    level = minimum_filter1d(low, w, mode="nearest")
    h = w // 2
    if len(level) > w:       # near the ends, the window stays whole inside the take
        level[:h] = level[h]
        level[len(level) - h:] = level[len(level) - h - 1]
    else:
        level[:] = low.min()
    if len(level) > 2:
        level = gaussian_filter1d(level, w / 4.0, mode="nearest")
    root[:, 1] -= level
    return lift_above_floor(skeleton, rotations, root, tolerance_m=SINK_M, smooth=True)
