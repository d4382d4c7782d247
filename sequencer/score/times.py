"""Times and lengths in a score: clock times (m:ss, h:mm:ss), seconds (12.5s, 500ms),
frames (f900), bars and beats (needs a ``tempo``), and relative times (+LENGTH).

``TimeReader`` reads one from a line's tokens and reports its own errors; it is made
once the ``fps`` and ``tempo`` directives are known. ``time_to_frame`` and
``format_time`` convert between seconds, frames and the score's clock notation.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

from sequencer.core.rate import NtscRate, time_frame
from sequencer.score.language import BEATS_PER_BAR
from sequencer.score.lexer import (INT_RE, NUM, NUM_RE, Cursor, Report, Token, integer, number,
                                   quoted)

__all__ = ["Time", "TimeReader", "time_to_frame", "format_time", "BEAT_UNITS", "LENGTH_FORMS"]

_SECONDS_RE = re.compile(rf"(?P<num>{NUM})(?P<unit>s|ms)?\Z")
_BEATS_RE = re.compile(rf"(?P<num>{NUM})(?P<unit>bars?|beats?)\Z")
_FRAMES_RE = re.compile(r"f(?P<n>[0-9]+)\Z")
_CLOCK_RE = re.compile(
    r"(?P<a>[0-9]+):(?P<b>[0-9]+)(?::(?P<c>[0-9]+))?(?P<frac>\.[0-9]+)?\Z")
_CLOCK_PREFIX_RE = re.compile(r"[0-9]+:[0-9]{2}(?::[0-9]{2})?(?:\.[0-9]+)?")
_TIME_PREFIX_RE = re.compile(rf"(?:{NUM}(?:ms|s)?|f[0-9]+)")
BEAT_UNITS = {"bar": BEATS_PER_BAR, "bars": BEATS_PER_BAR, "beat": 1, "beats": 1}
LENGTH_FORMS = "4s, 1.5s, 500ms, 1:30, f30, 2 bars or 3 beats"


def time_to_frame(time_s: float, fps) -> int:
    """The frame showing ``time_s``: floor(time_s * fps + 0.5), so halves round up. An NTSC
    rate (sequencer.core.rate.NtscRate) rounds with its exact ratio."""
    if isinstance(fps, NtscRate):
        return time_frame(time_s, fps)
    return int(math.floor(time_s * fps + 0.5))


def format_time(time_s: float) -> str:
    """Seconds as a score clock time: 4.5 -> '0:04.5', 3725.25 -> '1:02:05.25'."""
    if not math.isfinite(time_s) or abs(time_s) >= 1e7:
        return f"{time_s:.3g}s"
    sign = "-" if time_s < 0 else ""
    ms = round(abs(time_s) * 1000)
    h, rem = divmod(ms, 3_600_000)
    m, rem = divmod(rem, 60_000)
    s, frac_ms = divmod(rem, 1000)
    frac = f".{frac_ms:03d}".rstrip("0") if frac_ms else ""
    if h:
        return f"{sign}{h}:{m:02d}:{s:02d}{frac}"
    return f"{sign}{m}:{s:02d}{frac}"


@dataclass
class Time:
    """A parsed time or length: seconds (None when it could not be computed)."""
    seconds: float | None
    col: int
    end: int
    relative: bool = False

    @property
    def length(self) -> int:
        return max(1, self.end - self.col)


class TimeReader:
    """Reads times and lengths from a line's tokens, at the score's fps and tempo.

    Each method reports its own errors to ``report`` and returns None (or a Time with
    ``seconds`` None, when only the tempo is missing) where the value cannot be computed.
    """

    def __init__(self, report: Report, fps: int, tempo: float | None, grid=None,
                 tempo_offset: float = 0.0):
        self.report = report
        self.fps = fps
        self.tempo = tempo
        self.grid = grid                  # a music.grid.BeatGrid when the score has music
        self.tempo_offset = tempo_offset  # 'tempo 96 offset 0.35s' without music
        self.anchor = 0.0                 # score time a bar/beat length starts from

    def _need_tempo(self, lineno: int, col: int, length: int, what: str) -> bool:
        if self.tempo is None and self.grid is None:
            self.report.error(lineno, col, length,
                              f"{what} need a tempo: add a 'tempo' directive, e.g. 'tempo 120'")
            return False
        return True

    def _beats_to_s(self, beats: float) -> float:
        """A length of ``beats`` beats from ``anchor``: on the track's grid (a drifting
        tempo makes it depend on where it starts), else at the constant tempo."""
        if self.grid is not None:
            return self.grid.advance(self.anchor, beats) - self.anchor
        return beats * 60.0 / self.tempo

    def _bar_to_s(self, bar: int, beat: float) -> float:
        """Score time of bar/beat: the grid's (bar 9 = the track's ninth downbeat), else
        the constant tempo from ``tempo_offset``."""
        if self.grid is not None:
            return self.grid.score_time(bar, beat)
        return self.tempo_offset + ((bar - 1) * BEATS_PER_BAR + (beat - 1.0)) * 60.0 / self.tempo

    def time(self, lineno: int, cur: Cursor, absolute_only: bool = False) -> Time | None:
        """TIME: clock, seconds, frames, 'bar N [beat M]' or '+LENGTH'. Reports its errors."""
        tok = cur.next()
        report = self.report
        value = tok.value
        if value == "bar":
            return self._bar_time(lineno, tok, cur)
        if value.startswith("+"):
            if absolute_only:
                report.error(lineno, tok.col, len(tok.text),
                        "the end must be an absolute time, such as '0:40' or 'bar 20'", "syntax")
                return None
            if value == "+":
                inner = cur.next()
                if inner is None:
                    report.error(lineno, tok.end, 1, "'+' needs a length after it, e.g. '+2s'",
                            "syntax")
                    return None
            else:
                inner = Token(value[1:], tok.col + 1, value[1:])
            length = self.length(lineno, inner, cur, "relative time")
            if length is None:
                return None
            return Time(length.seconds, tok.col, length.end, relative=True)
        if value.startswith("-"):
            report.error(lineno, tok.col, len(tok.text),
                    "times cannot be negative (and relative times go forward: use '+')")
            return None
        if _SECONDS_RE.match(value) and cur.peek() is not None and cur.peek().value in BEAT_UNITS:
            unit = cur.next()
            report.error(lineno, tok.col, unit.end - tok.col,
                    f"{quoted(value + ' ' + unit.value)} is a length, not a time: write "
                    f"'bar N [beat M]' for a bar time or '+{value} {unit.value}' for a relative one",
                    "syntax")
            return None
        return self._simple_time(lineno, tok, "time")

    def _simple_time(self, lineno: int, tok: Token, what: str) -> Time | None:
        """Clock, seconds or frames in one token (a time or a length)."""
        report = self.report
        value = tok.value
        match = _SECONDS_RE.match(value)
        if match:
            amount = number(match["num"])
            return Time(amount / 1000.0 if match["unit"] == "ms" else amount, tok.col, tok.end)
        match = _FRAMES_RE.match(value)
        if match:
            return Time(integer(match["n"]) / self.fps, tok.col, tok.end)
        match = _CLOCK_RE.match(value)
        if match:
            return self._clock(lineno, tok, match)
        match = _BEATS_RE.match(value)
        if match:
            if what == "time":
                report.error(lineno, tok.col, len(value),
                        f"{quoted(value)} is a length, not a time: write 'bar N [beat M]' for a "
                        f"bar time or '+{value}' for a relative one", "syntax")
                return None
            if not self._need_tempo(lineno, tok.col, len(value), "bar and beat lengths"):
                return Time(None, tok.col, tok.end)
            beats = number(match["num"]) * BEAT_UNITS[match["unit"]]
            return Time(self._beats_to_s(beats), tok.col, tok.end)
        if tok.is_string:
            report.error(lineno, tok.col, len(tok.text),
                    f"expected a {what}, found a string", "syntax")
            return None
        prefix = _CLOCK_PREFIX_RE.match(value) or _TIME_PREFIX_RE.match(value)
        if prefix and re.fullmatch(r"[eE][-+]?[0-9]+", value[prefix.end():]):
            report.error(lineno, tok.col, len(value),
                    f"bad {what} {quoted(value)}: exponent notation is not a {what}; write "
                    f"seconds as 12.5s, or m:ss", "syntax")
            return None
        if prefix and prefix.end() < len(value) and value[prefix.end()].isalpha():
            report.error(lineno, tok.col, len(value),
                    f"bad {what} {quoted(value)}: put a space between {quoted(prefix.group())} "
                    f"and {quoted(value[prefix.end():])}", "syntax")
            return None
        forms = ("m:ss, h:mm:ss, 12.5s, f900, 'bar N [beat M]' or '+LENGTH'"
                 if what == "time" else LENGTH_FORMS)
        report.error(lineno, tok.col, len(tok.text),
                f"bad {what} {quoted(value)}: expected {forms}", "syntax")
        return None

    def _clock(self, lineno: int, tok: Token, match: re.Match) -> Time | None:
        first, second, third, frac = match["a"], match["b"], match["c"], match["frac"]
        example = "write m:ss or h:mm:ss with two-digit minutes and seconds, e.g. 1:05.5"
        if len(second) != 2 or (third is not None and len(third) != 2):
            self.report.error(lineno, tok.col, len(tok.text),
                              f"bad clock time {quoted(tok.text)}: {example}", "syntax")
            return None
        if third is None:
            hours, minutes, seconds = 0, integer(first), integer(second)
        else:
            hours, minutes, seconds = integer(first), integer(second), integer(third)
            if minutes >= 60:
                self.report.error(lineno, tok.col, len(tok.text),
                                  f"bad clock time {quoted(tok.text)}: minutes must be 00 to 59")
                return None
        if seconds >= 60:
            self.report.error(lineno, tok.col, len(tok.text),
                              f"bad clock time {quoted(tok.text)}: seconds must be 00 to 59")
            return None
        total = hours * 3600.0 + minutes * 60.0 + seconds + (float(frac) if frac else 0.0)
        return Time(total, tok.col, tok.end)

    def _bar_time(self, lineno: int, bar_tok: Token, cur: Cursor) -> Time | None:
        report = self.report
        num = cur.next()
        if num is None:
            report.error(lineno, bar_tok.end, 1, "'bar' needs a bar number, e.g. 'bar 14'", "syntax")
            return None
        end = num.end
        ok = True
        if not INT_RE.match(num.value) or num.is_string:
            report.error(lineno, num.col, len(num.text),
                    f"bar {quoted(num.text)} is not a whole bar number: bars count 1, 2, 3... "
                    "(for part of a bar, add 'beat M')", "syntax")
            ok = False
        elif integer(num.value) < 1:
            report.error(lineno, num.col, len(num.text), "bars count from 1: 'bar 1' is 0:00")
            ok = False
        beat = 1.0
        nxt = cur.peek()
        if nxt is not None and nxt.value == "beat":
            cur.next()
            bnum = cur.next()
            if bnum is None:
                report.error(lineno, nxt.end, 1, "'beat' needs a number from 1 to 4", "syntax")
                return None
            end = bnum.end
            if bnum.is_string or not NUM_RE.match(bnum.value):
                report.error(lineno, bnum.col, len(bnum.text),
                        f"beat {quoted(bnum.text)} is not a number from 1 to 4", "syntax")
                return None
            beat = number(bnum.value)
            if not 1.0 <= beat < BEATS_PER_BAR + 1:
                report.error(lineno, bnum.col, len(bnum.text),
                        f"beat {quoted(bnum.text)} is out of range: beats in a 4/4 bar run from 1 "
                        "to 4 (a fraction such as 2.5 is the 'and')")
                return None
        if not ok:
            return None
        if not self._need_tempo(lineno, bar_tok.col, end - bar_tok.col, "bar times"):
            return None
        seconds = self._bar_to_s(integer(num.value), beat)
        if seconds < 0:
            report.error(lineno, bar_tok.col, end - bar_tok.col,
                    f"bar {integer(num.value)} falls before the score's 0:00 "
                    f"({seconds:.3f} s): times cannot be negative")
            return None
        return Time(seconds, bar_tok.col, end)

    def length(self, lineno: int, tok: Token | None, cur: Cursor, what: str,
                missing_col: int = 1) -> Time | None:
        """LENGTH: one token, or a number and a 'bar(s)'/'beat(s)' unit token."""
        report = self.report
        if tok is None:
            report.error(lineno, missing_col, 1, f"{what} needs a length, e.g. {LENGTH_FORMS}",
                    "syntax")
            return None
        value = tok.value
        if value.startswith("-"):
            report.error(lineno, tok.col, len(tok.text), f"a {what} cannot be negative")
            return None
        if not tok.is_string and NUM_RE.match(value) and cur.peek() is not None \
                and cur.peek().value in BEAT_UNITS:
            unit = cur.next()
            if not self._need_tempo(lineno, tok.col, unit.end - tok.col, "bar and beat lengths"):
                return Time(None, tok.col, unit.end)
            beats = number(value) * BEAT_UNITS[unit.value]
            return Time(self._beats_to_s(beats), tok.col, unit.end)
        return self._simple_time(lineno, tok, "length")

    def positive_length(self, lineno: int, tok: Token | None, cur: Cursor, what: str,
                        missing_col: int, limit_s: float, too_long: str,
                        zero_hint: str = "") -> float | None:
        """A LENGTH (``length``) above zero and at most ``limit_s`` seconds, in seconds, or
        None (reported). ``too_long`` is the end of the message for a length past the
        limit ("longer than ..."); ``zero_hint`` is added to the one for zero."""
        length = self.length(lineno, tok, cur, what, missing_col=missing_col)
        if length is None or length.seconds is None:
            return None
        if length.seconds <= 0:
            self.report.error(lineno, length.col, length.length,
                              f"{what} needs a length above zero{zero_hint}")
            return None
        if length.seconds > limit_s:
            self.report.error(lineno, length.col, length.length,
                              f"{what} {format_time(length.seconds)} is longer than {too_long}")
            return None
        return length.seconds
