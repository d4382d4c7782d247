"""Render a timeline through Blender (Cycles, Workbench, EEVEE) and export it as a .blend.

This is the parent-process side: it never imports bpy. bpy is not thread-safe and
bundles its own libraries (OpenEXR among them) that can clash with ours, so every job
runs in a child process (``sequencer/render/bpy_worker.py``, see its docstring for the
axis and rotation conversion). The parent

1. describes the scene as plain data from the same GL-free modules the pyrender path
   uses: the camera path (``camera_track.camera_for``: the plan's shots), the skinned
   character (the same mesh, vertex colours and four weights a vertex as pyrender draws,
   ``sequencer.character.bpy_arrays``; the worker binds it to a real armature with
   weighted vertex groups and dual-quaternion deformation), the stage (the mat on
   its floor) and its lights (``scene_spec.STAGE``, ``stage_bounds``, the vertex-coloured
   stage mesh both engines draw, ``stage_mesh.floor_mesh``, the floor's fade,
   ``scene_spec.floor_fade``, and light frames, ``scene.light_pose``),
   and the segment markers from the timeline's Plan;
2. writes it to a temporary folder as ``job.json`` + ``job.npz`` and runs
   ``sys.executable bpy_worker.py job.json`` (with this package first on PYTHONPATH,
   for ``sequencer.core.quat``), reading per-frame progress lines from the child into
   the renderers' progress bar (``front.progress_bar``);
3. turns the child's frames into the requested output:

   * ``png``: the child renders RGBA with a transparent film; the parent composites it
     over the pyrender path's background gradient with the same ``hud.Overlay``, so
     both engines show the same backdrop and HUD.
   * ``mp4``: the same composited frames with the HUD, streamed as each frame arrives
     into the project's encoder (``writers.Mp4Writer``: H.264 yuv420p, CRF 18, bt709,
     +faststart).
   * ``exr``: the layout every engine writes (``sequencer.render.exr``): Blender's own
     multilayer names, ``ViewLayer.Combined`` premultiplied scene-linear RGBA half with
     the film's alpha and no backdrop, ``ViewLayer.Depth.Z`` float32 (metres along the
     view axis, 1e10 where empty), Cryptomatte ``ViewLayer.CryptoObject00`` (one matte
     per body part and one for the stage: the IDs from the pyrender ID pass of the same
     camera and character, ``exr.FrameIds``, the coverage Blender's alpha), the camera's
     matrices, fov, frame, fps and Rec.709 chromaticities, ZIP. Blender writes a float
     multilayer EXR in the child (Combined + Z pass); the parent reads it and rewrites
     it with the OpenEXR bindings, so Blender's OpenEXR and ours never share a process.

Entry: ``render_bpy(timeline, options, engine)`` with resolved ``RenderOptions``; callers
go through ``sequencer.render.front.render``. Safe output: every file is written through
``core.files.atomic_write`` (a temporary name beside its final name, moved into place only
when complete). Ctrl-C or SIGTERM kills the child, removes the
temporaries and raises KeyboardInterrupt (the CLI exits 130). A child that cannot start
an OpenGL context (Workbench and EEVEE need one even in the background; Mesa's llvmpipe
serves through EGL, with EGL_PLATFORM=surfaceless when there is no GPU) becomes a
RenderError that says so and suggests ``--engine cycles``, which needs no GL.

Engines. ``cycles``: CPU path tracing, no GL; lights and materials are calibrated to
the pyrender path (a sun of strength E gives albedo/pi * E, as a pyrender directional
light of intensity E; ambient = the world colour). ``eevee`` (BLENDER_EEVEE_NEXT): the
same lights and materials, rasterised through EGL. ``workbench``: a fast preview through
EGL with Blender's studio lighting and the vertex colours, so its shading does not match
the other two (darker floor, no key-light shadow), and it has no node materials, so its
floor does not fade: it stays opaque out to its rim, ~20 m beyond the mat.

Frame numbers: Blender frame k is timeline frame k (frame_start 0), at the score's fps.
"""
from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from pathlib import Path

import numpy as np

from sequencer.core.errors import RenderError
from sequencer.core.files import atomic_write, remove_quietly
from sequencer.core.rate import fps_parts
from sequencer.core.interrupt import check as _check_interrupt, interruptible
from sequencer.render.front import RenderOptions, RenderReport, progress_bar

