"""Layers and looks as library data: the ``[[layer]]`` tables and the ``[look]`` table of a
manifest (assets/library.toml).

A **layer** is an upper-body clip played over whatever move the dancer is in, blended per
joint (the C++ prototype's "run with a wave"): ``weights`` gives a weight 0..1 per joint
group of ``core.blend.JOINT_GROUPS`` (legs 0, spine partly, arms 1), ``joints`` overrides
single joints. Its clip is built from its key file like any other clip
(assets/clips/keys/<clip>.toml) and loops. Rules (each an AssetError naming the file):

 1. ``name`` is unique text and not a state or group name; ``clip`` text (default: the name).
 2. ``frames`` (int >= 2): the clip's cycle length; ``fps`` 1..480 (default the library's).
 3. ``weights``: a table of group -> number in 0..1; ``root`` must be 0 or absent (a layer
    never moves the hips: the floor and the route belong to the move); ``joints``: joint
    name -> 0..1 (checked against the skeleton when the plan is made).
 4. ``ease_s`` (0..2 s, default 0.25): how long the layer takes to come in and to go out.
 5. ``beats`` (optional, 0.5..64): the beats one cycle spans; with a beat grid in the plan
    (``sync beats``/``on beat``, or ``music``) the layer then plays on the grid, its
    ``beat_frame`` (a frame of the cycle, default 0: the pump, the wave's turn) on a beat.

The **look** table (``[look]``, optional; defaults below) says how far the head and neck
turn for ``look at``: ``yaw_deg`` (either side of the chest), ``pitch_up_deg``,
``pitch_down_deg``, ``neck_share`` (the neck's part of the turn, the head takes the rest),
``max_speed_deg_s`` (fastest head turn), ``ease_s``, and the targets: ``audience`` (a world
point: the front of the stage is +Z) and ``camera`` (``azimuth_deg``, ``elevation_deg`` and
``distance_m`` from the dancer: the follow camera's place, sequencer/core/camera.py; used
when the plan has no shots, else the look follows the director's track).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from sequencer.core.blend import JOINT_GROUPS
from sequencer.core.errors import AssetError

__all__ = ["Layer", "LookSetup", "load_layers", "load_look", "LOOK_DEFAULTS"]


@dataclass(frozen=True)
class Layer:
    """An upper-body clip blended over the move (see the module docstring)."""
    name: str
    clip: str
    frames: int
    fps: float = 30.0
    weights: Mapping[str, float] = field(default_factory=dict)
    joints: Mapping[str, float] = field(default_factory=dict)
    ease_s: float = 0.25
    description: str = ""
    beats: float | None = None
    beat_frame: int = 0

    def joint_weights(self, names) -> list[float]:
        """One weight per joint of ``names`` (the skeleton's): a joint's own entry, else its
        group's, else 0."""
        out = []
        for n in names:
            w = self.joints.get(n)
            if w is None:
                w = next((self.weights[g] for g, js in JOINT_GROUPS.items()
                          if n in js and g in self.weights), 0.0)
            out.append(float(w))
        return out


@dataclass(frozen=True)
class LookSetup:
    """How ``look at`` turns the head (see the module docstring); angles in degrees."""
    yaw_deg: float = 70.0
    pitch_up_deg: float = 35.0
    pitch_down_deg: float = 45.0
    neck_share: float = 0.4
    max_speed_deg_s: float = 360.0
    ease_s: float = 0.3
    audience: tuple[float, float, float] = (0.0, 1.5, 6.0)
    camera_azimuth_deg: float = 28.0
    camera_elevation_deg: float = 11.0
    camera_distance_m: float = 4.5

    def to_json(self) -> dict:
        return {"yaw_deg": self.yaw_deg, "pitch_up_deg": self.pitch_up_deg,
                "pitch_down_deg": self.pitch_down_deg, "neck_share": self.neck_share,
                "max_speed_deg_s": self.max_speed_deg_s}


LOOK_DEFAULTS = LookSetup()


def _e(path, msg) -> AssetError:
    return AssetError(f"{path}: {msg}")


def _number(d: dict, key: str, default, path, what: str, lo: float, hi: float) -> float:
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) \
            or not lo <= v <= hi:
        raise _e(path, f"{what}: {key} must be a number in {lo:g}..{hi:g}, not {v!r}")
    return float(v)


