"""The score parser: directives and timed move requests into a ``Score``, with
compiler-style diagnostics.

A score is a text file of directives (``title``, ``fps``, ``tempo``, ``skill``, ``end``)
and timed move requests (``0:04.5 windmill for 4s``). The full language is specified in
``docs/score-format.md``; this package is its reference implementation: the vocabulary
and limits in ``language``, tokens and diagnostics in ``lexer``, times in ``times``, the
result in ``model``, request lines in ``requests``, and the file and its directives here.

``parse_score`` never raises anything but ``ScoreError`` (or a subclass) on bad input,
and every diagnostic it produces has a line and a column. It collects every problem in
the file before it raises.

Validation rules, in the order they are checked:

1. The text must be at most ``MAX_SCORE_CHARS`` characters and not blank.
2. Each line is split into tokens; ``#`` starts a comment outside a quoted string;
   an unterminated string is an error.
3. A line is a directive (its first word is a directive name) or a request (it starts
   with a time). Anything else is an error, with a did-you-mean for directive names.
4. Directives apply to the whole file wherever they stand (``end`` is evaluated after
   ``fps`` and ``tempo``). A directive given twice is a warning; the last one wins.
   ``fps`` must be one of ``FPS_CHOICES``; ``tempo`` within ``TEMPO_RANGE_BPM``;
   ``skill`` in (0, 2]; ``end`` an absolute time in (0, ``MAX_DURATION_S``].
5. A request's time must be well formed, not negative, at most ``MAX_DURATION_S``, and
   not after ``end``. Bar and beat times need a ``tempo``.
6. Its move must be a known state or group name (a group resolves to its default
   variant), with a did-you-mean from the library's names.
7. Its options (``x N``, ``for D``, ``hold D``, ``speed S``) must be known, each given
   once, with values in range; ``x`` and ``for`` exclude each other; a time plus its
   ``for``/``hold`` length must not pass ``MAX_DURATION_S``.
8. At most ``MAX_REQUESTS`` requests; at least one.
9. Warnings, never errors: requests out of time order, duplicate directives, ``hold``
   on a loop, ``speed`` above the move's highest speed (when the caller knows it).
"""
from __future__ import annotations

import bisect
import re
from dataclasses import dataclass
from os import PathLike
from typing import Collection, Mapping

from sequencer.core.errors import Diagnostic, ScoreError
from sequencer.core.rate import fps_text, parse_fps
from sequencer.score.language import (BUILTIN_GROUP_DEFAULTS, BUILTIN_MOVES, BUILTIN_ONE_SHOTS,
                                      DEFAULT_FPS, DEFAULT_SKILL, DIRECTIVES, FPS_CHOICES,
                                      MAX_DURATION_S, MAX_ERRORS, MAX_REQUESTS, MAX_SCORE_BYTES,
                                      MAX_SCORE_CHARS, SKILL_MAX, TEMPO_RANGE_BPM)
from sequencer.score.lexer import (INT_RE, LINE_BREAK_RE, NUM_RE, WORD_RE, Cursor, Report, Token,
                                   TooManyErrors, integer, number, quoted, score_error, suggest,
                                   tokenize)
from sequencer.score.model import Request, Score
from sequencer.score.camera import CameraReader, default_joint_names
from sequencer.score.requests import RequestReader
from sequencer.score.times import TimeReader, format_time

__all__ = ["parse_score", "load_score"]

_SMART_QUOTES = "\u201c\u201d\u201e\u00ab\u00bb\u2018\u2019"


@dataclass
class _Directive:
    name: str
    lineno: int
    tokens: list[Token]


