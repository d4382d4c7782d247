"""Bake: frame accuracy, root motion accumulation, alignment at boundaries, ramps, crossfades,
determinism of the timeline file."""
from __future__ import annotations

import hashlib
import os
import stat

import numpy as np
import pytest

from sequencer.core import quat as Q
from sequencer.bake.baker import bake, rate_profile, segment_clip_frames
from sequencer.core.clip import Clip
from sequencer.core.errors import AssetError
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.plan import Plan, Segment
from sequencer.core.skeleton import load_skeleton
from sequencer.core.timeline import load_timeline, save_timeline

SK = load_skeleton()
J = SK.num_joints
H = 1.0  # root height of the fixtures: high enough that the leaning body clears the floor


def lean_pose(n: int, lean_deg: float = 50.0) -> np.ndarray:
    r = Q.identity((n, J))
    r[:, 0] = Q.from_axis_angle([1, 0, 0], np.radians(lean_deg))
    return r


def walk_loop(frames=10, step=0.05, yaw_deg=90.0) -> Clip:
    """A loop that walks `step` m per frame along +Z and turns yaw_deg per cycle."""
    tr = np.zeros((frames, 3))
    tr[:, 1] = H
    tr[:, 2] = np.arange(frames) * step
    return Clip("walk", lean_pose(frames), tr, fps=30, loop=True, cycle_yaw_deg=yaw_deg,
                cycle_translation=np.array([0, 0, frames * step]), exit_frames=(0,))


def still_oneshot(frames=6, x=3.0) -> Clip:
    tr = np.tile([x, H, 0.0], (frames + 1, 1))
    return Clip("still", lean_pose(frames + 1), tr, fps=30, loop=False)


def seg(s0, s1, clip, c0, c1, rate=1.0, **kw):
    d = dict(start_frame=s0, end_frame=s1, clip=clip, clip_start=float(c0), clip_end=float(c1),
             play_rate=rate, state=clip, kind="move", cause="request", limit=None, request=0,
             reason="")
    d.update(kw)
    return Segment(**d)


def plan(frames, *segments, fps=30) -> Plan:
    return Plan(fps=fps, frames=frames, segments=tuple(segments))


def test_rate_profile_constant_and_ramp_land_exactly_on_their_ends():
    np.testing.assert_allclose(rate_profile(4, 1.0), [0, 0.25, 0.5, 0.75, 1.0])
    g = rate_profile(10, [1.0, 3.0])
    assert g[0] == 0 and g[-1] == pytest.approx(1.0)
    assert np.all(np.diff(np.diff(g)) > 0)  # accelerating


def test_segment_frames_map_to_clip_frames():
    u = segment_clip_frames(seg(0, 4, "x", 2.0, 6.0))
    np.testing.assert_allclose(u, [2, 3, 4, 5, 6])


def test_frame_k_shows_clip_time_k_over_fps():
    clip = walk_loop()
    pl = plan(20, seg(0, 20, "walk", 0.0, 20.0))
    tl = bake(pl, {"walk": clip}, SK)
    assert tl.num_frames == 20
    # frame 5: 5 frames in, 0.25 m along +Z
    np.testing.assert_allclose(tl.root_translation[5], [0, H, 0.25], atol=1e-6)


def test_loop_accumulates_its_cycle_delta():
    clip = walk_loop(frames=10, step=0.05, yaw_deg=90.0)
    pl = plan(21, seg(0, 21, "walk", 0.0, 21.0))
    tl = bake(pl, {"walk": clip}, SK)
    # one cycle later (frame 10): at z=0.5, turned 90 degrees
    np.testing.assert_allclose(tl.root_translation[10], [0, H, 0.5], atol=1e-6)
    assert np.degrees(Q.yaw_angle(tl.rotations[10, 0].astype(float))) == pytest.approx(90, abs=1e-3)
    # two cycles: second 0.5 m goes along +X
    np.testing.assert_allclose(tl.root_translation[20], [0.5, H, 0.5], atol=1e-6)


