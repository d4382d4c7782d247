"""A group name in a score plays the group's default variant, and the parser's checks
('hold' on a loop, 'speed' above the highest) judge that variant, also when the library
lists its group names among the requestable names (it does: a score may write them)."""
from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

from sequencer.pipeline import library_for, plan_for
from sequencer.score import parse_score

ROOT = Path(__file__).resolve().parent.parent
LIB = library_for()
NAMES = dict(move_names=LIB.requestable_names, group_defaults=LIB.group_defaults,
             one_shots=LIB.one_shots, max_speeds=LIB.max_speeds)


def _parse(text):
    return parse_score(text, "g.txt", **NAMES)


def test_the_library_lists_its_groups_as_requestable():
    # the case the parser must handle: a name that is both requestable and a group
    assert "freeze" in LIB.requestable_names and "freeze" in LIB.group_defaults


def test_a_group_name_resolves_to_its_default_variant():
    s = _parse("0:00 toprock\n0:02 freeze\n0:05 footwork\n0:08 headspin\n")
    got = [(r.move, r.state) for r in s.requests]
    assert got == [("toprock", "toprock"), ("freeze", LIB.group_defaults["freeze"]),
                   ("footwork", LIB.group_defaults["footwork"]),
                   ("headspin", LIB.group_defaults["headspin"])]
    assert all(r.state in LIB.states for r in s.requests)


def test_hold_on_a_one_shot_group_is_not_a_loop_warning():
    assert LIB.group_defaults["freeze"] in LIB.one_shots
    s = _parse("0:00 toprock\n0:02 freeze hold 1s\n")
    assert not [w for w in s.warnings if "loop" in w.message], s.warnings


def test_hold_on_a_loop_group_warns_naming_the_variant():
    s = _parse("0:00 toprock\n0:02 footwork hold 1s\n")
    msgs = [w.message for w in s.warnings]
    assert len(msgs) == 1 and "'footwork.sixstep' is a loop" in msgs[0]


def test_speed_above_the_variants_highest_warns_for_a_group():
    top = LIB.max_speeds[LIB.group_defaults["headspin"]]
    s = _parse(f"0:00 toprock\n0:02 headspin speed {top + 1:g}\n")
    msgs = [w.message for w in s.warnings]
    assert len(msgs) == 1 and f"highest speed of '{LIB.group_defaults['headspin']}'" in msgs[0]


def test_the_plan_is_the_same_as_naming_the_variant():
    s = _parse("0:00 toprock\n0:02 freeze hold 1s\n0:05 toprock\n")
    named = _parse("0:00 toprock\n0:02 freeze.chair hold 1s\n0:05 toprock\n")
    a, b = plan_for(s, LIB).to_json(), plan_for(named, LIB).to_json()
    assert a["segments"] == b["segments"]
    again = plan_for(replace(s, requests=tuple(replace(r, state=r.move) for r in s.requests)),
                     LIB).to_json()
    assert again == a                     # the machine resolves groups the same way


def test_check_prints_no_loop_warning_for_freeze_hold(tmp_path):
    p = tmp_path / "f.txt"
    p.write_text("0:00 toprock\n0:02 freeze hold 1s\n0:05 toprock\n", encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "sequencer.cli", "check", str(p)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "is a loop" not in r.stdout + r.stderr
