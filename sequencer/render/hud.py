"""The heads-up display: state, clip, kind and cause, score time and frame (Pillow text).

GL-free. ``hud_lines`` reads what it can from the plan JSON and tolerates missing
fields; ``draw_hud`` draws on the top-left corner of a frame in place.
"""
from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
from PIL import Image, ImageDraw, ImageFont

__all__ = ["plan_segments", "hud_lines", "draw_hud"]

_FONT_PATHS = ("/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf",
               "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")


def plan_segments(plan_json: str) -> list[dict]:
    """The plan's segments (a list of dicts), or [] when the JSON has none."""
    try:
        plan = json.loads(plan_json) if plan_json else {}
    except (TypeError, ValueError):
        return []
    segs = plan.get("segments", []) if isinstance(plan, dict) else []
    return [s for s in segs if isinstance(s, dict)] if isinstance(segs, list) else []


def _fmt_time(t: float) -> str:
    m, s = divmod(max(t, 0.0), 60.0)
    return f"{int(m)}:{s:05.2f}"


def hud_lines(segments: list[dict], segment_index: int, frame: int, fps: float,
              num_frames: int) -> list[str]:
    """The HUD's text lines for one frame."""
    seg = segments[segment_index] if 0 <= segment_index < len(segments) else {}
    state = str(seg.get("state", "?"))
    clip = seg.get("clip")
    lines = [state if clip in (None, "", state) else f"{state}  [{clip}]"]
    kind = seg.get("kind")
    cause = seg.get("cause") or seg.get("limit") or seg.get("reason")
    if kind or cause:
        bits = [str(kind)] if kind else []
        if cause:
            bits.append(f"cause: {cause}")
        if seg.get("limit") and seg.get("limit") != cause:
            bits.append(f"limit: {seg['limit']}")
        lines.append("  ".join(bits))
    lines.append(f"t {_fmt_time(frame / fps)}   frame {frame}/{max(num_frames - 1, 0)}")
    return lines


@lru_cache(maxsize=8)
def _font(px: int):
    for p in _FONT_PATHS:
        try:
            return ImageFont.truetype(p, px)
        except OSError:
            continue
    try:
        return ImageFont.load_default(size=px)
    except TypeError:  # Pillow without FreeType
        return ImageFont.load_default()


def draw_hud(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """Draw lines on a (H, W, 3) uint8 frame's top-left corner; returns the frame."""
    h, w = frame.shape[:2]
    px = max(9, int(round(h * 0.028)))
    font = _font(px)
    pad = max(3, px // 2)
    line_h = int(px * 1.3)
    width = max(int(font.getlength(s)) for s in lines) + 2 * pad
    height = line_h * len(lines) + 2 * pad
    bw, bh = min(width, w), min(height, h)
    x0 = y0 = max(2, px // 2)
    bw, bh = min(bw, w - x0), min(bh, h - y0)
    if bw <= 0 or bh <= 0:
        return frame
    region = frame[y0:y0 + bh, x0:x0 + bw]
    region[:] = (region.astype(np.uint16) * 2 // 5).astype(np.uint8)   # darken the box
    img = Image.fromarray(np.ascontiguousarray(region))
    d = ImageDraw.Draw(img)
    for i, s in enumerate(lines):
        d.text((pad, pad + i * line_h), s, font=font,
               fill=(255, 255, 255) if i == 0 else (210, 215, 225))
    region[:] = np.asarray(img)
    return frame
