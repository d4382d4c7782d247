"""Options and click types shared by the `sequence` commands.

One declaration per option, so that every command spells, types and checks it the same
way: ``--library`` is always an existing folder (click checks that it exists), ``-o/--out``
is always a file path, ``--react``/``--strict``/``--json`` are always flags, and a size is
always ``WIDTHxHEIGHT`` within bounds; the render options (``--camera``, ``--no-shadows``,
``--msaa``, ``--quiet``) read the same in ``render`` and ``reel``. Each decorator takes an
optional ``help`` so that a command can say what the option means for it. ``console()`` is
the rich Console the table-printing commands share.
"""
from __future__ import annotations

import re
from pathlib import Path

import click

__all__ = ["LIBRARY_DIR", "USER_LIBRARY_DIR", "INPUT_FILE", "OutputFile", "OUTPUT_FILE", "Size", "SIZE",
           "library_option", "library_dir_option", "user_library_option", "react_option",
           "strict_option", "json_option", "out_option", "size_option", "CAMERAS",
           "camera_option", "no_shadows_option", "msaa_option", "quiet_option", "console",
           "character_options", "load_character_option"]

# an existing user library folder (library.toml + clips/built/)
LIBRARY_DIR = click.Path(exists=True, file_okay=False, path_type=Path)
# the library folder the mocap commands write into: created on the first `sequence import`
USER_LIBRARY_DIR = click.Path(file_okay=False, path_type=Path)
# a file to read (a score, a timeline, a take)
INPUT_FILE = click.Path(exists=True, dir_okay=False, path_type=Path)


class OutputFile(click.Path):
    """A file to write: not a directory, and (when ``suffixes`` are given) named with one of
    them, e.g. ``OutputFile((".bvh", ".glb"))``. Its folder is checked by the writer."""

    def __init__(self, suffixes=()):
        super().__init__(dir_okay=False, path_type=Path)
        self.suffixes = tuple(s.lower() for s in suffixes)

    def convert(self, value, param, ctx):
        path = super().convert(value, param, ctx)
        if self.suffixes and path.suffix.lower() not in self.suffixes:
            ends = ", ".join(self.suffixes[:-1]) + " or " if len(self.suffixes) > 1 else ""
            self.fail(f"{path}: the name must end in {ends}{self.suffixes[-1]}", param, ctx)
        return path


OUTPUT_FILE = OutputFile()


class Size(click.ParamType):
    """``WIDTHxHEIGHT`` in pixels -> ``(width, height)``, each within [lo, hi]; optionally even."""

    name = "WxH"

    def __init__(self, lo: int = 16, hi: int = 8192, even: bool = False):
        self.lo, self.hi, self.even = int(lo), int(hi), bool(even)

    def convert(self, value, param, ctx):
        if isinstance(value, tuple):
            w, h = value
        else:
            m = re.fullmatch(r"\s*([0-9]{1,5})\s*[xX]\s*([0-9]{1,5})\s*", str(value or ""))
            if not m:
                self.fail(f"{value!r} is not WIDTHxHEIGHT (e.g. 1280x720)", param, ctx)
            w, h = int(m.group(1)), int(m.group(2))
        if not (self.lo <= w <= self.hi and self.lo <= h <= self.hi):
            self.fail(f"{w}x{h}: width and height must be {self.lo}..{self.hi}", param, ctx)
        if self.even and (w % 2 or h % 2):
            self.fail(f"{w}x{h}: MP4 (H.264, yuv420p) needs an even width and height", param, ctx)
        return int(w), int(h)


SIZE = Size()


def library_option(help: str = "A user library folder to add (repeatable)."):
    """``--library DIR`` (repeatable) -> ``library_dirs``: a tuple of existing folders."""
    return click.option("--library", "library_dirs", multiple=True, type=LIBRARY_DIR, help=help)


def library_dir_option(help: str = "Library folder (library.toml + clips/built/); "
                                   "default: the built-in library."):
    """``--library DIR`` (once) -> ``library_dir``: an existing folder, or None."""
    return click.option("--library", "library_dir", type=LIBRARY_DIR, default=None, help=help)