__all__ = ["render_bpy", "export_blend", "BLENDER_ENGINES", "build_job", "require_bpy"]


def require_bpy(what: str) -> None:
    """bpy is an optional extra (``sequencer[blender]``): say so, exit status 2, before
    anything is started or written, when it is not installed."""
    import importlib.util
    try:
        missing = importlib.util.find_spec("bpy") is None
    except (ImportError, ValueError):  # a finder that refuses it, a broken install
        missing = True
    if missing:
        raise RenderError(f"{what} needs Blender as a Python module (bpy), which is not "
                          f"installed: pip install 'sequencer[blender]' (or use the pyrender "
                          f"engine)")

#: engine names on the command line -> Blender's identifiers (4.5)
BLENDER_ENGINES = {"cycles": "CYCLES", "workbench": "BLENDER_WORKBENCH", "eevee": "BLENDER_EEVEE_NEXT"}
WORKER = Path(__file__).resolve().parent / "bpy_worker.py"
# the folder that holds the sequencer package: the worker imports sequencer.core.quat
PACKAGE_ROOT = Path(__file__).resolve().parents[2]

# what Blender/epoxy print when no OpenGL context can be made
_GL_FAILURE_MARKERS = ("Couldn't find current GLX or EGL context", "No OpenGL vendor",
                       "EGL Error", "Failed to create GPU context", "GPU context",
                       "epoxy_get_proc_address", "Unable to initialize GPU")


# ------------------------------------------------------------------ scene description

def _character_arrays(skeleton, character=None):
    """The skinned character for the worker: char_verts (V, 3) rest (Y-up), char_faces,
    char_vcol (V, 3) linear, char_joints / char_weights (V, 4) into the skeleton's
    joints, char_fmat (T,) zeros; and its one vertex-coloured material."""
    from sequencer.character.bpy_arrays import character_job_arrays
    from sequencer.character.rig import default_character
    ch = character or default_character()
    arrays = character_job_arrays(skeleton.names, ch.mesh)
    mats = [{"name": "dancer", "rgb": [1.0, 1.0, 1.0], "roughness": 0.6, "vertex_colour": True}]
    return arrays, mats


def _user_rig(timeline, rig) -> dict:
    """A user rig's own armature, motion (retarget + contact IK) and bound mesh, in the
    worker's terms (sequencer.character.bpy_arrays.user_rig_job_arrays)."""
    from sequencer.core import quat as Q
    from sequencer.core.kinematics import forward_kinematics
    from sequencer.character.bpy_arrays import user_rig_job_arrays
    from sequencer.character.proportions import timeline_contacts
    sk = timeline.skeleton
    pos, wrot = forward_kinematics(sk, timeline.rotations, timeline.root_translation)
    gm = np.zeros(pos.shape[:2] + (4, 4))
    gm[..., :3, :3], gm[..., :3, 3], gm[..., 3, 3] = Q.to_matrix(wrot), pos, 1.0
    return user_rig_job_arrays(rig, sk, gm, timeline_contacts(timeline))


def _no_character() -> dict:
    z3 = np.zeros((0, 3))
    return {"char_verts": z3, "char_faces": np.zeros((0, 3), np.int64), "char_vcol": z3,
            "char_joints": np.zeros((0, 4), np.int64), "char_weights": np.zeros((0, 4)),
            "char_fmat": np.zeros(0, np.int64)}


def _stage(positions):
    """(centre_x, centre_z, half) of the mat and its mesh (verts, faces, linear colours)."""
    from sequencer.render.scene_spec import STAGE, stage_bounds
    from sequencer.render.stage_mesh import floor_mesh

    cx, cz, half = stage_bounds(np.asarray(positions)[..., [0, 2]].reshape(-1, 2), STAGE)
    floor = floor_mesh(cx, cz, half, STAGE)
    vcol = np.asarray(floor.visual.vertex_colors, dtype=np.float64)[:, :3] / 255.0
    return (cx, cz, half), np.asarray(floor.vertices, float), np.asarray(floor.faces, np.int64), vcol


