"""The .glb export carries the director's camera: a perspective camera node "director"
keyed on every frame, the same track the renderer draws (render.camera_track.camera_for),
read back with pygltflib, trimesh and Blender's own glTF importer (bpy in a subprocess)."""
from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from sequencer.core import quat as Q
from sequencer.formats.export import EXPORT_ASPECT, export_glb

ROOT = Path(__file__).resolve().parent.parent
SCORE = """title "camera export"
end 0:03
0:00 toprock
0:01 camera close on head
0:02 camera orbit ease 0.5s
"""
AXIS4 = np.eye(4)
AXIS4[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]   # Blender = (x, -z, y)


@pytest.fixture(scope="module")
def shot_timeline():
    """A 3 s score of three shots: the director's wide, a cut to close on head at 1 s, an
    ease into an orbit at 2 s."""
    from sequencer.pipeline import library_for, plan_for, timeline_for_plan
    from sequencer.score import parse_score
    lib = library_for()
    sc = parse_score(SCORE, "camera.txt", move_names=lib.requestable_names,
                     group_defaults=lib.group_defaults, one_shots=lib.one_shots,
                     max_speeds=lib.max_speeds, layer_names=list(lib.layers))
    return timeline_for_plan(plan_for(sc, lib), lib)


@pytest.fixture(scope="module")
def glb(shot_timeline, tmp_path_factory):
    p = tmp_path_factory.mktemp("cam") / "shots.glb"
    export_glb(shot_timeline, p)
    return p


def render_camera(tl):
    from sequencer.render.camera_track import camera_for
    return camera_for("score", tl, EXPORT_ASPECT)


def read_camera(path) -> dict:
    """The camera node, its perspective, and its keys (times, translations, xyzw rotations)
    and their accessors, read with pygltflib."""
    import pygltflib as G
    g = G.GLTF2().load_binary(str(path))
    blob = g.binary_blob()

    def read(ai):
        a = g.accessors[ai]
        n = {G.SCALAR: 1, G.VEC3: 3, G.VEC4: 4}[a.type]
        assert a.componentType == G.FLOAT
        off = (g.bufferViews[a.bufferView].byteOffset or 0) + (a.byteOffset or 0)
        return np.frombuffer(blob, np.float32, a.count * n, off).reshape(a.count, n), a

    nodes = [i for i, n in enumerate(g.nodes) if n.camera is not None]
    assert len(nodes) == 1 and len(g.cameras) == 1
    node = nodes[0]
    out = {"g": g, "node": node, "camera": g.cameras[g.nodes[node].camera]}
    assert len(g.animations) == 1
    anim = g.animations[0]
    for ch in anim.channels:
        if ch.target.node == node:
            s = anim.samplers[ch.sampler]
            out["times"], out["times_acc"] = read(s.input)
            out[ch.target.path], out[ch.target.path + "_acc"] = read(s.output)
            out[ch.target.path + "_interp"] = s.interpolation
    return out


def test_the_glb_has_a_perspective_camera_named_director_at_the_scene_root(glb):
    c = read_camera(glb)
    g, cam = c["g"], c["camera"]
    assert g.nodes[c["node"]].name == "director" and cam.name == "director"
    assert cam.type == "perspective"
    assert cam.perspective.yfov == pytest.approx(np.radians(38.0))
    assert cam.perspective.aspectRatio == pytest.approx(16 / 9)
    assert 0 < cam.perspective.znear < 0.5 < 20 < cam.perspective.zfar
    assert c["node"] in g.scenes[g.scene].nodes
    assert not any(c["node"] in (n.children or []) for n in g.nodes)


def test_the_camera_is_keyed_on_every_frame_of_the_one_animation(glb, shot_timeline):
    c = read_camera(glb)
    F, fps = shot_timeline.num_frames, shot_timeline.fps
    t = c["times"][:, 0]
    assert len(t) == F and c["translation"].shape == (F, 3) and c["rotation"].shape == (F, 4)
    np.testing.assert_allclose(t, np.arange(F) / fps, atol=1e-6)
    assert np.all(np.diff(t) > 0)
    assert c["times_acc"].min == [0.0] and c["times_acc"].max[0] == pytest.approx((F - 1) / fps)
    assert c["translation_interp"] == c["rotation_interp"] == "LINEAR"
    # the glTF rules: the translation accessor's bounds are its data's, quaternions unit
    tr = c["translation"]
    np.testing.assert_allclose(c["translation_acc"].min, tr.min(axis=0), atol=1e-6)
    np.testing.assert_allclose(c["translation_acc"].max, tr.max(axis=0), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(c["rotation"], axis=1), 1.0, atol=1e-6)
    # one hemisphere from key to key: an importer that interpolates component-wise turns
    # the short way
    assert np.all(np.sum(c["rotation"][1:] * c["rotation"][:-1], axis=1) > 0)
    # the rest pose is frame 0's
    node = c["g"].nodes[c["node"]]
    np.testing.assert_allclose(node.translation, tr[0], atol=1e-6)
    np.testing.assert_allclose(node.rotation, c["rotation"][0], atol=1e-6)


