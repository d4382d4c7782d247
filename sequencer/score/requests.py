"""Request lines: ``TIME MOVE [OPTIONS]`` into a ``Request``, with their diagnostics.

``RequestReader`` reads one line at a time (the parser hands it the tokens): the time
(absolute, or relative to the previous request), the move (a state, or a group that
resolves to its default variant), the options (``x N``, ``for LENGTH``, ``hold LENGTH``,
``speed S``), then the checks that need them together. It reports every problem to the
file's report and keeps the requests that have none.
"""
from __future__ import annotations

import re
from typing import Any, Collection, Mapping

from sequencer.score.language import MAX_CYCLES, MAX_DURATION_S, MAX_SPEED, OPTIONS
from sequencer.score.lexer import (INT_RE, NUM_RE, WORD_RE, Cursor, Report, Token, integer, number,
                                   printable, quoted, suggest)
from sequencer.score.model import Request
from sequencer.score.times import Time, TimeReader, format_time, time_to_frame

__all__ = ["RequestReader"]

_X_ATTACHED_RE = re.compile(r"x(?P<n>.+)\Z")

Options = dict[str, tuple[Any, Token]]   # option name -> (value or None, keyword token)


class RequestReader:
    """Reads the request lines of one score (after its directives are known).

    move_names : requestable state names; group_defaults : group -> default state;
    one_shots : states that are one-shots ('hold' on any other is a warning);
    max_speeds : state -> highest speed (a higher 'speed' is a warning);
    end_s, end_line : the score's ``end`` and its line, or None.
    """

    def __init__(self, report: Report, times: TimeReader, lines: list[str], fps: int,
                 move_names: Collection[str], group_defaults: Mapping[str, str],
                 one_shots: Collection[str], max_speeds: Mapping[str, float],
                 end_s: float | None, end_line: int | None, layer_names=None):
        self.report = report
        self.times = times
        self.lines = lines
        self.fps = fps
        self.move_names = frozenset(move_names)
        self.groups = dict(group_defaults)
        self.one_shots = frozenset(one_shots)
        self.max_speeds = dict(max_speeds)
        self.end_s = end_s
        self.end_line = end_line
        self.requests: list[Request] = []
        # layers and looks (sequencer.score.overlays): 'with LAYER', 'layer' and 'look' lines
        from sequencer.score.overlays import BUILTIN_LAYERS
        self.layer_names = frozenset(BUILTIN_LAYERS if layer_names is None else layer_names)
        self.overlays: list = []
        self.cameras: list = []          # score.camera.CameraRequest, in file order
        self.camera_reader = None        # a score.camera.CameraReader (set by the parser)
        self.was_camera = False          # the last line read was a camera line

    def all_moves(self) -> list[str]:
        return sorted(self.move_names | set(self.groups))

    def read(self, index: int, lineno: int, tokens: list[Token],
             prev: tuple[float, int] | None, prev_unknown: bool) -> float | None:
        """Parse one request line; return its time (or None when it is unknown).

        prev is the (time, line) of the last earlier request with a known time;
        prev_unknown is True when the request just before this one has no known time,
        so a relative time cannot be computed (that line already has an error).
        """
        errors_before = self.report.n_errors
        cur = Cursor(tokens)
        self.times.anchor = prev[0] if prev else 0.0   # '+2 bars' counts from there
        time = self.times.time(lineno, cur)
        time_s: float | None = None
        if time is not None and time.seconds is not None:
            if not time.relative:
                time_s = time.seconds
            elif not prev_unknown:  # relative to the previous request, or to 0:00
                time_s = (prev[0] if prev else 0.0) + time.seconds
        time_text = " ".join(tok.text for tok in tokens[:cur.i])
        if time_s is not None:
            self.times.anchor = time_s                  # 'for 2 bars' counts from here

        move_tok = cur.next()
        if move_tok is None:
            if self.report.n_errors == errors_before:  # a bad time has already been reported
                self.report.error(lineno, cur.prev_end(), 1,
                                  "the request has no move: write one after the time, "
                                  "e.g. '0:00 toprock'", "syntax")
            return time_s
        self.was_camera = self.camera_reader is not None and not move_tok.is_string \
            and move_tok.value == "camera"
        if self.was_camera:
            return self._camera(lineno, tokens, cur, move_tok, time, time_s, time_text, prev)
        from sequencer.score import overlays
        if overlays.is_overlay_line(move_tok, self.move_names, self.groups):
            return overlays.read_overlay_line(self, lineno, cur, move_tok, time, time_s, prev)
        state = self._state(lineno, move_tok)
        opts = self._options(lineno, cur)

        # checks that need the time and the options together
        if "x" in opts and "for" in opts:
            tok = opts["for"][1]
            self.report.error(lineno, tok.col, len(tok.text),
                              "'x' and 'for' both set how long the move plays: give only one")
        if time_s is not None:
            time_s = self._check_time(lineno, time, time_s, opts, prev)
        if state is not None:
            self._warn_for_state(lineno, state, opts)

        if self.report.n_errors == errors_before and time_s is not None and state is not None:
            last = tokens[-1]
            self.requests.append(Request(
                index=index, time_s=time_s, frame=time_to_frame(time_s, self.fps),
                time_text=time_text, move=move_tok.value, state=state,
                cycles=_opt(opts, "x"), for_s=_opt(opts, "for"), hold_s=_opt(opts, "hold"),
                speed=_opt(opts, "speed"), on_beat=bool(_opt(opts, "on")),
                line=lineno, col=tokens[0].col,
                length=last.end - tokens[0].col, move_col=move_tok.col,
                source_line=printable(self.lines[lineno - 1])))
            if _opt(opts, "with") is not None:
                from sequencer.score.overlays import with_overlay
                self.overlays.append(with_overlay(self, lineno, index, _opt(opts, "with")))
        return time_s

    def _camera(self, lineno: int, tokens: list[Token], cur: Cursor, word: Token, time: Time,
                time_s: float | None, time_text: str, prev) -> float | None:
        """A camera line (sequencer.score.camera): kept in ``cameras``, not a request."""
        from sequencer.score.camera import CameraRequest
        errors_before = self.report.n_errors
        got = self.camera_reader.read(lineno, word, cur)
        if time_s is not None:
            time_s = self._check_time(lineno, time, time_s, {}, None)  # any order: by time
        if got is not None and time_s is not None and self.report.n_errors == errors_before:
            shot, target, transition, ease_s = got
            self.cameras.append(CameraRequest(
                time_s, time_to_frame(time_s, self.fps), time_text, shot, target, transition,
                ease_s, lineno, tokens[0].col, tokens[-1].end - tokens[0].col,
                printable(self.lines[lineno - 1])))
        return time_s

    def _state(self, lineno: int, move_tok: Token) -> str | None:
        """The state a move name resolves to, or None (reported) when it is not one."""
        report = self.report
        if move_tok.is_string:
            if move_tok.closed:
                report.error(lineno, move_tok.col, len(move_tok.text),
                        "expected a move name, found a string", "syntax")
            return None
        # a group first: the library lists its group names among the requestable names,
        # and a group plays its default variant (freeze -> freeze.chair), which the
        # 'hold' and 'speed' checks below must see
        if move_tok.value in self.groups:
            return self.groups[move_tok.value]
        if move_tok.value in self.move_names:
            return move_tok.value
        name = move_tok.value
        if name in self.max_speeds:      # a state of the library that scores may not name
            report.error(lineno, move_tok.col, len(move_tok.text),
                    f"{quoted(name)} is internal: the state machine inserts it itself (e.g. "
                    f"the bail and recover after an over-speed request); a score cannot "
                    f"request it", "move")
            return None
        hint = suggest(name, self.all_moves())
        report.error(lineno, move_tok.col, len(move_tok.text), f"unknown move {quoted(name)}{hint}", "move")
        return None

    def _check_time(self, lineno: int, time: Time, time_s: float, opts: Options,
                    prev: tuple[float, int] | None) -> float | None:
        """The request's time against the previous request, the longest score and the
        score's end; None when it is out of range (later relative times cannot build on it)."""
        report = self.report
        span_col = time.col
        span_len = time.length
        if prev is not None and time_s < prev[0]:
            report.warning(lineno, span_col, span_len,
                      f"this request ({format_time(time_s)}) comes before the one on line "
                      f"{prev[1]} ({format_time(prev[0])}); requests play in time order, "
                      "not file order")
        if time_s > MAX_DURATION_S:
            report.error(lineno, span_col, span_len,
                    f"time {format_time(time_s)} is past the longest score allowed "
                    f"({format_time(MAX_DURATION_S)})")
            return None
        if self.end_s is not None and time_s > self.end_s:
            report.error(lineno, span_col, span_len,
                    f"time {format_time(time_s)} is past the score's end "
                    f"({format_time(self.end_s)}, line {self.end_line})")
            return None
        for name in ("for", "hold"):
            if name in opts and opts[name][0] is not None \
                    and time_s + opts[name][0] > MAX_DURATION_S:
                tok = opts[name][1]
                report.error(lineno, tok.col, len(tok.text),
                        f"'{name}' runs the score past the longest allowed "
                        f"({format_time(MAX_DURATION_S)})")
        return time_s

    def _warn_for_state(self, lineno: int, state: str, opts: Options) -> None:
        """Warnings that need the state: 'hold' on a loop, 'speed' above its highest."""
        report = self.report
        if "hold" in opts and state not in self.one_shots:
            tok = opts["hold"][1]
            report.warning(lineno, tok.col, len(tok.text),
                      f"'hold' is for one-shot moves, and '{state}' is a loop: use "
                      "'for LENGTH' to make a loop last")
        top = self.max_speeds.get(state)
        if "speed" in opts and opts["speed"][0] is not None and top is not None \
                and opts["speed"][0] > top:
            tok = opts["speed"][1]
            report.warning(lineno, tok.col, len(tok.text),
                      f"speed {opts['speed'][0]:g} is above the highest speed of "
                      f"'{state}' ({top:g}): the dancer will bail")

    # -- options --

    @staticmethod
    def _option_name(tok: Token) -> str | None:
        if tok.is_string:
            return None
        value = tok.value
        if value in OPTIONS:
            return value
        if _X_ATTACHED_RE.match(value) and value[1:2].isdigit():
            return "x"
        if value.startswith("@"):
            return "speed"
        return None

    def _options(self, lineno: int, cur: Cursor) -> Options:
        """Parse OPTIONS to the end of the line: name -> (value or None, keyword token)."""
        report = self.report
        opts: Options = {}
        while (tok := cur.next()) is not None:
            name = self._option_name(tok)
            if name is None:
                if tok.is_string and not tok.closed:
                    pass
                elif not tok.is_string and WORD_RE.match(tok.value):
                    hint = suggest(tok.value, OPTIONS)
                    report.error(lineno, tok.col, len(tok.text),
                            f"unknown option {quoted(tok.value)}{hint}; options are 'x N', "
                            "'for LENGTH', 'hold LENGTH', 'speed S' and 'on beat'", "syntax")
                else:
                    report.error(lineno, tok.col, len(tok.text),
                            f"unexpected {quoted(tok.text)}: options are 'x N', "
                            "'for LENGTH', 'hold LENGTH', 'speed S' and 'on beat'", "syntax")
                # skip to the next option keyword, so one mistake gives one error
                while cur.peek() is not None and self._option_name(cur.peek()) is None:
                    cur.next()
                continue
            value = self._option_value(lineno, name, tok, cur)
            if name in opts:
                first = opts[name][1]
                report.error(lineno, tok.col, len(tok.text),
                        f"option '{name}' is given twice (first at column {first.col})",
                        "syntax")
                continue
            opts[name] = (value, tok)
        return opts

    def _option_value(self, lineno: int, name: str, tok: Token, cur: Cursor) -> Any:
        report = self.report
        if name == "with":
            from sequencer.score.overlays import read_with
            return read_with(self, lineno, tok, cur)
        if name == "on":
            arg = cur.next()
            if arg is None or arg.is_string or arg.value != "beat":
                where = (tok.end, 1) if arg is None else (arg.col, len(arg.text))
                report.error(lineno, where[0], where[1],
                             "'on' must be followed by 'beat' ('0:08 windmill on beat')",
                             "syntax")
                return None
            if self.times.tempo is None and self.times.grid is None:
                report.error(lineno, tok.col, arg.end - tok.col,
                             "'on beat' needs a beat grid: add a 'tempo' directive, e.g. "
                             "'tempo 120', or 'music \"track.wav\"' with 'tempo auto'")
                return None
            return True
        if name in ("for", "hold"):
            return self.times.positive_length(
                lineno, cur.next(), cur, f"'{name}'", tok.end, MAX_DURATION_S,
                f"the longest score allowed ({format_time(MAX_DURATION_S)})")
        # x and speed take a number, attached ('x3', '@1.3') or in the next token
        attached = tok.value[1:] if tok.value not in OPTIONS else ""
        if attached:
            arg = Token(attached, tok.col + 1, attached)
        else:
            arg = cur.next()
            if arg is None:
                example = "x 3" if name == "x" else "speed 1.3"
                report.error(lineno, tok.end, 1, f"'{name}' needs a number, e.g. '{example}'",
                        "syntax")
                return None
        if name == "x":
            if arg.is_string or not INT_RE.match(arg.value):
                report.error(lineno, arg.col, len(arg.text),
                        f"'x' needs a whole number of cycles, 1 or more, not {quoted(arg.text)}")
                return None
            cycles = integer(arg.value)
            if not 1 <= cycles <= MAX_CYCLES:
                report.error(lineno, arg.col, len(arg.text),
                        f"'x {printable(arg.text)}' is out of range: use 1 to {MAX_CYCLES} cycles")
                return None
            return cycles
        if arg.is_string or not NUM_RE.match(arg.value):
            report.error(lineno, arg.col, len(arg.text),
                    f"'speed' needs a number above 0, not {quoted(arg.text)}")
            return None
        speed = number(arg.value)
        if not 0.0 < speed <= MAX_SPEED:
            report.error(lineno, arg.col, len(arg.text),
                    f"speed {quoted(arg.text)} is out of range: use a value above 0 and at most "
                    f"{MAX_SPEED:g}")
            return None
        return speed


def _opt(opts: Options, name: str) -> Any:
    return opts[name][0] if name in opts else None