def _stage_fade(cx: float, cz: float, half: float) -> dict:
    """The floor's fade for the worker's stage material, as the pyrender shader has it:
    start/end radii about the centre (scene_spec.floor_fade) and the horizon haze's sine."""
    from sequencer.render.scene_spec import STAGE, floor_fade
    start, end = floor_fade(half, STAGE)
    return {"centre": [cx, 0.0, cz], "start": start, "end": end,
            "haze": float(np.sin(np.radians(STAGE.horizon_haze_deg)))}


def _markers(timeline) -> list[tuple[int, str]]:
    """(frame, name) at every segment start: the state, or 'state (limit: X)' when a
    limit fired there."""
    out = []
    for seg in timeline.plan.segments:
        s0 = int(seg.start_frame)
        if s0 < 0 or s0 >= timeline.num_frames:
            continue
        name = str(seg.state or seg.clip or "segment")
        if seg.limit:
            name = f"{name} (limit: {seg.limit})"
        out.append((s0, name))
    return out


def _shot_markers(cam) -> list[tuple[int, str]]:
    """A marker at every shot's first frame, 'camera: close on head' (the plan's shots,
    as the camera track frames them)."""
    if cam.shot is None or not len(cam.shot):
        return []
    starts = [0] + [int(k) for k in np.flatnonzero(np.diff(cam.shot)) + 1]
    return [(k, f"camera: {cam.labels[int(cam.shot[k])]}") for k in starts]


def build_job(timeline, *, mode: str, size=(1280, 720), camera: str = "score",
              engine: str = "cycles", samples: int = 16, denoise: bool = True,
              fmt: str = "png", frames=(0, None), character: bool = True,
              rig=None) -> tuple[dict, dict]:
    """The worker's job (JSON-able dict) and its arrays (dict for np.savez), GL-free.
    character False: the empty stage; rig: a sequencer.character.rig.Character (None:
    the default one)."""
    from sequencer.render.camera_track import camera_for
    from sequencer.render.scene import light_pose  # GL-free: the module imports pyrender lazily
    from sequencer.render.scene_spec import STAGE, hex_to_srgb, srgb_to_linear

    sk = timeline.skeleton
    w, h = int(size[0]), int(size[1])
    pos = np.asarray(timeline.positions, dtype=np.float64)
    try:
        cam = camera_for(camera, timeline, w / h)
    except ValueError as e:
        raise RenderError(str(e)) from None
    (cx, cz, half), fv, ff, fc = _stage(pos)
    user = {}
    if character and rig is not None and rig.is_user_rig:
        # the user's own armature: its joints, rest pose and motion replace the skeleton's
        user = _user_rig(timeline, rig)
        char = {k: user.pop(k) for k in list(user) if k.startswith("char_")}
        mats = [{"name": "dancer", "rgb": [1.0, 1.0, 1.0], "roughness": 0.6, "vertex_colour": True}]
    elif character:
        char, mats = _character_arrays(sk, rig)
    else:
        char, mats = _no_character(), []
    joint_names = user.pop("joint_names", list(sk.names))
    lin = lambda hx: srgb_to_linear(hex_to_srgb(hx)).tolist()  # noqa: E731
    lights = [{"name": L.name, "kind": L.kind, "distance_m": float(getattr(L, "distance_m", 0.0) or 0.0),
               "direction": list(L.direction), "rgb": lin(L.colour),
               "strength": float(L.intensity), "shadows": bool(L.shadows),
               "rotation": light_pose(np.asarray(L.direction, dtype=np.float64))[:3, :3].tolist()}
              for L in STAGE.lights]
    job = {
        "mode": mode, "engine": BLENDER_ENGINES[engine], "samples": int(samples), "denoise": bool(denoise),
        "fmt": fmt, "frames": [int(frames[0]), int(frames[1] if frames[1] is not None else timeline.num_frames)],
        "size": [w, h], "fps": list(fps_parts(timeline.fps)), "joint_names": joint_names,
        "yfov": float(cam.yfov), "znear": float(cam.znear), "zfar": float(cam.zfar),
        "lights": lights, "ambient_rgb": lin(STAGE.ambient), "bg_top_rgb": lin(STAGE.bg_top),
        "bg_bottom_rgb": lin(STAGE.bg_bottom), "stage_centre": [cx, 0.0, cz], "stage_half": half,
        "stage_fade": _stage_fade(cx, cz, half),
        "materials": mats, "character": bool(character),
        "markers": _markers(timeline) + _shot_markers(cam),
        "parent_pid": os.getpid(),
    }
    arrays = {
        "rest_positions": sk.rest_positions(), "parents": np.asarray(sk.parents, np.int64),
        "rotations": np.asarray(timeline.rotations, np.float64),
        "root_translation": np.asarray(timeline.root_translation, np.float64),
        "cam_poses": cam.poses, **char, "floor_verts": fv, "floor_faces": ff, "floor_vcol": fc,
        **user,
    }
    return job, arrays


