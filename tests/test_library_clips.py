"""The built-in move library clips: every manifest clip is built, loads, and measures
right (plants, floor, seams, bridge ends, speeds), and the build reproduces them."""
from pathlib import Path

import numpy as np
import pytest
from build_compare import assert_same_clip

from sequencer.authoring.build import BUILT_DIR, build_all
from sequencer.checks.lint import BRIDGE_MAX_M, lint_library, load_bands
from sequencer.core.kinematics import forward_kinematics
from sequencer.library.manifest import load_library
from sequencer.core.skeleton import load_skeleton

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def lib():
    return load_library(ROOT / "assets" / "library.toml")


@pytest.fixture(scope="module")
def skel():
    return load_skeleton(ROOT / "assets" / "skeleton.toml")


@pytest.fixture(scope="module")
def clips(lib):
    return lib.load_clips()


@pytest.fixture(scope="module")
def report(lib, clips, skel):
    return lint_library(lib, clips, skel)


@pytest.fixture(scope="module")
def rows(report):
    return {r.clip: r for r in report.rows}


def test_every_state_and_bridge_has_a_built_clip_of_the_declared_length(lib, clips):
    for s in lib.states.values():
        c = clips[s.clip]
        assert c.loop == s.is_loop, s.name
        assert c.fps == s.fps, s.name
        assert c.num_frames == (s.frames if s.is_loop else s.frames + 1), s.name
    for b in lib.bridges:
        if b.clip:
            assert clips[b.clip].num_frames == b.frames + 1, b.clip
            assert clips[b.clip].fps == b.fps, b.clip


def test_every_clip_passes_the_linter(report, clips):
    # new checks (speed, accel, skate) against the committed baseline, the rest clean
    from lint_ratchet import problems
    bad = problems(report.violations, clips)
    assert not bad, "\n".join(bad)
    assert {r.clip for r in report.rows} == set(clips)


def test_planted_effectors_are_on_the_floor_and_do_not_slide(clips, skel):
    for name, c in clips.items():
        pos = c.positions(skel)
        for eff, m in c.contacts.items():
            j = skel.index(eff)
            assert np.all(np.abs(pos[m, j, 1] - skel.radius[j]) <= 0.03), (name, eff)
            step = np.linalg.norm(np.diff(pos[:, j][:, [0, 2]], axis=0), axis=-1)
            assert np.all(step[m[1:] & m[:-1]] <= 0.01), (name, eff)


def test_no_body_surface_goes_through_the_floor(clips, skel):
    for name, c in clips.items():
        pos = c.positions(skel)
        assert np.min(pos[..., 1] - skel.radius[None]) >= -0.02, name


def test_crown_stays_on_one_floor_point_in_every_headspin(clips, skel):
    k = skel.index("crown")
    for name in ("headspin.tick", "headspin.glide", "headspin.drill"):
        c = clips[name]
        assert c.contacts["crown"].all(), name
        p = c.positions(skel)[:, k]
        assert np.ptp(p[:, 0]) < 1e-4 and np.ptp(p[:, 2]) < 1e-4, name


