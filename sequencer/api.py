"""The public Python API: the stages as functions a pipeline can call (docs/api.md).

    import sequencer
    score = sequencer.load_score("my.txt")
    plan = sequencer.resolve(score)
    timeline = sequencer.bake(plan)
    sequencer.render(timeline, "renders/my.mp4", size=(640, 360))
    sequencer.export(timeline, "renders/my.glb")

or all at once: ``sequencer.render_score("my.txt", "renders/my.mp4", size=(640, 360))``.

Every function takes and returns the pipeline's plain data (``Score``, ``Plan``,
``Timeline``); ``library`` is a ``MoveLibrary`` (``load_library``) or ``None`` for the
built-in one. Errors are the typed exceptions of ``sequencer.core.errors`` - bad input a
``SequencerError`` subclass (``ScoreError`` with its diagnostics, ``AssetError``,
``RenderError``), a failed write an ``OutputError`` - never ``SystemExit``; Ctrl-C is a
``KeyboardInterrupt`` with no partial file left. Nothing here imports the GL stack or bpy
until a render or a .blend export asks for it.
"""
from __future__ import annotations

from dataclasses import fields
from pathlib import Path

from sequencer.core.errors import RenderError

__all__ = ["load_library", "load_score", "parse_score", "resolve", "bake", "render", "export",
           "render_score"]

EXPORT_SUFFIXES = (".bvh", ".glb", ".blend")


def load_library(library_dirs=None):
    """The built-in move library, plus user libraries (folders holding a library.toml)."""
    from sequencer.pipeline import library_for
    return library_for(library_dirs)


def _library(library):
    return load_library() if library is None else library


def load_score(path, library=None):
    """Read and parse a score file with ``library``'s move names (suggestions, group
    defaults, one-shots, speed limits). Raises ScoreError (with ``.diagnostics``)."""
    from sequencer.pipeline import score_for
    return score_for(path, _library(library))


def parse_score(text: str, path: str = "<score>", library=None):
    """Parse score text (``path`` names it in diagnostics). Raises ScoreError."""
    from sequencer.score import parse_score as parse
    lib = _library(library)
    return parse(text, path, lib.requestable_names, lib.group_defaults,
                 one_shots=lib.one_shots, max_speeds=lib.max_speeds, layer_names=list(lib.layers))


def resolve(score, library=None, *, react: bool = False):
    """Score -> Plan with the state machine (``react``: notice requests at their time
    instead of arriving on time). Raises UnknownMoveError / UnreachableMoveError."""
    from sequencer.pipeline import plan_for
    return plan_for(score, _library(library), react=react)


def bake(plan, library=None):
    """Plan -> Timeline (every frame's pose), with the library's clips."""
    from sequencer.pipeline import timeline_for_plan
    return timeline_for_plan(plan, _library(library))


def _options(out, options: dict):
    """RenderOptions from keyword options (its field names; ``format`` defaults from the
    extension of ``out``). An unknown option is a RenderError, not a TypeError."""
    from sequencer.render.front import FORMAT_OF_EXTENSION, RenderOptions
    names = {f.name for f in fields(RenderOptions)} - {"out"}
    unknown = sorted(set(options) - names)
    if unknown:
        raise RenderError(f"unknown render option(s) {', '.join(unknown)} "
                          f"(choose from {', '.join(sorted(names))})")
    options = dict(options)
    if "format" not in options:
        options["format"] = FORMAT_OF_EXTENSION.get(Path(out).suffix.lower(), "mp4")
    options.setdefault("progress", False)
    try:
        return RenderOptions(out=Path(out), **options)
    except (TypeError, ValueError) as e:
        raise RenderError(f"bad render option: {e}") from None


def render(timeline, out, *, engine: str = "pyrender", **options):
    """Render a Timeline to ``out`` (an .mp4, a ``name.####.exr``/``.png`` sequence, or a
    still with ``still=FRAME``). ``options`` are RenderOptions' fields (size, frames,
    camera, hud, shadows, msaa, samples, denoise, still, resume, progress, format, ...).
    Returns a RenderReport (paths, frames, skipped, seconds)."""
    from sequencer.render.front import render as render_with
    return render_with(timeline, _options(out, options), engine)


def export(timeline, out):
    """Write a Timeline's animation: ``.bvh`` (generic skeleton, centimetres), ``.glb``
    (glTF 2.0 binary, skinned) or ``.blend`` (a Blender scene; needs bpy). Returns the path."""
    out = Path(out)
    ext = out.suffix.lower()
    if ext not in EXPORT_SUFFIXES:
        raise RenderError(f"{out}: export writes {', '.join(EXPORT_SUFFIXES)}, not {ext or 'no extension'}")
    if ext == ".blend":
        from sequencer.render.blender import export_blend as write
    else:
        from sequencer.formats.export import export_bvh, export_glb
        write = export_bvh if ext == ".bvh" else export_glb
    write(timeline, out)
    return out


def render_score(score, out, *, react: bool = False, library_dirs=None, engine: str = "pyrender",
                 **options):
    """A score file (or a baked .npz timeline) rendered to ``out`` in one call: load the
    library, parse, resolve, bake, render. ``options`` as for ``render``."""
    from sequencer.pipeline import load_any_timeline
    opts = _options(out, options)  # bad options fail before the score is baked
    timeline = load_any_timeline(score, react=react, library_dirs=library_dirs)
    from sequencer.render.front import render as render_with
    return render_with(timeline, opts, engine)
