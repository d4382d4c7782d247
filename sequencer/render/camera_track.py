"""The render's camera: the director's track over a timeline (sequencer.core.shot_track,
the plan's shots) or one of sequencer.core.camera's paths, and the in-frame check of it.

    track = camera_for("score", timeline, aspect)                   # or "follow", "orbit"...
    report = timeline_framing(timeline)                             # checks.framing's report

The track's math is numpy only and lives in core (the bake's ``look at camera`` follows
it too); its names are re-exported here for the renderers and older callers.
"""
from __future__ import annotations

import numpy as np

from sequencer.core.camera import RENDER_CAMERAS, CameraPath, camera_path
from sequencer.core.shot_track import (FIT_MARGIN, PAD_M, STYLES, YFOV, ShotStyle,
                                       contact_points, director_track, shot_track)

__all__ = ["ShotStyle", "STYLES", "shot_track", "camera_for", "timeline_framing",
           "contact_points", "PAD_M", "FIT_MARGIN", "YFOV", "CameraPath"]


def camera_for(kind: str, timeline, aspect: float) -> CameraPath:
    """The camera path a render uses: ``"score"`` the plan's shots (``shot_track``; a plan
    without shots, such as an old timeline's, gets camera_path's follow camera, as
    before shots existed), else one of camera_path's kinds over the whole timeline."""
    if kind not in RENDER_CAMERAS:
        raise ValueError(f"unknown camera {kind!r} (choose from {', '.join(RENDER_CAMERAS)})")
    if kind == "score":
        return director_track(timeline, aspect)
    return camera_path(kind, np.asarray(timeline.positions, dtype=np.float64), timeline.fps, aspect)


def timeline_framing(timeline, camera: str = "score", aspect: float = 16 / 9):
    """Does the render's camera keep the whole dancer in frame on every frame? The
    ``sequencer.checks.framing`` report of ``camera_for(camera, timeline, aspect)`` over the
    timeline's joints (``report.ok``, ``report.describe(names)``)."""
    from sequencer.checks.framing import framing
    cam = camera_for(camera, timeline, aspect)
    return framing(timeline.positions, timeline.skeleton.radius, cam.poses, cam.yfov, aspect,
                   znear=cam.znear)
