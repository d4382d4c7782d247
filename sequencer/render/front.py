"""The one way into rendering: ``render(timeline, options, engine)``.

    from sequencer.render.front import RenderOptions, render
    render(timeline, RenderOptions(out="renders/take.mp4", size=(1280, 720)), "pyrender")

``RenderOptions`` holds every choice a render takes (size, frames, camera, HUD, format,
shadows, MSAA, samples, still, resume, output, file numbering) and checks each one when it
is made, so a bad value is a ``RenderError`` (exit status 2) before any GL or Blender work
starts; the checks that need the timeline (frame selection, still frame) run in
``resolved``. The engines take resolved options and nothing else:

* ``pyrender`` (``sequencer.render.loop.render_pyrender``): EGL offscreen, fast;
* ``cycles`` / ``workbench`` / ``eevee`` (``sequencer.render.blender.render_bpy``):
  Blender through bpy in a child process.

Frames. ``select`` is any sorted selection of timeline frames (the CLI's inclusive
``--frames 1-100x5,200`` spec, ``sequencer.render.frames``); ``frames`` is the Python API's
half-open ``(a, b)``, like ``range(a, b)``. Resolved options hold both: ``select`` the
frames to render, ``frames`` their span. Sequence files are numbered frame + ``start_number``
and named from a ``%04d``/``####`` pattern (``sequencer.render.patterns``).

``render`` adds what is common to every engine around the engine's own call: ``--resume``
(frames whose file exists are dropped from the selection first, for every engine) and the
score's music. ``run_engine`` is the engine alone (the render farm's chunks call it).

The CLI's ``render`` command, the reel (``sequencer.render.reel``) and the contact sheets
(``sequencer.render.sheet``) all take a ``RenderOptions``. ``progress_bar`` is the one
progress display every renderer uses: a bar on a terminal, plain lines in a log. GL-free
at import.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from sequencer.core.errors import RenderError
from sequencer.render.camera import RENDER_CAMERAS
from sequencer.render.frames import check_selection, check_start_number, is_contiguous
from sequencer.render.patterns import parse_pattern

__all__ = ["FORMATS", "ENGINES", "BPY_ENGINES", "FORMAT_OF_EXTENSION", "RenderOptions",
           "RenderReport", "render", "run_engine", "add_music", "progress_bar", "sequence_pattern",
           "PROGRESS_INTERVAL_S"]

FORMATS = ("mp4", "exr", "png")
BPY_ENGINES = ("cycles", "workbench", "eevee")
ENGINES = ("pyrender",) + BPY_ENGINES
FORMAT_OF_EXTENSION = {".mp4": "mp4", ".exr": "exr", ".png": "png"}
MSAA_CHOICES = (0, 2, 4, 8)
# llvmpipe pays ~70 ms a 1280x720 frame for 4x MSAA; off by default for video and
# sequences (the grid lines are drawn wide enough to hold up without it), on for a still
DEFAULT_MSAA, STILL_MSAA = 0, 4


@dataclass(frozen=True)
class RenderReport:
    """paths : files written (for sequences, the frames written this run); frames :
    frames rendered; skipped : frames already complete (resume); seconds : wall time."""
    paths: list
    frames: int
    skipped: int
    seconds: float

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


def sequence_pattern(out: str | Path, ext: str) -> Path:
    """out as the writers' '####' pattern: a '#' run or '%04d' kept as the frame number,
    or '.####' put before the extension (``sequencer.render.patterns``); PatternError
    (exit 2) for zero/several placeholders where one is needed, '%4d', a placeholder in a
    folder."""
    return parse_pattern(out, ext).hash_pattern


@dataclass(frozen=True)
class RenderOptions:
    """Every choice of one render, checked when made.

    out        : the MP4; for png/exr a sequence pattern ('####' or '%04d' is the file
                 number; a name without one gets '.####' before the extension); a still
                 is written to exactly ``out``
    format     : "mp4" | "exr" | "png"
    size       : (width, height) pixels, 16..8192 each, even for mp4
    frames     : (a, b) half-open timeline frame range, like range(a, b); None for all
    select     : the timeline frames to render, any selection (sorted, de-duplicated
                 here); instead of ``frames``. Resolved options always hold it
    start_number : sequences: frame k is written as file number k + start_number
    segment    : mp4: one closed GOP over the whole file and no B-frames, so that files
                 rendered apart join without re-encoding (the render farm's segments)
    camera     : "score" (the plan's shots: the score's camera lines and automatic
                 direction, sequencer.render.camera_track) | "follow" | "orbit" | "front" |
                 "side" (one path over the whole timeline, sequencer.render.camera)
    hud        : the text overlay; None means on for mp4 only; never on exr
    shadows    : the key light's shadow map (pyrender)
    msaa       : pyrender multisamples per pixel (0, 2, 4, 8); None means 0 for video and
                 PNG sequences, 4 for a still and for EXR (antialiased alpha)
    samples    : Cycles/EEVEE samples per pixel; Workbench: 8x AA from 8 up, else 5x
    denoise    : Cycles: OpenImageDenoise after sampling
    still      : a frame index: render that one frame (png, or exr with Blender) to ``out``
    resume     : png/exr sequences with pyrender: skip frames whose file exists
    progress   : None: a bar on stderr on a terminal, plain lines on stdout when stdout is
                 not a terminal; True/False: on/off; a function: called with the frames
                 done (see progress_bar)
    id_channel : exr with pyrender: the per-part ID channel (a second, unlit pass a frame)
    character  : False renders the empty stage (Blender; tests compare the two)
    character_path : a user's skinned humanoid (--character: .glb/.gltf/.vrm/.fbx/.npz);
                 None: the bundled default (sequencer.character.rig.character_for)
    map_path   : its joint map (--map MAP.toml); None: the built-in map that matches
    """
    out: Path | None = None
    format: str = "mp4"
    size: tuple[int, int] = (1280, 720)
    frames: tuple[int, int] | None = None
    camera: str = "score"
    hud: bool | None = None
    shadows: bool = True
    msaa: int | None = None
    samples: int = 16
    denoise: bool = True
    still: int | None = None
    resume: bool = False
    progress: bool | None = None
    id_channel: bool = True
    character: bool = True
    character_path: Path | None = None
    map_path: Path | None = None
    select: tuple[int, ...] | None = None
    start_number: int = 0
    segment: bool = False

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise RenderError(f"unknown format {self.format!r} (choose from {', '.join(FORMATS)})")
        if self.camera not in RENDER_CAMERAS:
            raise RenderError(f"unknown camera {self.camera!r} (choose from {', '.join(RENDER_CAMERAS)})")
        w, h = (int(v) for v in self.size)
        object.__setattr__(self, "size", (w, h))
        if not (16 <= w <= 8192 and 16 <= h <= 8192):
            raise RenderError(f"image size {w}x{h} is outside 16..8192 pixels")
        if self.format == "mp4" and self.still is None and (w % 2 or h % 2):
            raise RenderError(f"MP4 (yuv420p) needs an even width and height, got {w}x{h}")
        if self.msaa is not None and int(self.msaa) not in MSAA_CHOICES:
            raise RenderError(f"msaa {self.msaa} is not one of {', '.join(map(str, MSAA_CHOICES))}")
        if int(self.samples) < 1:
            raise RenderError("--samples must be at least 1")
        if self.still is not None and self.format == "mp4":
            raise RenderError("a still is a png or exr image, not an mp4")
        if self.resume and (self.format == "mp4" or self.still is not None):
            raise RenderError("--resume works for png and exr sequences, not mp4 or a still")
        if self.frames is not None:
            object.__setattr__(self, "frames", (int(self.frames[0]), int(self.frames[1])))
        if self.select is not None:
            object.__setattr__(self, "select", check_selection(self.select, 1 << 62))
        object.__setattr__(self, "start_number", check_start_number(self.start_number))
        if self.start_number and (self.format == "mp4" or self.still is not None):
            raise RenderError("--start-number numbers the files of png and exr sequences, "
                              "not an mp4 or a still")
        if self.segment and (self.format != "mp4" or self.still is not None):
            raise RenderError("an MP4 segment (segment=True) is an mp4")
        if self.out is not None:
            object.__setattr__(self, "out", Path(self.out))
        for k in ("character_path", "map_path"):
            if getattr(self, k) is not None:
                object.__setattr__(self, k, Path(getattr(self, k)))

    @property
    def range(self) -> tuple[int, int]:
        """The half-open span of the frames (first, last + 1); only on resolved options."""
        if self.still is not None:
            return self.still, self.still + 1
        if self.frames is None:
            raise RenderError("the options are not resolved against a timeline")
        return self.frames

    @property
    def selection(self) -> tuple[int, ...]:
        """The timeline frames to render, in order; only on resolved options."""
        if self.still is not None:
            return (int(self.still),)
        if self.select is None:
            raise RenderError("the options are not resolved against a timeline")
        return self.select

    def resolved(self, timeline, engine: str = "pyrender") -> "RenderOptions":
        """These options checked against ``timeline`` and ``engine``, defaults filled in:
        the frame range, the HUD, MSAA and, for sequences, the '####' pattern."""
        if engine not in ENGINES:
            raise RenderError(f"unknown engine {engine!r} (choose from {', '.join(ENGINES)})")
        if self.out is None:
            raise RenderError("no output path given")
        if engine == "pyrender" and not self.character:
            raise RenderError("the empty stage (character=False) is a Blender engine option")
        if engine == "pyrender" and self.still is not None and self.format != "png":
            raise RenderError("a pyrender still is a png")
        n = timeline.num_frames
        if n == 0:
            raise RenderError("the timeline has no frames")
        frames = self.frames
        if self.still is not None:
            if not 0 <= int(self.still) < n:
                raise RenderError(f"frame {self.still} is outside the timeline's 0..{n - 1}")
            sel = (int(self.still),)
        elif self.select is not None:
            sel = check_selection(self.select, n)
            if frames is not None and tuple(frames) != (sel[0], sel[-1] + 1):  # resolved: the span
                raise RenderError("give frames (a half-open range) or select, not both")
        else:
            a, b = (0, n) if frames is None else frames
            if not (0 <= a < b <= n):
                raise RenderError(f"frame range {a}-{b} is outside the timeline's 0-{n} (half-open)")
            sel = tuple(range(a, b))
        frames = (sel[0], sel[-1] + 1)
        hud = (self.format == "mp4") if self.hud is None else bool(self.hud)
        # EXR sequences are antialiased by default too: their alpha is a compositor's matte
        msaa = (STILL_MSAA if self.still is not None or self.format == "exr" else DEFAULT_MSAA) \
            if self.msaa is None else int(self.msaa)
        out = self.out
        if self.still is None and self.format != "mp4":
            out = sequence_pattern(out, self.format)
        return replace(self, frames=frames, select=sel, hud=hud and self.format != "exr",
                       msaa=msaa, out=out)


def render(timeline, options: RenderOptions, engine: str = "pyrender") -> RenderReport:
    """Render ``timeline`` as ``options`` say with ``engine`` (see ENGINES); returns the
    report. Raises RenderError (bad options, the engine failed) and KeyboardInterrupt on
    Ctrl-C/SIGTERM, with no partial file left under a final name."""
    opts = options.resolved(timeline, engine)
    return add_music(timeline, opts, lambda o: _resumed(timeline, o, engine))


def add_music(timeline, opts: RenderOptions, run) -> RenderReport:
    """``run(opts) -> report`` with the score's music added to what it writes: muxed into
    an MP4, a sidecar WAV beside a sequence (``render.audio.with_music``, MUSIC #17). A
    stepped or listed MP4 stays silent, with a warning: its frames are not contiguous in
    time, so no track can follow them."""
    from sequencer.render.audio import plan_track, with_music
    if opts.format == "mp4" and opts.still is None and not is_contiguous(opts.selection) \
            and plan_track(timeline.plan) is not None:
        print("warning: a stepped or listed frame selection gives a silent MP4 (its "
              "frames are not contiguous in time, so the music cannot follow them)",
              file=sys.stderr)
        return run(opts)
    return with_music(timeline, opts, run)


def _resumed(timeline, opts: RenderOptions, engine: str) -> RenderReport:
    """--resume: drop the frames whose file exists, then the engine; any engine."""
    t0 = time.perf_counter()
    skipped = 0
    if opts.resume:
        from sequencer.render.writers import sequence_path
        todo = tuple(k for k in opts.selection
                     if not sequence_path(opts.out, k + opts.start_number).exists())
        skipped = len(opts.selection) - len(todo)
        if not todo:
            return RenderReport([], 0, skipped, time.perf_counter() - t0)
        opts = replace(opts, select=todo, frames=(todo[0], todo[-1] + 1), resume=False)
    rep = run_engine(timeline, opts, engine)
    return replace(rep, skipped=rep.skipped + skipped, seconds=time.perf_counter() - t0)


def run_engine(timeline, opts: RenderOptions, engine: str, **kw) -> RenderReport:
    """The engine's own render of resolved options: no music, no resume (``render`` adds
    both; the render farm's chunks call this). ``kw`` go to the engine
    (``frames_of=`` a prepared ``loop.TimelineFrames`` for pyrender)."""
    if engine == "pyrender":
        from sequencer.render.loop import render_pyrender
        return render_pyrender(timeline, opts, **kw)
    from sequencer.render.blender import render_bpy
    return render_bpy(timeline, opts, engine, **kw)


PROGRESS_INTERVAL_S = 5.0
"""Seconds between two plain progress lines (stdout not a terminal)."""


def progress_bar(enabled: bool | None, total: int, label: str = "render"):
    """The progress display of a render (frames done, fps, elapsed, eta), used like
    rich's Progress: ``with p: t = p.add_task(..., total=n, fps=0.0); p.update(t,
    advance=1 or completed=k, fps=...)``.

    enabled None: when stdout is not a terminal (a pipe, a farm's log), one plain line on
    stdout every PROGRESS_INTERVAL_S seconds and one at the end
    (``render: 120/1392 frames (9%), 14.20 fps, eta 1m29s``); on a terminal, a rich bar
    on stderr (when stderr is one too). True: the bar on a terminal, else the lines.
    False: nothing. A function: called with the frames done (the render farm's workers
    report through it) and nothing shown."""
    if callable(enabled):
        return _ProgressLines(total, label, None, enabled)
    from rich.console import Console
    from rich.progress import (BarColumn, MofNCompleteColumn, Progress, TextColumn,
                               TimeElapsedColumn, TimeRemainingColumn)
    console = Console(stderr=True)
    if enabled is not False:
        tty_out = bool(getattr(sys.stdout, "isatty", lambda: False)())
        if enabled is None and not tty_out or enabled and not console.is_terminal:
            return _ProgressLines(total, label, sys.stdout)
        enabled = console.is_terminal
    return Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[fps]:5.1f} fps"), TimeElapsedColumn(),
                    TextColumn("eta"), TimeRemainingColumn(), console=console,
                    disable=not enabled, transient=False)


def _clock(seconds: float) -> str:
    if math.isnan(seconds) or math.isinf(seconds):
        return "?"
    s = int(round(seconds))
    if s >= 3600:
        return f"{s // 3600}h{s % 3600 // 60:02d}m"
    return f"{s // 60}m{s % 60:02d}s"


class _ProgressLines:
    """rich Progress's add_task/update for a log: plain lines, flushed, at most one every
    PROGRESS_INTERVAL_S seconds, and a last one when the block ends normally. The fps is
    frames done over the time since the block began (what a farm's log wants)."""

    def __init__(self, total: int, label: str, stream, callback=None):
        self.total, self.label, self.stream = int(total), label, stream
        self.callback = callback
        self.done, self.description = 0, ""
        self.t0 = self.last = time.monotonic()

    def __enter__(self):
        self.t0 = self.last = time.monotonic()
        return self

    def __exit__(self, exc_type, *_):
        if exc_type is None and self.callback is None:
            self._print()
        return False

    def add_task(self, description="", total=None, **_):
        self.description = description
        if total is not None:
            self.total = int(total)
        return 0

    def update(self, task=0, *, advance=None, completed=None, total=None, description=None, **_):
        if total is not None:
            self.total = int(total)
        if description is not None:
            self.description = description
        if completed is not None:
            self.done = int(completed)
        if advance:
            self.done += int(advance)
        if self.callback is not None:
            self.callback(self.done)
        elif time.monotonic() - self.last >= PROGRESS_INTERVAL_S:
            self._print()

    def line(self) -> str:
        el = time.monotonic() - self.t0
        fps = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / fps if fps > 0 else float("nan")
        pct = 100.0 * self.done / self.total if self.total else 100.0
        label = self.label
        if "{" in label:
            from types import SimpleNamespace
            from rich.text import Text
            try:
                desc = Text.from_markup(str(self.description)).plain
            except Exception:  # noqa: BLE001 (a label is cosmetic)
                desc = str(self.description)
            try:
                label = label.format(task=SimpleNamespace(description=desc))
            except (KeyError, AttributeError, IndexError, ValueError):
                pass
        label = " ".join(label.split())
        return (f"{label}: {self.done}/{self.total} frames ({pct:.0f}%), {fps:.2f} fps, "
                f"eta {_clock(eta) if self.done < self.total else '0m00s'}")

    def _print(self) -> None:
        self.last = time.monotonic()
        try:
            print(self.line(), file=self.stream, flush=True)
        except (OSError, ValueError):   # a closed pipe: progress is not worth failing for
            pass
