"""Contact sheets: n stills of a clip from one fixed camera, as a matplotlib 3D stick
figure with limb thickness, the floor grid and the planted effectors marked."""
from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["contact_sheet"]

_LEFT = "#c0392b"
_RIGHT = "#2466b0"
_MID = "#333333"


def contact_sheet(clip, skeleton, path, n: int = 8, elev: float = 18.0, azim: float = -60.0) -> Path:
    """Write ``path`` (PNG): n stills evenly spread over the clip, one fixed camera.

    The camera looks at the clip's centre of motion from (elev, azim) degrees; every
    still shares the same bounds, so motion reads across the row. Planted effectors are
    drawn as black dots on the floor.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from ..kinematics import forward_kinematics

    pos, _ = forward_kinematics(skeleton, clip.rotations, clip.root_translation)
    F = pos.shape[0]
    last = F if clip.loop else F - 1
    frames = np.unique(np.round(np.linspace(0, last, n, endpoint=not clip.loop)).astype(int))
    frames = np.clip(frames, 0, F - 1)
    # viewing box: world coords (x, z on the floor, y up) -> matplotlib (x, y, z) = (x, -z, y)
    c = pos.reshape(-1, 3)
    lo, hi = c.min(0), c.max(0)
    mid = (lo + hi) / 2
    half = max(0.9, float(np.max(hi - lo)) / 2 + 0.1)
    cols = min(n, 4)
    rows = int(np.ceil(len(frames) / cols))
    fig = plt.figure(figsize=(3.2 * cols, 3.4 * rows), dpi=90)
    names = skeleton.names
    for i, f in enumerate(frames):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        ax.view_init(elev=elev, azim=azim)
        gx = np.linspace(mid[0] - half, mid[0] + half, 9)
        gz = np.linspace(mid[2] - half, mid[2] + half, 9)
        for g in gx:
            ax.plot([g, g], [-gz[0], -gz[-1]], [0, 0], color="#bbbbbb", lw=0.5)
        for g in gz:
            ax.plot([gx[0], gx[-1]], [-g, -g], [0, 0], color="#bbbbbb", lw=0.5)
        p = pos[f]
        for j in range(1, skeleton.num_joints):
            a = int(skeleton.parents[j])
            nm = names[j]
            col = _LEFT if nm.endswith("_l") else _RIGHT if nm.endswith("_r") else _MID
            lw = 2 + 40 * float(skeleton.radius[j] + skeleton.radius[a]) / 2
            ax.plot([p[a, 0], p[j, 0]], [-p[a, 2], -p[j, 2]], [p[a, 1], p[j, 1]],
                    color=col, lw=lw, solid_capstyle="round", alpha=0.85)
        h = skeleton.index("head")
        ax.scatter([p[h, 0]], [-p[h, 2]], [p[h, 1]], s=110, color="#e0b080", edgecolor="k", zorder=5)
        for eff, m in clip.contacts.items():
            if m[f]:
                j = skeleton.index(eff)
                ax.scatter([p[j, 0]], [-p[j, 2]], [0.0], s=18, color="k", zorder=6)
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(-mid[2] - half, -mid[2] + half)
        ax.set_zlim(0, 2 * half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
        ax.set_title(f"{clip.name} f{f}", fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