# ------------------------------------------------------------------ the child process

def _child_env() -> dict:
    """The worker's environment: EGL surfaceless without a GPU, and this copy of the
    sequencer package first on PYTHONPATH (the worker is started as a script)."""
    from sequencer.render.scene import have_gpu
    env = dict(os.environ)
    if not have_gpu():
        env.setdefault("EGL_PLATFORM", "surfaceless")
    env["PYTHONPATH"] = os.pathsep.join([str(PACKAGE_ROOT)] + (
        [env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGKILL)   # the child leads its own session
    except (ProcessLookupError, PermissionError):
        proc.kill()
    with contextlib.suppress(Exception):
        proc.wait(timeout=10)


def _run_worker(job: dict, arrays: dict, tmpdir: Path, on_frame=None, label: str = "bpy") -> None:
    """Run one job in a child; on_frame(blender_frame, done, total, path) per frame."""
    require_bpy(label)
    job_path = tmpdir / "job.json"
    np.savez(tmpdir / "job.npz", **arrays)
    job_path.write_text(json.dumps(job), encoding="utf-8")
    tail: deque[str] = deque(maxlen=80)
    error = None
    # a new session: a terminal's Ctrl-C reaches only us, and we kill the child ourselves
    proc = subprocess.Popen([sys.executable, str(WORKER), str(job_path)], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=_child_env(),
                            text=True, errors="replace", bufsize=1, start_new_session=True)
    try:
        for line in proc.stdout:
            _check_interrupt()
            line = line.rstrip("\n")
            if line.startswith("@@SEQ "):
                words = line.split(" ", 5)
                if words[1] == "frame" and on_frame is not None:
                    on_frame(int(words[2]), int(words[3]), int(words[4]), words[5] if len(words) > 5 else "")
                elif words[1] == "error":
                    error = line.split(" ", 2)[2] if len(words) > 2 else "unknown error"
                elif words[1] == "warning":
                    print("warning: " + line.split(" ", 2)[2], file=sys.stderr)
            else:
                tail.append(line)
        rc = proc.wait()
    except BaseException:
        _kill(proc)
        raise
    finally:
        if proc.stdout:
            proc.stdout.close()
    if rc == 0 and error is None:
        return
    log = "\n".join(tail)
    eng = job.get("engine", "")
    # a GL failure: the child died on a signal (epoxy aborts) or printed a GL error
    # without a Python error of its own; or its Python error names GL itself
    gl_markers = any(m in log for m in _GL_FAILURE_MARKERS)
    if eng in ("BLENDER_WORKBENCH", "BLENDER_EEVEE_NEXT") and (
            (error is None and (rc < 0 or gl_markers))
            or (error is not None and any(m in error for m in _GL_FAILURE_MARKERS + ("OpenGL", "EGL")))):
        name = "workbench" if eng == "BLENDER_WORKBENCH" else "eevee"
        first = next((ln for ln in tail if any(m in ln for m in _GL_FAILURE_MARKERS)), "")
        raise RenderError(
            f"bpy could not start an OpenGL (EGL) context for the {name} engine"
            + (f" ({first.strip()})" if first else f" (the Blender process exited with {rc})")
            + ".\n  Use `--engine cycles`, which renders on the CPU without OpenGL, or install "
              "the EGL stack (./scripts/ensure-egl.sh); EGL_PLATFORM="
            + repr(_child_env().get("EGL_PLATFORM", "")))
    last = "\n".join(list(tail)[-15:])
    raise RenderError(f"{label} failed in Blender (exit {rc}): {error or 'see the log below'}\n{last}")


# ------------------------------------------------------------------ outputs

def _exr_frame(path: str, ids, id_names, camera) -> tuple[dict, dict]:
    """Blender's EXR of a frame in the layout every engine writes (sequencer.render.exr):
    its Combined and Depth, the Cryptomatte from ``ids`` with Blender's alpha as coverage,
    the camera attributes."""
    from sequencer.render.exr import frame_exr
    ch = _exr_channels(path)
    return frame_exr(ch["RGBA"], ch["Z"], ids=ids, id_names=id_names, camera=camera)


def _exr_channels(path: str) -> dict:
    """Blender's multilayer EXR -> the pyrender path's channels: RGBA (H, W, 4) half,
    premultiplied linear, and Z (H, W) float32 metres along the view axis (1e10: empty)."""
    import OpenEXR

    with OpenEXR.File(path, separate_channels=True) as f:
        ch = {n: np.array(c.pixels) for n, c in f.parts[0].channels.items()}
    names = list(ch)

    def find(*suffixes):
        for sfx in suffixes:
            for n in names:
                if n.endswith(sfx):
                    return ch[n]
        raise RenderError(f"{path}: Blender's EXR has no channel {suffixes[0]!r} (has {names})")

    rgba = np.stack([find(f"Combined.{c}", f".{c}") for c in "RGBA"], axis=-1)
    z = find("Depth.Z", ".Z").astype(np.float32)
    z = np.where(np.isfinite(z) & (z < 1e9), z, np.float32(1e10)).astype(np.float32)
    return {"RGBA": rgba.astype(np.float16), "Z": z}


def _write_exr(path: Path, frame: tuple[dict, dict]) -> None:
    """frame: (header, channels) from _exr_frame."""
    from sequencer.render.exr import write_frame
    write_frame(path, *frame)


class _Output:
    """Where frames go: the project's writers (sequencer.render.writers) for MP4 and
    PNG sequences, EXR sequences in the same layout, and a still at exactly ``out``,
    each file through ``atomic_write``."""

    def __init__(self, opts: RenderOptions, fps: int):
        from sequencer.render.writers import Mp4Writer, PngSequenceWriter

        self.opts = opts
        self.written: list[Path] = []
        self._writer = None
        if opts.still is None and opts.format == "mp4":
            from sequencer.render.writers import segment_args
            self._writer = Mp4Writer(opts.out, opts.size, fps, extra_args=segment_args(
                len(opts.selection)) if opts.segment else ())
        elif opts.still is None and opts.format == "png":
            self._writer = PngSequenceWriter(opts.out, opts.start_number)

    def write(self, frame: int, rgb=None, exr=None) -> None:
        from sequencer.render.writers import sequence_path
        if self._writer is not None:
            self._writer.write(frame, rgb)
            return
        final = self.opts.out if self.opts.still is not None else \
            sequence_path(self.opts.out, frame + self.opts.start_number)
        with atomic_write(final, mode=None) as tmp:
            if exr is not None:
                _write_exr(tmp, exr)
            else:
                from PIL import Image
                Image.fromarray(rgb).save(tmp, format="PNG", compress_level=4)
        self.written.append(final)

    def close(self) -> list[Path]:
        if self._writer is not None:
            return list(self._writer.close())
        return self.written

    def abort(self) -> None:
        if self._writer is not None:
            self._writer.abort()


def render_bpy(timeline, opts: RenderOptions, engine: str = "cycles") -> RenderReport:
    """Render a timeline through Blender; ``opts`` are resolved (front.render does it).

    engine : "cycles" (CPU, no GL) | "workbench" | "eevee" (both need EGL). Of the
    options it uses out, format, size, frames/still, camera, hud, samples (Cycles/EEVEE
    samples per pixel; Workbench: 8x AA from 8 up, else 5x), denoise (Cycles only:
    OpenImageDenoise, BALANCED/fast prefilter under 64 samples, HIGH/accurate from 64),
    progress and character; see the module docstring for what each format holds.

    Raises RenderError (Blender failed, no GL for workbench/eevee) and KeyboardInterrupt
    on Ctrl-C/SIGTERM, with no partial file left under a final name.
    """
    require_bpy(f"the {engine} engine")
    from sequencer.render.hud import Overlay

    t0 = time.perf_counter()
    a, b = opts.range
    w, h = opts.size
    fmt = opts.format
    job, arrays = build_job(timeline, mode="render", size=(w, h), camera=opts.camera, engine=engine,
                            samples=opts.samples, denoise=opts.denoise,
                            fmt="exr" if fmt == "exr" else "png", frames=(a, b),
                            character=opts.character, rig=_rig(timeline, opts))
    # any selection: one animation range (with a frame step) per run, in one Blender process
    from sequencer.render.frames import frame_runs
    n = len(opts.selection)
    job["runs"] = [[f, last + 1, step] for f, last, step in frame_runs(opts.selection)]
    from sequencer.render.camera_track import camera_for   # the shot names on the HUD
    overlay = (Overlay(timeline, (w, h), opts.hud, camera=camera_for(opts.camera, timeline, w / h))
               if fmt != "exr" else None)
    out = _Output(opts, timeline.fps)
    try:
        with contextlib.ExitStack() as stack:
            tmpdir = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="sequencer-bpy-")))
            job["out_dir"] = str(tmpdir / "frames")
            (tmpdir / "frames").mkdir()
            stack.enter_context(interruptible())
            bar = stack.enter_context(progress_bar(opts.progress, n, f"{engine} {w}x{h}"))
            task = bar.add_task("render", total=n, fps=0.0)

            ids_of = None
            if fmt == "exr":  # the body-part IDs and camera (sequencer.render.exr.FrameIds)
                from sequencer.render.exr import FrameIds
                ids_of = FrameIds(timeline, opts)
                stack.callback(ids_of.close)

            def on_frame(frame, done, total, path):
                if overlay is None:
                    out.write(frame, exr=_exr_frame(path, *ids_of(frame)))
                else:
                    from PIL import Image
                    with Image.open(path) as im:
                        rgba = np.asarray(im.convert("RGBA"), dtype=np.uint8)
                    out.write(frame, rgb=overlay.finish(frame, rgba, premultiplied=False))
                os.unlink(path)
                el = time.perf_counter() - t0
                bar.update(task, completed=done, fps=done / el if el > 0 else 0.0)

            _run_worker(job, arrays, tmpdir, on_frame, label=f"rendering with {engine}")
            written = out.close()
    except BaseException:
        out.abort()
        raise
    if fmt != "mp4" and len(written) != n:
        raise RenderError(f"Blender wrote {len(written)} of {n} frames")
    return RenderReport(list(written), n, 0, time.perf_counter() - t0)


