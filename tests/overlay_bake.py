"""Shared setup of the layer and look tests: the built-in library, a parser with its names,
and a score baked with and without its overlays."""
from __future__ import annotations

from dataclasses import replace

from sequencer.pipeline import library_for, plan_for, timeline_for_plan
from sequencer.score import parse_score

LIB = library_for()
NAMES = dict(move_names=LIB.requestable_names, group_defaults=LIB.group_defaults,
             one_shots=LIB.one_shots, max_speeds=LIB.max_speeds, layer_names=list(LIB.layers))


def parse(text):
    return parse_score(text, "s.txt", **NAMES)


def bake_both(text):
    """(timeline with the overlays, the same score's timeline without them)."""
    score = parse(text)
    tl = timeline_for_plan(plan_for(score, LIB), LIB)
    base = timeline_for_plan(plan_for(replace(score, overlays=()), LIB), LIB)
    return tl, base
