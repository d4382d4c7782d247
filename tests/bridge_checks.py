"""The checks every new bridge's tests make (tests/test_bridges_*.py), one copy each.

A bridge file names its bridges as ``BRIDGES = {clip: (from state, to state, most
frames)}`` and the states at their ends as ``ENDS``, imports the ``report`` fixture, and
calls these from thin test functions; what is particular to one bridge (its exit and entry
frames, the shape its sheet shows) stays in its own file. The bars are the
project's: 12 m/s, 270 m/s^2, skate 5 % (sequencer.checks.thresholds), 2 cm at a bridge's
ends and across each cut.
"""
from __future__ import annotations

import numpy as np
import pytest
from build_compare import assert_same_clip
from clip_lint import lint_clips

from sequencer.authoring.build import BUILT_DIR, KEYS_DIR, build_all, write_clip
from sequencer.checks.thresholds import THRESHOLDS
from sequencer.core.clip import load_clip
from sequencer.core.kinematics import forward_kinematics

__all__ = ["report", "bridge", "track", "assert_in_library", "assert_rebuilds", "assert_lint_clean",
           "assert_within_check_11", "assert_no_known_row", "assert_routes_through",
           "resolve_through", "assert_bakes_clean"]


@pytest.fixture(scope="module")
def report(request, sk, library):
    """The linter's report over the test module's BRIDGES and the states at their ENDS."""
    return lint_clips(library, sk, tuple(request.module.BRIDGES) + tuple(request.module.ENDS))


def bridge(library, name: str):
    """The library's one bridge that plays clip ``name``."""
    found = [b for b in library.bridges if b.clip == name]
    assert len(found) == 1, (name, found)
    return found[0]


def track(sk, name: str):
    """(clip, joint positions per frame) of the built clip ``name``."""
    c = load_clip(BUILT_DIR / f"{name}.npz")
    return c, forward_kinematics(sk, c.rotations, c.root_translation)[0]


# ----------------------------------------------------------------------------- the library
def assert_in_library(library, name: str, src: str, dst: str, most: int):
    """``name`` is the bridge src -> dst, of 1 to ``most`` frames, with a key file and a
    built clip of its frames + 1 poses (both ends' included). Returns the bridge."""
    b = bridge(library, name)
    assert (b.src, b.dst) == (src, dst), (name, b.src, b.dst)
    assert 0 < b.frames <= most, (name, b.frames)
    assert (KEYS_DIR / f"{name}.toml").is_file() and (BUILT_DIR / f"{name}.npz").is_file(), name
    poses = load_clip(BUILT_DIR / f"{name}.npz").num_frames
    assert poses == b.frames + 1, (name, poses, b.frames)
    return b


def assert_rebuilds(library, sk, names, tmp_path=None) -> None:
    """Rebuilt from their key files (at the manifest's lengths) the clips match the
    committed ones, within build_compare's tolerance (builds differ in the last bit across
    CPUs); given ``tmp_path``, a second build writes the same bytes as the first."""
    built = build_all(library, sk, only=set(names))
    for name in names:
        assert_same_clip(built[name], load_clip(BUILT_DIR / f"{name}.npz"), name)
    if tmp_path is None:
        return
    again = build_all(library, sk, only=set(names))
    for name in names:
        first, second = tmp_path / f"{name}.1.npz", tmp_path / f"{name}.2.npz"
        write_clip(built[name], first)
        write_clip(again[name], second)
        assert first.read_bytes() == second.read_bytes(), name


# ----------------------------------------------------------------------------- the linter
def assert_lint_clean(report, bridges: dict, *, cuts: bool = True) -> None:
    """No lint violation (but the graph's) names a bridge or its edge src->dst; each
    bridge's row is within 12 m/s, 270 m/s^2 and skate 5 %, its ends within 2 cm of the
    states' poses and (``cuts``) the step across each cut within 2 cm."""
    labels = set(bridges) | {f"{s}->{d}" for s, d, _ in bridges.values()}
    bad = [v.format() for v in report.violations if v.check != "graph" and v.clip in labels]
    assert bad == [], bad
    rows = {r.clip: r for r in report.rows}
    for name in bridges:
        r = rows[name]
        assert r.speed_m_s <= 12.0 and r.accel_m_s2 <= 270.0 and r.skate_pct <= 5.0, \
            (name, r.speed_m_s, r.accel_m_s2, r.skate_pct)
        assert r.bridge_cm is not None and r.bridge_cm <= 2.0, (name, r.bridge_cm)
        if cuts:
            assert r.velocity_cm is not None and r.velocity_cm <= 2.0, (name, r.velocity_cm)


def assert_within_check_11(report, library, names) -> None:
    """Check 11 by hand: the rate the machine may play each bridge at (its rate_limit, else
    the lower of its ends' speed_max) times its fastest joint stays within 12 m/s, and the
    rate squared times its largest acceleration within 270 m/s^2."""
    rows = {r.clip: r for r in report.rows}
    for name in names:
        r, rate = rows[name], library.bridge_cap(bridge(library, name))
        assert rate * r.speed_m_s <= 12.0 and rate ** 2 * r.accel_m_s2 <= 270.0, \
            (name, rate, r.speed_m_s, r.accel_m_s2)


def assert_no_known_row(names) -> None:
    """None of the clips has a row in the lint ratchet's baseline, tests/data/lint_known.toml."""
    from lint_ratchet import load_baseline
    known = {k[0] for k in load_baseline()} & set(names)
    assert not known, sorted(known)


# ----------------------------------------------------------------------------- the machine
def assert_routes_through(library, name: str, src: str, dst: str, most: int | None = None):
    """The machine's quickest route from leaving src to arriving in dst is the bridge
    ``name`` alone (and, given ``most``, takes at most that many frames)."""
    from sequencer.fsm.graph import Graph
    from sequencer.fsm.route import route_after_leaving
    route = route_after_leaving(Graph(library), src, dst)
    assert route is not None, name
    assert [e.bridge.clip for e in route.edges] == [name], (name, route.states)
    if most is not None:
        assert route.after_frames <= most, (name, route.after_frames)


def resolve_through(library, score: str, names):
    """The plan of a score's text, which plays every clip in ``names``; and its clips."""
    from sequencer.api import parse_score, resolve
    plan = resolve(parse_score(score, library=library), library)
    clips = [s.clip for s in plan.segments]
    for name in names:
        assert name in clips, (name, clips)
    return plan, clips


def assert_bakes_clean(plan, library, *, every_bake_check: bool = False):
    """Measured on the baked timeline as tests/test_scores_quality.py does (the bake checks
    `sequence check` runs): no bake-check warning about speed, acceleration or skating (with
    ``every_bake_check``: none at all), no joint over 12 m/s, skating on at most 5 % of
    contact frames; baked twice, the same. Returns (the warnings, the bake's figures)."""
    from sequencer.api import bake
    from sequencer.pipeline import with_bake_checks
    figures: dict = {}
    checked = with_bake_checks(plan, library, figures)
    motion = [w.message for w in checked.warnings if w.message.startswith("bake check")
              and (every_bake_check or "m/s" in w.message or "skating" in w.message)]
    assert motion == [], motion
    assert figures["speed_m_s"] <= 12.0, figures
    assert figures["skate_ratio"] <= THRESHOLDS["skate_ratio_max"], figures
    a, b = bake(plan, library), bake(plan, library)
    assert np.array_equal(a.rotations, b.rotations), "two bakes of one plan differ"
    return checked.warnings, figures