def _rig(timeline, opts: RenderOptions):
    from sequencer.character.rig import character_for
    return character_for(opts.character_path, opts.map_path, timeline.skeleton)


def export_blend(timeline, path, size=(1280, 720), camera: str = "score", samples: int = 64,
                 rig=None) -> None:
    """Write the choreography as a Blender 4.5 scene, atomically.

    The .blend holds the armature "dancer" (one bone per skeleton joint) with the skinned
    mesh "dancer_body" (the skinned default character: one vertex group per bone with its
    weights, an Armature modifier with preserve volume, i.e. DQS), the baked animation
    as one action "choreography" (frame k = timeline frame k, at the score's fps), the
    camera path (action "camera_path": the plan's shots by default, one key a frame), the
    three sun lights, the stage mat, a world (ambient light; the camera sees the backdrop
    gradient), a marker at every segment start named for the state (or 'state (limit:
    X)') and one at every shot's first frame ('camera: close on head'), and Cycles set up
    (CPU, samples, denoising, Standard view transform). ``rig``: a user character (rig.Character,
    ``--character``): the armature is then its own rig (its joints and bind pose) with
    its mesh and weights, and the action the timeline retargeted onto it (contact IK
    included).
    """
    require_bpy("a .blend export")
    path = Path(path)
    if timeline.num_frames == 0:
        raise RenderError("the timeline has no frames")
    job, arrays = build_job(timeline, mode="blend", size=size, camera=camera, engine="cycles",
                            samples=samples, denoise=True, rig=rig)
    with atomic_write(path, mode=None, suffix=".part.blend") as tmp:
        os.unlink(tmp)  # Blender would keep the empty placeholder as a .blend1 backup
        try:
            job["blend_path"] = str(tmp)
            with tempfile.TemporaryDirectory(prefix="sequencer-bpy-") as td, interruptible():
                _run_worker(job, arrays, Path(td), label="writing the .blend")
        finally:
            remove_quietly(Path(str(tmp) + "1"))
