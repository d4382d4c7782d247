"""A user rig's proportions: its planted feet and hands held where the floor is.

The retarget (``retarget.retarget_world``) copies world rotations onto the character's
own bone lengths and scales the hips' motion by the hip-height ratio, so a character
with longer shins or shorter arms puts its feet above or below the floor and slides its
planted hands. ``fix_contacts`` corrects that with two-bone IK on the character's limbs
(hip-knee-ankle, shoulder-elbow-wrist, through the joint map) on the frames where the
timeline has the limb's effector on the floor (``timeline_contacts``: the project's one
contact detector, ``core.contacts.floor_contacts`` with the ``measured`` rule):

* target height: the limb's lowest surface (the sole of the foot, the heel or the toes
  when the timeline's foot is tilted; the palm or fingers of a hand) as high above the
  floor as the generic limb's lowest surface (its end joints' spheres), i.e. on the floor
  when the timeline's limb is. The character's own surface is measured from its mesh: the
  vertices bound mostly to the end joint's subtree, placed by their joints' matrices.
  The end joint keeps its world orientation through the IK and its subtree moves with it
  rigidly, so that surface's drop below the end joint is known before solving, and the
  target is exact whatever the character's size or foot shape (no generic ankle height);
* target place: over each contact run the end joint stays where it was on the run's first
  frame (no slide);
* reach: where a planted limb cannot reach its target (a rig with shorter arms than the
  generic dancer's, hands on the floor), the whole body is moved towards the targets,
  smoothed over a few frames (``_reach_shift``);
* edges: the EASE_FRAMES free frames either side of a run carry the run's edge
  correction on the free motion, faded out by a smoothstep, so a foot or hand does not
  jump onto or off its plant (``_ease_in_out``);
* the limb keeps its own bend plane (the knee or elbow turns about the upper->target line
  only as much as the new reach needs), the reach is eased near full length with
  ``core.ik.soft_reach``, and the end joint (foot, hand) keeps its world orientation.
  The character's matrices may carry a scale (a rig brought to metres, ``bind``), so
  rotations are undone with their inverse, not their transpose.

Why not ``core.ik.solve_chains``: it solves local rotations of the generic skeleton's
limbs (collinear rest offsets, known hinge axes); a user rig has its own bind
orientations, so this solves the same triangle on the character's world matrices and
applies the two bone rotations to their subtrees.
"""
from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from sequencer.core.contacts import contact_rule, floor_contacts
from sequencer.core.ik import CHAINS, SOFT_FRACTION, soft_reach

__all__ = ["EFFECTORS", "timeline_contacts", "fix_contacts"]

# contact effector of the generic skeleton -> the chain it plants
EFFECTORS = {"foot_l": "leg_l", "toe_l": "leg_l", "ankle_l": "leg_l",
             "foot_r": "leg_r", "toe_r": "leg_r", "ankle_r": "leg_r",
             "palm_l": "arm_l", "wrist_l": "arm_l", "palm_r": "arm_r", "wrist_r": "arm_r"}
CHAIN_ORDER = ("leg_l", "leg_r", "arm_l", "arm_r")

_CACHE: dict = {}


def timeline_contacts(tl) -> np.ndarray:
    """(F, 4) bool: leg_l, leg_r, arm_l, arm_r planted on each frame (any effector of
    the chain touching under the ``measured`` contact rule). Cached per timeline."""
    key = id(tl)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is tl:
        return hit[1]
    pos = np.asarray(tl.positions, np.float64)
    found = floor_contacts(pos, tl.skeleton, EFFECTORS, contact_rule("measured"), fps=tl.fps)
    out = np.zeros((pos.shape[0], len(CHAIN_ORDER)), bool)
    for eff, mask in found.items():
        out[:, CHAIN_ORDER.index(EFFECTORS[eff])] |= mask
    _CACHE.clear()
    _CACHE[key] = (tl, out)
    return out