def test_tick_hands_touch_each_half_rev_and_drill_never(clips):
    tick = clips["headspin.tick"]
    n = tick.num_frames
    assert tick.contacts["palm_l"][: n // 2].any() and tick.contacts["palm_r"][n // 2:].any()
    drill = clips["headspin.drill"]
    assert not any(drill.contacts.get(h, np.zeros(1, bool)).any() for h in ("palm_l", "palm_r"))


def test_loop_seams_are_no_bigger_than_the_typical_frame_step(lib, clips, skel):
    for s in lib.states.values():
        if not s.is_loop:
            continue
        c = clips[s.clip]
        pos = c.positions(skel)
        r, t = c.sample(np.array([float(c.num_frames)]))
        nf = forward_kinematics(skel, r, t)[0][0]
        p95 = np.percentile(np.linalg.norm(np.diff(pos, axis=0), axis=-1), 95)
        assert np.max(np.linalg.norm(nf - pos[-1], axis=-1)) <= 1.5 * p95, s.name


def test_bridge_ends_match_source_exit_and_target_entry_within_2cm(lib, report, rows):
    assert BRIDGE_MAX_M == 0.02
    assert not [v for v in report.violations if v.check.startswith("bridge")]
    for b in lib.bridges:
        if not b.is_direct:
            assert rows[b.clip].bridge_cm <= 2.0, b.name


def _rev_s(lib, rows, state):
    return abs(rows[lib.states[state].clip].yaw_rev_s)


def test_headspin_speeds_are_ordered_drill_over_glide_over_tick(lib, rows):
    tick, glide, drill = (_rev_s(lib, rows, n)
                          for n in ("headspin.tick", "headspin.glide", "headspin.drill"))
    assert 0.5 <= tick <= 1.0 and 1.0 <= glide <= 2.0 and 2.0 <= drill <= 4.0
    assert drill > glide > tick


def test_swipe_turns_84_1_degrees_per_22_frame_cycle_at_25_fps(lib, clips, rows):
    c = clips["swipe"]
    assert c.num_frames == 22 and c.fps == 25
    assert c.cycle_yaw_deg == pytest.approx(84.1)
    assert _rev_s(lib, rows, "swipe") * 360 * 22 / 25 == pytest.approx(84.1, rel=0.02)


def test_power_move_yaw_rates_lie_in_their_bands(lib, rows):
    checked = {s: b for s, b in load_bands().items() if b.checked}
    assert set(checked) >= {"windmill", "flare", "swipe", "footwork.sixstep", "headspin.drill"}
    for state, band in checked.items():
        assert band.lo <= _rev_s(lib, rows, state) <= band.hi, state


def test_the_build_reproduces_the_committed_clips(lib, clips, skel):
    built = build_all(lib, skel)
    assert set(built) == set(clips)
    for n, c in built.items():               # within build_compare's tolerances: see there
        assert_same_clip(c, clips[n], n)


def test_the_build_writes_the_same_bytes_twice(tmp_path, clips):
    from sequencer.authoring.build import write_clip
    c = clips["windmill"]
    write_clip(c, tmp_path / "a.npz")
    write_clip(c, tmp_path / "b.npz")
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    assert (tmp_path / "a.npz").read_bytes() == (BUILT_DIR / "windmill.npz").read_bytes()


def test_every_clip_exports_to_bvh_and_reads_back(clips, skel, tmp_path):
    from sequencer.formats.bvh import read_generic_bvh, write_clip_bvh
    for name, c in clips.items():
        p = tmp_path / f"{name}.bvh"
        write_clip_bvh(p, c, skel)
        sk2, rot, tr, fps = read_generic_bvh(p)
        assert rot.shape[0] == c.num_frames and fps == pytest.approx(c.fps), name
        a = c.positions(skel)
        b = forward_kinematics(sk2, rot, tr)[0]
        assert np.max(np.abs(a - b)) < 2e-3, name


# ---------------------------------------------------------------- floor work, measured
def _touch(clip, skel, eff):
    from sequencer.core.contacts import contact_rule, touching
    nf = None
    if clip.loop:
        r, t = clip.sample(np.array([float(clip.num_frames)]))
        nf = forward_kinematics(skel, r, t)[0][0]
    return touching(clip.positions(skel), skel.radius, skel.index(eff), contact_rule("measured"), nf)


def test_something_is_on_the_floor_on_every_frame_of_every_clip(clips, skel):
    # except on the frames a clip declares airborne in its key file (the kip-up's jump),
    # read the way the linter's grounded check reads them
    from sequencer.authoring.build import KEYS_DIR
    from sequencer.checks.lint import GROUNDED_MAX_M, airborne_mask, load_airborne
    from sequencer.checks.measures import lowest_surface
    declared = load_airborne(KEYS_DIR)
    for name, c in clips.items():
        low = lowest_surface(c.positions(skel), skel.radius)
        air = airborne_mask(declared.get(name), len(low))
        assert air.sum() < len(low), name           # a declaration never covers a whole clip
        bad = np.flatnonzero((low > GROUNDED_MAX_M) & ~air)
        assert bad.size == 0, (name, bad.tolist(), float(low.max()))


def test_footwork_holds_the_floor_with_the_hands_and_steps_with_the_feet(clips, skel):
    c = clips["footwork.sixstep"]
    l, r = _touch(c, skel, "palm_l"), _touch(c, skel, "palm_r")
    assert l.mean() >= 0.5 and r.mean() >= 0.5 and (l | r).all()
    # six steps: each foot leaves the floor three times a cycle
    for foot in ("foot_l", "foot_r"):
        m = _touch(c, skel, foot)
        lifts = int(np.sum(m & ~np.roll(m, -1)))
        assert lifts == 3, (foot, lifts)


def test_flare_always_has_a_hand_down_and_the_chair_freeze_holds_on_the_right_hand(clips, skel):
    f = clips["flare"]
    assert (_touch(f, skel, "palm_l") | _touch(f, skel, "palm_r")).all()
    ch = clips["freeze.chair"]
    assert _touch(ch, skel, "palm_r")[14:27].all()


def test_bridges_play_the_source_on_so_the_first_step_matches_it(lib, clips, skel):
    from sequencer.checks.bridges import bridge_velocities
    assert bridge_velocities(lib, clips, skel, {}) == []


def test_a_locked_foot_holds_and_the_bridge_stays_on_the_floor(lib, clips, skel):
    # a [[lock]] on a bridge: the foot stays where it was at the reference frame, and the
    # grounding after the lock's IK keeps the clearance the blended clips have (it once
    # took the lock's reference frame for that clearance and lifted the body off the floor)
    from sequencer.authoring.bridge import build_bridge
    from sequencer.authoring.build import KEYS_DIR
    from sequencer.checks.measures import lowest_surface
    from sequencer.core.files import read_toml
    spec = read_toml(KEYS_DIR / "drop.footwork.toml")
    b = next(b for b in lib.bridges if b.clip == "drop.footwork")
    spec = {**spec, "frames": b.frames, "fps": b.fps,
            "lock": [{"effector": "foot_r", "start": 4, "end": 10, "ref": 4}]}
    c = build_bridge("locked", spec, skel, clips, "test")
    p = c.positions(skel)
    foot = p[5:10, skel.index("foot_r")]
    assert np.ptp(foot[:, 0]) < 1e-3 and np.ptp(foot[:, 2]) < 1e-3
    assert lowest_surface(p, skel.radius).max() <= 0.03