class _Parser:
    def __init__(self, text: str, path: str, move_names: Collection[str],
                 group_defaults: Mapping[str, str], one_shots: Collection[str],
                 max_speeds: Mapping[str, float], layer_names: Collection[str] | None = None,
                 joint_names: Collection[str] = ()):
        self.path = path
        self.layer_names = layer_names
        self.joint_names = tuple(joint_names) or default_joint_names()
        self.cameras: list = []
        self.lines = LINE_BREAK_RE.split(text)
        self.report = Report(path, self.lines)
        self.move_names = frozenset(move_names)
        self.groups = dict(group_defaults)
        self.one_shots = frozenset(one_shots)
        self.max_speeds = dict(max_speeds)
        self.title: str | None = None
        self.fps = DEFAULT_FPS
        self.tempo: float | None = None
        self.skill = DEFAULT_SKILL
        self.end_s: float | None = None
        self.end_line: int | None = None
        self.tempo_auto = False
        self.tempo_offset = 0.0
        self.tempo_tok: Token | None = None
        self.music_text: str | None = None
        self.music_tok: Token | None = None
        self.music_offset = 0.0
        self.music_path: str | None = None
        self.sync_beats = False
        self.grid = None
        self.requests: list[Request] = []
        self.overlays: list = []   # layers and looks (sequencer.score.overlays)
        self.bad_starts = 0  # lines that are neither a directive nor a request

    # -- top level --

    def run(self) -> Score:
        text_blank = all(not line.strip() for line in self.lines)
        try:
            if text_blank:
                self.report.error(1, 1, 1, "the score is empty: write at least one request, "
                                  "such as '0:00 toprock'", "syntax")
            else:
                self._parse()
        except TooManyErrors:
            pass
        diagnostics = self.report.sorted()
        if self.report.n_errors:
            raise score_error(self.path, self.report)
        return Score(path=self.path, title=self.title, fps=self.fps, tempo_bpm=self.tempo,
                     skill=self.skill, end_s=self.end_s, requests=tuple(self.requests),
                     warnings=tuple(diagnostics), music_path=self.music_path,
                     music_offset=self.music_offset, tempo_auto=self.tempo_auto,
                     tempo_offset=self.tempo_offset, sync_beats=self.sync_beats,
                     grid=self.grid, overlays=tuple(self.overlays), camera=tuple(self.cameras))

    def _parse(self) -> None:
        directives: list[_Directive] = []
        request_lines: list[tuple[int, list[Token]]] = []
        for lineno, text in enumerate(self.lines, start=1):
            tokens = tokenize(lineno, text, self.report)
            if not tokens:
                continue
            first = tokens[0]
            if not first.is_string and first.value in DIRECTIVES:
                directives.append(_Directive(first.value, lineno, tokens))
            elif self._starts_like_time(first):
                request_lines.append((lineno, tokens))
            else:
                self._bad_line_start(lineno, first)
        self._directives(directives)
        if not request_lines:
            if not self.bad_starts:
                self.report.error(1, 1, 1, "the score has no requests: add a line such as "
                                  "'0:00 toprock'", "syntax")
            return
        reader = RequestReader(self.report, self.times, self.lines, self.fps, self.move_names,
                               self.groups, self.one_shots, self.max_speeds, self.end_s,
                               self.end_line, self.layer_names)
        self.requests = reader.requests
        self.overlays = reader.overlays
        self.cameras = reader.cameras
        reader.camera_reader = CameraReader(self.report, self.times, self.joint_names)
        prev: tuple[float, int] | None = None  # (time, line) of the last known request
        prev_unknown = False
        count = 0                              # move requests so far (camera lines apart)
        for lineno, tokens in request_lines:
            if count + len(reader.cameras) >= MAX_REQUESTS:
                self.report.error(lineno, tokens[0].col, len(tokens[0].text),
                                  f"too many requests: a score holds at most {MAX_REQUESTS}")
                return
            # a 'layer' or 'look' line is not a request: requests are numbered on their own
            time_s = reader.read(len(reader.requests), lineno, tokens, prev, prev_unknown)
            if reader.was_camera:              # a camera line: relative times skip it
                continue
            count += 1
            prev_unknown = time_s is None
            if time_s is not None:
                prev = (time_s, lineno)
        if not reader.requests and not self.report.n_errors:
            self.report.error(1, 1, 1, "the score has no requests, only camera, layer or look "
                              "lines: add a line such as '0:00 toprock'", "syntax")

    @staticmethod
    def _starts_like_time(tok: Token) -> bool:
        if tok.is_string:
            return False
        value = tok.value
        return (value == "bar" or value[:1] in "+-." or value[:1].isdigit()
                or (len(value) > 1 and value[0] == "f" and value[1].isdigit()))

    def _bad_line_start(self, lineno: int, tok: Token) -> None:
        report = self.report
        self.bad_starts += 1
        if tok.is_string:
            if tok.closed:
                report.error(lineno, tok.col, len(tok.text),
                        "unexpected string: only 'title' takes a quoted string", "syntax")
            return
        value = tok.value
        if value == "camera":
            report.error(lineno, tok.col, len(value), "the camera line has no time: start the "
                         "line with one, e.g. '0:12 camera close on head'", "syntax")
        elif value in self.move_names or value in self.groups:
            report.error(lineno, tok.col, len(value),
                    f"the request for {quoted(value)} has no time: start the line with one, "
                    f"e.g. '0:12 {value}'", "syntax")
        elif re.fullmatch(r"f[-+.][0-9.]*", value):     # 'f-1', 'f+3', 'f.5': a frame time gone wrong
            report.error(lineno, tok.col, len(value),
                    f"bad time {quoted(value)}: a frame time is 'f' and a whole frame number "
                    f"0 or more, e.g. f90", "syntax")
        elif WORD_RE.match(value):
            hint = suggest(value, DIRECTIVES)
            if hint:
                report.error(lineno, tok.col, len(value), f"unknown directive {quoted(value)}{hint}", "syntax")
            else:
                hint = suggest(value, self._all_moves())
                extra = (f"; if you meant a move{hint}, put a time before it" if hint
                         else f"; expected a directive ({', '.join(DIRECTIVES)}) "
                              "or a request 'TIME MOVE [OPTIONS]'")
                report.error(lineno, tok.col, len(value), f"unknown directive {quoted(value)}{extra}", "syntax")
        else:
            report.error(lineno, tok.col, len(value),
                    f"unexpected {quoted(value)}: expected a directive "
                    f"({', '.join(DIRECTIVES)}) or a request 'TIME MOVE [OPTIONS]'", "syntax")

    def _all_moves(self) -> list[str]:
        return sorted(self.move_names | set(self.groups))

    # -- directives --

    def _directives(self, directives: list[_Directive]) -> None:
        seen: dict[str, int] = {}
        deferred: dict[str, _Directive] = {}  # read once fps is known, in this order
        for directive in directives:
            if directive.name in seen:
                self.report.warning(directive.lineno, directive.tokens[0].col, len(directive.name),
                                    f"duplicate '{directive.name}' directive (also on line "
                                    f"{seen[directive.name]}); this later one is used")
            seen[directive.name] = directive.lineno
            if directive.name in ("end", "music", "tempo"):
                deferred[directive.name] = directive
            else:
                getattr(self, "_directive_" + directive.name)(directive, Cursor(directive.tokens[1:]))
        for name in ("music", "tempo"):
            if name in deferred:
                getattr(self, "_directive_" + name)(deferred[name], Cursor(deferred[name].tokens[1:]))
        self._music_grid()
        self.times = TimeReader(self.report, self.fps, self.tempo, self.grid, self.tempo_offset)
        end = deferred.get("end")
        if end is not None:
            self._directive_end(end, Cursor(end.tokens[1:]))

    def _value_token(self, directive: _Directive, cur: Cursor, example: str) -> Token | None:
        tok = cur.next()
        if tok is None:
            head = directive.tokens[0]
            self.report.error(directive.lineno, head.end, 1,
                              f"'{directive.name}' needs a value, e.g. '{example}'", "syntax")
        return tok

    def _no_more(self, directive: _Directive, cur: Cursor, after: str) -> None:
        tok = cur.next()
        if tok is not None and tok.closed:
            last = directive.tokens[-1]
            self.report.error(directive.lineno, tok.col, last.end - tok.col,
                              f"unexpected {quoted(tok.text)} after {after}", "syntax")

    def _directive_title(self, directive: _Directive, cur: Cursor) -> None:
        tok = self._value_token(directive, cur, 'title "Cypher, round one"')
        if tok is None:
            return
        if not tok.is_string:
            hint = (" (use straight double quotes, not typographic ones)"
                    if tok.text[:1] in _SMART_QUOTES else "")
            self.report.error(directive.lineno, tok.col, directive.tokens[-1].end - tok.col,
                              f"the title must be a double-quoted string, "
                              f"e.g. 'title \"Cypher, round one\"'{hint}", "syntax")
            return
        self.title = tok.value
        self._no_more(directive, cur, "the title")

    def _directive_fps(self, directive: _Directive, cur: Cursor) -> None:
        tok = self._value_token(directive, cur, "fps 30")
        if tok is None:
            return
        choices = ", ".join(map(str, FPS_CHOICES))
        rate = None if tok.is_string else parse_fps(tok.value)
        if rate is None or rate not in FPS_CHOICES:
            ntsc = ", ".join(f"{r} ({fps_text(r)})" for r in FPS_CHOICES if not isinstance(r, int))
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"fps {quoted(tok.text)} is not supported: use one of {choices}; "
                              f"the NTSC rates are exact: {ntsc}")
        else:
            self.fps = rate
        self._no_more(directive, cur, "the fps")

    def _directive_tempo(self, directive: _Directive, cur: Cursor) -> None:
        """``tempo 120``, ``tempo 96 offset 0.35s`` (bar 1 beat 1 at that track time) or
        ``tempo auto`` (the grid from the ``music`` track's beats)."""
        tok = self._value_token(directive, cur, "tempo 120")
        if tok is None:
            return
        self.tempo_tok, self.tempo_line = tok, directive.lineno
        if not tok.is_string and tok.value == "auto":
            self.tempo_auto = True
            self._no_more(directive, cur, "'tempo auto'")
            return
        text = tok.value
        if not tok.is_string and text.endswith("bpm"):
            text = text[:-3]
        elif cur.peek() is not None and cur.peek().value == "bpm":
            cur.next()
        lo, hi = TEMPO_RANGE_BPM
        if tok.is_string or not NUM_RE.match(text):
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"tempo {quoted(tok.text)} is not a number of beats per minute, "
                              "e.g. 'tempo 120' (or 'tempo auto' with a 'music' track)")
        elif not lo <= number(text) <= hi:
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"tempo {quoted(tok.text)} is out of range: use {lo:g} to {hi:g} bpm")
        else:
            self.tempo = number(text)
        offset = self._offset(directive, cur, "tempo 96 offset 0.35s")
        if offset is not None:
            self.tempo_offset = offset
        self._no_more(directive, cur, "the tempo")

    def _offset(self, directive: _Directive, cur: Cursor, example: str) -> float | None:
        """An optional ``offset TIME`` (seconds, clock or frames; not negative)."""
        nxt = cur.peek()
        if nxt is None or nxt.is_string or nxt.value != "offset":
            return None
        cur.next()
        tok = cur.next()
        if tok is None:
            self.report.error(directive.lineno, nxt.end, 1,
                              f"'offset' needs a time, e.g. '{example}'", "syntax")
            return None
        if tok.value.startswith("-"):
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              "the offset cannot be negative")
            return None
        time = TimeReader(self.report, self.fps, None)._simple_time(directive.lineno, tok,
                                                                    "time")
        if time is None or time.seconds is None:
            return None
        if time.seconds > MAX_DURATION_S:
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"the offset is past the longest score allowed "
                              f"({format_time(MAX_DURATION_S)})")
            return None
        return time.seconds

    def _directive_music(self, directive: _Directive, cur: Cursor) -> None:
        """``music "track.wav" [offset 1.5s]``: the track (relative to the score's folder)
        whose time ``offset`` is the score's 0:00."""
        tok = self._value_token(directive, cur, 'music "track.wav"')
        if tok is None:
            return
        if not tok.is_string or not tok.value.strip():
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              "the track must be a double-quoted file name, "
                              "e.g. 'music \"track.wav\"'", "syntax")
            return
        self.music_text, self.music_tok, self.music_line = tok.value, tok, directive.lineno
        offset = self._offset(directive, cur, 'music "track.wav" offset 1.5s')
        if offset is not None:
            self.music_offset = offset
        self._no_more(directive, cur, "the track")

    def _directive_sync(self, directive: _Directive, cur: Cursor) -> None:
        """``sync beats``: every request lands its accents on the beat (as ``on beat``)."""
        tok = self._value_token(directive, cur, "sync beats")
        if tok is None:
            return
        if tok.is_string or tok.value != "beats":
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"unknown sync {quoted(tok.text)}: write 'sync beats'", "syntax")
            return
        self.sync_beats = True
        self.sync_tok, self.sync_line = tok, directive.lineno
        self._no_more(directive, cur, "'sync beats'")

    def _music_grid(self) -> None:
        """The beat grid bars and beats refer to, from the track (``tempo auto``) or from
        a known tempo on a track; a track that cannot be used is an error at its name."""
        if self.tempo_auto and self.music_text is None:
            tok = self.tempo_tok
            self.report.error(self.tempo_line, tok.col, len(tok.text),
                              "'tempo auto' needs a 'music' directive: the beats come from "
                              "the track")
            return
        if self.sync_beats and self.tempo is None and not self.tempo_auto:
            tok = self.sync_tok
            self.report.error(self.sync_line, tok.col, len(tok.text),
                              "'sync beats' needs a beat grid: add a 'tempo' directive, e.g. "
                              "'tempo 120', or 'tempo auto' with a 'music' track")
        if self.music_text is None:
            return  # a plain tempo keeps the constant arithmetic (no grid)
        from sequencer.music.audio import AudioError
        from sequencer.music.hooks import music_grid, resolve_track
        tok = self.music_tok
        line = self.music_line
        base = None if self.path.startswith("<") else self.path
        tempo = "auto" if self.tempo_auto else self.tempo
        try:
            self.music_path = str(resolve_track(base, self.music_text))
            _, self.grid = music_grid(base, self.music_text, self.music_offset, tempo,
                                      self.tempo_offset)
        except AudioError as e:
            self.report.error(line, tok.col, len(tok.text), f"music {e.path}: {e.reason}")

    def _directive_skill(self, directive: _Directive, cur: Cursor) -> None:
        tok = self._value_token(directive, cur, "skill 0.9")
        if tok is None:
            return
        if tok.is_string or not NUM_RE.match(tok.value):
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"skill {quoted(tok.text)} is not a number: use a value above 0 "
                              f"and at most {SKILL_MAX:g}, e.g. 'skill 0.9'")
        elif not 0.0 < number(tok.value) <= SKILL_MAX:
            self.report.error(directive.lineno, tok.col, len(tok.text),
                              f"skill {quoted(tok.text)} is out of range: use a value above 0 "
                              f"and at most {SKILL_MAX:g}")
        else:
            self.skill = number(tok.value)
        self._no_more(directive, cur, "the skill")

    def _directive_end(self, directive: _Directive, cur: Cursor) -> None:
        if cur.peek() is None:
            self._value_token(directive, cur, "end 0:40")
            return
        time = self.times.time(directive.lineno, cur, absolute_only=True)
        self._no_more(directive, cur, "the end time")
        if time is None or time.seconds is None:
            return
        if time.seconds <= 0:
            self.report.error(directive.lineno, time.col, time.length, "the end must be after 0:00")
        elif time.seconds > MAX_DURATION_S:
            self.report.error(directive.lineno, time.col, time.length,
                              f"the end ({format_time(time.seconds)}) is past the longest score "
                              f"allowed ({format_time(MAX_DURATION_S)})", "value")
        else:
            self.end_s, self.end_line = time.seconds, directive.lineno