def test_the_keys_are_the_renderers_camera_on_every_frame(glb, shot_timeline):
    c = read_camera(glb)
    want = render_camera(shot_timeline).poses
    np.testing.assert_allclose(c["translation"], want[:, :3, 3], atol=1e-5)
    rot = Q.to_matrix(np.asarray(c["rotation"], float)[:, [3, 0, 1, 2]])
    np.testing.assert_allclose(rot, want[:, :3, :3], atol=1e-5)
    # the glTF camera looks down its -Z: the direction to the renderer's look-at point
    look = render_camera(shot_timeline).target - want[:, :3, 3]
    look /= np.linalg.norm(look, axis=1, keepdims=True)
    np.testing.assert_allclose(-rot[:, :, 2], look, atol=1e-4)


def test_the_shots_are_named_in_the_camera_node_and_the_cut_jumps(glb, shot_timeline):
    c = read_camera(glb)
    shots = c["g"].nodes[c["node"]].extras["shots"]
    assert shots == [[0, "wide"], [30, "close on head"], [60, "orbit"]]
    step = np.linalg.norm(np.diff(c["translation"], axis=0), axis=1)
    assert step[29] > 10 * np.median(step)          # the cut to close on head: frame 29 -> 30
    assert step[59:75].max() < 0.2                  # the ease into the orbit moves smoothly


def test_the_dancer_is_unchanged_by_the_camera(shot_timeline, tmp_path):
    from sequencer.formats.export import read_glb_positions
    export_glb(shot_timeline, tmp_path / "with.glb")
    export_glb(shot_timeline, tmp_path / "without.glb", camera=False)
    import pygltflib as G
    assert not G.GLTF2().load_binary(str(tmp_path / "without.glb")).cameras
    names, pos, fps = read_glb_positions(tmp_path / "with.glb")
    names0, pos0, _ = read_glb_positions(tmp_path / "without.glb")
    assert names == names0 == list(shot_timeline.skeleton.names) and fps == pytest.approx(30)
    np.testing.assert_array_equal(pos, pos0)
    np.testing.assert_allclose(pos[[0, 45, 89]], shot_timeline.positions[[0, 45, 89]], atol=1e-3)


def test_the_export_is_byte_identical_run_to_run(glb, shot_timeline, tmp_path):
    export_glb(shot_timeline, tmp_path / "again.glb")
    assert (tmp_path / "again.glb").read_bytes() == glb.read_bytes()


def test_another_reader_sees_the_camera(glb):
    import trimesh
    scene = trimesh.load(str(glb), force="scene")
    assert "director" in scene.graph.nodes
    assert len(scene.geometry) == 1


def test_a_timeline_without_shots_gets_the_renders_follow_camera(tmp_path):
    from test_export import moving_timeline
    tl = moving_timeline()
    export_glb(tl, tmp_path / "t.glb")
    c = read_camera(tmp_path / "t.glb")
    np.testing.assert_allclose(c["translation"], render_camera(tl).poses[:, :3, 3], atol=1e-5)
    assert not c["g"].nodes[c["node"]].extras


def test_the_user_characters_glb_carries_the_camera_too(tmp_path):
    from sequencer.character.rig import load_user_character
    from sequencer.core.skeleton import load_skeleton
    from test_character_third_party import DATA, squat_timeline
    ch = load_user_character(DATA / "RiggedFigure.gltf", DATA / "RiggedFigure.map.toml",
                             load_skeleton())
    tl = squat_timeline(12)
    export_glb(tl, tmp_path / "figure.glb", ch)
    c = read_camera(tmp_path / "figure.glb")
    assert c["g"].nodes[c["node"]].name == "director" and len(c["times"]) == 12
    np.testing.assert_allclose(c["translation"], render_camera(tl).poses[:, :3, 3], atol=1e-5)
    assert [c["g"].nodes[j].name for j in c["g"].skins[0].joints] == list(ch.joint_names)


