"""`python -m sequencer.authoring.build`: build assets/clips/keys/*.toml into
assets/clips/built/<clip>.npz for every state and bridge of assets/library.toml.

Deterministic: the same keys give the same bytes (zip entries get a fixed timestamp).
Options: ``--only NAME`` (repeatable) builds just those clips (and what they start from),
``--check`` runs the linter (``sequence lint``'s checks) on them after building, ``--sheets
DIR`` writes contact sheets, ``-o/--out DIR`` writes the clips elsewhere.
"""
from __future__ import annotations

import io
import sys
import zipfile
from pathlib import Path

import click

from sequencer.core.clip import Clip, save_clip
from sequencer.core.errors import AssetError, SequencerError
from sequencer.core.files import atomic_write, read_toml
from sequencer.library.manifest import load_library, DEFAULT_LIBRARY_PATH
from sequencer.core.skeleton import ASSETS_DIR, load_skeleton
from sequencer.authoring.bridge import build_bridge
from sequencer.authoring.core import build_keyed

__all__ = ["build_all", "KEYS_DIR", "BUILT_DIR", "main"]

KEYS_DIR = ASSETS_DIR / "clips" / "keys"
BUILT_DIR = ASSETS_DIR / "clips" / "built"


def _read(path: Path) -> dict:
    return read_toml(path, "key file")


def expected_lengths(library) -> dict[str, tuple[str, int, float, list]]:
    """clip -> (kind, frames, fps, exit frames) as the manifest declares it."""
    out = {}
    for s in library.states.values():
        out[s.clip] = ("loop" if s.is_loop else "oneshot", s.frames, s.fps, list(s.exit_frames))
    for b in library.bridges:
        if b.clip:
            out[b.clip] = ("bridge", b.frames, b.fps, [b.frames])
    for layer in getattr(library, "layers", {}).values():   # [[layer]]: looped upper-body clips
        out[layer.clip] = ("loop", layer.frames, layer.fps, [0])
    return out


def build_all(library=None, skeleton=None, keys_dir: Path = KEYS_DIR,
              only: set[str] | None = None) -> dict[str, Clip]:
    """Build every clip the library names (in memory): name -> Clip."""
    library = library or load_library(DEFAULT_LIBRARY_PATH)
    skeleton = skeleton or load_skeleton()
    want = expected_lengths(library)
    specs: dict[str, dict] = {}
    clips: dict[str, Clip] = {}

    def build(name, stack=()):
        if name in clips:
            return clips[name]
        if name in stack:
            raise AssetError(f"{keys_dir}/{name}.toml: bridges start from each other in a cycle")
        spec = specs.get(name) or _read(Path(keys_dir) / f"{name}.toml")
        where = str(Path(keys_dir) / f"{name}.toml")
        kind, frames, fps, exits = want.get(name, (spec.get("kind"), spec.get("frames"), spec.get("fps", 30), []))
        if spec.get("frames", frames) != frames or float(spec.get("fps", fps)) != float(fps):
            raise AssetError(f"{where}: frames/fps {spec.get('frames')}/{spec.get('fps', 30)} "
                             f"differ from the manifest's {frames}/{fps}")
        spec = {**spec, "frames": frames, "fps": fps}
        if kind != "bridge":
            spec.setdefault("exit_frames", exits)
        if "from" in spec:
            for end in (spec["from"], spec["to"]):
                build(end["clip"], stack + (name,))
            c = build_bridge(name, spec, skeleton, clips, where)
            if kind in ("loop", "oneshot") and kind == "oneshot":
                c = Clip(**{**c.__dict__, "exit_frames": tuple(exits)})
        else:
            spec.setdefault("kind", kind)
            c = build_keyed(name, spec, skeleton, where)
        clips[name] = c
        return c

    for name in sorted(want):
        if only is None or name in only:
            build(name)
    return clips


def write_clip(clip: Clip, path: Path) -> None:
    """save_clip, then rewrite the zip with fixed timestamps and modes so the bytes are
    stable (written through ``atomic_write``)."""
    save_clip(clip, path)
    with zipfile.ZipFile(path) as z:
        entries = [(i.filename, z.read(i.filename)) for i in z.infolist()]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_STORED) as z:
        for fn, data in entries:
            zi = zipfile.ZipInfo(fn, date_time=(1980, 1, 1, 0, 0, 0))
            zi.external_attr = 0o644 << 16
            z.writestr(zi, data)
    with atomic_write(path) as f:
        f.write(buf.getvalue())


@click.command(name="python -m sequencer.authoring.build", help=__doc__.split("\n\n")[0])
@click.option("--only", multiple=True, metavar="NAME", help="build only this clip (repeatable)")
@click.option("--check", is_flag=True, help="run the linter (sequence lint's checks) afterwards")
@click.option("--sheets", type=click.Path(file_okay=False, path_type=Path), metavar="DIR",
              help="write a contact sheet per clip into DIR")
@click.option("-o", "--out", type=click.Path(file_okay=False, path_type=Path), default=BUILT_DIR,
              show_default=True, help="output directory")
def main(only: tuple[str, ...], check: bool, sheets: Path | None, out: Path) -> None:
    try:
        library = load_library(DEFAULT_LIBRARY_PATH)
        skel = load_skeleton()
        clips = build_all(library, skel, only=set(only) if only else None)
        out.mkdir(parents=True, exist_ok=True)
        chosen = [(n, c) for n, c in sorted(clips.items()) if not only or n in only]
        for name, c in chosen:
            write_clip(c, out / f"{name}.npz")
        print(f"built {len(clips)} clips into {out}")
        if sheets:
            from sequencer.authoring.sheet import contact_sheet
            sheets.mkdir(parents=True, exist_ok=True)
            for name, c in chosen:
                contact_sheet(c, skel, sheets / f"{name}.png")
        if check:
            from sequencer.checks.lint import lint_library
            report = lint_library(library, clips, skel)
            print(report.format())
            if not report.ok:
                sys.exit(1)
    except SequencerError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
