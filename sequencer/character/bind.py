"""A user character's rest pose brought into the generic skeleton's frame and pose.

Characters come facing any way, in any units, standing anywhere, in a T-pose or an
A-pose. Before the timeline can drive one (``retarget``):

``canonical_rest(mesh, joint_map, skeleton)`` turns and moves the whole character (mesh,
normals and bind matrices together, so its skinning is unchanged) so that, as the
generic skeleton: its left (right hip -> left hip, through the joint map) is +X, up
(hips -> head) is +Y, so it faces +Z; its lowest vertex is on the floor (y = 0) and its
hips are over the origin; and it is brought to a human height (``stature_scale``).

Units. glTF is metres by its specification, and an FBX has already been converted to
metres by Blender's importer from the file's own ``UnitScaleFactor``; so the file's
declared height is believed when it is a human one (``HUMAN_HEIGHT_M``, child to tall
adult). Files often lie, though: a rig exported from centimetres or millimetres without
its unit, or modelled at an arbitrary size (Quaternius's Zombie: 8.2 "metres" in a file
that says its unit is the centimetre, i.e. already converted). So a height outside the
range is tried in the usual mislabelled units (cm, mm, inch); if one of them gives a
human height it is taken, and otherwise the character is scaled to the generic
skeleton's stature (its crown's top) with a warning that says so.

``rest_alignment(mesh, joint_map, skeleton)`` gives, for every mapped joint, the world
rotation that turns its bone (joint -> the character joint mapped to the generic child)
onto the generic rest bone's direction: applied on top of the bind pose, it puts the
character in the generic T-pose, so an A-posed rig's arms follow the timeline's arms
instead of staying 45 degrees low. The feet are left as bound (flat on the floor).
"""
from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from sequencer.core.errors import AssetError

__all__ = ["canonical_rest", "rest_alignment", "stature_scale", "generic_stature",
           "HUMAN_HEIGHT_M"]

# the heights (m) taken as a human figure's, a child's to a tall adult's
HUMAN_HEIGHT_M = (0.9, 2.4)
# units a file's numbers are commonly in when its declared unit is wrong: cm, mm, inch
_MISLABELLED = (("centimetres", 0.01), ("millimetres", 0.001), ("inches", 0.0254))

# joints left as they are bound: a bind pose has its feet flat on the floor already (the
# rig's ankle -> toe joint need not point the generic foot's way)
_FLAT = ("ankle_l", "ankle_r", "foot_l", "foot_r")


def _bind(mesh) -> np.ndarray:
    return np.linalg.inv(mesh.inverse_bind_matrices())


def _joint(mesh, inv, generic: str, where: str) -> int:
    c = inv.get(generic)
    if c is None:
        raise AssetError(f"{where}: no joint is mapped to the generic {generic!r}")
    return list(mesh.joint_names).index(c)


def canonical_rest(mesh, joint_map: dict, skeleton):
    """The mesh turned to face +Z with its left on +X, on the floor, hips over the origin."""
    where = f"character {mesh.name!r}"
    inv = {g: c for c, g in joint_map.items()}
    bind = _bind(mesh)
    p = bind[:, :3, 3]
    left = p[_joint(mesh, inv, "pelvis_l", where)] - p[_joint(mesh, inv, "pelvis_r", where)]
    up = p[_joint(mesh, inv, "head", where)] - p[_joint(mesh, inv, "spine_1_base", where)]
    if np.linalg.norm(left) < 1e-6 or np.linalg.norm(up) < 1e-6:
        raise AssetError(f"{where}: its hips or spine have no length in the bind pose")
    x = left / np.linalg.norm(left)
    y = up - np.dot(up, x) * x
    if np.linalg.norm(y) < 1e-6:
        raise AssetError(f"{where}: its spine runs along its hips in the bind pose")
    y /= np.linalg.norm(y)
    m = np.eye(4)
    m[:3, :3] = np.stack([x, y, np.cross(x, y)])          # rows: world -> canonical
    v = np.asarray(mesh.vertices, np.float64) @ m[:3, :3].T
    height = float(v[:, 1].max() - v[:, 1].min())
    if not (np.isfinite(height) and height > 1e-6):
        raise AssetError(f"{where}: its mesh has no height (or non-finite vertices)")
    k, why = stature_scale(height, generic_stature(skeleton))
    if why:
        warnings.warn(f"{where}: {why}", stacklevel=2)
    m[:3, :3] *= k
    v *= k
    hips = (m[:3, :3] @ p[_joint(mesh, inv, "spine_1_base", where)])
    shift = np.array([-hips[0], -v[:, 1].min(), -hips[2]])
    m[:3, 3] = shift
    v = v + shift
    nrm = np.asarray(mesh.normals, np.float64) @ m[:3, :3].T
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    new_bind = m @ bind
    return replace(mesh, vertices=v.astype(np.float32), normals=nrm.astype(np.float32),
                   inverse_bind=np.linalg.inv(new_bind), bind_positions=new_bind[:, :3, 3])


def generic_stature(skeleton) -> float:
    """The generic skeleton's standing height (m): the top of its highest joint's
    radius in the rest pose (the crown's)."""
    rest = skeleton.rest_positions()
    return float(np.max(rest[:, 1] + np.asarray(skeleton.radius, np.float64)))


def stature_scale(height: float, generic: float) -> tuple[float, str]:
    """(scale, note) for a character ``height`` units tall (its file's metres): 1 when
    the height is human, else the first mislabelled unit giving a human height, else
    generic / height. note is "" when the file's own size is kept, else what was done."""
    lo, hi = HUMAN_HEIGHT_M
    if lo <= height <= hi:
        return 1.0, ""
    for unit, k in _MISLABELLED:
        if lo <= height * k <= hi:
            return k, (f"{height:.4g} units tall, not a human height in metres: read as "
                       f"{unit} ({height * k:.2f} m)")
    return generic / height, (f"{height:.4g} units tall, a human height in no usual unit: "
                              f"scaled to the dancer's {generic:.2f} m")


def rest_alignment(mesh, joint_map: dict, skeleton) -> dict:
    """{character joint index: (3, 3) world rotation} taking each mapped bone from the
    character's bind direction to the generic rest direction (identity where the bone
    cannot be told: no mapped child)."""
    names = list(mesh.joint_names)
    p = _bind(mesh)[:, :3, 3]
    rest = skeleton.rest_positions()
    inv = {g: c for c, g in joint_map.items()}
    out = {}
    for c, g in joint_map.items():
        gi = skeleton.index(g)
        kids = [k for k in skeleton.children(gi) if skeleton.names[k] in inv]
        # the generic child that continues the chain (the spine over a hip, the first)
        kids.sort(key=lambda k: -np.linalg.norm(rest[k] - rest[gi]))
        if not kids or g == skeleton.names[0] or g in _FLAT:
            continue
        k = kids[0]
        dc = p[names.index(inv[skeleton.names[k]])] - p[names.index(c)]
        dg = rest[k] - rest[gi]
        if np.linalg.norm(dc) < 1e-6 or np.linalg.norm(dg) < 1e-6:
            continue
        out[names.index(c)] = _between(dc, dg)
    return out


def _between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a = a / np.linalg.norm(a)
    b = b / np.linalg.norm(b)
    v = np.cross(a, b)
    c = float(np.dot(a, b))
    if c < -1 + 1e-9:                        # opposite: half a turn about any normal
        n = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(n) < 1e-6:
            n = np.cross(a, [0.0, 1.0, 0.0])
        n /= np.linalg.norm(n)
        return 2.0 * np.outer(n, n) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1.0 + c)
