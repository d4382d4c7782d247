"""Is the whole dancer in frame? A check from the joint positions and the camera matrices.

For every frame, every joint is taken as a sphere of its body radius (the skeleton's
``radius``, plus ``pad_m``) and tested against the camera's view frustum shrunk by
``margin`` (a fraction of the half width and half height on each side): a sphere of
radius r at camera-space depth z and lateral offset x is inside a side of half-angle a
when z sin a - |x| cos a >= r (its distance from that side plane), and in front of the
near plane when z - r >= znear. The slack of a frame is the smallest of these distances
over its joints and sides, in metres; a frame with a negative slack clips the dancer.

Poses are camera-to-world 4x4 matrices in the OpenGL convention (looking down -Z, +Y
up), as sequencer.core.camera makes them; numpy only, so any layer may run it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FramingReport", "framing", "FRAME_MARGIN"]

FRAME_MARGIN = 0.02
"""The check's margin: 2 % of the half width and half height on each side."""


@dataclass(frozen=True)
class FramingReport:
    """slack : (F,) metres, each frame's smallest distance of a joint's sphere inside the
    shrunk frustum (negative: out of frame); worst_joint : (F,) the joint index giving it;
    bad : the frames with a negative slack."""
    slack: np.ndarray
    worst_joint: np.ndarray

    @property
    def bad(self) -> np.ndarray:
        return np.flatnonzero(self.slack < 0.0)

    @property
    def ok(self) -> bool:
        return not len(self.bad)

    def describe(self, names=None) -> str:
        if self.ok:
            return f"every frame in frame (smallest slack {float(self.slack.min()):.3f} m)"
        k = int(self.bad[0])
        j = int(self.worst_joint[k])
        who = names[j] if names is not None else f"joint {j}"
        return (f"{len(self.bad)} frame(s) clip the dancer, first frame {k} ({who}, "
                f"{-float(self.slack[k]):.3f} m out)")


def framing(positions: np.ndarray, radius: np.ndarray, poses: np.ndarray, yfov: float,
            aspect: float, *, margin: float = FRAME_MARGIN, pad_m: float = 0.0,
            znear: float = 0.05) -> FramingReport:
    """The framing of every frame (see the module docstring).

    positions : (F, J, 3) world joint positions; radius : (J,) body radii, metres
    poses     : (F, 4, 4) camera-to-world; yfov : vertical field of view, radians
    aspect    : width / height
    """
    p = np.asarray(positions, dtype=np.float64)
    m = np.asarray(poses, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)[None, :] + float(pad_m)
    rel = p - m[:, None, :3, 3]
    cam = np.einsum("fjc,fcd->fjd", rel, m[:, :3, :3])       # R^T (x - eye), per frame
    depth = -cam[..., 2]
    tv = np.tan(yfov / 2.0) * (1.0 - margin)
    th = np.tan(yfov / 2.0) * aspect * (1.0 - margin)
    av, ah = np.arctan(tv), np.arctan(th)
    side_v = depth * np.sin(av) - np.abs(cam[..., 1]) * np.cos(av) - r
    side_h = depth * np.sin(ah) - np.abs(cam[..., 0]) * np.cos(ah) - r
    near = depth - r - znear
    s = np.minimum(np.minimum(side_v, side_h), near)                   # (F, J)
    return FramingReport(slack=s.min(axis=1), worst_joint=s.argmin(axis=1))
