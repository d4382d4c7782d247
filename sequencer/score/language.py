"""The score language's vocabulary and limits: directives, options, frame rates, the
built-in move names, and the sizes the parser refuses to go past.

The limits are documented in docs/score-format.md ("Limits"); tests/test_score.py pins them.
"""
from __future__ import annotations

from types import MappingProxyType

from sequencer.core.rate import NTSC_RATES
from typing import Mapping

__all__ = [
    "MAX_DURATION_S", "MAX_REQUESTS", "MAX_CYCLES", "MAX_SPEED", "MAX_ERRORS",
    "MAX_SCORE_BYTES", "MAX_SCORE_CHARS", "FPS_CHOICES", "DEFAULT_FPS", "DEFAULT_SKILL",
    "TEMPO_RANGE_BPM", "SKILL_MAX", "BEATS_PER_BAR", "DIRECTIVES", "OPTIONS",
    "BUILTIN_MOVES", "BUILTIN_GROUP_DEFAULTS", "BUILTIN_ONE_SHOTS",
]

# --- limits (documented in docs/score-format.md, "Limits") ---------------------------

MAX_DURATION_S = 7200.0
"""Longest score: 2 hours. No time, length or end may go past it."""
MAX_REQUESTS = 10_000
"""Most requests in one score."""
MAX_CYCLES = 1000
"""Largest ``x N``."""
MAX_SPEED = 10.0
"""Largest ``speed`` the parser accepts at all (the move's own limit is lower)."""
MAX_ERRORS = 100
"""The parser stops after this many errors (and says so)."""
MAX_SCORE_BYTES = 4 * 1024 * 1024
"""Largest score file ``load_score`` reads."""
MAX_SCORE_CHARS = MAX_SCORE_BYTES
"""Largest score text ``parse_score`` accepts."""

FPS_CHOICES = (24, 25, 30, 50, 60) + NTSC_RATES
"""Frame rates a score may ask for: whole rates, and 23.976, 29.97, 59.94 as the exact
NTSC ratios 24000/1001, 30000/1001, 60000/1001 (``fps 29.97`` or ``fps 30000/1001``; see
sequencer.core.rate)."""
DEFAULT_FPS = 30
DEFAULT_SKILL = 1.0
SKILL_MAX = 2.0
TEMPO_RANGE_BPM = (20.0, 400.0)
BEATS_PER_BAR = 4
DIRECTIVES = ("title", "fps", "tempo", "skill", "end", "music", "sync")
OPTIONS = ("x", "for", "hold", "speed", "on", "with")

# Fallback vocabulary, used only when the caller passes none. The real names come from
# the move library; ``drop`` is a bridge and cannot be requested.
BUILTIN_MOVES: tuple[str, ...] = (
    "toprock", "footwork.sixstep", "windmill", "swipe",
    "headspin.tick", "headspin.glide", "headspin.drill",
    "flare", "freeze.chair", "bail", "recover",
    "kneedrop", "standup", "kipup", "footwork.cc", "suicide", "coindrop", "backspin",
    "freeze.baby", "freeze.airchair", "turtle", "handspin.1990", "freeze.headstand",
    "helicopter", "footwork.threestep",
)
BUILTIN_GROUP_DEFAULTS: Mapping[str, str] = MappingProxyType({
    "headspin": "headspin.tick",
    "footwork": "footwork.sixstep",
    "freeze": "freeze.chair",
    "handspin": "handspin.1990",
})
BUILTIN_ONE_SHOTS: frozenset[str] = frozenset({
    "freeze.chair", "bail", "recover", "kneedrop", "standup", "kipup", "suicide", "coindrop",
    "freeze.baby", "freeze.airchair", "freeze.headstand"})
