"""Move names given on the command line (``import --as``, ``loop --as``): checked before
they become a state name and a file name in a user library.

A name must:

1. be a word of the score language: a letter or '_' then letters, digits, '_', '.' or '-'
   (``NAME_PATTERN``, the score parser's word grammar), at most ``MAX_NAME_CHARS`` long, so
   no space, quote, '#', path separator or non-ASCII look-alike; and contain no '..';
2. not be a word the score reads as something else: a frame time (``f30``), a bar/beat
   unit, an option (``x``, ``x2``, ``for``, ``hold``, ``speed``) or a directive;
3. not shadow a built-in state or group (``toprock``, ``headspin``...) unless
   ``allow_shadow`` is given;
4. give a clip path, ``LIBRARY/clips/built/NAME.npz``, that resolves inside the library
   folder (symlinks followed).

Errors are ``MoveNameError`` (a SequencerError: exit 2) naming the option and the rule.
"""
from __future__ import annotations

import re
from pathlib import Path

from sequencer.core.errors import SequencerError
from sequencer.core.text import printable

__all__ = ["check_move_name", "MoveNameError", "NAME_PATTERN", "MAX_NAME_CHARS", "RESERVED_WORDS",
           "clip_path"]

NAME_PATTERN = r"[A-Za-z_][A-Za-z0-9_.\-]*\Z"
"""The score language's word (sequencer.score.parse._WORD_RE; a test keeps them equal)."""
_NAME_RE = re.compile(NAME_PATTERN)
_TIME_LIKE_RE = re.compile(r"(f[0-9]+|x[0-9].*)\Z")
MAX_NAME_CHARS = 64
RESERVED_WORDS = frozenset({"bar", "bars", "beat", "beats", "x", "for", "hold", "speed", "on", "with",
                            "layer", "look",
                            "title", "fps", "tempo", "skill", "end", "music", "sync"})


class MoveNameError(SequencerError):
    """A move name from the command line that the library cannot take (exit 2)."""


def clip_path(library: str | Path, name: str) -> Path:
    """Where a user library keeps the clip of ``name`` (as sequencer.cli.mocap does)."""
    return Path(library) / "clips" / "built" / f"{name}.npz"


def _builtin_names() -> set[str]:
    from sequencer.library.manifest import load_library
    lib = load_library()
    return set(lib.states) | set(lib.groups)


def check_move_name(name: str, library: str | Path, *, allow_shadow: bool = False,
                    option: str = "--as", builtin: set[str] | None = None) -> str:
    """``name`` if a user library folder ``library`` may take it as a new move, else
    MoveNameError. builtin: the built-in state and group names (default: the manifest's)."""
    shown = f"{option} '{printable(name)[:80]}'"

    def bad(why: str) -> MoveNameError:
        return MoveNameError(f"{shown}: {why}")
    if not isinstance(name, str) or name == "":
        raise bad("a move name cannot be empty")
    if len(name) > MAX_NAME_CHARS:
        raise bad(f"a move name is at most {MAX_NAME_CHARS} characters")
    if any(c in name for c in "/\\") or ".." in name:
        raise bad("a move name cannot contain a path separator or '..': it is not a path")
    if any(c.isspace() for c in name):
        raise bad("a move name cannot contain spaces (a score could not request it)")
    if not _NAME_RE.match(name):
        if name[:1].isdigit() or name[:1] in "+-.@" or ":" in name:
            raise bad("a move name cannot look like a time or a number")
        raise bad("a move name is a letter or '_' followed by letters, digits, '_', '.' or '-' "
                  "(like 'headspin.tick')")
    if _TIME_LIKE_RE.match(name) or name in RESERVED_WORDS:
        raise bad("a score would read this as a time, an option or a directive, not a move")
    names = _builtin_names() if builtin is None else set(builtin)
    if name in names and not allow_shadow:
        raise bad(f"'{name}' is a built-in move; choose another name (or allow shadowing it)")
    root = Path(library).resolve()
    target = clip_path(library, name).resolve()
    if not target.is_relative_to(root):
        raise bad(f"the clip would be written outside the library folder {root} ({target})")
    return name

