"""The requests as the machine sees them: ``Req``, made from the parser's ``Request``.

A score's ``Request`` carries everything the parser knows (the time as written, its
span, the move as written and the state it resolves to). The machine needs less: the
score frame, the state, the options, and where to point a diagnostic (the move name).
``requests_from_score`` is the one place that reads a ``Score`` for the machine.
"""
from __future__ import annotations

from dataclasses import dataclass

from sequencer.score.model import Request, Score

__all__ = ["Req", "requests_from_score"]


@dataclass(frozen=True)
class Req:
    """One score request, as the machine needs it; ``line``, ``col``, ``length`` and
    ``source_line`` say where a diagnostic points (the move name)."""
    index: int                        # position in the score (file order)
    frame: int                        # requested score frame (arrive: the move's first frame)
    move: str                         # a state or group name (a group: its default variant)
    cycles: int | None = None         # x N
    for_s: float | None = None        # for LENGTH
    hold_s: float | None = None       # hold LENGTH (one-shots with a hold frame)
    speed: float | None = None        # speed S (play-rate multiplier)
    line: int | None = None
    col: int | None = None
    length: int = 1
    source_line: str | None = None
    written: str | None = None        # the name as written (for diagnostics)
    on_beat: bool = False             # on beat / sync beats: its rate is fitted to the beat
    asked: int | None = None          # the score's frame, when the beat search moved ``frame``
    slack: int = 0                    # frames after ``asked`` it may start with no warning
    late_why: str = ""                # what its lateness warning adds (the beat search's note)

    @property
    def asked_frame(self) -> int:
        """The frame the score asked for (lateness is counted from it)."""
        return self.frame if self.asked is None else self.asked

    @classmethod
    def from_request(cls, request: Request) -> "Req":
        """The machine's view of a parsed request: its canonical state, and a span
        under the move name as written."""
        return cls(index=request.index, frame=request.frame, move=request.state,
                   cycles=request.cycles, for_s=request.for_s, hold_s=request.hold_s,
                   speed=request.speed, line=request.line, col=request.move_col,
                   length=len(request.move) or 1, source_line=request.source_line or None,
                   written=request.move, on_beat=request.on_beat)


def requests_from_score(score: Score) -> list[Req]:
    """The score's requests, in file order, as the machine's ``Req``."""
    reqs = [Req.from_request(request) for request in score.requests]
    if getattr(score, "sync_beats", False):
        from dataclasses import replace
        reqs = [replace(r, on_beat=True) for r in reqs]
    return reqs
