"""The realism table: every built-in move's motion figures beside those of real breaking.

``realism_table(rows, real)`` turns the linter's per-clip figures (``lint.ClipRow``: the
fastest joint, the largest one-frame acceleration, the skate ratio, the lowest body
surface and the loop seam) and the same figures measured on a real capture (``real``,
a ClipRow from ``lint.lint_clip`` on the retargeted take) into the Markdown page
``sequence lint --report`` writes (docs/quality.md). The limits are the linter's own
(``checks.motion``), so the page shows how far each move is from them and from the take.
"""
from __future__ import annotations

from typing import Sequence

from sequencer.checks.motion import ACCEL_MAX, SKATE_RATIO_MAX, SKATE_SPEED_MAX, SPEED_MAX

__all__ = ["realism_table"]


def _cell(v, fmt: str) -> str:
    return "–" if v is None else fmt.format(v)


def _line(r, mark: str = "") -> str:
    over = []
    if r.speed_m_s > SPEED_MAX:
        over.append("speed")
    if r.accel_m_s2 > ACCEL_MAX:
        over.append("accel")
    if r.skate_pct > SKATE_RATIO_MAX * 100:
        over.append("skate")
    seam = _cell(r.seam_cm, "{:.2f}")
    return (f"| {mark}{r.clip}{mark} | {r.role} | {r.speed_m_s:.1f} | {r.accel_m_s2:.0f} | "
            f"{r.skate_pct:.1f} ({r.contact_frames}) | {r.low_cm:.1f} | {seam} | "
            f"{', '.join(over) or 'ok'} |")


def realism_table(rows: Sequence, real=None, real_source: str = "") -> str:
    """The Markdown page (see the module docstring). ``rows``: the built-in clips' ClipRows;
    ``real``: the real take's ClipRow (or None when the take is not at hand)."""
    out = [
        "# Motion quality: the built-in moves beside real breaking",
        "",
        "Written by `sequence lint --report` (sequencer.checks.quality); do not edit by hand.",
        "",
        f"Limits (assets/lint_bands.toml): every joint at most {SPEED_MAX:g} m/s and "
        f"{ACCEL_MAX:g} m/s²; a contact (a watched effector within 5 cm of the floor, after "
        f"its radius, on 2+ frames) slides at most {SKATE_SPEED_MAX:g} m/s on all but "
        f"{SKATE_RATIO_MAX * 100:g} % of its frames.",
        "",
        "Columns: the fastest joint (m/s) and the largest acceleration (m/s²), per second "
        "and read over steps of 1/30 s (one frame at 24-30 fps, two at 50-60: "
        "sequencer.checks.motion) so the fps does not change them, and for a clip whose fps is not the "
        "library's (the swipe, 25 fps) the worse of its own reading and the reading a score "
        "makes, the clip resampled at the library's fps over ten phases "
        "(sequencer.checks.resampled); the skate ratio (% of the contact "
        "frames that slide, the count of contact frames in brackets; declared sweeps not "
        "counted); the lowest body surface over the clip (cm, negative: under the floor); "
        "the loop seam (cm, the largest joint jump from the last frame to the next "
        "cycle's first); which limits the clip breaks.",
        "",
        "| clip | role | speed m/s | accel m/s² | skate % (frames) | lowest cm | seam cm | limits |",
        "|---|---|---:|---:|---:|---:|---:|---|",
    ]
    if real is not None:
        out.append(_line(real, "**"))
    out += [_line(r) for r in rows]
    out.append("")
    if real is not None:
        out.append(f"**{real.clip}** is real breaking: {real_source}, retargeted onto the "
                   "generic skeleton with `sequence import` at 30 fps and measured as it is "
                   "(no cleaning). The data used in this project was obtained from "
                   "mocap.cs.cmu.edu. The database was created with funding from NSF "
                   "EIA-0196217.")
    else:
        out.append("The real take was not at hand (give it with `--real BVH`), so its row "
                   "is missing.")
    out.append("")
    return "\n".join(out)