# --- entry points ------------------------------------------------------------------

def parse_score(text: str, path: str = "<score>", move_names: Collection[str] | None = None,
                group_defaults: Mapping[str, str] | None = None, *,
                one_shots: Collection[str] | None = None,
                max_speeds: Mapping[str, float] | None = None,
                layer_names: Collection[str] | None = None,
                joint_names: Collection[str] | None = None) -> Score:
    """Parse score text into a Score.

    text           : the score; a leading BOM is dropped; LF, CRLF and CR line ends
    path           : used in diagnostics only
    move_names     : requestable state names (default BUILTIN_MOVES)
    group_defaults : group name -> default state (default BUILTIN_GROUP_DEFAULTS)
    one_shots      : states that are one-shots, not loops (default BUILTIN_ONE_SHOTS);
                     'hold' on any other state is a warning
    max_speeds     : state -> highest speed; a higher 'speed' is a warning (default: none)
    layer_names    : the library's layers, for 'with LAYER' and 'layer' lines (default
                     sequencer.score.overlays.BUILTIN_LAYERS)
    joint_names    : the joints a camera line may target (default: the generic skeleton's)

    Returns a Score whose ``warnings`` hold every warning. Raises ScoreError (or
    ScoreSyntaxError / UnknownMoveError when every error is of that kind) carrying
    every diagnostic of the file, warnings included, each with a line and a column.
    """
    if text.startswith("\ufeff"):
        text = text[1:]
    if len(text) > MAX_SCORE_CHARS:
        report = Report(path, [""])
        report.error(1, 1, 1, f"the score is too large: at most {MAX_SCORE_CHARS} characters")
        raise score_error(path, report)
    parser = _Parser(
        text, path,
        BUILTIN_MOVES if move_names is None else move_names,
        BUILTIN_GROUP_DEFAULTS if group_defaults is None else group_defaults,
        BUILTIN_ONE_SHOTS if one_shots is None else one_shots,
        {} if max_speeds is None else max_speeds, layer_names, joint_names or ())
    return parser.run()


