"""The director's camera: camera lines in the score, automatic direction, the plan's shots,
the camera track (cuts, eases, determinism), the in-frame check, and a tiny render.

The timelines are baked once per module from small scores; renders are 160x90.
"""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sequencer.checks.framing import framing
from sequencer.core.errors import ScoreError
from sequencer.core.plan import Plan
from sequencer.core.shots import SHOT_KINDS, Shot
from sequencer.score import parse_score

ROOT = Path(__file__).resolve().parent.parent
ASPECT = 16 / 9

EVERY_SHOT = """\
title "Every shot"
tempo 120
end 0:20
0:00   toprock
0:00   camera wide
0:01.5 camera front cut
0:03   windmill for 4s
0:03   camera orbit ease 1s
0:05   camera top
0:06   camera side ease 0.5s
0:07.5 camera low on contact
0:09   footwork for 2s
0:09   camera close on head ease 1s
0:11   freeze
0:11.5 camera follow on palm_l cut
0:14   camera auto
0:15   toprock
"""


def _write(tmp_path_factory, name: str, text: str) -> Path:
    p = tmp_path_factory.mktemp("scores") / name
    p.write_text(text, encoding="utf-8")
    return p


@pytest.fixture(scope="module")
def every_shot(tmp_path_factory):
    from sequencer.pipeline import timeline_for_score
    return timeline_for_score(_write(tmp_path_factory, "every_shot.txt", EVERY_SHOT))


@pytest.fixture(scope="module")
def library():
    from sequencer.pipeline import library_for
    return library_for()


def _track(tl, aspect=ASPECT):
    from sequencer.render.camera_track import camera_for
    return camera_for("score", tl, aspect)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "sequencer.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


# ------------------------------------------------------------------ the score

def test_camera_lines_parse_into_the_score_and_round_trip():
    from sequencer.score.model import Score
    sc = parse_score(EVERY_SHOT)
    got = [(c.time_s, c.shot, c.target, c.transition, c.ease_s) for c in sc.camera]
    assert got[:3] == [(0.0, "wide", "body", "cut", 0.0), (1.5, "front", "body", "cut", 0.0),
                       (3.0, "orbit", "body", "ease", 1.0)]
    assert ("close", "head", "ease", 1.0) in [g[1:] for g in got]
    assert ("low", "contact") in [g[1:3] for g in got] and got[-1][1] == "auto"
    assert {g[1] for g in got} == set(SHOT_KINDS) | {"auto"}
    assert [r.move for r in sc.requests] == ["toprock", "windmill", "footwork", "freeze", "toprock"]
    assert [r.index for r in sc.requests] == [0, 1, 2, 3, 4]       # camera lines are not requests
    assert Score.from_json(sc.to_json()) == sc


def test_bars_beats_and_relative_times_in_camera_lines():
    sc = parse_score("tempo 120\n0:00 toprock\n0:03 windmill\n+1s camera orbit ease 2 beats\n"
                     "bar 4 camera wide\n+2s toprock\n")
    assert [(c.time_s, c.ease_s) for c in sc.camera] == [(4.0, 1.0), (6.0, 0.0)]
    assert sc.requests[-1].time_s == 5.0      # relative to the windmill: camera lines skip


@pytest.mark.parametrize("line, col, needle", [
    ("0:01 camera clos", 13, "unknown camera shot 'clos' (did you mean 'close'?)"),
    ("0:01 camera close on hed", 22, "unknown camera target 'hed' (did you mean 'head'?)"),
    ("0:01 camera close on", 21, "'on' needs a target"),
    ("0:01 camera", 12, "'camera' needs a shot"),
    ("0:01 camera wide ease", 22, "'ease' needs a length"),
    ("0:01 camera wide ease 0s", 23, "'ease' needs a length above zero"),
    ("0:01 camera wide cut ease 1s", 22, "a shot has one target and one transition"),
    ("0:01 camera auto on head", 18, "'camera auto' chooses its own shots"),
    ("0:01 camera wide zoom", 18, "unexpected 'zoom'"),
    ("camera wide", 1, "the camera line has no time"),
    ("0:50 camera wide", 1, "past the score's end"),
])
def test_bad_camera_lines_are_located_errors(line, col, needle):
    with pytest.raises(ScoreError) as e:
        parse_score(f"end 0:40\n0:00 toprock\n{line}\n", "s.txt")
    errs = [d for d in e.value.diagnostics if d.severity == "error"]
    assert len(errs) == 1, [d.message for d in errs]
    assert errs[0].line == 3 and errs[0].col == col and needle in errs[0].message, errs[0]


