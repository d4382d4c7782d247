"""A loop cut from a take, written as a clip key file (assets/clips/keys/README.md).

So that a move built from motion capture is rebuilt by the same pipeline as the authored
ones (``python -m sequencer.authoring.build``: grounding, contact cleanup, the declared
contacts, the linter's exemptions), and a fresh clone needs no third-party file, the
loop's every frame becomes a ``[[key]]``: the root position and orientation, and each
joint's local rotation. A periodic cubic spline through keys on every frame gives those
frames back exactly, so the key file *is* the retargeted data, in text.

The per-cycle root delta (yaw plus a floor translation) becomes ``spin_deg``: a turn with
a shift on the floor is a turn about one fixed point, so the take is moved to put that
point at the origin (the spin's pivot) and the keys are written in the body's frame (the
spin taken out) for the build to put back. An Euler channel that winds over the cycle (a whole turn) goes to ``[cycle]``.
Hand-written settings of an existing key file (where the take came from, declared sweeps
and impacts, airborne frames, grounding) are kept when it is written again.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sequencer.core import quat as Q
from sequencer.core.clip import Clip
from sequencer.core.errors import AssetError
from sequencer.core.files import atomic_write, read_toml
from sequencer.core.floor import lowest_surface
from sequencer.core.kinematics import forward_kinematics

__all__ = ["loop_key_text", "write_loop_keys", "KEPT_SETTINGS", "cycle_pivot"]

#: settings of an existing key file that a rewrite keeps (written by hand)
KEPT_SETTINGS = ("source", "ground", "lift", "snap", "airborne", "sweep", "impact",
                 "entry_frame")
ROOT_ORDER = "YXZ"       # the key files' root_rot = [yaw, pitch, roll]
#: hands and feet held where the take puts them down (see ``_plants``)
PLANT_EFFECTORS = ("palm_l", "palm_r", "foot_l", "foot_r")
_END_JOINT = {"palm_l": "wrist_l", "palm_r": "wrist_r", "foot_l": "ankle_l", "foot_r": "ankle_r"}
PLANT_GAP_M = 0.03          # surface within this of the floor ...
PLANT_MIN_FRAMES = 4        # ... on this many frames running: a plant
PLANT_CLEARANCE_M = 0.005   # a held effector's surface this far above the floor
JOINT_ORDER = "XYZ"      # and joint = [x, y, z]


def cycle_pivot(yaw_rad: float, translation: np.ndarray) -> np.ndarray:
    """[x, z] of the point the floor transform (yaw about +Y, then ``translation``) leaves
    in place: p = R p + t. A transform without a turn has none (an AssetError)."""
    if abs(np.sin(yaw_rad / 2.0)) < 1e-3:
        raise AssetError("the loop does not turn; a loop that travels without turning "
                         "cannot be written as a key file (its keys have no cycle translation)")
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    # R_yaw maps (x, z) to (x cos + z sin, -x sin + z cos); solve (I - R) p = t
    m = np.array([[1.0 - c, -s], [s, 1.0 - c]])
    t = np.asarray(translation, dtype=np.float64)
    return np.linalg.solve(m, np.array([t[0], t[2]]))


def _euler_track(q: np.ndarray, order: str) -> tuple[np.ndarray, np.ndarray]:
    """(keys (L, 3) degrees, winding (3,) degrees) of the rotations q (L + 1, 4), whose last
    sample is the first again: unwrapped Euler angles and how far each turns per cycle."""
    e = Q.to_euler(Q.hemisphere_continuous(q), order)
    e = np.degrees(np.unwrap(np.radians(e), axis=0))
    wind = np.round((e[-1] - e[0]) / 360.0) * 360.0
    return e[:-1], wind


def _num(x: float) -> str:
    s = f"{float(x):.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _fmt(v) -> str:
    return "[" + ", ".join(_num(x) for x in v) + "]"


def loop_key_text(clip: Clip, skeleton, header: list[str], kept: dict | None = None) -> str:
    """The key file text of the loop ``clip`` (see the module docstring); ``header`` lines
    become comments at the top, ``kept`` settings (KEPT_SETTINGS) follow them."""
    if not clip.loop:
        raise AssetError(f"clip {clip.name!r} is not a loop")
    L = clip.num_frames
    yaw = np.radians(clip.cycle_yaw_deg)
    pivot = cycle_pivot(yaw, clip.cycle_translation)
    c3 = np.array([pivot[0], 0.0, pivot[1]])
    rot, tr = clip.sample(np.arange(L + 1, dtype=np.float64))      # the last = frame 0 moved
    rot, tr = np.asarray(rot, np.float64), np.asarray(tr, np.float64)
    psi = yaw * np.arange(L + 1) / L
    back = Q.yaw_quat(-psi)
    # the fixed point is moved to the origin (the baker places every segment on the floor
    # anyway): the build spins about the pivot but gives its loops no cycle translation,
    # which a pivot off the origin needs for a spin other than whole turns
    root_b = Q.rotate(back, tr - c3)
    rot_b = rot.copy()
    rot_b[:, 0] = Q.multiply(back, rot[:, 0])
    chans: dict[str, np.ndarray] = {"root": root_b[:-1]}
    cycle: dict[str, np.ndarray] = {}
    for j, name in enumerate(skeleton.names):
        if j and np.allclose(Q.canonical(rot_b[:, j]), Q.identity((L + 1,)), atol=1e-6):
            continue
        keys, wind = _euler_track(rot_b[:, j], ROOT_ORDER if j == 0 else JOINT_ORDER)
        ch = "root_rot" if j == 0 else name
        ramp = np.arange(L)[:, None] / L * wind[None]
        chans[ch] = keys - ramp
        if np.any(wind):
            cycle[ch] = wind
    plants = _plants(skeleton, rot, tr - c3, psi, L, (kept or {}).get("sweep", []),
                     bool((kept or {}).get("ground", False)))
    out = [f"# {h}" if h else "#" for h in header]
    out += ["", 'kind = "loop"', f"frames = {L}", f"fps = {clip.fps:g}",
            f"spin_deg = {clip.cycle_yaw_deg:.4f}"]
    for k in KEPT_SETTINGS:
        if kept and k in kept:
            out.append(_toml_value(k, kept[k]))
    if cycle:
        out += ["", "[cycle]"] + [f"{ch} = {_fmt(v)}" for ch, v in cycle.items()]
    for p in plants:
        out += ["", "[[plant]]"] + [f"{k} = {v}" for k, v in p.items()]
    for f in range(L):
        out += ["", "[[key]]", f"frame = {f}"]
        out += [f"{ch} = {_fmt(v[f])}" for ch, v in chans.items()]
    return "\n".join(out) + "\n"


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) of each run of True in a cyclic mask; last may pass len(mask) (a run
    across the seam)."""
    n = len(mask)
    if mask.all():
        return [(0, n - 1)]
    start = int(np.argmin(mask))                 # a False frame: runs do not wrap past it
    out, f = [], None
    for i in range(start, start + n + 1):
        on = bool(mask[i % n]) and i < start + n
        if on and f is None:
            f = i
        elif not on and f is not None:
            out.append((f, i - 1))
            f = None
    return [(a % n, a % n + (b - a)) for a, b in out]