def test_next_segment_is_aligned_to_where_the_previous_one_ends():
    walk, still = walk_loop(yaw_deg=0.0), still_oneshot(x=3.0)
    pl = plan(16, seg(0, 10, "walk", 0.0, 10.0),
                                                  seg(10, 16, "still", 0.0, 6.0))
    tl = bake(pl, {"walk": walk, "still": still}, SK)
    # the walk reaches z = 0.5 at its clip_end; the still clip (authored at x=3) is moved there
    np.testing.assert_allclose(tl.root_translation[10], [0, H, 0.5], atol=1e-6)
    # no jump at the boundary beyond the walk's own per-frame motion
    jump = np.linalg.norm(tl.positions[10] - tl.positions[9], axis=-1).max()
    assert jump <= 0.05 + 1e-5


def test_alignment_never_changes_height():
    walk = walk_loop(yaw_deg=0.0)
    high = still_oneshot()
    high = Clip("high", high.rotations, np.asarray(high.root_translation) + [0, 0.3, 0], fps=30)
    pl = plan(14, seg(0, 10, "walk", 0, 10), seg(10, 14, "high", 0, 4))
    tl = bake(pl, {"walk": walk, "high": high}, SK)
    assert tl.root_translation[12, 1] == pytest.approx(H + 0.3)


def test_crossfade_starts_from_previous_pose():
    walk = walk_loop(yaw_deg=0.0)
    other_rot = Q.identity((7, J))
    other_rot[:, 0] = Q.from_axis_angle([1, 0, 0], np.radians(50))
    other_rot[:, SK.index("knee_l")] = Q.from_axis_angle([1, 0, 0], np.radians(90))
    other = Clip("bend", other_rot, np.tile([0, H, 0], (7, 1)), fps=30)
    pl = plan(16, seg(0, 10, "walk", 0, 10),
                                                  seg(10, 16, "bend", 0, 6, crossfade_frames=4))
    tl = bake(pl, {"walk": walk, "bend": other}, SK)
    knee = SK.index("knee_l")
    angles = [float(Q.to_axis_angle(tl.rotations[k, knee].astype(float))[1]) for k in range(10, 16)]
    assert angles[0] < np.radians(30)          # still mostly the walk pose
    assert np.all(np.diff(angles[:5]) > 0)      # rising through the 4 fade frames
    assert angles[-1] == pytest.approx(np.radians(90), abs=1e-4)  # fully the new clip after the fade


def test_crossfade_carries_the_previous_motion_on():
    """During a fade the outgoing clip keeps playing, so the root does not stop dead."""
    walk = walk_loop(yaw_deg=0.0, step=0.05)
    still = still_oneshot()
    pl = plan(16, seg(0, 10, "walk", 0, 10),
                                                  seg(10, 16, "still", 0, 6, crossfade_frames=4))
    tl = bake(pl, {"walk": walk, "still": still}, SK)
    steps = np.linalg.norm(np.diff(tl.root_translation[8:13], axis=0), axis=-1)
    assert steps[0] == pytest.approx(0.05, abs=1e-5)        # walking up to the boundary
    assert steps[1] == pytest.approx(0.05, abs=0.01)        # still moving into the fade
    assert np.all(np.diff(steps[1:]) < 0)                   # then slowing to a stop


def test_crossfade_never_pushes_the_body_through_the_floor():
    walk = walk_loop(yaw_deg=0.0)
    low = still_oneshot()
    low_rot = Q.identity((7, J))
    low_rot[:, 0] = Q.from_axis_angle([1, 0, 0], np.radians(-100))  # lying back
    low = Clip("low", low_rot, np.tile([0, 0.12, 0], (7, 1)), fps=30)
    pl = plan(16, seg(0, 10, "walk", 0, 10),
                                                  seg(10, 16, "low", 0, 6, crossfade_frames=5))
    tl = bake(pl, {"walk": walk, "low": low}, SK)
    surface = tl.positions[10:15, :, 1] - SK.radius[None, :]
    assert surface.min() >= -1e-5


def test_held_pose_segment_stays_still():
    still = still_oneshot()
    pl = plan(8, seg(0, 8, "still", 3.0, 3.0))
    tl = bake(pl, {"still": still}, SK)
    assert np.ptp(tl.positions, axis=0).max() == 0


