"""One resolve and one bake of each committed score per test session, shared by the tests
that only read them (tests/test_showreel.py, tests/test_scores_quality.py).

The showreel's `sync beats` search resolves the score hundreds of times (about 40 s on the
2-core machine), and three tests resolved it again each: that was the largest share of the
suite's time. A Plan and a Timeline are frozen dataclasses (their arrays are only read by
these tests), so sharing them changes nothing a test measures; an exception is not cached,
so every test that needs a score that fails to resolve or bake still fails on its own."""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from sequencer.pipeline import resolve_score, timeline_for_plan

__all__ = ["resolved", "baked"]


@lru_cache(maxsize=None)
def resolved(path: Path):
    """(Score, MoveLibrary, Plan) of a score file: sequencer.pipeline.resolve_score."""
    return resolve_score(Path(path))


@lru_cache(maxsize=None)
def baked(path: Path):
    """The score's Timeline: its resolved plan baked with the library's clips."""
    _, lib, plan = resolved(path)
    return timeline_for_plan(plan, lib)