def test_sequence_export_writes_the_camera(tmp_path):
    from sequencer.cli import main
    score = tmp_path / "camera.txt"
    score.write_text(SCORE, encoding="utf-8")
    out = tmp_path / "cli.glb"
    try:
        main(["export", str(score), "-o", str(out)])
    except SystemExit as e:
        assert e.code in (0, None)
    assert oct(out.stat().st_mode & 0o777) == oct(0o644 & ~_umask())
    c = read_camera(out)
    assert c["g"].nodes[c["node"]].extras["shots"][1] == [30, "close on head"]


def _umask() -> int:
    import os
    m = os.umask(0)
    os.umask(m)
    return m


def blender_camera(glb, frames, fps=30) -> dict:
    """Import ``glb`` with Blender's glTF importer (bpy in a subprocess): its cameras'
    names, the number of actions and armatures, the first camera's lens and clip range
    and its world matrix on ``frames`` (Blender's Z-up)."""
    script = textwrap.dedent("""
        import sys, json, bpy
        path, fps, frames = sys.argv[-3], int(sys.argv[-2]), json.loads(sys.argv[-1])
        bpy.ops.wm.read_factory_settings(use_empty=True)
        sc = bpy.context.scene
        sc.render.fps = fps
        bpy.ops.import_scene.gltf(filepath=path)
        cams = [o for o in bpy.data.objects if o.type == "CAMERA"]
        out = {"cameras": [o.name for o in cams], "actions": len(bpy.data.actions),
               "armatures": sum(o.type == "ARMATURE" for o in bpy.data.objects),
               "angle_y": cams[0].data.angle_y, "clip": [cams[0].data.clip_start, cams[0].data.clip_end],
               "m": []}
        for f in frames:
            sc.frame_set(f)
            out["m"].append([list(r) for r in cams[0].matrix_world])
        print("RESULT " + json.dumps(out))
    """)
    r = subprocess.run([sys.executable, "-c", script, "--", str(glb), str(fps), json.dumps(frames)],
                       capture_output=True, text=True, timeout=180, cwd=ROOT)
    line = [x for x in r.stdout.splitlines() if x.startswith("RESULT ")]
    assert line, r.stdout[-2000:] + r.stderr[-2000:]
    return json.loads(line[0][7:])


@pytest.mark.bpy
def test_blenders_importer_makes_the_camera_with_the_renderers_pose(glb, shot_timeline):
    """The strongest reading: Blender's glTF importer turns the node into a camera object
    whose world matrix on frames 0, 29, 30, 67 and 89 is the renderer's pose (in Blender's
    Z-up axes) and whose lens is the render's."""
    pytest.importorskip("bpy")
    frames = [0, 29, 30, 67, 89]
    got = blender_camera(glb, frames)
    assert got["cameras"] == ["director"] and got["armatures"] == 1 and got["actions"] == 1
    cam = render_camera(shot_timeline)
    assert got["angle_y"] == pytest.approx(cam.yfov, abs=1e-5)
    assert got["clip"] == pytest.approx([cam.znear, cam.zfar], rel=1e-5)
    want = np.einsum("ij,fjk->fik", AXIS4, cam.poses[frames])
    np.testing.assert_allclose(np.asarray(got["m"]), want, atol=1e-4)


@pytest.mark.bpy
def test_blender_imports_the_user_characters_camera_with_the_renderers_pose(tmp_path):
    pytest.importorskip("bpy")
    from sequencer.character.rig import load_user_character
    from sequencer.core.skeleton import load_skeleton
    from test_character_third_party import DATA, squat_timeline
    ch = load_user_character(DATA / "male_base_mesh.glb", DATA / "male_base_mesh.map.toml",
                             load_skeleton())
    tl = squat_timeline(12)
    export_glb(tl, tmp_path / "man.glb", ch)
    got = blender_camera(tmp_path / "man.glb", [0, 11])
    assert got["cameras"] == ["director"] and got["armatures"] == 1
    want = np.einsum("ij,fjk->fik", AXIS4, render_camera(tl).poses[[0, 11]])
    np.testing.assert_allclose(np.asarray(got["m"]), want, atol=1e-4)
