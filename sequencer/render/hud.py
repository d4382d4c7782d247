"""The heads-up display: state, clip, kind and cause, score time and frame, the camera's
shot (Pillow text), and the finish every engine gives its dancer frames: the backdrop
under, the HUD over.

GL-free. ``hud_lines`` reads the timeline's Plan (its ``Segment``s); ``draw_hud`` draws
on the top-left corner of a frame in place; ``Overlay`` composites a rendered RGBA frame
over the stage's backdrop gradient and draws the HUD (pyrender, Blender and the contact
sheets all go through it).
"""
from __future__ import annotations

from functools import lru_cache
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from sequencer.core.plan import Segment

__all__ = ["hud_lines", "plan_grid", "draw_hud", "font", "Overlay"]

_FONT_PATHS = ("/usr/share/fonts/truetype/dejavu/DejaVuSansMono.ttf",
               "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf")


def _fmt_time(t: float) -> str:
    m, s = divmod(max(t, 0.0), 60.0)
    return f"{int(m)}:{s:05.2f}"


def hud_lines(segments: Sequence[Segment], segment_index: int, frame: int, fps: float,
              num_frames: int, grid=None, shot: str | None = None) -> list[str]:
    """The HUD's text lines for one frame (a "?" state when the index has no segment);
    with a beat grid (``sequencer.music.grid.BeatGrid``: the plan's music) the time line
    also shows ``bar.beat``; with a ``shot`` (the camera track's shot name, 'close on
    head') a last line shows it."""
    seg = segments[segment_index] if 0 <= segment_index < len(segments) else None
    if seg is None:
        lines = ["?"]
    else:
        lines = [seg.state if seg.clip in ("", seg.state) else f"{seg.state}  [{seg.clip}]"]
        cause = seg.cause or seg.limit or seg.reason
        if seg.kind or cause:
            bits = [str(seg.kind)] if seg.kind else []
            if cause:
                bits.append(f"cause: {cause}")
            if seg.limit and seg.limit != cause:
                bits.append(f"limit: {seg.limit}")
            lines.append("  ".join(bits))
    bar = "" if grid is None else f"   bar {grid.label(frame / fps)}"
    lines.append(f"t {_fmt_time(frame / fps)}{bar}   frame {frame}/{max(num_frames - 1, 0)}")
    if shot:
        lines.append(f"camera: {shot}")
    return lines


def plan_grid(plan):
    """The beat grid a plan's music carries (``Plan.music["grid"]``), or None."""
    music = getattr(plan, "music", None)
    if not music or not music.get("grid"):
        return None
    from sequencer.music.grid import BeatGrid
    return BeatGrid.from_json(music["grid"])


@lru_cache(maxsize=8)
def font(px: int):
    """The HUD's font at px pixels (DejaVu Sans Mono, else Pillow's default)."""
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
    face = font(px)
    pad = max(3, px // 2)
    line_h = int(px * 1.3)
    width = max(int(face.getlength(s)) for s in lines) + 2 * pad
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
        d.text((pad, pad + i * line_h), s, font=face,
               fill=(255, 255, 255) if i == 0 else (210, 215, 225))
    region[:] = np.asarray(img)
    return frame


class Overlay:
    """What every engine puts on its dancer frames, for one timeline at one size: the
    stage's backdrop gradient under the frame and, when ``hud``, the HUD over it.

    finish(k, rgba, premultiplied=True) -> (H, W, 3) uint8 for timeline frame k: pyrender
        gives premultiplied RGBA, Blender straight-alpha RGBA (premultiplied=False)
    lines(k) -> the HUD's lines for frame k (the contact sheet draws them on its tiles)
    camera : the render's camera path (``camera.CameraPath``); when it has shots, the HUD
        names each frame's shot
    """

    def __init__(self, timeline, size, hud: bool, camera=None):
        from sequencer.render.scene import background_gradient
        self.timeline = timeline
        self.camera = camera          # a camera.CameraPath: its shots' names on the HUD
        self.hud = bool(hud)
        self.bg = background_gradient(int(size[0]), int(size[1]))
        self.segment = np.asarray(timeline.segment)
        self.grid = plan_grid(timeline.plan)

    def lines(self, k: int) -> list[str]:
        tl = self.timeline
        cam = self.camera
        shot = None if cam is None or cam.shot is None else cam.labels[int(cam.shot[k])]
        return hud_lines(tl.plan.segments, int(self.segment[k]), int(k), tl.fps, tl.num_frames,
                         self.grid, shot)

    def finish(self, k: int, rgba: np.ndarray, premultiplied: bool = True) -> np.ndarray:
        from sequencer.render.scene import composite_over
        if not premultiplied:
            a = rgba[..., 3:4].astype(np.uint16)
            rgba = np.concatenate([((rgba[..., :3] * a + 127) // 255).astype(np.uint8),
                                   rgba[..., 3:4]], axis=-1)
        rgb = composite_over(rgba, self.bg)
        if self.hud:
            draw_hud(rgb, self.lines(k))
        return rgb