def test_segments_with_a_gap_are_rejected():
    still = still_oneshot()
    pl = plan(8, seg(0, 3, "still", 0, 3), seg(4, 8, "still", 0, 4))
    with pytest.raises(AssetError, match="should start at 3"):
        bake(pl, {"still": still}, SK)


def test_unknown_clip_is_an_asset_error():
    pl = plan(3, seg(0, 3, "nope", 0, 3))
    with pytest.raises(AssetError, match="nope"):
        bake(pl, {}, SK)


def test_positions_are_forward_kinematics_of_the_rotations():
    tl = bake(plan(12, seg(0, 12, "walk", 0, 12)), {"walk": walk_loop()}, SK)
    pos, _ = forward_kinematics(SK, tl.rotations, tl.root_translation)
    np.testing.assert_allclose(tl.positions, pos, atol=1e-5)
    assert not tl.rotations.flags.writeable


def test_same_plan_gives_a_byte_identical_timeline_file(tmp_path):
    pl = plan(16, seg(0, 10, "walk", 0, 10), seg(10, 16, "still", 0, 6))
    clips = {"walk": walk_loop(), "still": still_oneshot()}
    digests = []
    for i in range(2):
        p = tmp_path / f"t{i}.npz"
        save_timeline(bake(pl, clips, SK), p)
        digests.append(hashlib.sha256(p.read_bytes()).hexdigest())
    assert digests[0] == digests[1]
    tl = load_timeline(tmp_path / "t0.npz")
    assert tl.num_frames == 16 and tl.plan == pl
    with np.load(tmp_path / "t0.npz", allow_pickle=False) as z:
        assert {"fps", "joint_names", "parents", "offsets", "rotations", "root_translation",
                "positions", "segment", "plan"} <= set(z.files)
        assert z["rotations"].dtype == np.float32 and z["rotations"].shape == (16, J, 4)


# ----------------------------------------------------------------- checks on every bake
from sequencer.checks.timeline import check_timeline  # noqa: E402
from sequencer.core.timeline import Timeline  # noqa: E402


def _tl(pos, rot=None, segment=None):
    F = pos.shape[0]
    rot = Q.identity((F, J)) if rot is None else rot
    segment = np.zeros(F, np.int32) if segment is None else segment
    return Timeline(30, SK, rot.astype(np.float32), pos[:, 0].astype(np.float32),
                    pos.astype(np.float32), segment, plan(F, seg(0, F, "x", 0, F)))


def _standing(F):
    pos, _ = forward_kinematics(SK, Q.identity((F, J)), np.tile([0, 0.95, 0], (F, 1)))
    return pos


def test_check_clean_timeline_has_no_issues():
    assert check_timeline(_tl(_standing(10))) == []


def test_check_flags_a_jump_at_a_segment_boundary():
    pos = _standing(10)
    pos[5:, :, 0] += 0.10  # 10 cm teleport at the boundary
    seg = np.array([0] * 5 + [1] * 5, np.int32)
    issues = check_timeline(_tl(pos, segment=seg))
    cont = [i for i in issues if i.check == "continuity"]
    assert len(cont) == 1 and cont[0].frame == 5
    # the feet slide 10 cm in that frame: the skating check sees it too (any segment)
    assert {i.check for i in issues} == {"continuity", "skate"}


def test_check_ignores_the_same_jump_inside_a_segment():
    pos = _standing(10)
    pos[5:, :, 0] += 0.10
    assert [i for i in check_timeline(_tl(pos)) if i.check == "continuity"] == []


def test_check_flags_floor_penetration_with_body_radius():
    pos = _standing(4)
    pos[2, :, 1] -= 0.06  # feet 6 cm down: beyond radius + 2 cm
    issues = check_timeline(_tl(pos))
    assert {i.check for i in issues} == {"floor"} and all(i.frame == 2 for i in issues)


def test_check_flags_nan_and_non_unit_quaternions():
    pos = _standing(3)
    rot = Q.identity((3, J))
    rot[1, 4] *= 1.1
    assert [i.check for i in check_timeline(_tl(pos, rot))] == ["unit"]
    pos[2, 3, 0] = np.nan
    assert [i.check for i in check_timeline(_tl(pos, rot))] == ["nan"]


# ----------------------------------------------------------------- the typed plan on disk
from pathlib import Path  # noqa: E402

