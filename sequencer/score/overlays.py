"""Layers and looks in a score: what plays *over* the moves, not instead of them.

Three forms (docs/score-format.md, "Layers and looks"):

    0:04  footwork.sixstep with arms.hype [for 2s]   # a layer riding on a request
    0:06  layer arms.wave [for 2s]                    # a layer over whatever plays
    0:10  look at camera|audience|JOINT [for 2s]     # the head and neck turn to a target

``with LAYER`` is an option of a request (``for`` right after the layer's name is the
layer's own length; a ``for`` anywhere else is the move's). ``layer`` and ``look`` lines
start with a time like a request but are not requests: they get no request index, and
the state machine never routes for them. Each becomes an ``Overlay``; the plan gives it
its frames (sequencer.fsm.overlays) and the baker blends it in (sequencer.bake.overlays).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from sequencer.score.lexer import WORD_RE, Cursor, Token, printable, quoted, suggest

__all__ = ["Overlay", "BUILTIN_LAYERS", "LOOK_TARGETS", "OVERLAY_WORDS", "is_overlay_line",
           "read_with", "read_overlay_line", "with_overlay", "look_target_names"]

#: the built-in library's layers (the parser's fallback when the caller passes none)
BUILTIN_LAYERS: tuple[str, ...] = ("arms.flex", "arms.hype", "arms.wave")
#: the targets of ``look at`` besides the skeleton's joints
LOOK_TARGETS: tuple[str, ...] = ("camera", "audience")
#: the words that start a layer or look line (after its time)
OVERLAY_WORDS = ("layer", "look")


@dataclass(frozen=True)
class Overlay:
    """One layer or look, in file order.

    kind      : "layer" | "look"
    name      : the layer's name, or the look's target ("camera", "audience", a joint)
    time_s, frame : a ``layer``/``look`` line's time; None for ``with`` (it starts with
                its request's move)
    for_s     : ``for LENGTH`` in seconds, or None (see docs/score-format.md for how long
                it lasts then)
    request   : the index of the request a ``with`` rides on, else None
    line, col, length : the span of the layer's name or the target (diagnostics)
    source_line : the line's text
    """
    kind: str
    name: str
    time_s: float | None = None
    frame: int | None = None
    for_s: float | None = None
    request: int | None = None
    line: int = 1
    col: int = 1
    length: int = 1
    source_line: str = ""

    def to_json(self) -> dict:
        return {"kind": self.kind, "name": self.name, "time_s": self.time_s,
                "frame": self.frame, "for_s": self.for_s, "request": self.request,
                "span": {"line": self.line, "col": self.col, "length": self.length},
                "source_line": self.source_line}

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> "Overlay":
        span = d["span"]
        kind = d["kind"]
        if kind not in OVERLAY_WORDS:
            raise ValueError(f"overlay kind {kind!r} is not 'layer' or 'look'")
        opt = (lambda v, t: None if v is None else t(v))
        return cls(str(kind), str(d["name"]), opt(d.get("time_s"), float),
                   opt(d.get("frame"), int), opt(d.get("for_s"), float),
                   opt(d.get("request"), int), int(span["line"]), int(span["col"]),
                   int(span["length"]), str(d.get("source_line", "")))


def look_target_names() -> list[str]:
    """Every target ``look at`` takes: camera, audience and the skeleton's joints."""
    from sequencer.core.skeleton import load_skeleton
    own = ("neck", "head", "crown")       # the head cannot look at itself
    return list(LOOK_TARGETS) + [n for n in load_skeleton().names if n not in own]


def is_overlay_line(tok: Token, move_names, groups) -> bool:
    """Is this word (the one after a line's time) ``layer`` or ``look``, not a move?"""
    return (not tok.is_string and tok.value in OVERLAY_WORDS and tok.value not in move_names
            and tok.value not in groups)


