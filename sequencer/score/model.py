"""The parsed score: ``Score`` and ``Request``, and their JSON form ("sequencer.score/1").

These are the parser's output and the state machine's input (sequencer.fsm.resolve).
``Score.to_json`` / ``Score.from_json`` round-trip exactly; malformed JSON is a ScoreError.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from sequencer.core.errors import AssetError, Diagnostic, ScoreError
from sequencer.core.rate import fps_from_json, fps_to_json
from sequencer.music.grid import BeatGrid
from sequencer.score.language import DEFAULT_FPS, DEFAULT_SKILL
from sequencer.score.times import time_to_frame

__all__ = ["Score", "Request", "JSON_FORMAT"]

JSON_FORMAT = "sequencer.score/1"


@dataclass(frozen=True)
class Request:
    """One timed move request, in file order.

    index      : 0-based position among the score's requests (file order)
    time_s     : float seconds from the start of the score (>= 0)
    frame      : int, floor(time_s * fps + 0.5)
    time_text  : the time as written, e.g. "0:04.5", "bar 14 beat 3", "+4s"
    move       : the move as written, e.g. "headspin"
    state      : the canonical state it resolves to, e.g. "headspin.tick"
    cycles     : ``x N``, or None
    for_s      : ``for D`` in float seconds, or None
    hold_s     : ``hold D`` in float seconds, or None
    speed      : ``speed S``, or None (the move's own speed)
    on_beat    : ``on beat``: land the move's accents on the beat grid
    line, col, length : the span of the whole request (1-based line and column)
    move_col   : the column of the move name (its length is len(move))
    source_line: the text of the line, for diagnostics
    """
    index: int
    time_s: float
    frame: int
    time_text: str
    move: str
    state: str
    cycles: int | None = None
    for_s: float | None = None
    hold_s: float | None = None
    speed: float | None = None
    line: int = 1
    col: int = 1
    length: int = 1
    move_col: int = 1
    source_line: str = ""
    on_beat: bool = False

    def to_json(self) -> dict:
        extra = {"on_beat": True} if self.on_beat else {}
        return {**extra,
            "index": self.index, "time_s": self.time_s, "frame": self.frame,
            "time_text": self.time_text, "move": self.move, "state": self.state,
            "cycles": self.cycles, "for_s": self.for_s, "hold_s": self.hold_s,
            "speed": self.speed,
            "span": {"line": self.line, "col": self.col, "length": self.length},
            "move_col": self.move_col, "source_line": self.source_line,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Request":
        span = d["span"]
        return cls(
            index=_json_int(d["index"]), time_s=_json_float(d["time_s"]),
            frame=_json_int(d["frame"]), time_text=_json_str(d["time_text"]),
            move=_json_str(d["move"]), state=_json_str(d["state"]),
            cycles=_json_opt(d.get("cycles"), _json_int),
            for_s=_json_opt(d.get("for_s"), _json_float),
            hold_s=_json_opt(d.get("hold_s"), _json_float),
            speed=_json_opt(d.get("speed"), _json_float),
            line=_json_int(span["line"]), col=_json_int(span["col"]),
            length=_json_int(span["length"]), move_col=_json_int(d["move_col"]),
            source_line=_json_str(d.get("source_line", "")),
            on_beat=bool(d.get("on_beat", False)),
        )


@dataclass(frozen=True)
class Score:
    """A parsed score: its directives, its requests in file order, and its warnings.

    fps        : frames per second, one of FPS_CHOICES (default 30): an int, or an NTSC
                 rate (sequencer.core.rate.NtscRate, exact)
    tempo_bpm  : float beats per minute (4/4), or None when not given
    skill      : float in (0, 2], dancer skill (default 1.0)
    end_s      : float seconds, or None: the last request decides the length
    requests   : tuple of Request in file order; the FSM plays them in time order
    warnings   : tuple of Diagnostic(severity="warning"), by line and column
    music_path : the ``music`` track, resolved from the score's folder (absolute), or None
    music_offset: track seconds at score time 0 (``music "x.wav" offset 1.5s``)
    tempo_auto : ``tempo auto``: the grid comes from the track's beats
    tempo_offset: ``tempo 96 offset 0.35s``: bar 1 beat 1 at this track time
    sync_beats : ``sync beats``: every request behaves as ``on beat``
    grid       : the beat grid bars and beats refer to (sequencer.music.grid.BeatGrid), or
                 None (no music: a plain ``tempo`` keeps the constant arithmetic)
    camera     : the camera lines (sequencer.score.camera.CameraRequest), in file order
    """
    path: str
    title: str | None = None
    fps: int = DEFAULT_FPS
    tempo_bpm: float | None = None
    skill: float = DEFAULT_SKILL
    end_s: float | None = None
    requests: tuple[Request, ...] = ()
    warnings: tuple[Diagnostic, ...] = ()
    music_path: str | None = None
    music_offset: float = 0.0
    tempo_auto: bool = False
    tempo_offset: float = 0.0
    sync_beats: bool = False
    grid: BeatGrid | None = None
    overlays: tuple = ()   # layers and looks (sequencer.score.overlays.Overlay), file order
    camera: tuple = ()

    @property
    def end_frame(self) -> int | None:
        """The frame of ``end`` (exclusive end of the timeline), or None."""
        return None if self.end_s is None else time_to_frame(self.end_s, self.fps)

    def music_json(self) -> dict | None:
        """``{"path", "offset", "tempo", "grid"}`` (what ``check --json`` shows as ``music``
        and what travels in the plan to the renderers), or None without a grid or track."""
        if self.grid is None and self.music_path is None:
            return None
        return {"path": self.music_path, "offset": self.music_offset,
                "tempo": None if self.grid is None else self.grid.tempo,
                "tempo_auto": self.tempo_auto, "sync_beats": self.sync_beats,
                "grid": None if self.grid is None else self.grid.to_json()}

    def to_json(self) -> dict:
        """A JSON-ready dict; ``Score.from_json(score.to_json()) == score``."""
        music = {} if self.music_path is None and self.grid is None and not self.sync_beats \
            and not self.tempo_offset else {"music": {**(self.music_json() or {}),
                                                      "tempo_offset": self.tempo_offset,
                                                      "sync_beats": self.sync_beats}}
        if self.overlays:
            music["overlays"] = [o.to_json() for o in self.overlays]
        if self.camera:
            music["camera"] = [c.to_json() for c in self.camera]
        return {**music,
            "format": JSON_FORMAT, "path": self.path, "title": self.title,
            **fps_to_json(self.fps), "tempo_bpm": self.tempo_bpm, "skill": self.skill,
            "end_s": self.end_s,
            "requests": [r.to_json() for r in self.requests],
            "warnings": [_diagnostic_to_json(w) for w in self.warnings],
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Score":
        """Load what ``to_json`` wrote. Malformed input raises ScoreError."""
        try:
            if d.get("format") != JSON_FORMAT:
                raise ValueError(f"'format' is {d.get('format')!r}, expected {JSON_FORMAT!r}")
            return cls(
                path=_json_str(d["path"]), title=_json_opt(d.get("title"), _json_str),
                fps=fps_from_json(d),
                tempo_bpm=_json_opt(d.get("tempo_bpm"), _json_float),
                skill=_json_float(d["skill"]),
                end_s=_json_opt(d.get("end_s"), _json_float),
                requests=tuple(Request.from_json(r) for r in d["requests"]),
                warnings=tuple(_diagnostic_from_json(w) for w in d.get("warnings", ())),
                **_music_from_json(d.get("music")),
                overlays=_overlays_from_json(d.get("overlays", ())),
                camera=_camera_from_json(d.get("camera", ())),
            )
        except (KeyError, TypeError, ValueError, AttributeError, AssetError) as e:
            detail = f"missing key {e}" if isinstance(e, KeyError) else str(e)
            raise ScoreError(f"malformed score JSON: {detail}") from None


def _overlays_from_json(rows) -> tuple:
    from sequencer.score.overlays import Overlay
    return tuple(Overlay.from_json(r) for r in rows)


def _camera_from_json(items) -> tuple:
    from sequencer.score.camera import CameraRequest
    return tuple(CameraRequest.from_json(c) for c in items)


def _music_from_json(m: Mapping[str, Any] | None) -> dict:
    if m is None:
        return {}
    grid = m.get("grid")
    return {"music_path": _json_opt(m.get("path"), _json_str),
            "music_offset": _json_float(m.get("offset", 0.0)),
            "tempo_auto": bool(m.get("tempo_auto", False)),
            "tempo_offset": _json_float(m.get("tempo_offset", 0.0)),
            "sync_beats": bool(m.get("sync_beats", False)),
            "grid": None if grid is None else BeatGrid.from_json(grid)}


def _json_int(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise TypeError(f"expected an integer, got {v!r}")
    return v


def _json_float(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise TypeError(f"expected a number, got {v!r}")
    return float(v)


def _json_str(v: Any) -> str:
    if not isinstance(v, str):
        raise TypeError(f"expected a string, got {v!r}")
    return v


def _json_opt(v: Any, conv):
    return None if v is None else conv(v)


def _diagnostic_to_json(d: Diagnostic) -> dict:
    return {**d.to_json(), "length": d.length, "source_line": d.source_line}


def _diagnostic_from_json(d: Mapping[str, Any]) -> Diagnostic:
    return Diagnostic(
        path=_json_str(d["path"]), line=_json_opt(d.get("line"), _json_int),
        col=_json_opt(d.get("col"), _json_int), message=_json_str(d["message"]),
        severity=_json_str(d.get("severity", "error")),
        length=_json_int(d.get("length", 1)),
        source_line=_json_opt(d.get("source_line"), _json_str),
    )
