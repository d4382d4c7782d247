"""The checks' limits as data: the ``[thresholds]`` table of assets/lint_bands.toml.

One set, read by the library linter (sequencer.checks.lint) and by the checks run on every
baked timeline (sequencer.checks.timeline); what each limit means is said beside it in the
file. ``THRESHOLDS`` holds the built-in values (read once, at import).
"""
from __future__ import annotations

from pathlib import Path

from sequencer.core.contacts import RULES_PATH
from sequencer.core.errors import AssetError
from sequencer.core.files import read_toml

__all__ = ["load_thresholds", "THRESHOLDS", "NAMES", "FLOOR_MAX_DEPTH_M", "QUAT_NORM_TOL"]

#: every limit the file must give; the ones that count frames are whole numbers
NAMES = ("seam_ratio", "seam_percentile", "seam_floor_m", "bridge_max_m", "bridge_velocity_max_m",
         "plant_max_height_m", "plant_max_slide_m", "floor_max_depth_m", "grounded_max_m",
         "hyperextension_max_deg", "quat_norm_tol", "continuity_slack_m",
         "continuity_context_frames", "joint_speed_max_m_s", "joint_accel_max_m_s2",
         "motion_read_fps", "skate_speed_max_m_s", "skate_ratio_max")
_WHOLE = ("continuity_context_frames",)


def load_thresholds(path: str | Path = RULES_PATH) -> dict[str, float]:
    """name -> limit, from the ``[thresholds]`` table of ``path``; every name of ``NAMES``
    must be there, as a positive number (a whole one for frame counts), and no other."""
    path = Path(path)
    d = read_toml(path, "band file").get("thresholds")
    if not isinstance(d, dict):
        raise AssetError(f"{path}: no [thresholds] table")
    missing = [n for n in NAMES if n not in d]
    unknown = sorted(set(d) - set(NAMES))
    if missing or unknown:
        raise AssetError(f"{path}: [thresholds] " + "; ".join(
            ([f"missing {', '.join(missing)}"] if missing else [])
            + ([f"unknown {', '.join(unknown)}"] if unknown else [])))
    out = {}
    for n in NAMES:
        v = d[n]
        whole = n in _WHOLE
        if isinstance(v, bool) or not isinstance(v, int if whole else (int, float)) or not v > 0:
            raise AssetError(f"{path}: [thresholds] {n} must be a positive "
                             f"{'whole number' if whole else 'number'}")
        out[n] = int(v) if whole else float(v)
    return out


THRESHOLDS = load_thresholds()

# the two limits both the linter and the timeline checks apply: one name each
FLOOR_MAX_DEPTH_M = THRESHOLDS["floor_max_depth_m"]    # body surface below y = 0
QUAT_NORM_TOL = THRESHOLDS["quat_norm_tol"]            # | |q| - 1 | of a unit quaternion