def _plants(skeleton, rot, tr, psi, L, sweeps, grounded: bool) -> list[dict]:
    """``[[plant]]`` tables for the hands and feet the take puts down: a run of at least
    PLANT_MIN_FRAMES frames with the surface within PLANT_GAP_M of the floor (not declared
    a sweep there) is held at its mean spot on the floor, fingers / toes as at its middle
    frame, so a hand the retargeted arm drags (our arms are not the performer's) stays
    planted. ``tr`` is the root track with the pivot at the origin. ``grounded``: the key
    file grounds the clip (``ground = true``: the build puts the lowest body surface on the
    floor on every frame), so heights count from each frame's lowest surface."""
    pos, wrot = forward_kinematics(skeleton, rot[:L], tr[:L])
    floor = lowest_surface(pos, skeleton.radius) if grounded else np.zeros(L)
    out = []
    for eff in PLANT_EFFECTORS:
        if eff not in skeleton.names:
            continue
        j = skeleton.index(eff)
        end = skeleton.index(_END_JOINT[eff])
        near = pos[:, j, 1] - skeleton.radius[j] - floor <= PLANT_GAP_M
        for a, b in _runs(near):
            if b - a + 1 < PLANT_MIN_FRAMES:
                continue
            frames = np.arange(a, b + 1) % L
            if any(e.get("effector") == eff and any(
                    int(e["frames"][0]) <= f <= int(e["frames"][1]) for f in frames)
                   for e in sweeps if isinstance(e, dict) and "frames" in e):
                continue
            mid = int(frames[len(frames) // 2])
            spot = pos[frames, j].mean(axis=0)
            spot[1] = skeleton.radius[j] + PLANT_CLEARANCE_M
            at = Q.rotate(Q.yaw_quat(-psi[mid]), spot)          # the body frame at mid
            heading = float(Q.yaw_angle(wrot[mid, end])) - float(psi[mid])
            heading += {"palm_l": np.pi / 2, "palm_r": -np.pi / 2}.get(eff, 0.0)
            out.append({"effector": f'"{eff}"', "start": str(a), "end": str(b),
                        "at": _fmt(at), "at_frame": str(mid),
                        "yaw": _num(np.degrees(np.arctan2(np.sin(heading), np.cos(heading)))),
                        "ease": "2"})
    return out


def _toml_value(key: str, v) -> str:
    """``key = value`` for the kept settings (booleans, numbers, strings, lists, inline
    tables of those)."""
    def val(x):
        if isinstance(x, bool):
            return "true" if x else "false"
        if isinstance(x, (int, float)):
            return repr(x)
        if isinstance(x, str):
            return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(x, list):
            return "[" + ", ".join(val(i) for i in x) + "]"
        if isinstance(x, dict):
            return "{ " + ", ".join(f"{k} = {val(i)}" for k, i in x.items()) + " }"
        raise AssetError(f"cannot write {key} = {x!r}")
    if isinstance(v, list) and v and all(isinstance(i, dict) for i in v):
        return f"{key} = [\n" + ",\n".join("  " + val(i) for i in v) + ",\n]"
    return f"{key} = {val(v)}"


def write_loop_keys(clip: Clip, skeleton, path: str | Path, header: list[str]) -> Path:
    """Write ``loop_key_text`` to ``path`` atomically, keeping the KEPT_SETTINGS of the key
    file already there."""
    path = Path(path)
    kept = {}
    if path.exists():
        old = read_toml(path, "key file")
        kept = {k: old[k] for k in KEPT_SETTINGS if k in old}
    try:
        text = loop_key_text(clip, skeleton, header, kept)
    except AssetError as e:
        raise AssetError(f"{path}: {e}") from None
    with atomic_write(path) as f:
        f.write(text.encode("utf-8"))
    return path
