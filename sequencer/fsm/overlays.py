"""Layers and looks in the plan: each score overlay (sequencer.score.overlays) gets its
frames, its ease in and out, and what the baker needs to blend it (docs/fsm.md, "Layers
and looks").

- ``with LAYER`` starts on its request's first frame (``Plan.requests[i].start_frame``)
  and ends with that request's move (its last requested segment: not the route or the
  settle after it), or after its own ``for``,
  whichever comes first. A request that never starts gives its layer a warning.
- A ``layer`` or ``look`` line starts on its own frame and lasts its ``for`` (over
  whatever plays); without one, until the next request begins (the next move's first
  frame), or the plan's end. Nothing lasts past the plan's end.
- A layer that declares ``beats`` plays on the plan's beat grid when it has one (the
  plan row carries ``beats`` and ``beat_frame``; bake/layers.py, ``layer_clip_frames``).
- Each eases in and out over the layer's ``ease_s`` (a look: ``[look] ease_s``), at most
  half its length: the weights are a smoothstep up and down (bake/overlays.py).

The plan keeps them as plain dicts in ``Plan.layers`` and ``Plan.looks`` (their keys are
in docs/fsm.md); no motion is read here. A layer the library does not have (a caller that
parsed the score without the library's layer names) is a located UnknownMoveError.
"""
from __future__ import annotations

from dataclasses import replace

from sequencer.core.errors import Diagnostic, UnknownMoveError, did_you_mean
from sequencer.core.plan import Plan, PlanWarning
from sequencer.core.rate import time_frame

__all__ = ["attach_overlays"]


def attach_overlays(score, library, plan: Plan) -> Plan:
    """The plan with the score's layers and looks (unchanged when the score has none)."""
    overlays = tuple(getattr(score, "overlays", ()) or ())
    if not overlays:
        return plan
    _check_layers(score, library, overlays)
    names = library.layers
    fps = plan.fps
    starts = sorted(r.start_frame for r in plan.requests if r.start_frame is not None)
    layers, looks, warnings = [], [], []
    for o in overlays:
        where = f"line {o.line}, col {o.col}"
        if o.request is not None:
            span = _request_span(plan, o.request)
            if span is None:
                warnings.append(PlanWarning(f"layer {o.name!r} ({where}): its move never "
                                            "starts, so the layer is not played", o.line))
                continue
            a, b = span
            how = f"with request {o.request} (line {o.line})"
        else:
            a = min(int(o.frame), plan.frames)
            b = next((s for s in starts if s > a), plan.frames)
            how = f"from line {o.line}"
            if o.for_s is not None:      # its own length, over whatever plays
                b = a + max(1, time_frame(o.for_s, fps))
        if o.for_s is not None:
            b = min(b, a + max(1, time_frame(o.for_s, fps)))
        b = min(b, plan.frames)
        if b <= a:
            warnings.append(PlanWarning(f"{o.kind} {o.name!r} ({where}) starts at the plan's "
                                        "end and is not played", o.line))
            continue
        ease_s = names[o.name].ease_s if o.kind == "layer" else library.look.ease_s
        ease = min(time_frame(ease_s, fps), (b - a) // 2)
        row = {"start_frame": a, "end_frame": b, "ease_in_frames": ease,
               "ease_out_frames": ease, "line": o.line, "col": o.col}
        if o.kind == "layer":
            layer = names[o.name]
            beat = ({"beats": layer.beats, "beat_frame": layer.beat_frame}
                    if layer.beats and (plan.music or {}).get("grid") else {})
            layers.append({"layer": o.name, "clip": layer.clip, **row,
                           "request": o.request, "weights": dict(layer.weights),
                           "joints": dict(layer.joints), **beat,
                           "reason": f"{o.name} over the move {how}"
                                     + (" on the beat" if beat else "")})
        else:
            looks.append({"target": o.name, **row, **_look_data(library.look, o.name),
                          "reason": f"look at {o.name} {how}"})
    return replace(plan, layers=tuple(layers), looks=tuple(looks),
                   warnings=tuple(plan.warnings) + tuple(warnings))


def _request_span(plan: Plan, index: int) -> tuple[int, int] | None:
    """[first frame of the request's move, end of its last segment), or None."""
    result = next((r for r in plan.requests if r.index == index), None)
    if result is None or result.start_frame is None:
        return None
    mine = [s for s in plan.segments if s.request == index]
    moves = [s for s in mine if s.kind == "move" and s.cause == "request"]
    ends = [s.end_frame for s in (moves or mine)]
    end = max(ends) if ends else result.start_frame
    return (int(result.start_frame), int(end)) if end > result.start_frame else None


def _look_data(setup, target: str) -> dict:
    """What the baker needs for one look: the neck limits and the target's place."""
    out = {"limits": setup.to_json()}
    if target == "audience":
        out["point"] = list(setup.audience)
    elif target == "camera":
        out["camera"] = {"azimuth_deg": setup.camera_azimuth_deg,
                         "elevation_deg": setup.camera_elevation_deg,
                         "distance_m": setup.camera_distance_m}
    return out


def _check_layers(score, library, overlays) -> None:
    """Every layer named must be in the library (a located error with a suggestion)."""
    bad = []
    for o in overlays:
        if o.kind == "layer" and o.name not in library.layers:
            bad.append(Diagnostic(score.path, o.line, o.col,
                                  f"unknown layer {o.name!r}" + did_you_mean(o.name, library.layers),
                                  "error", o.length, o.source_line or None))
    if bad:
        raise UnknownMoveError(bad[0].message, bad)
