"""Every example score bakes within real breaking's limits (issue 15): no joint faster
than 12 m/s or 270 m/s^2 outside a declared impact, and contacts skating on at most 5 %
of their frames, measured on the baked timeline by the same checks `sequence check` runs
(sequencer.checks.timeline), and the whole dancer in frame under the director's camera."""
from __future__ import annotations

from pathlib import Path

import pytest

from score_cache import baked, resolved  # tests/score_cache.py: one resolve/bake a session
from sequencer.checks.thresholds import THRESHOLDS
from sequencer.pipeline import with_bake_checks

SCORES = sorted((Path(__file__).resolve().parent.parent / "scores").glob("*.txt"))
SKATE_MAX = THRESHOLDS["skate_ratio_max"]


@pytest.mark.parametrize("score", SCORES, ids=[p.stem for p in SCORES])
def test_the_score_bakes_within_the_limits_of_real_breaking(score):
    _, lib, plan = resolved(score)
    figures: dict = {}
    checked = with_bake_checks(plan, lib, figures, timeline=baked(score))
    motion = [w.message for w in checked.warnings if w.message.startswith("bake check:")
              and ("m/s" in w.message or "skating" in w.message)]
    assert not motion, f"{score.name}: " + "; ".join(motion[:5])
    assert figures["skate_ratio"] <= SKATE_MAX, (score.name, figures)


@pytest.mark.parametrize("score", SCORES, ids=[p.stem for p in SCORES])
def test_the_director_keeps_the_whole_dancer_in_frame(score):
    from sequencer.render.camera_track import timeline_framing
    tl = baked(score)
    rep = timeline_framing(tl)
    assert rep.ok, rep.describe(tl.skeleton.names)