GOLDEN = Path(__file__).resolve().parent / "golden"
V1 = GOLDEN / "timeline_v1.npz"   # baked by the code before Timeline.plan became a Plan


def test_a_timeline_baked_before_the_typed_plan_loads_and_saves_byte_identically(tmp_path):
    tl = load_timeline(V1)
    assert isinstance(tl.plan, Plan)
    assert [s.kind for s in tl.plan.segments] == ["move", "bridge", "move"]
    assert tl.plan.segments[1].state == "toprock->windmill"
    assert tl.plan.title == "Old format" and tl.plan.frames == tl.num_frames == 90
    save_timeline(tl, tmp_path / "again.npz")
    assert (tmp_path / "again.npz").read_bytes() == V1.read_bytes()


def test_the_old_timeline_has_the_plan_its_score_resolves_to_today():
    """timeline_v1.npz was baked before the layout change (issue 14). Its plan and segment
    table are still what its score gives today. Its poses are not: the clips were
    re-authored on purpose afterwards (issue 15: IK continuity, footskate cleanup, new
    keys), so only the format and the plan are pinned here, not the positions."""
    from sequencer.pipeline import library_for, plan_for, score_for, timeline_for_plan
    library = library_for()
    pl = plan_for(score_for(GOLDEN / "timeline_v1.txt", library), library)
    old = load_timeline(V1)
    # the camera's shots (Plan.shots, issue 21) came later: the old file has none
    from dataclasses import replace
    assert old.plan.shots == () and pl.shots
    assert replace(pl, shots=()) == old.plan
    tl = timeline_for_plan(pl, library)
    np.testing.assert_array_equal(tl.segment, old.segment)
    assert tl.positions.shape == old.positions.shape


def test_plan_json_round_trips_exactly():
    from sequencer.pipeline import library_for, plan_for, score_for
    library = library_for()
    pl = plan_for(score_for(GOLDEN / "score.txt", library), library)
    assert any(isinstance(s.play_rate, tuple) for s in pl.segments) or pl.fatigue
    assert Plan.from_json(pl.to_json()) == pl
    assert Plan.loads(pl.dumps()) == pl
    assert Plan.loads(pl.dumps(stored=True)) == pl
    assert Plan.loads(pl.dumps(stored=True)).dumps(stored=True) == pl.dumps(stored=True)


def test_a_timeline_whose_plan_is_not_a_plan_is_an_asset_error(tmp_path):
    with np.load(V1, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    for bad in ("not json", "[1, 2]", '{"fps": 30}'):
        arrays["plan"] = np.array(bad, dtype=np.str_)
        p = tmp_path / "bad.npz"
        np.savez(p, **arrays)
        with pytest.raises(AssetError, match="'plan'"):
            load_timeline(p)


def test_bake_takes_a_plan_not_its_json():
    with pytest.raises(TypeError, match="Plan"):
        bake({"fps": 30, "frames": 3, "segments": []}, {}, SK)


def test_timeline_and_plan_files_are_0644_under_umask_022(tmp_path):
    from sequencer.core.plan import save_plan
    old = os.umask(0o022)
    try:
        save_timeline(load_timeline(V1), tmp_path / "t.npz")
        save_plan(load_timeline(V1).plan, tmp_path / "p.json")
    finally:
        os.umask(old)
    for name in ("t.npz", "p.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json", "t.npz"]


def test_windmill_score_bakes_with_no_speed_or_acceleration_warning():
    # issue 15: the drop into the windmill shares a foot contact with the toprock; the
    # baker's pin used to ease it out so fast that the foot reached 13 m/s at frame 78
    # (the clip alone: 11.6); a pin that makes a step faster is not kept
    from sequencer.checks.timeline import check_timeline
    from sequencer.pipeline import (library_for, plan_for, score_for, timeline_exemptions,
                                    timeline_for_plan)
    library = library_for()
    pl = plan_for(score_for(Path(__file__).resolve().parent.parent / "scores" / "windmill.txt",
                            library), library)
    tl = timeline_for_plan(pl, library)
    issues = check_timeline(tl, exempt=timeline_exemptions(pl, library))
    assert not [i.message for i in issues if i.check in ("joint.speed", "joint.accel")]
