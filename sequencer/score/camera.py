"""Camera lines: ``TIME camera SHOT [on TARGET] [cut | ease LENGTH]`` and ``TIME camera auto``.

    0:12    camera close on head        # a joint of the skeleton
    bar 9   camera orbit ease 1s        # a smooth move into the orbit over one second
    0:20    camera wide cut             # a cut (also what no transition means)
    0:30    camera low on contact       # where the dancer touches the floor
    0:40    camera auto                 # automatic direction from here on

``CameraReader.read`` gets a line's tokens after its time (the request reader hands them
over when the word after the time is ``camera``) and gives a ``CameraRequest`` or reports
every problem at its column. The shots and targets are sequencer.core.shots's; the joint
names come from the skeleton (the parser's caller may pass its own). The director
(sequencer.fsm.direct) turns the requests into the plan's shots.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Collection

from sequencer.core.shots import SHOT_KINDS, TARGET_WORDS
from sequencer.score.lexer import Cursor, Report, Token, quoted, suggest
from sequencer.score.times import TimeReader

__all__ = ["CameraRequest", "CameraReader", "CAMERA_WORD", "AUTO", "default_joint_names"]

CAMERA_WORD = "camera"
AUTO = "auto"
MAX_EASE_S = 60.0
_FORM = "'camera SHOT [on TARGET] [cut | ease LENGTH]'"


@dataclass(frozen=True)
class CameraRequest:
    """One camera line, in file order.

    time_s, frame, time_text : as a Request's
    shot        : one of sequencer.core.shots.SHOT_KINDS, or "auto"
    target      : "body" (default), "contact" or a joint name
    transition  : "cut" (default) or "ease"; ease_s : the ease's length in seconds (0 for a cut)
    line, col, length : the span of the line; source_line : its text
    """
    time_s: float
    frame: int
    time_text: str
    shot: str
    target: str = "body"
    transition: str = "cut"
    ease_s: float = 0.0
    line: int = 1
    col: int = 1
    length: int = 1
    source_line: str = ""

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d) -> "CameraRequest":
        return cls(float(d["time_s"]), int(d["frame"]), str(d["time_text"]), str(d["shot"]),
                   str(d.get("target", "body")), str(d.get("transition", "cut")),
                   float(d.get("ease_s", 0.0)), int(d.get("line", 1)), int(d.get("col", 1)),
                   int(d.get("length", 1)), str(d.get("source_line", "")))


def default_joint_names() -> tuple[str, ...]:
    """The generic skeleton's joint names (assets/skeleton.toml)."""
    from sequencer.core.skeleton import load_skeleton
    return tuple(load_skeleton().names)


class CameraReader:
    """Reads the camera lines of one score; reports to the file's report."""

    def __init__(self, report: Report, times: TimeReader, joint_names: Collection[str]):
        self.report = report
        self.times = times
        self.joints = tuple(joint_names)

    def read(self, lineno: int, word: Token, cur: Cursor) -> tuple | None:
        """The line's (shot, target, transition, ease_s) after the word ``camera``, or None
        when it has an error (reported)."""
        report = self.report
        errors = report.n_errors
        tok = cur.next()
        if tok is None:
            report.error(lineno, word.end, 1, f"'camera' needs a shot: one of "
                         f"{', '.join(SHOT_KINDS)} or 'auto', e.g. '0:12 camera close on head'",
                         "syntax")
            return None
        shot = self._shot(lineno, tok)
        target, transition, ease_s = "body", "cut", 0.0
        seen: dict[str, Token] = {}
        while (tok := cur.next()) is not None:
            word_ = None if tok.is_string else tok.value
            if word_ in seen or (word_ in ("cut", "ease") and ({"cut", "ease"} & set(seen))):
                first = seen.get(word_) or seen.get("cut") or seen.get("ease")
                report.error(lineno, tok.col, len(tok.text),
                             f"{quoted(tok.text)} after {quoted(first.text)} (column {first.col}): "
                             "a shot has one target and one transition", "syntax")
                self._skip(cur)
                continue
            if word_ == "on":
                seen["on"] = tok
                target = self._target(lineno, tok, cur.next(), shot)
            elif word_ == "cut":
                seen["cut"] = tok
            elif word_ == "ease":
                seen["ease"] = tok
                transition = "ease"
                ease_s = self._ease(lineno, tok, cur)
            else:
                hint = suggest(tok.value, ("on", "cut", "ease")) if word_ else ""
                report.error(lineno, tok.col, len(tok.text),
                             f"unexpected {quoted(tok.text)}{hint} in a camera line: write "
                             f"{_FORM}", "syntax")
                self._skip(cur)
        if report.n_errors != errors or shot is None or target is None or ease_s is None:
            return None
        return shot, target, transition, ease_s

    @staticmethod
    def _skip(cur: Cursor) -> None:
        """After a mistake, skip to the next keyword: one mistake, one error."""
        while cur.peek() is not None and cur.peek().value not in ("on", "cut", "ease"):
            cur.next()

    def _shot(self, lineno: int, tok: Token) -> str | None:
        if not tok.is_string and (tok.value in SHOT_KINDS or tok.value == AUTO):
            return tok.value
        hint = "" if tok.is_string else suggest(tok.value, SHOT_KINDS + (AUTO,))
        self.report.error(lineno, tok.col, len(tok.text),
                          f"unknown camera shot {quoted(tok.text)}{hint}: the shots are "
                          f"{', '.join(SHOT_KINDS)}, and 'auto' for automatic direction")
        return None

    def _target(self, lineno: int, on: Token, tok: Token | None, shot: str | None) -> str | None:
        report = self.report
        if tok is None:
            report.error(lineno, on.end, 1, "'on' needs a target: 'body', 'contact' or a joint "
                         "name, e.g. 'camera close on head'", "syntax")
            return None
        if shot == AUTO:
            report.error(lineno, on.col, tok.end - on.col,
                         "'camera auto' chooses its own shots and targets: give no target")
            return None
        name = tok.value
        if not tok.is_string and (name in TARGET_WORDS or name in self.joints):
            return name
        hint = "" if tok.is_string else suggest(name, TARGET_WORDS + self.joints)
        report.error(lineno, tok.col, len(tok.text),
                     f"unknown camera target {quoted(tok.text)}{hint}: a target is 'body' (the "
                     "default), 'contact' (where the dancer touches the floor) or a joint of "
                     "the skeleton (head, spine_1_base, palm_l, foot_r, ...)")
        return None

    def _ease(self, lineno: int, ease: Token, cur: Cursor) -> float | None:
        return self.times.positive_length(lineno, cur.next(), cur, "'ease'", ease.end,
                                          MAX_EASE_S, f"a camera move may be ({MAX_EASE_S:g} s)",
                                          " (for no move at all, write 'cut')")