def load_score(path: str | PathLike, library_names: Collection[str] | None = None,
               group_defaults: Mapping[str, str] | None = None, *,
               one_shots: Collection[str] | None = None,
               max_speeds: Mapping[str, float] | None = None,
               layer_names: Collection[str] | None = None) -> Score:
    """Read a score file (UTF-8, optional BOM) and parse it; see ``parse_score``.

    Bytes that are not UTF-8 are errors with a line and column (the first
    MAX_ERRORS of them; the file is not parsed further). A file that cannot be
    read or is over MAX_SCORE_BYTES is a ScoreError without a line.
    """
    shown = str(path)
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SCORE_BYTES + 1)
    except OSError as e:
        reason = e.strerror or str(e)
        raise ScoreError(f"cannot read score {shown}: {reason}",
                         [Diagnostic(shown, None, None, f"cannot read score: {reason}")]) from None
    if len(data) > MAX_SCORE_BYTES:
        msg = f"the score file is too large: at most {MAX_SCORE_BYTES} bytes"
        raise ScoreError(f"{shown}: {msg}", [Diagnostic(shown, None, None, msg)])
    text = _decode(data, shown)
    return parse_score(text, shown, library_names, group_defaults,
                       one_shots=one_shots, max_speeds=max_speeds, layer_names=layer_names)


