"""`sequence plot`: the plan drawn as a timeline with matplotlib, to look at before rendering.

Lanes: moves, bridges, and the camera's shots under them (``Plan.shots``: the score's
``camera`` lines and ``camera auto``'s; each shot named, coloured by its kind, the
director's automatic ones hatched; a cut is a bold bar at its first frame, an ease a
wedge from the shot before over its ease frames); markers for limit events; with music,
the track's waveform and its beat and bar grid under them, with each on-beat accent
marked where it lands; the fatigue meter (continuous time in a fatigue-limited state)
against its limit; requested against actual start times.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sequencer.core.files import atomic_write
from sequencer.core.plan import Plan

__all__ = ["plot_plan", "fatigue_meter", "shot_spans", "draw_shots"]

_PALETTE = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3",
            "#8c8c8c", "#ccb974", "#64b5cd", "#2a9d8f", "#e76f51"]


def fatigue_meter(plan: Plan, state: str, fps: int) -> tuple[np.ndarray, np.ndarray]:
    """(times_s (F,), meter_s (F,)): seconds of continuous ``state`` up to each frame."""
    F = int(plan.frames)
    inside = np.zeros(F, dtype=bool)
    for s in plan.segments:
        if s.state == state:
            inside[int(s.start_frame):int(s.end_frame)] = True
    # run length of True values, vectorised: frames since the last False
    idx = np.arange(F)
    last_false = np.maximum.accumulate(np.where(~inside, idx, -1))
    meter = np.where(inside, idx - last_false, 0) / fps
    return idx / fps, meter


_SHOT_COLOURS = {"wide": "#4c72b0", "close": "#c44e52", "low": "#937860", "orbit": "#8172b3",
                 "follow": "#55a868", "front": "#dd8452", "side": "#64b5cd", "top": "#ccb974"}
SHOT_ROW = -1.0
"""The camera lane's y in the plan's main axes (moves at 1, bridges at 0)."""


def shot_spans(plan: Plan) -> list[dict]:
    """The plan's shots as they play (as sequencer.core.shot_track reads them: by frame,
    the last of two at one frame kept, the first from frame 0): [{"start", "end" (frames,
    end exclusive), "label", "shot", "transition", "ease" (frames, 0 for a cut or the
    first shot), "source"}], empty spans left out."""
    by_frame = {max(int(s.frame), 0): s for s in sorted(plan.shots, key=lambda s: s.frame)}
    shots = [by_frame[f] for f in sorted(by_frame)]
    F = int(plan.frames)
    starts = [0] + [min(f, F) for f in sorted(by_frame)[1:]]
    ends = starts[1:] + [F]
    out = []
    for i, (s, a, b) in enumerate(zip(shots, starts, ends)):
        if b <= a:
            continue
        ease = min(s.ease_frames, b - a) if s.transition == "ease" and out else 0
        out.append({"start": a, "end": b, "label": s.label, "shot": s.shot,
                    "transition": "ease" if ease else "cut", "ease": ease, "source": s.source})
    return out


def draw_shots(ax, plan: Plan, fps: float, y: float = SHOT_ROW) -> list[dict]:
    """The camera lane on ``ax`` at row ``y``: one bar a shot (its label inside when it
    fits the plot's 14-inch width), a bold bar at each cut, a wedge over each ease from
    the colour of the shot before. Returns the spans drawn (shot_spans)."""
    spans = shot_spans(plan)
    s_per_char = int(plan.frames) / fps / 230.0    # one 7 pt character at 110 dpi
    h = 0.6
    for i, sp in enumerate(spans):
        t0, t1 = sp["start"] / fps, sp["end"] / fps
        c = _SHOT_COLOURS.get(sp["shot"], "#8c8c8c")
        auto = sp["source"] == "auto"
        ax.barh(y, t1 - t0, left=t0, height=h, color=c, alpha=0.55 if auto else 0.95,
                edgecolor="#333333", lw=0.6, hatch=".." if auto else None)
        if sp["transition"] == "ease":
            te = (sp["start"] + sp["ease"]) / fps
            prev = spans[i - 1]
            ax.fill([t0, te, t0], [y - h / 2, y + h / 2, y + h / 2], ec="#333333", lw=0.6,
                    fc=_SHOT_COLOURS.get(prev["shot"], "#8c8c8c"),
                    alpha=0.55 if prev["source"] == "auto" else 0.95, gid="shot-ease")
        elif i > 0:
            ax.plot([t0, t0], [y - h / 2 - 0.08, y + h / 2 + 0.08], color="#111111", lw=2.4,
                    solid_capstyle="butt", gid="shot-cut")
        if t1 - t0 >= (len(sp["label"]) + 1) * s_per_char:
            ax.text((t0 + t1) / 2, y, sp["label"], ha="center", va="center", fontsize=7,
                    color="#222222" if auto else "white", clip_on=True, gid="shot-label")
    return spans


def _music_row(axm, plan: Plan, dur: float) -> None:
    """The track's waveform (8 kHz is plenty for an envelope), the beat and bar grid, and
    the on-beat accents (green within a frame of their beat, red beyond)."""
    from sequencer.music.audio import load
    from sequencer.music.grid import BeatGrid
    from sequencer.music.plotgrid import draw_music
    music = plan.music
    audio = load(music["path"], 8000) if music.get("path") else None
    grid = BeatGrid.from_json(music["grid"]) if music.get("grid") else None
    draw_music(axm, audio, grid, duration_s=dur, label_every=1 if dur < 90 else 4)
    for a in plan.accents:
        ok = abs(a["error_frames"]) <= 1.0
        axm.plot([a["accent_s"]], [-0.8], "^", ms=4, color="#2a9d8f" if ok else "#c0392b")


def plot_plan(plan: Plan, out: str | Path, title: str | None = None,
              fatigue_state: str | None = None, fatigue_limit_s: float | None = None) -> Path:
    """Draw the plan; write a PNG atomically (core.files.atomic_write). Returns the path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fps = float(plan.fps)  # an NTSC rate is not cut to a whole number
    segs = plan.segments
    states = sorted({s.state for s in segs if s.kind != "bridge"})
    colour = {n: _PALETTE[i % len(_PALETTE)] for i, n in enumerate(states)}
    dur = int(plan.frames) / fps
    music = plan.music
    if music:
        fig, axes = plt.subplots(4, 1, figsize=(14, 8.6), sharex=True,
                                 gridspec_kw={"height_ratios": [2.2, 0.9, 1.2, 1.3]})
        ax, axm, axr, axf = axes
        _music_row(axm, plan, dur)
    else:
        fig, axes = plt.subplots(3, 1, figsize=(14, 7.1), sharex=True,
                                 gridspec_kw={"height_ratios": [2.2, 1.2, 1.3]})
        ax, axr, axf = axes
    for s in segs:
        t0, t1 = s.start_frame / fps, s.end_frame / fps
        if s.kind == "bridge":
            ax.barh(0, t1 - t0, left=t0, height=0.6, color="#bbbbbb", edgecolor="#555555", lw=0.6)
            ax.text((t0 + t1) / 2, 0, "→", ha="center", va="center", fontsize=7)
        else:
            c = colour[s.state]
            hatch = "//" if s.cause == "limit" else None
            ax.barh(1, t1 - t0, left=t0, height=0.6, color=c, edgecolor="#333333", lw=0.6, hatch=hatch)
            if t1 - t0 > 0.6:
                ax.text((t0 + t1) / 2, 1, s.state.replace("headspin.", "hs."), ha="center",
                        va="center", fontsize=7, color="white", clip_on=True)
        if s.limit:
            ax.plot([t0], [1.45], marker="v", color="#c0392b", ms=7)
            ax.text(t0, 1.62, s.limit, fontsize=7, color="#c0392b", rotation=20)
    if plan.shots:
        draw_shots(ax, plan, fps)
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch, Polygon
        ax.legend(handles=[
            Line2D([], [], color="#111111", lw=2.4, label="camera cut"),
            Polygon([[0, 0], [1, 1], [0, 1]], closed=True, fc="#bbbbbb", ec="#333333",
                    label="camera ease (from the shot before)"),
            Patch(fc="#bbbbbb", ec="#333333", hatch="..", alpha=0.55, label="camera auto")],
            loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=7, ncol=3, frameon=False)
        ax.set_yticks([SHOT_ROW, 0, 1], ["camera", "bridges", "moves"])
        ax.set_ylim(SHOT_ROW - 0.6, 2.0)
    else:
        ax.set_yticks([0, 1], ["bridges", "moves"])
        ax.set_ylim(-0.6, 2.0)
    ax.set_title(title or "plan")
    # requested vs actual starts
    for r in plan.requests:
        tr = r.requested_frame / fps
        ta = r.start_frame / fps if r.start_frame is not None else None
        axr.plot([tr], [0.5], "o", mfc="none", color="#333333")
        if ta is not None:
            late = (r.late_frames or 0) > 0
            axr.plot([ta], [0.5], "o", color="#c0392b" if late else "#2a9d8f")
            axr.plot([tr, ta], [0.5, 0.5], "-", color="#c0392b" if late else "#2a9d8f", lw=1)
        axr.text(tr, 0.8, str(r.move)[:14], fontsize=6.5, rotation=30)
    axr.set_yticks([])
    axr.set_ylim(0, 1.6)
    axr.set_ylabel("requests")
    axr.plot([], [], "o", mfc="none", color="#333333", label="requested")
    axr.plot([], [], "o", color="#2a9d8f", label="started on time")
    axr.plot([], [], "o", color="#c0392b", label="started late")
    axr.legend(loc="upper right", fontsize=7, ncol=3)
    if fatigue_state:
        t, m = fatigue_meter(plan, fatigue_state, fps)
        axf.plot(t, m, color="#8172b3", lw=1.5, label=f"continuous {fatigue_state} (s)")
        if fatigue_limit_s:
            axf.axhline(fatigue_limit_s, color="#c0392b", ls="--", lw=1, label="fatigue limit")
        axf.legend(loc="upper right", fontsize=7)
    axf.set_ylabel("fatigue (s)")
    axf.set_xlabel("time (s)")
    axf.set_xlim(0, dur)
    fig.tight_layout()
    out = Path(out)
    try:
        with atomic_write(out) as f:
            fig.savefig(f, dpi=110, format="png")
    finally:
        plt.close(fig)
    return out