def _subtree(parents: np.ndarray, j: int) -> np.ndarray:
    inside = np.zeros(len(parents), bool)
    inside[j] = True
    changed = True
    while changed:
        new = inside | ((parents >= 0) & inside[np.maximum(parents, 0)])
        changed = bool((new != inside).any())
        inside = new
    return np.flatnonzero(inside)


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(F, 3, 3) the smallest rotations taking unit directions a to b (F, 3)."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    v = np.cross(a, b)
    c = np.sum(a * b, axis=-1)
    k = np.zeros(a.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    f = 1.0 / np.maximum(1.0 + c, 1e-9)
    return np.eye(3) + k + (k @ k) * f[..., None, None]


def _turn(out: np.ndarray, joints: np.ndarray, pivot: np.ndarray, rot: np.ndarray, frames) -> None:
    """Rotate the joints' world matrices on ``frames`` by rot (n, 3, 3) about pivot (n, 3)."""
    m = out[frames][:, joints]
    r = rot[:, None]
    m[..., :3, :3] = r @ m[..., :3, :3]
    m[..., :3, 3] = (r @ (m[..., :3, 3] - pivot[:, None])[..., None])[..., 0] + pivot[:, None]
    out[np.ix_(frames, joints)] = m


def fix_contacts(skeleton, generic_mats: np.ndarray, char_mats: np.ndarray, character,
                 contacts: np.ndarray) -> np.ndarray:
    """generic (F, Jg, 4, 4), character (F, Jc, 4, 4) world matrices and (F, 4) planted
    chains (timeline_contacts) -> the character's matrices with planted limbs solved."""
    out = np.array(char_mats, np.float64)
    names = list(character.joint_names)
    parents = np.asarray(character.mesh.joint_parents)
    inv = {g: c for c, g in character.joint_map.items()}
    bind = np.linalg.inv(character.mesh.inverse_bind_matrices())[:, :3, 3]
    floor = float(np.asarray(character.mesh.vertices)[:, 1].min())
    size = _size_ratio(skeleton, character, inv, bind)
    solves = []
    for ci, chain in enumerate(CHAIN_ORDER):
        mask = np.asarray(contacts[:, ci], bool)
        upper, mid, end, tip = CHAINS[chain]
        if not mask.any() or not all(g in inv for g in (upper, mid, end)):
            continue
        u, m, e = (names.index(inv[g]) for g in (upper, mid, end))
        frames = np.flatnonzero(mask)
        tgt = _anchored(out[:, e, :3, 3], mask)[frames]
        # the generic limb's lowest surface above the floor (0 when it touches), scaled
        ends = [skeleton.index(g) for g in _SURFACE[chain]]
        gen = generic_mats[frames][:, ends, 1, 3] - np.asarray(skeleton.radius)[ends]
        clearance = np.maximum(gen.min(axis=1), 0.0) * size
        drop = _surface_drop(out, character, _subtree(parents, e), e, frames)
        tgt[:, 1] = floor + clearance + drop
        solves.append((u, m, e, frames, tgt, floor + clearance))
    _reach_shift(out, solves)
    base = out.copy()
    for u, m, e, frames, tgt, _ in solves:
        _solve(out, parents, u, m, e, frames, tgt)
    # the surface's vertices near the wrist or ankle also follow the forearm or shin,
    # which the IK turned: measure again and solve again towards the difference, on the
    # frames still off (the others solve to the same pose again)
    active = [np.ones(len(frames), bool) for _, _, _, frames, _, _ in solves]
    for _ in range(_MEASURE_PASSES):
        moved = False
        for i, (u, m, e, frames, tgt, want) in enumerate(solves):
            idx = np.flatnonzero(active[i])
            if not idx.size:
                continue
            f = frames[idx]
            miss = out[f, e, 1, 3] - _surface_drop(out, character, _subtree(parents, e), e, f) \
                - want[idx]
            off = np.abs(miss) > 1e-4
            tgt[idx[off], 1] -= _MEASURE_STEP * miss[off]
            active[i][:] = False
            active[i][idx[off]] = True
            if off.any():
                # the limb's own joints from before its solve, solved again to the new
                # targets on those frames (limbs do not share joints)
                f = frames[idx[off]]
                sub = _subtree(parents, u)
                out[np.ix_(f, sub)] = base[np.ix_(f, sub)]
                _solve(out, parents, u, m, e, f, tgt[idx[off]])
                moved = True
        if not moved:
            break
    for u, m, e, frames, tgt, _ in solves:
        _ease_in_out(out, base, parents, u, m, e, frames, tgt, len(out))
    return out


# frames over which a limb is eased onto its plant before a contact and off it after
# (without it the foot or hand jumps by the proportions' difference on the first frame)
EASE_FRAMES = 4


def _ease_in_out(out, base, parents, u, m, e, frames, tgt, F: int) -> None:
    """Solve the EASE_FRAMES free frames either side of each contact run with the end
    joint where the free motion puts it plus the run's first (before) or last (after)
    correction, weighted by a smoothstep of how near the run they are; the nearer run
    wins between two close runs."""
    mask = np.zeros(F, bool)
    mask[frames] = True
    at = np.full(F, -1)
    at[frames] = np.arange(len(frames))
    best_w = np.zeros(F)
    best_i = np.full(F, -1)
    starts = frames[~np.isin(frames - 1, frames)]
    ends = frames[~np.isin(frames + 1, frames)]
    for edge, step in ((starts, -1), (ends, 1)):
        for k in range(1, EASE_FRAMES + 1):
            f = edge + step * k
            ok = (f >= 0) & (f < F)
            f, src = f[ok], edge[ok]
            ok = ~mask[f]
            f, src = f[ok], src[ok]
            x = 1.0 - k / (EASE_FRAMES + 1.0)
            w = x * x * (3.0 - 2.0 * x)
            better = w > best_w[f]
            best_w[f[better]] = w
            best_i[f[better]] = at[src[better]]
    ease = np.flatnonzero(best_i >= 0)
    if not ease.size:
        return
    # the correction the plant made on its edge frame, carried on the free motion and
    # faded out (not a pull towards the planted place: a foot kicking away would lag)
    edge = frames[best_i[ease]]
    offset = tgt[best_i[ease]] - base[edge, e, :3, 3]
    target = base[ease, e, :3, 3] + best_w[ease, None] * offset
    sub = _subtree(parents, u)
    out[np.ix_(ease, sub)] = base[np.ix_(ease, sub)]
    _solve(out, parents, u, m, e, ease, target)


# how far a planted limb may reach, as a fraction of its length, before the whole body
# is moved towards its target (soft_reach eases the last SOFT_FRACTION), and the
# smoothing (frames, a Gaussian's sigma) of that move so it has no corner
REACH_FRACTION = 1.0 - 1.5 * SOFT_FRACTION
SHIFT_SIGMA_FRAMES = 2.0
_SHIFT_PASSES = 10
_MEASURE_PASSES = 5
# half steps: where a vertex at the wrist follows the forearm the sole moves about twice
# as far as the wrist, and a full step oscillates
_MEASURE_STEP = 0.5


def _reach_shift(out: np.ndarray, solves: list) -> None:
    """Move the whole character (every joint, in place) on frames where a planted limb
    cannot reach its target: a shorter-armed rig with its hands on the floor lowers and
    leans its body towards them, as the generic dancer's body is closer to its hands.
    Each pass adds the mean of the limbs' overshoots (along upper -> target), smoothed
    over frames; the targets do not move, so planted ends stay where they landed."""
    if not solves:
        return
    F = out.shape[0]
    shift = np.zeros((F, 3))
    for _ in range(_SHIFT_PASSES):
        need = np.zeros((F, 3))
        count = np.zeros(F)
        for u, m, e, frames, tgt, _ in solves:
            length = (np.linalg.norm(out[frames, m, :3, 3] - out[frames, u, :3, 3], axis=-1)
                      + np.linalg.norm(out[frames, e, :3, 3] - out[frames, m, :3, 3], axis=-1))
            d = tgt - (out[frames, u, :3, 3] + shift[frames])
            dist = np.linalg.norm(d, axis=-1)
            over = np.maximum(dist - REACH_FRACTION * length, 0.0)
            need[frames] += d / np.maximum(dist, 1e-12)[:, None] * over[:, None]
            count[frames] += over > 0
        if not count.any():
            break
        need /= np.maximum(count, 1.0)[:, None]
        shift += gaussian_filter1d(need, SHIFT_SIGMA_FRAMES, axis=0, mode="nearest") \
            if F > 1 else need
    out[..., :3, 3] += shift[:, None]


# the generic joints whose spheres are a chain's contact surface
_SURFACE = {"leg_l": ("ankle_l", "foot_l", "toe_l"), "leg_r": ("ankle_r", "foot_r", "toe_r"),
            "arm_l": ("wrist_l", "palm_l"), "arm_r": ("wrist_r", "palm_r")}


def _surface_drop(mats: np.ndarray, character, joints: np.ndarray, e: int, frames) -> np.ndarray:
    """(n,) how far the end joint e is above its limb's lowest vertex on ``frames``: the
    vertices bound mostly to ``joints`` (e's subtree), skinned as the renderer skins them
    (``skin.Skinner``, dual quaternions, on that part of the mesh only)."""
    from dataclasses import replace
    from sequencer.character.skin import Skinner
    key = ("surface", e)
    skin = character._cache.get(key)
    mesh = character.mesh
    if skin is None:
        sel = np.isin(np.asarray(mesh.joints[:, 0]), joints)
        if not sel.any():
            sel = np.zeros(len(mesh.vertices), bool)
            sel[0] = True                       # no vertex on the limb: any, harmless
        part = replace(mesh, vertices=mesh.vertices[sel], normals=mesh.normals[sel],
                       colours=mesh.colours[sel], joints=mesh.joints[sel],
                       weights=mesh.weights[sel], faces=np.zeros((0, 3), np.int32))
        skin = character._cache[key] = Skinner(part)
    low = np.empty(len(frames))
    for k in range(0, len(frames), _SKIN_CHUNK):
        f = frames[k:k + _SKIN_CHUNK]
        low[k:k + _SKIN_CHUNK] = skin(mats[f])[0][..., 1].min(axis=-1)
    return mats[frames, e, 1, 3] - low


_SKIN_CHUNK = 256


def _anchored(end_pos: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(F, 3): on planted frames, the position at the start of the frame's run."""
    F = len(mask)
    start = mask & ~np.concatenate([[False], mask[:-1]])
    first = np.where(start, np.arange(F), 0)
    first = np.maximum.accumulate(first)
    return end_pos[first]


def _size_ratio(skeleton, character, inv, bind) -> float:
    hip = inv.get(skeleton.names[0])
    rest = skeleton.rest_positions()[0, 1]
    if hip is None or rest <= 0:
        return 1.0
    return float(max(bind[list(character.joint_names).index(hip), 1], 1e-3) / rest)


def _solve(out, parents, u, m, e, frames, tgt) -> None:
    """Two-bone IK on world matrices for the given frames (see the module header)."""
    a = out[frames, u, :3, 3]
    b = out[frames, m, :3, 3]
    c = out[frames, e, :3, 3]
    end_rot = out[frames, e, :3, :3].copy()
    l1 = np.linalg.norm(b - a, axis=-1)
    l2 = np.linalg.norm(c - b, axis=-1)
    d_vec = tgt - a
    d = np.linalg.norm(d_vec, axis=-1)
    full = l1 + l2
    d = np.clip(soft_reach(d, full * (1 - 1e-6), SOFT_FRACTION * full),
                np.abs(l1 - l2) + 1e-4, full * (1 - 1e-6))
    v = d_vec / np.maximum(np.linalg.norm(d_vec, axis=-1, keepdims=True), 1e-12)
    # the bend direction: the current mid joint's offset from the upper->target line
    pole = (b - a) - np.sum((b - a) * v, axis=-1, keepdims=True) * v
    n = np.linalg.norm(pole, axis=-1, keepdims=True)
    fallback = np.cross(v, np.array([1.0, 0.0, 0.0]))
    pole = np.where(n > 1e-6, pole / np.maximum(n, 1e-12), fallback)
    cos_a = np.clip((l1 * l1 + d * d - l2 * l2) / (2 * l1 * d), -1.0, 1.0)
    sin_a = np.sqrt(1.0 - cos_a * cos_a)
    b_new = a + l1[:, None] * (cos_a[:, None] * v + sin_a[:, None] * pole)
    c_new = a + v * d[:, None]
    _turn(out, _subtree(parents, u), a, _rotation_between(b - a, b_new - a), frames)
    c_mid = out[frames, e, :3, 3]
    _turn(out, _subtree(parents, m), b_new, _rotation_between(c_mid - b_new, c_new - b_new), frames)
    # the foot or hand keeps its world orientation (inv, not the transpose: a scaled rig)
    fix = end_rot @ np.linalg.inv(out[frames, e, :3, :3])
    _turn(out, _subtree(parents, e), out[frames, e, :3, 3], fix, frames)