def _decode(data: bytes, path: str) -> str:
    """UTF-8 text, or ScoreSyntaxError with one located diagnostic per bad byte sequence."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        pass
    pieces: list[str] = []
    bad: list[tuple[int, bytes]] = []  # (char offset, bad bytes)
    pos, n_chars = 0, 0
    while pos < len(data):
        try:
            pieces.append(data[pos:].decode("utf-8"))
            break
        except UnicodeDecodeError as e:
            good = data[pos:pos + e.start].decode("utf-8")
            pieces.append(good)
            n_chars += len(good)
            bad.append((n_chars, data[pos + e.start:pos + e.end]))
            pieces.append("\ufffd")
            n_chars += 1
            pos += e.end
            if len(bad) >= MAX_ERRORS:
                pieces.append(data[pos:].decode("utf-8", errors="replace"))
                break
    text = "".join(pieces)
    lines = LINE_BREAK_RE.split(text)
    starts = [0]
    for m in LINE_BREAK_RE.finditer(text):
        starts.append(m.end())
    report = Report(path, lines)
    for offset, raw in bad:
        line_index = bisect.bisect_right(starts, offset) - 1
        report.error(line_index + 1, offset - starts[line_index] + 1, 1,
                     f"invalid UTF-8 byte{'s' if len(raw) > 1 else ''} "
                     f"{' '.join(f'0x{b:02x}' for b in raw)}: save the score as UTF-8",
                     "syntax")
    raise score_error(path, report)
