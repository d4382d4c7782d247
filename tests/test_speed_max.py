"""Lint check 11 (sequencer.checks.rates): a state's speed_max may not play its clip faster
than the speed and acceleration limits (speed_max x fastest joint <= 12 m/s, speed_max^2 x
largest acceleration <= 270 m/s^2), on synthetic clips whose figures are exact, and on the
built-in library."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sequencer.checks import lint as L
from sequencer.checks import motion as MO
from sequencer.checks.rates import highest_rate
from sequencer.core import quat as Q
from sequencer.core.clip import Clip, save_clip
from sequencer.core.skeleton import load_skeleton
from sequencer.library.manifest import load_library

SK = load_skeleton()
FPS = 30.0


def manifest(speed_max: float, kind: str = "loop", frames: int = 10) -> str:
    return (f'[library]\nfps = 30\nentry = "move"\n\n[[state]]\nname = "move"\nkind = "{kind}"\n'
            f'clip = "move"\nframes = {frames}\nexit_frames = [0]\nspeed_default = 1.0\n'
            f'speed_max = {speed_max}\n')


def clip_moving(xs, loop: bool, cycle_x: float = 0.0) -> Clip:
    """The rest pose with its root at x = xs[k] on frame k: every joint moves as the root."""
    n = len(xs)
    rot = np.tile(Q.identity((1, SK.num_joints)), (n, 1, 1))
    tr = np.tile(SK.offsets[0], (n, 1)).astype(np.float64)
    tr[:, 0] = xs
    return Clip("move", rot, tr, FPS, loop=loop, cycle_translation=np.array([cycle_x, 0, 0]))


def rate_records(tmp_path, speed_max, clip, kind="loop", exemptions=None):
    p = tmp_path / "library.toml"
    p.write_text(manifest(speed_max, kind, clip.num_frames - (kind != "loop")))
    rep = L.lint_library(load_library(p), {"move": clip}, SK, bands={}, expectations={},
                         airborne={}, exemptions=exemptions or {})
    return [v for v in rep.violations if v.check == "speed_max"], rep


def gliding(step_m=0.3):
    """A loop gliding along x at step_m per frame: 9 m/s at 0.3 m, no acceleration."""
    return clip_moving(np.arange(10) * step_m, loop=True, cycle_x=10 * step_m)


def zigzag(d=0.1):
    """A loop shaking d metres each frame: d x 30 m/s and 2 d x 900 m/s^2."""
    return clip_moving(np.array([0.0, d] * 5), loop=True)


def test_highest_rate_is_the_tighter_of_the_two_limits():
    assert highest_rate(9.0, 0.0) == pytest.approx(1.33)
    assert highest_rate(3.0, 180.0) == pytest.approx(1.22)          # sqrt(270 / 180) = 1.2247
    assert highest_rate(0.0, 0.0) == float("inf")


def test_a_speed_max_that_plays_a_joint_past_12_m_s_is_flagged_with_the_passing_rate(tmp_path):
    recs, rep = rate_records(tmp_path, 1.5, gliding())
    assert rep.rows[0].speed_peak.value == pytest.approx(9.0, rel=1e-5)
    (v,) = recs
    assert v.clip == "move" and v.unit == "m/s"
    assert v.figure == pytest.approx(13.5, rel=1e-5) and v.limit == 12.0
    assert "highest speed_max that passes is 1.33" in v.message
    assert "move" in v.format() and "speed_max 1.5" in v.format()


def test_the_highest_passing_speed_max_passes(tmp_path):
    recs, _ = rate_records(tmp_path, 1.33, gliding())
    assert recs == []


def test_acceleration_scales_with_the_square_of_speed_max(tmp_path):
    # 3 m/s and 180 m/s^2 at 1x: 1.3x keeps the speed (3.9 m/s) but not the accel (304)
    recs, rep = rate_records(tmp_path, 1.3, zigzag())
    assert rep.rows[0].accel_peak.value == pytest.approx(180.0, rel=1e-4)
    (v,) = recs
    assert v.unit == "m/s²" and v.figure == pytest.approx(1.69 * 180.0, rel=1e-4)
    assert "highest speed_max that passes is 1.22" in v.message
    assert rate_records(tmp_path, 1.22, zigzag())[0] == []


def test_a_declared_impact_frame_is_exempt(tmp_path):
    # still, then off at 6 m/s from frame 5: one 180 m/s^2 kink there, 6 m/s after
    xs = np.maximum(np.arange(12) - 5, 0) * 0.2
    clip = clip_moving(xs, loop=False)
    recs, _ = rate_records(tmp_path, 1.5, clip, kind="oneshot")
    assert [v.unit for v in recs] == ["m/s²"] and recs[0].frame == 5
    ex = {"move": MO.Exemptions(impact={5: "lands"})}
    recs, rep = rate_records(tmp_path, 1.5, clip, kind="oneshot", exemptions=ex)
    assert recs == [] and rep.rows[0].accel_peak.value < 1.0


def test_a_clip_over_the_limit_at_1x_asks_speed_max_1(tmp_path):
    recs, _ = rate_records(tmp_path, 1.2, gliding(0.45))      # 13.5 m/s at 1x: check 9's
    assert recs and "passes is 1.00" in recs[0].message
    assert rate_records(tmp_path, 1.0, gliding(0.45))[0] == []


def test_a_user_library_is_linted_by_the_lint_command(tmp_path, capsys):
    from sequencer.cli import main
    (tmp_path / "library.toml").write_text(manifest(1.5))
    (tmp_path / "lint_bands.toml").write_text('[move]\nnone = true\n')
    d = tmp_path / "clips" / "built"
    d.mkdir(parents=True)
    save_clip(gliding(), d / "move.npz")
    with pytest.raises(SystemExit) as e:
        main(["lint", "--library", str(tmp_path)])
    assert e.value.code == 1
    out = capsys.readouterr().out
    assert "speed_max" in out and "1.33" in out


def test_the_builtin_library_passes_check_11():
    built = Path(__file__).resolve().parent.parent / "assets" / "clips" / "built"
    if not built.is_dir() or not any(built.glob("*.npz")):
        pytest.skip("no built clips yet (run `make clips`)")
    lib = load_library()
    rep = L.lint_library(lib, L.load_available_clips(lib), SK)
    bad = [v.format() for v in rep.violations if v.check == "speed_max"]
    assert not bad, "\n".join(bad)
    for s in lib.states.values():
        assert s.speed_min <= s.speed_default <= s.speed_max