def test_only_camera_lines_is_not_a_score():
    with pytest.raises(ScoreError, match="no requests"):
        parse_score("0:00 camera wide\n")


def test_a_bad_camera_line_exits_2_with_file_line_and_column(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("0:00 toprock\n0:02 camera close on elbow\n", encoding="utf-8")
    r = _cli("check", p, "--no-bake")
    assert r.returncode == 2
    assert f"{p}:2:22: error: unknown camera target 'elbow'" in r.stderr + r.stdout
    assert "Traceback" not in r.stderr


# ------------------------------------------------------------------ the director

def test_move_classes_come_from_the_library_data_not_the_names():
    from sequencer.fsm.direct import move_class
    from sequencer.library.manifest import State
    s = lambda **kw: State(**{"name": "x", "kind": "loop", "clip": "x", "frames": 30,  # noqa: E731
                              "exit_frames": (0,), **kw})
    assert move_class(s()) == "standing"
    assert move_class(s(posture="floor")) == "power"                       # a backspin, a 1990
    assert move_class(s(posture="floor", group="footwork")) == "footwork"  # a three-step
    assert move_class(s(posture="floor", group="freeze", kind="oneshot")) == "freeze"
    assert move_class(s(posture="floor", kind="oneshot", hold_frame=10)) == "freeze"
    assert move_class(s(kind="oneshot", from_any=True)) is None            # bail: keep the shot


def test_auto_direction_wide_low_close_on_the_lock_orbit(library):
    from sequencer.pipeline import plan_for, score_for
    sc = score_for(ROOT / "scores" / "freeze_chair.txt", library)
    plan = plan_for(sc, library)
    shots = [(s.shot, s.source) for s in plan.shots]
    assert shots == [("wide", "auto"), ("low", "auto"), ("close", "auto"), ("wide", "auto")]
    close = plan.shots[2]
    hold = [g for g in plan.segments if g.state == "freeze.chair"
            and g.clip_start == g.clip_end == library.states["freeze.chair"].hold_frame]
    assert close.frame == hold[0].start_frame           # the close-up cuts on the lock
    # tempo 120: every other cut is on a bar line (a bar is 60 frames)
    assert [s.frame % 60 for s in plan.shots if s is not close] == [0, 0, 0]
    sc = score_for(ROOT / "scores" / "windmill.txt", library)   # no tempo: at the move
    plan = plan_for(sc, library)
    orbit = [s for s in plan.shots if s.shot == "orbit"]
    first = next(g for g in plan.segments if g.state == "windmill")
    assert orbit and orbit[0].frame == first.start_frame


def test_score_shots_replace_auto_until_camera_auto(every_shot):
    shots = every_shot.plan.shots
    assert [s.source for s in shots[:8]] == ["score"] * 8
    auto_line = [s for s in shots if s.source == "auto"]
    assert auto_line and auto_line[0].line == 16 and auto_line[0].frame == 14 * 30
    eases = {s.label: s.ease_frames for s in shots if s.transition == "ease"}
    assert eases == {"orbit": 30, "side": 15, "close on head": 30}


def test_shots_in_the_plan_json_and_check(tmp_path_factory, every_shot):
    plan = every_shot.plan
    assert Plan.loads(plan.dumps()) == plan and Plan.loads(plan.dumps(stored=True)) == plan
    p = _write(tmp_path_factory, "every.txt", EVERY_SHOT)
    r = _cli("check", p, "--no-bake", "--json")
    assert r.returncode == 0, r.stderr
    cam = json.loads(r.stdout)["camera"]
    assert cam[2] == {"frame": 90, "shot": "orbit", "target": "body", "transition": "ease",
                      "ease_frames": 30, "source": "score", "line": 8, "reason": "camera line 8"}
    r = _cli("check", p, "--no-bake")
    assert "close on head" in r.stdout and "ease 1.00 s" in r.stdout


# ------------------------------------------------------------------ the track

def test_every_shot_keeps_the_whole_dancer_in_frame(every_shot):
    cam = _track(every_shot)
    tl = every_shot
    for aspect in (ASPECT, 1.0, 9 / 16):
        c = _track(tl, aspect)
        rep = framing(tl.positions, tl.skeleton.radius, c.poses, c.yfov, aspect)
        assert rep.ok, rep.describe(tl.skeleton.names)
    assert set(cam.labels) >= {"wide", "front", "orbit", "top", "side", "low on contact",
                               "close on head", "follow on palm_l"}


@pytest.mark.parametrize("name", ["freeze_chair", "windmill"])
def test_automatic_direction_keeps_the_whole_dancer_in_frame(name):
    from sequencer.pipeline import timeline_for_score
    from sequencer.render.camera_track import timeline_framing
    tl = timeline_for_score(ROOT / "scores" / f"{name}.txt")
    assert len(tl.plan.shots) >= 3
    rep = timeline_framing(tl)
    assert rep.ok, rep.describe(tl.skeleton.names)


def test_the_in_frame_check_fails_a_camera_too_close(every_shot):
    tl, cam = every_shot, _track(every_shot)
    close = cam.poses.copy()
    close[:, :3, 3] = cam.target + 0.4 * (cam.poses[:, :3, 3] - cam.target)
    rep = framing(tl.positions, tl.skeleton.radius, close, cam.yfov, ASPECT)
    assert not rep.ok and len(rep.bad) > tl.num_frames // 2
    assert "clip the dancer" in rep.describe(tl.skeleton.names)


def _steps(poses):
    eye = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    rot = np.einsum("fij,fij->f", poses[1:, :3, :3], poses[:-1, :3, :3])
    turn = np.degrees(np.arccos(np.clip((rot - 1) / 2, -1, 1)))
    return eye, turn       # step k: frame k -> k + 1


def test_a_cut_changes_the_camera_on_its_frame_and_an_ease_moves_smoothly(every_shot):
    cam = _track(every_shot)
    eye, turn = _steps(cam.poses)
    shots = every_shot.plan.shots
    calm = np.ones(len(eye), bool)
    for s in shots[1:]:
        calm[max(0, s.frame - 1):s.frame + s.ease_frames + 1] = False
    typical = max(np.percentile(eye[calm], 99), 0.02)
    for s in shots[1:]:
        k = s.frame - 1                       # the step into the shot's first frame
        if s.transition == "cut":
            assert eye[k] > 5 * typical or turn[k] > 10, (s.label, eye[k], turn[k])
            assert eye[k - 1] < 3 * typical and eye[k + 1] < 3 * typical, s.label
        else:   # a smoothstep: no jump in, none out, at most 1.5x its mean speed between
            E = s.ease_frames
            span = slice(k, s.frame + E)
            for step in (eye, turn):
                mean = step[span].sum() / E
                assert step[k] < 0.2 * mean + 3 * (typical if step is eye else 1.0), s.label
                assert step[span].max() < 1.7 * mean + typical, (s.label, step[span].max(), mean)
                assert np.abs(np.diff(step[span])).max() < 7 * mean / E + typical, s.label
    # the ease arrives: after it, the camera is the new shot's own
    orbit = next(s for s in shots if s.shot == "orbit")
    assert cam.shot[orbit.frame] == shots.index(orbit)


def test_the_track_is_deterministic(every_shot):
    a, b = _track(every_shot), _track(every_shot)
    assert a.poses.tobytes() == b.poses.tobytes() and a.labels == b.labels


def test_without_shots_the_render_camera_is_the_old_follow_camera():
    from synthetic import synthetic_timeline
    from sequencer.render.camera import camera_path
    tl = synthetic_timeline(24, fps=24)
    assert not tl.plan.shots
    np.testing.assert_array_equal(_track(tl).poses, camera_path("follow", tl.positions, 24,
                                                                ASPECT).poses)


def test_hud_names_the_shot_and_blender_gets_shot_markers_and_the_same_keys(every_shot):
    from sequencer.render.blender import build_job
    from sequencer.render.hud import Overlay
    cam = _track(every_shot)
    ov = Overlay(every_shot, (160, 90), True, camera=cam)
    assert ov.lines(9 * 30 + 40)[-1] == "camera: close on head"
    job, arrays = build_job(every_shot, mode="blend", size=(160, 90))
    marks = [m for m in job["markers"] if m[1].startswith("camera: ")]
    assert marks[:3] == [(0, "camera: wide"), (45, "camera: front"), (90, "camera: orbit")]
    np.testing.assert_array_equal(arrays["cam_poses"], _track(every_shot, 160 / 90).poses)


# ------------------------------------------------------------------ a tiny render

@pytest.mark.render
def test_rendered_shots_change_at_the_cuts_and_never_touch_the_frame_edge(every_shot, tmp_path):
    from sequencer.render import RenderOptions
    from sequencer.render.loop import TimelineFrames
    shots = every_shot.plan.shots
    cut = next(s for s in shots if s.shot == "top")
    ks = [cut.frame - 2, cut.frame - 1, cut.frame, cut.frame + 1] + \
         [s.frame + 10 for s in shots if s.frame + 10 < every_shot.num_frames]
    opts = RenderOptions(out=tmp_path / "x.png", format="png", size=(160, 90), msaa=0,
                         shadows=False)
    with TimelineFrames(every_shot, opts) as fr:
        rgb = {k: fr.finish(k, p).astype(np.int16) for k, p in fr.render(ks[:4])}
        fr.scene._colour_nodes = [fr.scene.dancer_node]     # the dancer alone: its coverage
        alpha = {k: p["rgba"][..., 3] for k, p in fr.render(ks)}
    for k, a in alpha.items():
        assert a.max() == 255, k                                      # the dancer is there
        edge = np.concatenate([a[0], a[-1], a[:, 0], a[:, -1]])
        assert edge.max() == 0, f"frame {k}: the dancer touches the frame's edge"
    diff = lambda i, j: np.abs(rgb[i] - rgb[j]).mean()      # noqa: E731
    f = cut.frame                                            # the picture changes at the cut
    assert diff(f - 1, f) > 4 * max(diff(f - 2, f - 1), diff(f, f + 1), 1.0)


@pytest.mark.bpy
def test_the_blend_has_the_shots_as_markers_and_the_track_as_camera_keys(every_shot, tmp_path):
    pytest.importorskip("bpy")
    import textwrap
    from sequencer.render.blender import export_blend
    out = tmp_path / "shots.blend"
    export_blend(every_shot, out, size=(160, 90))
    frames = [0, 100, 300]
    script = textwrap.dedent("""
        import json, sys
        import bpy
        bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
        sc = bpy.context.scene
        out = {"markers": sorted([m.frame, m.name] for m in sc.timeline_markers
                                 if m.name.startswith("camera: ")), "eye": []}
        for f in json.loads(sys.argv[2]):
            sc.frame_set(f)
            out["eye"].append(list(sc.camera.matrix_world.translation))
        print("RESULT " + json.dumps(out))
    """)
    r = subprocess.run([sys.executable, "-c", script, str(out), json.dumps(frames)],
                       capture_output=True, text=True, timeout=180)
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("RESULT ")]
    assert r.returncode == 0 and line, r.stdout[-2000:] + r.stderr[-2000:]
    got = json.loads(line[0][len("RESULT "):])
    cam = _track(every_shot, 160 / 90)
    starts = [0] + [int(k) for k in np.flatnonzero(np.diff(cam.shot)) + 1]
    assert got["markers"] == [[k, f"camera: {cam.labels[cam.shot[k]]}"] for k in starts]
    axis = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)  # blender = AXIS y-up
    np.testing.assert_allclose(np.asarray(got["eye"]) @ axis, cam.poses[frames, :3, 3], atol=1e-4)