def _layer_name(reader, lineno: int, tok: Token | None, after: Token) -> Token | None:
    """The layer name token, checked against the library's layers; None (reported)."""
    report = reader.report
    if tok is None or tok.is_string or not WORD_RE.match(tok.value):
        where = (after.end, 1) if tok is None else (tok.col, len(tok.text))
        report.error(lineno, where[0], where[1],
                     f"'{after.value}' needs a layer name, e.g. '{after.value} arms.hype'",
                     "syntax")
        return None
    if tok.value not in reader.layer_names:
        hint = suggest(tok.value, reader.layer_names)
        report.error(lineno, tok.col, len(tok.text),
                     f"unknown layer {quoted(tok.value)}{hint}; the layers are "
                     f"{', '.join(sorted(reader.layer_names)) or '(none)'}", "move")
        return None
    return tok


def _own_for(reader, lineno: int, cur: Cursor, what: str) -> float | None:
    """An optional ``for LENGTH`` right here (the layer's or look's own length)."""
    nxt = cur.peek()
    if nxt is None or nxt.is_string or nxt.value != "for":
        return None
    cur.next()
    return reader._option_value(lineno, "for", nxt, cur)


def read_with(reader, lineno: int, tok: Token, cur: Cursor):
    """The value of a request's ``with LAYER [for LENGTH]``: (name token, for_s), or None."""
    name = _layer_name(reader, lineno, cur.next(), tok)
    if name is None:
        return None
    return (name, _own_for(reader, lineno, cur, "layer"))


def with_overlay(reader, lineno: int, request_index: int, value) -> Overlay:
    """The Overlay of a request's ``with`` (``value`` from ``read_with``)."""
    name, for_s = value
    return Overlay("layer", name.value, None, None, for_s, request_index, lineno, name.col,
                   len(name.text), printable(reader.lines[lineno - 1]))


def read_overlay_line(reader, lineno: int, cur: Cursor, head: Token, time, time_s,
                      prev) -> float | None:
    """A ``layer NAME [for D]`` or ``look at TARGET [for D]`` line (after its time). Adds
    an Overlay to ``reader.overlays``; returns the line's time (or None)."""
    report = reader.report
    errors_before = report.n_errors
    if head.value == "layer":
        target = _layer_name(reader, lineno, cur.next(), head)
    else:
        target = _look_target(reader, lineno, cur, head)
    for_s = _own_for(reader, lineno, cur, head.value)
    extra = cur.next()
    if extra is not None and extra.closed:
        report.error(lineno, extra.col, len(extra.text),
                     f"unexpected {quoted(extra.text)}: a '{head.value}' line takes only "
                     f"'for LENGTH' after its {'layer' if head.value == 'layer' else 'target'}",
                     "syntax")
    if time_s is not None:
        opts = {} if for_s is None else {"for": (for_s, head)}
        time_s = reader._check_time(lineno, time, time_s, opts, prev)
    if report.n_errors == errors_before and time_s is not None and target is not None:
        from sequencer.score.times import time_to_frame
        reader.overlays.append(Overlay(
            head.value, target.value, time_s, time_to_frame(time_s, reader.fps), for_s, None,
            lineno, target.col, len(target.text), printable(reader.lines[lineno - 1])))
    return time_s


def _look_target(reader, lineno: int, cur: Cursor, head: Token) -> Token | None:
    """``at TARGET``: camera, audience or a joint of the skeleton; None (reported)."""
    report = reader.report
    at = cur.next()
    if at is None or at.is_string or at.value != "at":
        where = (head.end, 1) if at is None else (at.col, len(at.text))
        report.error(lineno, where[0], where[1],
                     "'look' needs 'at' and a target: 'look at camera', 'look at audience' "
                     "or 'look at JOINT' (e.g. 'look at palm_r')", "syntax")
        return None
    tok = cur.next()
    if tok is None:
        report.error(lineno, at.end, 1, "'look at' needs a target: camera, audience or a "
                     "joint (e.g. palm_r)", "syntax")
        return None
    names = look_target_names()
    if tok.is_string or tok.value not in names:
        hint = suggest(tok.value, names)
        report.error(lineno, tok.col, len(tok.text),
                     f"unknown look target {quoted(tok.text)}{hint}: look at camera, "
                     f"audience or a joint of the skeleton", "move")
        return None
    return tok