def user_library_option(help: str = "User library folder (library.toml + clips/built/); "
                                    "created when missing."):
    """``--library DIR`` (once) -> ``library_dir``: the user library the mocap commands write."""
    return click.option("--library", "library_dir", type=USER_LIBRARY_DIR, default=Path("library"),
                        show_default=True, help=help)


def react_option(help: str = "Seed timing: notice requests at their time, take the next exit."):
    """``--react`` -> ``react``."""
    return click.option("--react", is_flag=True, help=help)


def strict_option(help: str = "Treat warnings as errors."):
    """``--strict`` -> ``strict``."""
    return click.option("--strict", is_flag=True, help=help)


def json_option(help: str = "Write JSON to stdout."):
    """``--json`` -> ``as_json``."""
    return click.option("--json", "as_json", is_flag=True, help=help)


def out_option(help: str = "The file to write.", default=None, required: bool = False,
               show_default: bool = False, suffixes=()):
    """``-o/--out FILE`` -> ``out``: a file path, named with one of ``suffixes`` when given."""
    return click.option("-o", "--out", "out", type=OutputFile(suffixes) if suffixes else OUTPUT_FILE,
                        default=default, required=required, show_default=show_default, help=help)


def size_option(default: str = "1280x720", even: bool = False,
                help: str = "WIDTHxHEIGHT in pixels."):
    """``--size WxH`` -> ``size``: ``(width, height)``, 16..8192 each (even when asked)."""
    return click.option("--size", type=Size(even=even) if even else SIZE, default=default,
                        show_default=True, help=help)


CAMERAS = ("score", "follow", "orbit", "front", "side")  # sequencer.render.camera.RENDER_CAMERAS


def camera_option(default: str = "score"):
    """``--camera score|follow|orbit|front|side`` -> ``camera``."""
    return click.option("--camera", type=click.Choice(CAMERAS), default=default, show_default=True,
                        help="Camera: the score's shots (its camera lines, else automatic "
                             "direction), or one path for the whole take: follow the dancer, "
                             "orbit, or a fixed front or side view.")


def no_shadows_option():
    """``--no-shadows`` -> ``no_shadows``."""
    return click.option("--no-shadows", is_flag=True, help="Faster: no shadow map.")


def msaa_option(default: str | None = "0",
                help: str = "Multisamples per pixel: 4 smooths edges, 0 is faster."):
    """``--msaa 0|4`` -> ``msaa`` (a string, or None when the command decides)."""
    return click.option("--msaa", type=click.Choice(["0", "4"]), default=default,
                        show_default=default is not None, help=help)


def quiet_option():
    """``--quiet`` -> ``quiet``."""
    return click.option("--quiet", is_flag=True, help="No progress bar.")


def character_options(f):
    """--character PATH (a skinned humanoid: .glb/.gltf/.vrm/.fbx) and --map MAP.toml."""
    f = click.option("--map", "map_path", type=INPUT_FILE, default=None, metavar="MAP.toml",
                     help="Joint map of --character onto the generic skeleton ([joints] "
                          "\"its joint\" = \"generic joint\"); default: the built-in map "
                          "(Mixamo, VRM, Unreal, Reallusion CC) that matches.")(f)
    return click.option("--character", "character_path", type=INPUT_FILE, default=None,
                        metavar="PATH",
                        help="Dance with this skinned humanoid (.glb/.gltf, .vrm, .fbx) "
                             "instead of the default character.")(f)


def load_character_option(character_path, map_path, skeleton=None):
    """The Character for --character/--map (the default one when neither is given);
    a bad file is an AssetError (exit 2) naming what is missing."""
    from sequencer.character.rig import character_for
    return character_for(character_path, map_path, skeleton)


def console():
    """A rich Console; wide when the output is not a terminal (logs, pipes, CI)."""
    from rich.console import Console
    c = Console()
    return c if c.is_terminal else Console(width=200)
