"""Camera shots: the director's part of a Plan (``Plan.shots``), as plain data.

A score asks for shots (``0:12 camera close on head``, ``bar 9 camera orbit ease 1s``,
``0:20 camera wide cut``, ``camera auto``: docs/score-format.md, "Camera"); the state
machine's director (sequencer.fsm.direct) turns them, and its own automatic direction,
into a list of ``Shot``s over plan frames; the renderers compute one camera track from
them and the timeline's joints (sequencer.core.shot_track), the same for pyrender,
Blender, the .blend export, the HUD and the bake's ``look at camera``.

Vocabulary (shared by the parser, the director and the track):

    SHOT_KINDS  : wide, close, low, orbit, follow, front, side, top
    TARGETS     : "body" (the whole body, the default), "contact" (where the dancer
                  touches the floor), or a joint name of the skeleton
    TRANSITIONS : "cut" (the default: the new shot from its first frame) or "ease"
                  (a smooth move from the shot before over ``ease_frames``)
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["Shot", "SHOT_KINDS", "TARGET_WORDS", "TRANSITIONS", "shot_label", "shot_at"]

SHOT_KINDS = ("wide", "close", "low", "orbit", "follow", "front", "side", "top")
TARGET_WORDS = ("body", "contact")
TRANSITIONS = ("cut", "ease")
SOURCES = ("score", "auto")


@dataclass(frozen=True)
class Shot:
    """One shot, from plan frame ``frame`` until the next shot (or the plan's end).

    shot        : one of SHOT_KINDS
    target      : "body", "contact" or a joint name
    transition  : "cut" or "ease"
    ease_frames : for an ease, how many frames the move from the previous shot takes
                  (0 for a cut)
    source      : "score" (a camera line) or "auto" (automatic direction)
    line        : the score line of the camera line (None for automatic shots)
    reason      : one human sentence (``check`` shows it)
    """
    frame: int
    shot: str
    target: str = "body"
    transition: str = "cut"
    ease_frames: int = 0
    source: str = "score"
    line: int | None = None
    reason: str = ""

    def __post_init__(self) -> None:
        if self.shot not in SHOT_KINDS:
            raise ValueError(f"unknown shot {self.shot!r} (choose from {', '.join(SHOT_KINDS)})")
        if self.transition not in TRANSITIONS:
            raise ValueError(f"unknown transition {self.transition!r}")
        if self.frame < 0 or self.ease_frames < 0:
            raise ValueError("a shot's frame and ease are not negative")

    @property
    def label(self) -> str:
        return shot_label(self.shot, self.target)

    def to_json(self) -> dict:
        return asdict(self)

    @classmethod
    def from_json(cls, d: dict) -> "Shot":
        line = d.get("line")
        return cls(int(d["frame"]), str(d["shot"]), str(d.get("target", "body")),
                   str(d.get("transition", "cut")), int(d.get("ease_frames", 0) or 0),
                   str(d.get("source", "score")), None if line is None else int(line),
                   str(d.get("reason", "")))


def shot_label(shot: str, target: str = "body") -> str:
    """'close on head', 'wide' (the body is the default target and not named)."""
    return shot if target == "body" else f"{shot} on {target}"


def shot_at(shots, frame: int) -> int:
    """Index of the shot showing ``frame`` (the last one starting at or before it); -1
    when there is none. ``shots`` are sorted by frame."""
    idx = -1
    for i, s in enumerate(shots):
        if s.frame <= frame:
            idx = i
        else:
            break
    return idx
