"""The move manifest's field readers: each reads one value of a TOML table and says, in an
AssetError naming the file, what is wrong with it (sequencer.library.manifest's rules).

One copy, shared by the manifest's loaders (states, groups, bridges, limits).
"""
from __future__ import annotations

import math
from pathlib import Path

from sequencer.core.errors import AssetError

__all__ = ["SPEED_RANGE", "SPEED_MIN_DEFAULT"]


def _err(path, msg) -> AssetError:
    return AssetError(f"{path}: {msg}")


def _ints(v, path, what) -> tuple[int, ...]:
    if not isinstance(v, list) or not all(isinstance(x, int) and not isinstance(x, bool) for x in v):
        raise _err(path, f"{what} must be a list of integers")
    return tuple(v)


#: play-rate multipliers a manifest may declare (speed_min, speed_default, speed_max)
SPEED_RANGE = (0.05, 10.0)
#: the default lowest speed a score may ask for (a state may declare its own speed_min)
SPEED_MIN_DEFAULT = 0.25
#: a user's own manifest entries carry this key (their file, for messages); not TOML
_SOURCE = "\0source"


def _num(d, key, default, path, what, lo=None, hi=None):
    v = d.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise _err(path, f"{what}: {key} must be a finite number, not {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise _err(path, f"{what}: {key} = {v!r} is outside {lo:g}..{hi:g}")
    return float(v)


def _text(d, key, path, what, default=None, required=False):
    """d[key] as text (default when absent); a list or a number is an error."""
    v = d.get(key, default)
    if v is None and not required:
        return None
    if not isinstance(v, str) or (required and not v):
        raise _err(path, f"{what}: {key} must be text, not {v!r}")
    return v


def _tables(data, key, path) -> list[dict]:
    """The [[key]] entries, each a table."""
    v = data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(e, dict) for e in v):
        raise _err(path, f"[[{key}]] must be an array of tables")
    return v


def _where(entry: dict, path: Path) -> Path:
    """The file an entry came from (a user manifest's, or ``path``)."""
    return entry.get(_SOURCE, path)
