"""Golden-image and golden-timeline regression tests.

The fixed score tests/golden/score.txt is baked and compared with
tests/golden/timeline.npz (every frame, within 1e-5), and rendered at 320x180 at chosen
frames (tests/golden/frames.json: one per move, a bridge, the drill-fatigue rest and the
over-speed bail) compared with tests/golden/frame_*.png under the tolerances of
tests/golden_compare.py. On failure the expected, actual and an 8x difference image go
to tests/_failures/golden/, which the message names.

Regenerate only on purpose: `pytest tests/test_golden.py --update-goldens` (or
SEQUENCER_UPDATE_GOLDENS=1, or `make goldens`), and say in the commit why the look changed.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from golden_compare import compare, load_rgb, profile, write_failure

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "golden"
FAILURES = HERE / "_failures" / "golden"
SCORE = GOLDEN / "score.txt"
SIZE = (320, 180)

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def timeline():
    from sequencer.pipeline import timeline_for_score
    return timeline_for_score(SCORE)


def choose_frames(plan) -> dict[str, int]:
    """name -> frame: the middle of the first segment of every move, of the first bridge,
    of the first fatigue rest and of the over-speed bail; the middle of the score's first
    eased camera shot and the first frame of its first cut."""
    out: dict[str, int] = {}
    for s in plan.segments:
        mid = (s.start_frame + s.end_frame) // 2
        if s.kind == "bridge":
            out.setdefault("bridge", mid)
        elif s.limit and s.state == "headspin.tick":
            out.setdefault("fatigue_rest", mid)
        else:
            out.setdefault(s.state, mid)
    for sh in getattr(plan, "shots", ()):          # the score's own camera lines
        if sh.source == "score" and sh.transition == "ease":
            out.setdefault("camera_ease", sh.frame + sh.ease_frames // 2)
        elif sh.source == "score":
            out.setdefault("camera_cut", sh.frame)
    return out


def render_frames(tl, frames: dict[str, int], **kw) -> dict[str, np.ndarray]:
    import tempfile
    from sequencer.render import RenderOptions, render
    out = {}
    with tempfile.TemporaryDirectory() as d:
        for name, k in frames.items():
            pat = Path(d) / f"{name}.####.png"
            render(tl, RenderOptions(out=pat, format="png", size=SIZE, frames=(k, k + 1), hud=False,
                                     progress=False, **kw))
            out[name] = load_rgb(Path(d) / f"{name}.{k:04d}.png")
    return out


def test_golden_timeline_matches_every_frame(timeline, update_goldens):
    path = GOLDEN / "timeline.npz"
    if update_goldens:
        np.savez_compressed(path, positions=timeline.positions, rotations=timeline.rotations,
                            segment=timeline.segment)
    with np.load(path, allow_pickle=False) as z:
        assert z["positions"].shape == timeline.positions.shape, "the plan's length changed"
        np.testing.assert_array_equal(z["segment"], timeline.segment)
        np.testing.assert_allclose(timeline.positions, z["positions"], atol=1e-5, rtol=0)
        # sign-insensitive: q and -q are the same rotation
        dots = np.abs(np.sum(timeline.rotations.astype(np.float64) * z["rotations"], axis=-1))
        assert np.all(dots > 1 - 1e-5)


def test_golden_frames_cover_every_move_a_bridge_fatigue_and_bail(timeline):
    chosen = choose_frames(timeline.plan)
    required = {"toprock", "footwork.sixstep", "windmill", "swipe", "headspin.tick", "headspin.glide",
                "headspin.drill", "flare", "freeze.chair", "bail", "recover", "bridge", "fatigue_rest",
                "camera_ease", "camera_cut"}
    assert required <= set(chosen), f"the golden score no longer reaches {required - set(chosen)}"


def test_golden_frames_match(timeline, update_goldens):
    frames = choose_frames(timeline.plan)
    images = render_frames(timeline, frames)
    if update_goldens:
        (GOLDEN / "frames.json").write_text(json.dumps(frames, indent=1, sort_keys=True) + "\n")
        for name, img in images.items():
            from PIL import Image
            Image.fromarray(img).save(GOLDEN / f"frame_{name}.png")
    stored = json.loads((GOLDEN / "frames.json").read_text())
    assert stored == frames, "the plan moved: the golden frames no longer show the same moments"
    tol = profile()
    bad = []
    if FAILURES.exists():
        shutil.rmtree(FAILURES)
    for name, img in images.items():
        exp = load_rgb(GOLDEN / f"frame_{name}.png")
        c = compare(exp, img, tol)
        if not c.ok:
            write_failure(FAILURES, name, exp, img)
            bad.append(f"{name} (frame {frames[name]}): {c.describe(tol)}")
    assert not bad, f"golden frames differ; see {FAILURES}:\n" + "\n".join(bad)


# ---------------------------------------------------------------- the comparison can fail
def _one(timeline, **kw):
    k = choose_frames(timeline.plan)["windmill"]
    return k, render_frames(timeline, {"windmill": k}, **kw)["windmill"]


def test_an_altered_frame_fails_the_comparison():
    exp = load_rgb(GOLDEN / "frame_windmill.png")
    alt = exp.copy()
    alt[60:100, 140:180] = 255 - alt[60:100, 140:180]  # a 40x40 patch: an arm in a new place
    assert compare(exp, exp).ok
    assert not compare(exp, alt).ok


def test_a_changed_camera_fails_the_golden(timeline):
    _, img = _one(timeline, camera="side")
    assert not compare(load_rgb(GOLDEN / "frame_windmill.png"), img).ok


def test_changed_lights_fail_the_golden(timeline, monkeypatch):
    import dataclasses
    from sequencer.render import scene_spec
    lights = tuple(dataclasses.replace(L, intensity=L.intensity * 0.6) if L.shadows else L
                   for L in scene_spec.STAGE.lights)
    dim = dataclasses.replace(scene_spec.STAGE, lights=lights)
    from sequencer.render import scene
    original = scene.DancerScene.__init__

    def dimmed(self, *a, **kw):
        kw["spec"] = dim
        original(self, *a, **kw)
    monkeypatch.setattr(scene.DancerScene, "__init__", dimmed)
    _, img = _one(timeline)
    assert not compare(load_rgb(GOLDEN / "frame_windmill.png"), img).ok


def test_a_changed_clip_fails_the_golden(timeline):
    """Bend one knee 25 degrees more in the whole windmill: the frame must fail."""
    from sequencer.core import quat as Q
    from sequencer.core.kinematics import forward_kinematics
    from sequencer.core.timeline import Timeline
    rot = timeline.rotations.astype(np.float64).copy()
    j = timeline.skeleton.index("knee_l")
    rot[:, j] = Q.multiply(rot[:, j], Q.from_axis_angle([1, 0, 0], np.radians(25)))
    pos, _ = forward_kinematics(timeline.skeleton, rot, timeline.root_translation)
    changed = Timeline(timeline.fps, timeline.skeleton, rot.astype(np.float32), timeline.root_translation,
                       pos.astype(np.float32), timeline.segment, timeline.plan)
    _, img = _one(changed)
    assert not compare(load_rgb(GOLDEN / "frame_windmill.png"), img).ok