def test_a_saved_timeline_keeps_its_shots(every_shot, tmp_path):
    from sequencer.core.timeline import load_timeline, save_timeline
    save_timeline(every_shot, tmp_path / "t.npz")
    back = load_timeline(tmp_path / "t.npz")
    assert back.plan.shots == every_shot.plan.shots
    np.testing.assert_array_equal(_track(back).poses, _track(every_shot).poses)


def test_a_plan_shot_on_a_joint_the_skeleton_lacks_is_a_render_error(every_shot):
    from dataclasses import replace
    from sequencer.core.errors import RenderError
    shots = (Shot(0, "wide"), Shot(30, "close", "elbow"), Shot(60, "side", "head", "ease", 20))
    with pytest.raises(RenderError, match="no joint 'elbow'"):
        _track(replace(every_shot, plan=replace(every_shot.plan, shots=shots)))
    shots = (shots[0], shots[1], Shot(30, "top"), shots[2])            # two at frame 30: the last
    cam = _track(replace(every_shot, plan=replace(every_shot.plan, shots=shots)))
    assert cam.labels == ("wide", "top", "side on head")


def test_a_long_passage_cuts_between_two_framings_every_four_bars(library):
    from sequencer.fsm import resolve
    sc = parse_score("tempo 120\nend 0:24\n0:00 toprock\n", "<s>", library.requestable_names,
                     library.group_defaults, one_shots=library.one_shots)
    shots = resolve(sc, library).shots
    bar = 60                                                   # frames at 120 bpm, 30 fps
    assert [s.shot for s in shots] == ["wide", "front", "wide"]
    assert [s.frame for s in shots] == [0, 4 * bar, 8 * bar]    # none in the last 2 bars
