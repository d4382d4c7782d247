"""`sequence plot` draws the camera's shots in a lane under the moves: each shot named,
a cut drawn as a bold bar, an ease as a wedge from the shot before, automatic shots
hatched; and the picture shows them."""
from __future__ import annotations

import numpy as np
from PIL import Image

from sequencer.core.plan import Plan
from sequencer.render.plot import SHOT_ROW, draw_shots, plot_plan, shot_spans

SEGMENTS = [
    {"start_frame": 0, "end_frame": 30, "state": "toprock", "clip": "toprock", "kind": "move", "cause": "request", "limit": None},
    {"start_frame": 30, "end_frame": 90, "state": "headspin.drill", "clip": "headspin.drill", "kind": "move", "cause": "request", "limit": None}]
SHOTS = [
    {"frame": 0, "shot": "wide", "source": "auto", "reason": "auto: standing"},
    {"frame": 20, "shot": "front", "line": 3},                       # replaced: same frame
    {"frame": 20, "shot": "close", "target": "head", "line": 4},
    {"frame": 50, "shot": "orbit", "transition": "ease", "ease_frames": 15, "line": 5},
    {"frame": 80, "shot": "low", "transition": "ease", "ease_frames": 30, "source": "auto"}]


def plan(shots=SHOTS) -> Plan:
    return Plan.from_json({"fps": 10, "frames": 90, "segments": SEGMENTS, "requests": [],
                           "camera": shots})


def test_the_spans_are_the_shots_as_they_play():
    spans = shot_spans(plan())
    assert [(s["start"], s["end"], s["label"], s["transition"], s["ease"], s["source"])
            for s in spans] == [
        (0, 20, "wide", "cut", 0, "auto"),
        (20, 50, "close on head", "cut", 0, "score"),
        (50, 80, "orbit", "ease", 15, "score"),
        (80, 90, "low", "ease", 10, "auto")]          # an ease no longer than its shot
    assert shot_spans(plan([])) == []


def test_the_lane_names_each_shot_and_draws_cuts_and_eases_apart():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(14, 3))
    try:
        draw_shots(ax, plan(), 10.0)
        labels = [t.get_text() for t in ax.texts if t.get_gid() == "shot-label"]
        cuts = [ln for ln in ax.lines if ln.get_gid() == "shot-cut"]
        eases = [p for p in ax.patches if p.get_gid() == "shot-ease"]
        bars = [p for p in ax.patches if p.get_gid() is None]
    finally:
        plt.close(fig)
    assert labels == ["wide", "close on head", "orbit", "low"]
    assert [ln.get_xdata()[0] for ln in cuts] == [2.0]            # the cut to close, at 2 s
    assert len(eases) == 2
    wedge = eases[0].get_xy()[:, 0]
    assert wedge.min() == 5.0 and wedge.max() == 6.5              # orbit's 15-frame ease
    assert len(bars) == 4
    assert [b.get_hatch() for b in bars] == ["..", None, None, ".."]   # camera auto hatched
    assert all(abs(b.get_y() + b.get_height() / 2 - SHOT_ROW) < 1e-9 for b in bars)


def _pixels_near(path, hex_colour: str, alpha: float) -> int:
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)], float)
    want = alpha * rgb + (1 - alpha) * 255.0                       # over the white axes
    im = np.asarray(Image.open(path).convert("RGB"), float)
    return int((np.abs(im - want).max(axis=-1) < 6).sum())


def test_the_picture_shows_the_camera_lane(tmp_path):
    with_shots = plot_plan(plan(), tmp_path / "shots.png")
    without = plot_plan(plan([]), tmp_path / "none.png")
    # the close shot's red and the orbit's violet are in no move's colour here
    assert _pixels_near(with_shots, "#c44e52", 0.95) > 2000
    assert _pixels_near(with_shots, "#8172b3", 0.95) > 2000
    assert _pixels_near(without, "#c44e52", 0.95) == 0
    assert _pixels_near(without, "#8172b3", 0.95) == 0
