"""The pyrender engine: a Timeline in, MP4 / EXR / PNG out, streamed frame by frame.

    render_pyrender(timeline, options)     # options: RenderOptions.resolved(timeline)

Callers go through ``sequencer.render.front.render``, which checks the options. The
camera path and the stage are computed from the whole timeline first (so a frame range
looks exactly as it does in the full render). Then, chunk by chunk, forward kinematics
gives every joint's world matrix; the render thread poses the nodes and reads the image
back, and a writer thread (bounded queue) composites the background, draws the HUD and
encodes (``hud.Overlay``). Memory stays flat whatever the length.

``TimelineFrames`` is that per-timeline setup and frame source on its own, for callers
that put frames somewhere else (``sequencer.render.reel`` puts several timelines into one
MP4, ``sequencer.render.sheet`` lays frames out in a grid).
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from sequencer.core import quat as Q
from sequencer.core.errors import RenderError
from sequencer.core.files import atomic_write
from sequencer.core.interrupt import check as check_interrupt
from sequencer.core.interrupt import deferred as deferred_interrupt
from sequencer.core.kinematics import forward_kinematics
from sequencer.render.camera_track import camera_for
from sequencer.render.front import DEFAULT_MSAA, RenderOptions, RenderReport, progress_bar
from sequencer.render.hud import Overlay
from sequencer.render.scene_spec import STAGE, stage_bounds
from sequencer.render.writers import (ExrSequenceWriter, Mp4Writer, PngSequenceWriter, ThreadedWriter,
                                      segment_args, sequence_path)

__all__ = ["render_pyrender", "joint_matrices", "TimelineFrames", "check_output_dir"]

_CHUNK = 64


def joint_matrices(skeleton, rotations: np.ndarray, root_translation: np.ndarray) -> np.ndarray:
    """(F, J, 4) local rotations + (F, 3) root -> (F, J, 4, 4) world joint matrices."""
    pos, wrot = forward_kinematics(skeleton, rotations, root_translation)
    m = np.zeros(pos.shape[:2] + (4, 4))
    m[..., :3, :3] = Q.to_matrix(wrot)
    m[..., :3, 3] = pos
    m[..., 3, 3] = 1.0
    return m


class TimelineFrames:
    """One timeline made ready to render: its camera path, stage, scene and overlay.

    Rendering and finishing are split so that a writer thread can do the second:

    render(ks, depth, ids) : yields (k, payload) for timeline frames ks, on the calling
        (GL) thread; payload {"rgba": (H, W, 4) uint8 premultiplied sRGB, transparent
        background} plus "depth" (H, W) float32 metres and "ids" (H, W) uint32 when asked
    finish(k, payload)     : -> (H, W, 3) uint8, the rgba over the background gradient with
        the HUD drawn when ``options.hud`` (``hud.Overlay``); touches no GL, so any
        thread may call it
    close()                : releases the GL context (also as a context manager)

    Of the options it uses size, camera, hud, shadows and msaa (None: DEFAULT_MSAA). The
    camera path and the stage come from the whole timeline, so any frame looks the same
    whichever range is rendered.
    """

    def __init__(self, timeline, options: RenderOptions, character=None):
        from sequencer.character.rig import character_for
        from sequencer.render.scene import DancerScene
        tl = self.timeline = timeline
        if character is None:
            character = character_for(options.character_path, options.map_path, tl.skeleton)
        self.character = character
        self.size = options.size
        pos = np.asarray(tl.positions, dtype=np.float64)
        self.cam = camera_for(options.camera, tl, self.size[0] / self.size[1])
        stage = stage_bounds(pos[:, :, [0, 2]].reshape(-1, 2), STAGE)
        msaa = DEFAULT_MSAA if options.msaa is None else int(options.msaa)
        self.scene = DancerScene(tl.skeleton.names, stage, self.size, self.cam.yfov,
                                 self.cam.znear, self.cam.zfar, character,
                                 shadows=options.shadows, msaa=msaa,
                                 float_colour=options.format == "exr" and options.still is None)
        self.scene.fit_shadow(tl.positions)
        self.overlay = Overlay(tl, self.size, bool(options.hud), camera=self.cam)

    def exr_camera(self, k: int) -> dict:
        """Frame k's camera and time attributes (sequencer.render.exr.camera_header)."""
        from sequencer.render.exr import camera_header
        return camera_header(self.cam.poses[k], self.cam.yfov, self.size, self.cam.znear,
                             self.cam.zfar, k, self.timeline.fps)

    def id_names(self) -> dict[int, str]:
        return self.scene.id_names(self.timeline.skeleton.names)

    def render(self, ks, depth: bool = False, ids: bool = False):
        ks = np.asarray(list(ks), dtype=np.int64)
        tl = self.timeline
        for c0 in range(0, len(ks), _CHUNK):
            chunk = ks[c0:c0 + _CHUNK]
            mats = joint_matrices(tl.skeleton, tl.rotations[chunk], tl.root_translation[chunk])
            cmats = self._character_mats(chunk, mats)
            for i, k in enumerate(chunk):
                self.scene.set_pose(mats[i], self.cam.poses[k],
                                    None if cmats is None else cmats[i])
                rgba, z = self.scene.render(depth=depth)
                payload = {"rgba": rgba}
                if depth:
                    payload["depth"] = z
                if ids:
                    payload["ids"] = self.scene.render_ids()
                elif depth:
                    payload["ids"] = None
                yield int(k), payload

    def _character_mats(self, chunk, mats):
        """A user rig's own joint matrices for a chunk; None for the default character (it
        is on the generic skeleton). Retarget and contact IK run once over the whole
        timeline, so a frame range looks as it does in the full render."""
        ch = self.character
        if not ch.is_user_rig:
            return None
        if getattr(self, "_cmats", None) is None:
            from sequencer.character.proportions import timeline_contacts
            tl = self.timeline
            allm = joint_matrices(tl.skeleton, tl.rotations, tl.root_translation)
            self._cmats = ch.pose(tl.skeleton, allm, timeline_contacts(tl))
        return self._cmats[chunk]

    def finish(self, k: int, payload) -> np.ndarray:
        return self.overlay.finish(k, payload["rgba"])

    def close(self) -> None:
        self.scene.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def render_pyrender(timeline, opts: RenderOptions, *, character=None,
                    frames_of: "TimelineFrames | None" = None) -> RenderReport:
    """Render the frames opts.selection of a Timeline with pyrender; ``opts`` are resolved
    (``RenderOptions.resolved``: front.render does it). A still is one PNG at exactly
    opts.out; a sequence is opts.out's '####' pattern (file number = frame +
    opts.start_number); mp4 is one file. ``frames_of``: a prepared TimelineFrames of this
    timeline and options to render with (the render farm reuses one between chunks); it
    is left open."""
    t0 = time.perf_counter()
    a, b = opts.range
    out, fmt = opts.out, opts.format
    todo = list(opts.selection)
    skipped = 0
    if opts.resume:
        todo = [k for k in todo if not sequence_path(out, k + opts.start_number).exists()]
        skipped = len(opts.selection) - len(todo)
    if not todo:
        return RenderReport([], 0, skipped, time.perf_counter() - t0)
    check_output_dir(out)
    own = frames_of is None
    if own:
        frames_of = TimelineFrames(timeline, opts, character)
    try:
        if opts.still is not None:
            _, payload = next(iter(frames_of.render(todo)))
            _write_png(out, frames_of.finish(a, payload))
            return RenderReport([out], 1, 0, time.perf_counter() - t0)
        # hardening R1: the writer (ffmpeg, a .part) is created inside the try, in a
        # deferred section, so a signal during its start-up cannot leave either behind
        base = writer = None
        try:
            with deferred_interrupt():
                if fmt == "mp4":
                    base = Mp4Writer(out, opts.size, timeline.fps,
                                     extra_args=segment_args(len(todo)) if opts.segment else ())
                elif fmt == "png":
                    base = PngSequenceWriter(out, opts.start_number)
                else:
                    base = ExrSequenceWriter(out, frames_of.id_names() if opts.id_channel else None,
                                             opts.start_number)

                def finish(k, payload):
                    if fmt == "exr":  # the frame's camera and time for the EXR header
                        return {**payload, "camera": frames_of.exr_camera(k)}
                    return {"rgb": frames_of.finish(k, payload)}

                writer = ThreadedWriter(base, finish)
            prog = progress_bar(opts.progress, len(todo))
            with prog:
                task = prog.add_task("render", total=len(todo), fps=0.0)
                t_start = time.perf_counter()
                done = 0
                for k, payload in frames_of.render(todo, depth=fmt == "exr",
                                                   ids=fmt == "exr" and opts.id_channel):
                    check_interrupt()
                    writer.put(k, payload)
                    done += 1
                    el = time.perf_counter() - t_start
                    prog.update(task, advance=1, fps=done / el if el > 0 else 0.0)
                paths = writer.close()
        except BaseException:
            if writer is not None:
                writer.abort()
            elif base is not None:
                base.abort()
            check_interrupt()  # a signal that surfaced as another error is still an interrupt
            raise
    finally:
        if own:
            frames_of.close()
    return RenderReport(list(paths), len(todo), skipped, time.perf_counter() - t0)


def _write_png(out: Path, rgb: np.ndarray) -> None:
    from PIL import Image
    with atomic_write(out) as f:
        Image.fromarray(rgb).save(f, format="PNG", compress_level=4)


def check_output_dir(out: Path) -> None:
    """Create out's folder if missing; a RenderError naming out when it cannot be written."""
    parent = Path(out).parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RenderError(f"{out}: cannot create the output directory ({e.strerror})") from None
    if not parent.is_dir():
        raise RenderError(f"{out}: {parent} is not a directory")
    if not os.access(parent, os.W_OK):
        raise RenderError(f"{out}: the directory {parent} is not writable")
