"""The stage reaches the horizon: no camera sees an edge of the stage against the backdrop.

The mat lies on a floor whose coverage fades to 0 with distance (scene_spec.floor_fade),
so wherever the stage meets the backdrop in a frame, the stage is (nearly) transparent
there and the composited colour does not jump. The old look (the mat's far edge, opaque,
against the gradient) fails ``test_no_camera_sees_an_edge_of_the_stage`` in every view
but the top one: its edge pixels are opaque and step by 108-154 levels.

Renders are small (192x108, no MSAA), one frame in the middle of every shot the showreel's
director cuts to (wide, low, orbit, top on crown, close, front) and of every fixed camera.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from score_cache import baked

REPO = Path(__file__).resolve().parent.parent
SHOWREEL = REPO / "scores" / "showreel.txt"
SIZE = (192, 108)
EDGE_ALPHA = 0.06        # the stage's coverage where it meets the backdrop, at most
EDGE_STEP = 8            # sRGB levels between a backdrop pixel and the stage pixel beside it


@pytest.fixture(scope="module")
def showreel():
    return baked(SHOWREEL)


def _shot_frames(cam) -> dict[str, int]:
    """label -> the middle frame of that shot's first run (every label once)."""
    shot = np.asarray(cam.shot)
    starts = [0] + [int(k) for k in np.flatnonzero(np.diff(shot)) + 1] + [len(shot)]
    out: dict[str, int] = {}
    for a, b in zip(starts[:-1], starts[1:]):
        out.setdefault(cam.labels[int(shot[a])], (a + b) // 2)
    return out


def _stage_edges(ids: np.ndarray):
    """(backdrop pixels, stage pixels): (N, 2) row/column indices of the 4-neighbour
    pairs where ID 0 (nothing) lies beside ID 1 (the stage)."""
    back, stage = [], []
    for d in ((1, 0), (0, 1)):
        h, w = ids.shape[0] - d[0], ids.shape[1] - d[1]
        a, b = ids[:h, :w], ids[d[0]:, d[1]:]
        for lo_is_back in (True, False):
            hit = np.argwhere((a == 0) & (b == 1) if lo_is_back else (a == 1) & (b == 0))
            moved = hit + np.array(d)
            back.append(hit if lo_is_back else moved)
            stage.append(moved if lo_is_back else hit)
    return np.concatenate(back), np.concatenate(stage)


def _frames(tl, camera: str, ks):
    from sequencer.render import RenderOptions
    from sequencer.render.loop import TimelineFrames
    opts = RenderOptions(out=Path("unused.png"), format="png", size=SIZE, camera=camera,
                         msaa=0, hud=False, progress=False).resolved(tl)
    with TimelineFrames(tl, opts) as tf:
        for k, payload in tf.render(ks, ids=True):
            yield k, payload["rgba"], payload["ids"], tf.finish(k, payload)


def _edge_faults(rgba, ids, rgb) -> tuple[int, str]:
    """(pairs looked at, '' or what is wrong at the stage's edge against the backdrop)."""
    back, stage = _stage_edges(ids)
    if not len(back):
        return 0, ""
    alpha = rgba[stage[:, 0], stage[:, 1], 3] / 255.0
    step = np.abs(rgb[back[:, 0], back[:, 1]].astype(int) - rgb[stage[:, 0], stage[:, 1]].astype(int)).max(axis=1)
    i = int(np.argmax(step))
    if alpha.max() > EDGE_ALPHA or step.max() > EDGE_STEP:
        return len(back), (f"stage alpha up to {alpha.max():.2f} (max {EDGE_ALPHA}) and a step of "
                           f"{int(step.max())} levels (max {EDGE_STEP}) at pixel {tuple(stage[i])}")
    return len(back), ""


def test_no_camera_sees_an_edge_of_the_stage(showreel):
    from sequencer.render.camera_track import camera_for
    tl = showreel
    director = _shot_frames(camera_for("score", tl, SIZE[0] / SIZE[1]))
    assert {"wide", "low", "orbit", "top on crown", "close", "front"} <= set(director)
    views = [("score", label, k) for label, k in director.items()]
    views += [(cam, cam, k) for cam in ("follow", "orbit", "front", "side")
              for k in (tl.num_frames // 4, 3 * tl.num_frames // 4)]
    bad, seen = [], {}
    for camera in dict.fromkeys(c for c, _, _ in views):
        mine = [(label, k) for c, label, k in views if c == camera]
        for (label, _), (k, rgba, ids, rgb) in zip(mine, _frames(tl, camera, [k for _, k in mine])):
            n, fault = _edge_faults(rgba, ids, rgb)
            seen[f"{camera}/{label}@{k}"] = n
            if fault:
                bad.append(f"{camera} camera, {label} (frame {k}): {fault}")
    assert not bad, "the stage shows an edge against the backdrop:\n" + "\n".join(bad)
    # not vacuous: the wide shots do see where the floor ends
    assert seen[f"score/wide@{director['wide']}"] > SIZE[0] // 2, seen


def test_the_floor_fades_before_any_camera_clips_it(showreel):
    """The floor ends (alpha 0) nearer than the far clip plane of every camera, at
    every frame: a clipped floor would show its cut as a line."""
    from sequencer.render.camera_track import camera_for
    from sequencer.render.scene_spec import STAGE, floor_fade, stage_bounds
    tl = showreel
    cx, cz, half = stage_bounds(np.asarray(tl.positions)[:, :, [0, 2]].reshape(-1, 2), STAGE)
    end = floor_fade(half, STAGE)[1]
    for camera in ("score", "follow", "orbit", "front", "side"):
        cam = camera_for(camera, tl, 16 / 9)
        eye = cam.poses[:, :3, 3]
        far = np.hypot(np.hypot(eye[:, 0] - cx, eye[:, 2] - cz) + end, eye[:, 1] + STAGE.thickness_m)
        assert far.max() < cam.zfar, (camera, float(far.max()), cam.zfar)


def test_the_floor_mesh_lies_under_the_mat_out_to_the_fade():
    from sequencer.render.scene_spec import STAGE, floor_fade, mat_corner_radius
    from sequencer.render.stage_mesh import floor_mesh
    cx, cz, half = 1.0, -2.0, 4.0
    m = floor_mesh(cx, cz, half, STAGE)
    v = np.asarray(m.vertices)
    r = np.hypot(v[:, 0] - cx, v[:, 2] - cz)
    start, end = floor_fade(half, STAGE)
    assert mat_corner_radius(half, STAGE) < start < end
    low = v[:, 1] <= -STAGE.thickness_m + 1e-9
    assert r[low].max() >= end and r[low].max() < end * 1.01     # the floor ends at the fade
    assert r[~low].max() <= mat_corner_radius(half, STAGE) + 1e-9  # the mat inside the start
    assert v[:, 1].max() < 0.01                                    # flat
    # the floor faces up (pyrender culls back faces): every face of the floor points +Y
    top = np.asarray(m.triangles_center)[:, 1] <= -STAGE.thickness_m + 1e-9
    floor_normals = np.asarray(m.face_normals)[top & (np.hypot(
        np.asarray(m.triangles_center)[:, 0] - cx, np.asarray(m.triangles_center)[:, 2] - cz) > start)]
    assert len(floor_normals) and np.all(floor_normals[:, 1] > 0.999)
    # the floor tiles the ring between the mat's outline and its rim, nothing under the mat
    from sequencer.render.stage_mesh import FLOOR_SIDES
    n, inner = FLOOR_SIDES, half + STAGE.border_m
    rim = end / np.cos(np.pi / n)
    ring = 0.5 * n * rim ** 2 * np.sin(2 * np.pi / n) - (2 * inner) ** 2
    up = top & (np.asarray(m.face_normals)[:, 1] > 0)       # not the mat's underside
    assert np.isclose(np.asarray(m.area_faces)[up].sum(), ring, rtol=1e-9)
    centres = np.asarray(m.triangles_center)[up]
    assert np.all(np.maximum(np.abs(centres[:, 0] - cx), np.abs(centres[:, 2] - cz)) > inner - 1e-9)


def test_the_fade_is_opaque_on_the_mat_and_gone_at_its_end():
    """Rendered: the mat's pixels are opaque, the floor's coverage falls with distance,
    and the floor's rim is transparent (the shader's fade, read back from the frame)."""
    from sequencer.render.scene import DancerScene, light_pose
    from sequencer.render.scene_spec import STAGE, floor_fade
    from sequencer.core.skeleton import load_skeleton
    sk = load_skeleton()
    half = 3.0
    start, end = floor_fade(half, STAGE)
    scene = DancerScene(sk.names, (0.0, 0.0, half), (96, 96), np.radians(60), 0.05, 200.0,
                        shadows=False, msaa=0)
    try:
        mats = np.repeat(np.eye(4)[None], len(sk.names), axis=0)
        mats[:, 1, 3] = -50.0                        # the dancer out of sight, under the floor
        # straight down from high above: the whole floor in view
        cam = light_pose(np.array([0.0, -1.0, 0.0]))
        cam[:3, 3] = [0.0, end * 1.9, 0.0]
        scene.set_pose(mats, cam)
        rgba, _ = scene.render()
    finally:
        scene.close()
    h, w = rgba.shape[:2]
    yy, xx = np.mgrid[:h, :w]
    # pixel -> floor distance from the centre (pinhole, 60 degrees, looking down)
    t = np.tan(np.radians(30)) * (end * 1.9 + STAGE.thickness_m)
    r = np.hypot((xx + 0.5 - w / 2) / (w / 2), (yy + 0.5 - h / 2) / (h / 2)) * t
    a = rgba[..., 3].astype(float) / 255
    assert a[r < half].min() == 1.0                              # the mat: opaque
    assert a[r > end * 1.02].max() == 0.0                        # beyond the floor: empty
    # between: smooth in 1 / distance, from 1 at the start to 0 at the end
    u = np.clip((end / r - 1) / (end / start - 1), 0, 1)
    want = u * u * (3 - 2 * u)
    floor = (r > start * 0.9) & (r < end)
    assert np.abs(a[floor] - want[floor]).max() < 0.03
    assert a[floor].min() < 0.05 and a[floor].max() > 0.95


@pytest.mark.parametrize("field, value, words", [
    ("floor_colour", "grey", "floor_colour"),
    ("bg_top", "#12345", "bg_top"),
    ("fade_end_m", 1.0, "beyond"),
    ("fade_start_m", -1.0, "fade_start_m"),
    ("grid_step_m", 0.0, "grid_step_m"),
    ("major_every", 0, "major_every"),
])
def test_a_bad_stage_spec_is_refused_naming_the_field(field, value, words):
    from sequencer.render.scene_spec import StageSpec
    with pytest.raises(ValueError, match=words):
        StageSpec(**{field: value})


@pytest.mark.bpy
def test_blender_floor_fades_into_the_film_as_pyrender_does(tmp_path):
    """Cycles: the stage material's fade (bpy_worker._fade_material) leaves no hard edge
    in the empty stage's alpha: coverage climbs from 0 above the horizon to 1 on the mat
    by small steps, where the old mat's edge against the empty film was a step of 1."""
    pytest.importorskip("bpy")
    OpenEXR = pytest.importorskip("OpenEXR")
    from test_blender import render_bpy, small_timeline
    paths = render_bpy(small_timeline(), tmp_path / "stage.exr", fmt="exr", size=(128, 72),
                       frames=(3, 4), samples=8, denoise=False, progress=False,
                       character=False).paths
    with OpenEXR.File(str(paths[0]), separate_channels=True) as f:
        a = np.array(f.parts[0].channels["ViewLayer.Combined.A"].pixels, dtype=np.float64)
    assert a[0].max() == 0.0 and a[-1].min() > 0.999           # film above, mat below
    step = np.abs(np.diff(a, axis=0)).max()
    assert step < 0.4, f"the stage's coverage jumps by {step:.2f} between two rows"


def test_the_exr_alpha_is_the_video_alpha(showreel):
    """The floor's coverage is the same in an EXR (float target, scene-linear) as in the
    8-bit frames (MP4/PNG): one alpha, whatever the format (premultiplied in both)."""
    from sequencer.render import RenderOptions
    from sequencer.render.camera_track import camera_for
    from sequencer.render.loop import TimelineFrames
    tl = showreel
    k = _shot_frames(camera_for("score", tl, SIZE[0] / SIZE[1]))["wide"]
    alpha = {}
    for fmt in ("png", "exr"):
        opts = RenderOptions(out=Path(f"unused.{fmt}"), format=fmt, size=SIZE, msaa=0,
                             hud=False, progress=False).resolved(tl)
        with TimelineFrames(tl, opts) as tf:
            (_, payload), = tf.render([k])
        a = payload["rgba"][..., 3]
        alpha[fmt] = a.astype(np.float64) / (255.0 if a.dtype == np.uint8 else 1.0)
        if fmt == "exr":
            rgb = payload["rgba"][..., :3]
            assert (rgb[alpha[fmt] == 0] == 0).all()        # premultiplied: nothing, no light
    assert ((alpha["png"] > 0) & (alpha["png"] < 1)).sum() > SIZE[0]     # the fade is there
    assert np.abs(alpha["png"] - alpha["exr"]).max() <= 1.0 / 255 + 1e-6
