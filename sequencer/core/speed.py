"""Joint speed and acceleration of sampled positions: the one copy of these differences.

    speed          |p[f+h] - p[f]| x fps / h                          m/s
    acceleration   |(p[f+h] - p[f]) - (p[f] - p[f-h])| x (fps / h)^2  m/s^2

over steps of h samples. The checks (sequencer.checks.motion: the linter, the timeline
checks), the baker's seam choices and the layers' speed guard (sequencer.bake) all read
motion through these, so a figure means the same wherever it is printed. ``read_step``
says which h a frame rate is read at: steps of 1/``read_fps`` s (the yardstick's 1/30 s,
``motion_read_fps`` in assets/lint_bands.toml), one frame at 24-30 fps, two at 50-60, so
the same motion reads the same figures whatever fps it is baked at (checks/motion.py says
why). With h = 1 the values are np.diff's, bit for bit.

Positions are differenced in float64 blocks of ``BLOCK`` samples: a two-hour take never
makes a float64 copy of all its positions (bounded memory; the values are the same).
"""
from __future__ import annotations

import numpy as np

__all__ = ["BLOCK", "read_step", "joint_speed", "joint_accel", "peak_step", "peak_accel"]

#: samples differenced at a time (float64 within a block)
BLOCK = 8192


def read_step(fps: float, read_fps: float) -> int:
    """Frames per step over which speed and acceleration are read at ``fps``:
    round(fps / read_fps), at least 1."""
    return max(1, int(round(float(fps) / float(read_fps))))


def _diff_norm(positions: np.ndarray, n: int, scale: float, h: int) -> np.ndarray:
    """|n-th difference (n = 1 or 2) of p over steps of h samples| x scale, (N - n h, J)."""
    p = np.asarray(positions)
    m = max(0, p.shape[0] - n * h)
    out = np.empty((m,) + p.shape[1:-1], dtype=np.float64)
    for a in range(0, m, BLOCK):
        b = min(m, a + BLOCK)
        x = np.asarray(p[a:b + n * h], dtype=np.float64)
        d = x[h:] - x[:-h]
        if n == 2:
            d = d[h:] - d[:-h]
        out[a:b] = np.linalg.norm(d, axis=-1) * scale
    return out


def joint_speed(positions: np.ndarray, fps: float, h: int = 1) -> np.ndarray:
    """(N-h, J) m/s (m/frame with fps 1): entry k is the step from sample k to k + h."""
    return _diff_norm(positions, 1, float(fps) / h, int(h))


def joint_accel(positions: np.ndarray, fps: float, h: int = 1) -> np.ndarray:
    """(N-2h, J) m/s^2 (m/frame^2 with fps 1): entry k is at sample k + h."""
    return _diff_norm(positions, 2, (float(fps) / h) ** 2, int(h))


def peak_step(positions: np.ndarray) -> float:
    """The largest one-frame step of any joint of (n, J, 3) positions, m/frame (0: n < 2)."""
    return float(joint_speed(positions, 1.0).max(initial=0.0))


def peak_accel(positions: np.ndarray) -> float:
    """The largest one-frame second difference of (n, J, 3) positions, m/frame^2 (0: n < 3)."""
    return float(joint_accel(positions, 1.0).max(initial=0.0))
