"""The Plan: what the state machine decided, as contiguous clip segments over score frames.

A Plan is plain data, the hand-over from the FSM (sequencer.fsm) to the baker
(sequencer.bake.baker), and it travels inside the baked Timeline to the renderers (the
HUD, the Blender markers), the plot and the contact sheets, always as this typed object.
Only saving and loading touch JSON: ``Plan.to_json`` / ``Plan.from_json`` (dicts) and
``Plan.dumps`` / ``Plan.loads`` (text) round-trip exactly; ``sequence check SCORE --json``
prints it, and a timeline .npz stores it (``Plan.dumps(stored=True)``).

Frames are score frames at ``fps``; ranges are half-open ``[start_frame, end_frame)``.
Clip positions (``clip_start``, ``clip_end``) are fractional frames in the clip's own fps
(see docs/conventions-for-developers.md and docs/fsm.md for the whole format).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from sequencer.core.files import atomic_write
from sequencer.core.shots import Shot

__all__ = ["Segment", "RequestResult", "PlanWarning", "Plan", "save_plan", "load_plan"]

KINDS = ("move", "bridge")
CAUSES = ("request", "route", "limit")


@dataclass(frozen=True)
class Segment:
    """One clip played over score frames [start_frame, end_frame).

    state      : the state's name, or ``"src->dst"`` for a bridge
    clip       : the clip's name (a state's or a bridge's clip)
    kind       : "move" | "bridge"
    cause      : "request" (a requested move), "route" (on the way to one), "limit"
                 (inserted by a physical limit: see ``limit``)
    limit      : the limit's name (e.g. "drill_fatigue", "overspeed"), or None
    play_rate  : a number, or (r0, r1) for a linear ramp across the segment
    request    : index of the request the segment serves, or None (before the first)
    reason     : one human sentence
    clip_start, clip_end : fractional clip frames shown at start_frame and at end_frame
                 (equal for a held pose)
    crossfade_frames : blend from the previous pose over this many frames (a from_any
                 bail; a bridge with crossfade_frames)
    """
    start_frame: int
    end_frame: int
    state: str
    clip: str
    kind: str
    cause: str
    limit: str | None
    play_rate: float | tuple[float, float]
    request: int | None
    reason: str
    clip_start: float
    clip_end: float
    crossfade_frames: int = 0

    @property
    def frames(self) -> int:
        return self.end_frame - self.start_frame

    def to_json(self) -> dict:
        d = asdict(self)
        if isinstance(self.play_rate, tuple):
            d["play_rate"] = [self.play_rate[0], self.play_rate[1]]
        return d

    @classmethod
    def from_json(cls, d: dict) -> "Segment":
        pr = d.get("play_rate", 1.0)
        if isinstance(pr, (list, tuple)):
            pr = (float(pr[0]), float(pr[1]))
        else:
            pr = float(pr)
        return cls(int(d["start_frame"]), int(d["end_frame"]), str(d["state"]), str(d["clip"]),
                   str(d["kind"]), str(d["cause"]), d.get("limit"), pr, d.get("request"),
                   str(d.get("reason", "")), float(d.get("clip_start", 0.0)),
                   float(d.get("clip_end", d.get("clip_start", 0.0))),
                   int(d.get("crossfade_frames", 0) or 0))


@dataclass(frozen=True)
class RequestResult:
    """How one request was honoured.

    late_frames = start_frame - requested_frame (negative: it began early, which happens
    only when no exit point lets it begin exactly on time); None when the plan ended
    before the request could start (a warning says so).
    """
    index: int
    line: int | None
    move: str
    requested_frame: int
    start_frame: int | None
    late_frames: int | None
    late_s: float | None

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d: dict) -> "RequestResult":
        return cls(int(d.get("index", 0)), d.get("line"), str(d["move"]), int(d["requested_frame"]),
                   d.get("start_frame"), d.get("late_frames"), d.get("late_s"))


@dataclass(frozen=True)
class PlanWarning:
    """A warning about the plan (not an error): lateness, a limit that fired, ..."""
    message: str
    line: int | None = None

    def to_json(self) -> dict:
        return {"message": self.message, "line": self.line}



@dataclass(frozen=True)
class Plan:
    """The resolved choreography.

    fps      : score frame rate: an int, or an NTSC rate (sequencer.core.rate.NtscRate;
               its JSON adds "fps_rational": [num, den])
    frames   : total frame count; segments cover 0..frames contiguously
    segments : in order
    requests : one RequestResult per score request, in score order
    warnings : PlanWarning, in the order they arose
    fatigue  : fatigue events (dicts: limit, state, run_start_frame, left_frame, run_s,
               limit_s, rest_state)
    trace    : the decisions, in order (dicts: frame, state, decision, queue, next, detail)
    mode     : "arrive" or "react"
    skill    : the dancer's skill
    music    : the score's music and beat grid (``Score.music_json``: path, offset, tempo,
               grid), or None; the renderers mux the track and the HUD counts bars from it
    accents  : one dict per accent of an ``on beat`` request (sequencer.fsm.beats): request,
               line, state, accent_s, beat_s, error_s, error_frames
    layers   : one dict per layer blended over the moves (sequencer.fsm.overlays; keys in
               docs/fsm.md), in score order; the baker adds ``held_off`` (bake/overlays.py)
    looks    : one dict per ``look at`` (the same way)
    shots    : the camera's shots (sequencer.core.shots.Shot), by frame: the score's camera
               lines and the automatic direction (sequencer.fsm.direct); JSON key "camera"
    """
    fps: int
    frames: int
    segments: tuple[Segment, ...]
    requests: tuple[RequestResult, ...] = ()
    warnings: tuple[PlanWarning, ...] = ()
    fatigue: tuple[dict, ...] = ()
    trace: tuple[dict, ...] = ()
    mode: str = "arrive"
    skill: float = 1.0
    title: str | None = None
    music: dict | None = None
    accents: tuple[dict, ...] = ()
    layers: tuple[dict, ...] = ()
    looks: tuple[dict, ...] = ()
    shots: tuple[Shot, ...] = ()

    def to_json(self) -> dict:
        # music and accents only when there are some: a plan without music is the same
        # JSON (and the same stored .npz text) as before they existed
        extra = {}
        if self.music is not None:
            extra["music"] = dict(self.music)
        if self.accents:
            extra["accents"] = [dict(a) for a in self.accents]
        if self.layers:
            extra["layers"] = [dict(x) for x in self.layers]
        if self.looks:
            extra["looks"] = [dict(x) for x in self.looks]
        if self.shots:
            extra["camera"] = [s.to_json() for s in self.shots]
        from sequencer.core.rate import fps_to_json
        if "fps_rational" in fps_to_json(self.fps):  # an NTSC rate: exactly, beside "fps"
            extra["fps_rational"] = fps_to_json(self.fps)["fps_rational"]
        return {**extra,
            "fps": self.fps, "frames": self.frames, "title": self.title, "mode": self.mode,
            "skill": self.skill,
            "segments": [s.to_json() for s in self.segments],
            "requests": [r.to_json() for r in self.requests],
            "warnings": [w.to_json() for w in self.warnings],
            "fatigue": [dict(f) for f in self.fatigue],
            "trace": [dict(t) for t in self.trace],
        }

    def dumps(self, stored: bool = False) -> str:
        """The plan as JSON text: indented for people, or with ``stored`` compact with sorted
        keys, as a timeline .npz keeps it (the format is unchanged since the first .npz)."""
        if stored:
            return json.dumps(self.to_json(), sort_keys=True)
        return json.dumps(self.to_json(), indent=2)

    @classmethod
    def loads(cls, text: str) -> "Plan":
        """The plan from JSON text (``dumps``'s, either form). Raises ValueError, KeyError or
        TypeError on text that is not a plan."""
        d = json.loads(text)
        if not isinstance(d, dict):
            raise ValueError("the plan JSON is not an object")
        return cls.from_json(d)

    @classmethod
    def from_json(cls, d: dict | str) -> "Plan":
        if isinstance(d, str):
            return cls.loads(d)
        from sequencer.core.rate import fps_from_json
        return cls(fps_from_json(d), int(d["frames"]),
                   tuple(Segment.from_json(s) for s in d.get("segments", [])),
                   tuple(RequestResult.from_json(r) for r in d.get("requests", [])),
                   tuple(PlanWarning(w["message"], w.get("line")) for w in d.get("warnings", [])),
                   tuple(d.get("fatigue", [])), tuple(d.get("trace", [])),
                   str(d.get("mode", "arrive")), float(d.get("skill", 1.0)), d.get("title"),
                   d.get("music"), tuple(d.get("accents", ())),
                   tuple(d.get("layers", ())), tuple(d.get("looks", ())),
                   tuple(Shot.from_json(s) for s in d.get("camera", ())))


def save_plan(plan: Plan, path: str | Path) -> None:
    """Write the plan as indented JSON, atomically (sequencer.core.files.atomic_write)."""
    with atomic_write(path, "w") as f:
        f.write(plan.dumps() + "\n")


def load_plan(path: str | Path) -> Plan:
    return Plan.from_json(Path(path).read_text(encoding="utf-8"))
