"""The built-in `helicopter`, a move from real capture (CMU 85_08, issue 15), and the mocap
tools it was made with: grounding, loop picking, the loop written as a key file."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import bridge_checks as bc  # tests/ is on the path
from build_compare import assert_same_clip

from sequencer.authoring.build import BUILT_DIR, KEYS_DIR, build_all, write_clip
from sequencer.authoring.core import build_keyed
from sequencer.checks import motion as MO
from sequencer.checks.lint import lint_library
from sequencer.core import quat as Q
from sequencer.core.clip import Clip, load_clip
from sequencer.core.files import read_toml
from sequencer.core.floor import lowest_surface
from sequencer.core.kinematics import forward_kinematics
from sequencer.mocap.keys import cycle_pivot, loop_key_text
from sequencer.mocap.motion import find_loop, floor_fit

MOCAP = Path(__file__).resolve().parents[2] / "shared" / "mocap"
TAKE = MOCAP / "cmu_85_08_helicopter.bvh"
MINE = ("helicopter", "toprock.to.helicopter", "helicopter.to.toprock",
        "footwork.to.helicopter", "helicopter.to.footwork")
CMU = ("The data used in this project was obtained from mocap.cs.cmu.edu. The database was "
       "created with funding from NSF EIA-0196217.")


@pytest.fixture(scope="module")
def take(sk):
    if not TAKE.exists():
        pytest.skip(f"{TAKE} is absent (third-party BVH files live in ../shared/mocap)")
    from sequencer.mocap.retarget import import_take
    clip, _ = import_take(TAKE, name="helicopter.take", fps=30, skeleton=sk)
    return clip


def _speed_accel(pos, fps):
    v = np.linalg.norm(np.diff(pos, axis=0), axis=-1) * fps
    a = np.linalg.norm(np.diff(pos, n=2, axis=0), axis=-1) * fps ** 2
    return float(v.max()), float(a.max())


def _cycle_positions(clip, sk, extra=2):
    """Positions over a cycle and ``extra`` frames either side (the seam included)."""
    t = np.arange(-extra, clip.num_frames + extra, dtype=np.float64)
    return forward_kinematics(sk, *clip.sample(t))[0]


# ----------------------------------------------------------------------------- the library
def test_helicopter_is_in_the_library_with_bridges_to_and_from_toprock_and_footwork(library):
    st = library.states["helicopter"]
    assert st.is_loop and st.clip == "helicopter" and st.frames == 33
    edges = {(b.src, b.dst): b.clip for b in library.bridges}
    for other in ("toprock", "footwork.sixstep"):
        assert (other, "helicopter") in edges and ("helicopter", other) in edges
    for name in MINE:
        assert (BUILT_DIR / f"{name}.npz").is_file(), name
        assert (KEYS_DIR / f"{name}.toml").is_file(), name


def test_the_source_and_licence_sit_beside_the_built_clip():
    text = (BUILT_DIR / "helicopter.source.txt").read_text(encoding="utf-8")
    assert CMU in text
    assert "85_08" in text and "subject 85" in text and "trial 08" in text


def test_the_key_file_holds_the_data_not_a_path_outside_the_repo():
    spec = read_toml(KEYS_DIR / "helicopter.toml", "key file")
    assert spec["kind"] == "loop" and len(spec["key"]) == spec["frames"] == 33
    assert "shared" not in (KEYS_DIR / "helicopter.toml").read_text(encoding="utf-8")
    assert "85_08" in spec["source"] and "helicopter.source.txt" in spec["source"]
    assert (KEYS_DIR / "helicopter.toml").stat().st_size < 64_000       # small


def test_the_committed_clip_is_what_its_key_file_builds(sk, library, tmp_path):
    clips = build_all(library, sk, only={"helicopter"})
    write_clip(clips["helicopter"], tmp_path / "helicopter.npz")
    write_clip(clips["helicopter"], tmp_path / "again.npz")       # bytes: on one machine
    assert (tmp_path / "helicopter.npz").read_bytes() == (tmp_path / "again.npz").read_bytes()
    assert_same_clip(clips["helicopter"], load_clip(BUILT_DIR / "helicopter.npz"), "helicopter")


def test_helicopter_and_its_bridges_pass_the_linter(sk, library):
    clips = {n: load_clip(BUILT_DIR / f"{n}.npz") for n in MINE + ("toprock", "footwork.sixstep")}
    rep = lint_library(library, clips, sk, exemptions=MO.load_exemptions(KEYS_DIR))
    mine = [v for v in rep.violations if v.clip in MINE and v.check != "graph"]
    assert mine == [], "\n".join(str(v) for v in mine)
    rows = {r.clip: r for r in rep.rows}
    for n in MINE:
        assert rows[n].skate_pct <= 5.0 and rows[n].speed_m_s <= 12.0 and rows[n].accel_m_s2 <= 270.0


def test_the_leg_sweep_is_declared_with_a_reason_and_only_there():
    ex = MO.load_exemptions(KEYS_DIR)["helicopter"]
    assert not ex.impact
    sweeps = {(e, a, b) for e, a, b, why in ex.sweep if why.strip()}
    assert ("foot_l", 13, 32) in sweeps and ("toe_l", 13, 32) in sweeps
    assert {e for e, *_ in ex.sweep} <= {"foot_l", "toe_l", "knee_l", "foot_r", "toe_r"}


def test_without_its_declared_sweeps_the_helicopter_skates(sk):
    """The exemption is doing real work: the sweep really slides along the floor."""
    c = load_clip(BUILT_DIR / "helicopter.npz")
    pos, wrot = forward_kinematics(sk, c.rotations, c.root_translation)
    bare = MO.skating(pos, wrot, sk, c.fps)
    ex = MO.load_exemptions(KEYS_DIR)["helicopter"]
    kept = MO.skating(pos, wrot, sk, c.fps, sweep=ex.sweep_masks(np.arange(c.num_frames)))
    assert bare.ratio > 0.2 and kept.ratio <= 0.05


def test_speed_and_acceleration_stay_near_the_real_takes(sk, take):
    c = load_clip(BUILT_DIR / "helicopter.npz")
    v, a = _speed_accel(_cycle_positions(c, sk), c.fps)
    tv, ta = _speed_accel(take.positions(sk), take.fps)
    assert 0.85 * tv <= v <= 12.0 and 0.75 * ta <= a <= 270.0, (v, a, tv, ta)


def test_a_score_through_the_helicopter_bakes_clean(library):
    text = ("0:00 toprock\n0:02 helicopter for 3s\n0:06 toprock\n"
            "0:09 footwork.sixstep for 2s\n0:12 helicopter for 2s\n0:15 footwork.sixstep\n")
    plan, _ = bc.resolve_through(library, text, MINE)
    _, figures = bc.assert_bakes_clean(plan, library, every_bake_check=True)
    assert figures["accel_m_s2"] <= 270.0, figures


# ----------------------------------------------------------------------------- the tools
def test_grounding_puts_the_standing_take_on_the_floor(sk, take):
    low = lowest_surface(take.positions(sk)[:40], sk.radius)      # it stands first
    assert np.abs(low).max() < 0.01                               # was 14 cm up


def test_loop_picks_the_sweep_not_the_standing_start_and_closes_its_seam(sk, take):
    res = find_loop(take, sk, 24, 45)
    assert res.start > 140                                        # not frames 0..40
    assert -330 < res.cycle_yaw_deg < -230                        # the real turn
    v, a = _speed_accel(_cycle_positions(res.clip, sk, extra=3), take.fps)
    assert v <= 12.0 and a <= 270.0                               # across the seam too


def _periodic(sk, frames=90, period=30, yaw_per_cycle=-200.0, still=30):
    """A clip that stands still for ``still`` frames, then loops: the legs swing, the body
    turns ``yaw_per_cycle`` a period about a point off the origin."""
    t = np.arange(frames, dtype=np.float64)
    ph = 2 * np.pi * np.clip(t - still, 0, None) / period
    rot = Q.identity((frames, sk.num_joints))
    for name, amp in (("pelvis_l", 0.7), ("pelvis_r", -0.7), ("knee_l", 0.5), ("shoulder_r", 0.6)):
        rot[:, sk.index(name)] = Q.from_axis_angle(np.array([1.0, 0, 0]), amp * np.sin(ph))
    psi = np.radians(yaw_per_cycle) * np.clip(t - still, 0, None) / period
    rot[:, 0] = Q.yaw_quat(psi)
    c = np.array([0.4, 0.0, -0.3])
    root = Q.rotate(Q.yaw_quat(psi), np.array([0.3, 0.95, 0.0]) - c) + c
    return Clip("synthetic", rot, root, 30.0)


def test_loop_skips_a_still_window_and_finds_the_period_and_turn(sk):
    res = find_loop(_periodic(sk), sk, 10, 40)
    assert res.start >= 28 and res.length == 30
    assert res.cycle_yaw_deg == pytest.approx(-200.0, abs=0.5)


def test_floor_fit_recovers_a_turn_and_shift():
    rng = np.random.default_rng(3)
    b = rng.normal(size=(28, 3))
    a = Q.rotate(Q.yaw_quat(1.1), b) + np.array([0.5, 0.0, -2.0])
    yaw, t = floor_fit(a, b)
    assert yaw == pytest.approx(1.1) and t == pytest.approx([0.5, 0.0, -2.0])


def test_a_loop_written_as_keys_builds_back_to_the_same_motion(sk):
    res = find_loop(_periodic(sk), sk, 10, 40)
    text = loop_key_text(res.clip, sk, ["test"])
    import tomllib
    spec = tomllib.loads(text)
    built = build_keyed("synthetic", {**spec, "exit_frames": [0]}, sk, "<test>")
    assert built.cycle_yaw_deg == pytest.approx(res.cycle_yaw_deg, abs=1e-3)
    # the body (the limbs' ends are the plants' and the contact cleanup's to move)
    body = sk.indices(["spine_1_base", "spine_2", "spine_3", "spine_4", "spine_5", "neck",
                       "head", "clavicle_l", "clavicle_r", "pelvis_l", "pelvis_r"])
    want = _cycle_positions(res.clip, sk, extra=3)[:, body]
    got = _cycle_positions(built, sk, extra=3)[:, body]
    # the same motion up to one floor transform (the keys put the turn's fixed point at
    # the origin), over the cycle and across its seam
    yaw, t = floor_fit(want.reshape(-1, 3), got.reshape(-1, 3))
    moved = Q.rotate(Q.yaw_quat(yaw), got) + t
    assert np.abs(moved - want).max() < 1e-3


def test_cycle_pivot_is_the_fixed_point_and_a_loop_that_does_not_turn_is_refused():
    from sequencer.core.errors import AssetError
    p = cycle_pivot(np.radians(-279.0), np.array([0.2, 0.0, -0.4]))
    x = Q.rotate(Q.yaw_quat(np.radians(-279.0)), np.array([p[0], 0.0, p[1]])) + [0.2, 0.0, -0.4]
    assert x[[0, 2]] == pytest.approx(p)
    with pytest.raises(AssetError, match="does not turn"):
        cycle_pivot(0.0, np.array([0.3, 0.0, 0.0]))


# ----------------------------------------------------------------------------- the command
def _run(capfd, *args):
    from sequencer.cli import main
    capfd.readouterr()
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err, err
    return code, out, err


def _user_take(sk, lib, name, **kw):
    from sequencer.library.user import add_state, save_user_clip
    c = _periodic(sk, **kw)
    save_user_clip(lib, Clip(name, c.rotations, c.root_translation, c.fps), name)
    add_state(lib, name, "oneshot", c.num_frames - 1, c.fps, description="test take")


def test_loop_command_writes_keys_and_keeps_the_hand_written_settings(capfd, sk, tmp_path):
    lib = tmp_path / "lib"
    _user_take(sk, lib, "spin.take")
    keys = tmp_path / "spin.toml"
    keys.write_text('ground = true\nsweep = [{ effector = "foot_l", frames = [2, 5], '
                    'reason = "it sweeps" }]\n')
    code, out, err = _run(capfd, "loop", "spin.take", "--library", lib, "--start", 20,
                          "--min", 10, "--max", 40, "--keys", keys)
    assert code == 0, err
    assert "30 frames" in out and f"wrote {keys}" in out
    spec = read_toml(keys, "key file")
    assert spec["frames"] == 30 and spec["ground"] is True and len(spec["key"]) == 30
    assert spec["sweep"] == [{"effector": "foot_l", "frames": [2, 5], "reason": "it sweeps"}]
    assert spec["spin_deg"] == pytest.approx(-200.0, abs=0.5)
    assert not list(tmp_path.glob("*.part"))


def test_loop_command_refusals_exit_2_naming_what_is_wrong(capfd, sk, tmp_path):
    lib = tmp_path / "lib"
    _user_take(sk, lib, "spin.take")
    code, _, err = _run(capfd, "loop", "spin.take", "--library", lib, "--start", 500)
    assert code == 2 and "--start" in err, err
    _user_take(sk, lib, "still.turn", yaw_per_cycle=0.0)
    keys = tmp_path / "still.toml"
    code, _, err = _run(capfd, "loop", "still.turn", "--library", lib, "--start", 20,
                        "--min", 10, "--max", 40, "--keys", keys)
    assert code == 2 and str(keys) in err and "does not turn" in err, err
    assert not keys.exists() and not list(tmp_path.glob("*.part"))