def _weight_table(v, path, what: str, allowed) -> dict[str, float]:
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise _e(path, f"{what} must be a table of name = weight (0..1)")
    out = {}
    for k, w in v.items():
        if allowed is not None and k not in allowed:
            raise _e(path, f"{what}: unknown joint group {k!r} (one of {', '.join(allowed)})")
        out[k] = _number(v, k, None, path, what, 0.0, 1.0)
    return out


def load_layers(rows: list[dict], path: Path, fps: int, taken, where=lambda row, p: p
                ) -> dict[str, Layer]:
    """Rules 1-4 for the ``[[layer]]`` rows; ``taken``: the state and group names;
    ``where(row, path)``: the file a row came from (a user manifest's, for messages)."""
    layers: dict[str, Layer] = {}
    for row in rows:
        p = where(row, path)
        name = row.get("name")
        if not isinstance(name, str) or not name:
            raise _e(p, f"a [[layer]] has no name (name must be text, not {name!r})")
        what = f"layer {name!r}"
        if name in layers or name in taken:
            raise _e(p, f"{what} is defined twice, or has a state's or group's name")
        clip = row.get("clip", name)
        if not isinstance(clip, str) or not clip:
            raise _e(p, f"{what}: clip must be text, not {clip!r}")
        frames = row.get("frames")
        if isinstance(frames, bool) or not isinstance(frames, int) or not 2 <= frames <= 100_000:
            raise _e(p, f"{what}: frames must be an integer 2..100000")
        weights = _weight_table(row.get("weights"), p, f"{what}: weights", tuple(JOINT_GROUPS))
        if weights.get("root", 0.0) != 0.0:
            raise _e(p, f"{what}: weights.root must be 0: a layer never moves the hips")
        joints = _weight_table(row.get("joints"), p, f"{what}: joints", None)
        desc = row.get("description", "")
        if not isinstance(desc, str):
            raise _e(p, f"{what}: description must be text")
        beats = None if row.get("beats") is None else _number(row, "beats", None, p, what, 0.5, 64.0)
        beat_frame = row.get("beat_frame", 0)
        if isinstance(beat_frame, bool) or not isinstance(beat_frame, int) \
                or not 0 <= beat_frame < frames:
            raise _e(p, f"{what}: beat_frame must be a frame in 0..{frames - 1}")
        layers[name] = Layer(name, clip, frames, _number(row, "fps", fps, p, what, 1.0, 480.0),
                             weights, joints, _number(row, "ease_s", 0.25, p, what, 0.0, 2.0),
                             desc, beats, beat_frame)
    return layers


def load_look(table, path: Path) -> LookSetup:
    """The ``[look]`` table (absent: the defaults)."""
    if table is None:
        return LOOK_DEFAULTS
    if not isinstance(table, dict):
        raise _e(path, "[look] must be a table")
    known = {"yaw_deg", "pitch_up_deg", "pitch_down_deg", "neck_share", "max_speed_deg_s",
             "ease_s", "audience", "camera"}
    unknown = set(table) - known
    if unknown:
        raise _e(path, f"[look]: unknown key(s) {', '.join(sorted(unknown))}")
    d = LOOK_DEFAULTS
    aud = table.get("audience", list(d.audience))
    if not (isinstance(aud, list) and len(aud) == 3 and all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in aud)):
        raise _e(path, "[look]: audience must be a point [x, y, z] in metres")
    cam = table.get("camera", {})
    if not isinstance(cam, dict) or set(cam) - {"azimuth_deg", "elevation_deg", "distance_m"}:
        raise _e(path, "[look]: camera must be { azimuth_deg, elevation_deg, distance_m }")
    w = "[look]"
    return LookSetup(
        _number(table, "yaw_deg", d.yaw_deg, path, w, 0.0, 90.0),
        _number(table, "pitch_up_deg", d.pitch_up_deg, path, w, 0.0, 60.0),
        _number(table, "pitch_down_deg", d.pitch_down_deg, path, w, 0.0, 70.0),
        _number(table, "neck_share", d.neck_share, path, w, 0.0, 1.0),
        _number(table, "max_speed_deg_s", d.max_speed_deg_s, path, w, 30.0, 2000.0),
        _number(table, "ease_s", d.ease_s, path, w, 0.0, 2.0),
        tuple(float(x) for x in aud),
        _number(cam, "azimuth_deg", d.camera_azimuth_deg, path, w + " camera", -180.0, 180.0),
        _number(cam, "elevation_deg", d.camera_elevation_deg, path, w + " camera", -60.0, 80.0),
        _number(cam, "distance_m", d.camera_distance_m, path, w + " camera", 0.5, 50.0))
