"""The skinned character as arrays for the Blender worker's job (GL-free, bpy-free):
what ``sequencer.render.blender.build_job`` puts in JOB.npz (the worker binds them to
its armature with weighted vertex groups)."""
from __future__ import annotations

import numpy as np

from sequencer.character.mesh import DEFAULT_CHARACTER_NPZ, load_character

__all__ = ["character_job_arrays", "user_rig_job_arrays", "SHARED_ROOT"]

# the bone added above a rig with several root joints (a glTF skin whose joints are two
# trees, e.g. the body and a helper or prop): the worker keys one root's location
SHARED_ROOT = "sequencer_root"


def character_job_arrays(joint_names, character=DEFAULT_CHARACTER_NPZ) -> dict:
    """char_verts (V, 3) f64 rest, char_faces (T, 3) i64, char_vcol (V, 3) f64 linear,
    char_joints (V, 4) i64 into joint_names, char_weights (V, 4) f64, char_fmat (T,) i64
    zeros (one vertex-coloured material)."""
    m = load_character(character) if not hasattr(character, "weights") else character
    names = list(joint_names)
    remap = np.array([names.index(n) for n in m.joint_names], dtype=np.int64)
    return {"char_verts": m.vertices.astype(np.float64), "char_faces": m.faces.astype(np.int64),
            "char_vcol": m.colours_linear()[:, :3].astype(np.float64),
            "char_joints": remap[m.joints], "char_weights": m.weights.astype(np.float64),
            "char_fmat": np.zeros(len(m.faces), np.int64)}


def user_rig_job_arrays(character, skeleton, generic_mats: np.ndarray, contacts=None) -> dict:
    """A user rig (rig.Character with a joint map) for the Blender worker: its own
    armature and motion in the worker's terms, and its mesh bound to it.

    generic_mats (F, Jg, 4, 4): the timeline's joint world matrices; contacts: its
    planted chains (proportions.timeline_contacts), for the contact IK. The worker's
    rest frames have identity rotations at the bind positions, so each joint's local
    rotation is its world rotation relative to the bind (D = R(t) R_bind^-1) taken
    relative to its parent's; the joints are put in parent-before-child order.
    Returns joint_names, rest_positions (Jc, 3), parents (Jc,), rotations (F, Jc, 4
    w,x,y,z), root_translation (F, 3) and the char_* arrays.

    Several roots: the worker keys one root bone's location, so a bone ``SHARED_ROOT``
    at the origin (identity rotation) is put above them and carries their common
    translation. The retarget moves every root by the same amount (the hips' motion,
    then the contact IK's body shift), so that is exact; roots that move apart are
    refused with an AssetError naming them."""
    from sequencer.core import quat as Q
    from sequencer.core.errors import AssetError
    m = character.mesh
    parents = np.asarray(m.joint_parents, np.int64)
    roots = np.flatnonzero(parents < 0)
    if len(roots) == 0:
        raise AssetError(f"{character.source}: the rig has no root joint (its hierarchy is a cycle)")
    order, seen = [], set()
    while len(order) < len(parents):            # parents first, stable
        for j in range(len(parents)):
            if j not in seen and (parents[j] < 0 or int(parents[j]) in seen):
                order.append(j)
                seen.add(j)
    order = np.asarray(order, np.int64)
    new_of = np.empty_like(order)
    new_of[order] = np.arange(len(order))
    world = character.pose(skeleton, generic_mats, contacts)[:, order]          # (F, Jc, 4, 4)
    bind = np.linalg.inv(m.inverse_bind_matrices())[order]
    d = world[..., :3, :3] @ np.linalg.inv(bind[:, :3, :3])[None]               # world deltas
    par = np.array([-1 if parents[j] < 0 else new_of[parents[j]] for j in order], np.int64)
    local = d.copy()
    has = par >= 0
    local[:, has] = np.swapaxes(d[:, par[has]], -1, -2) @ d[:, has]
    rot = Q.normalize(Q.from_matrix(local))
    names = [m.joint_names[j] for j in order]
    rest = bind[:, :3, 3]
    root_t = world[:, 0, :3, 3]
    joint_of = new_of[np.asarray(m.joints)]
    if len(roots) > 1:
        new_roots = np.flatnonzero(par < 0)
        moves = world[:, new_roots][..., :3, 3] - rest[new_roots][None]          # (F, R, 3)
        apart = np.abs(moves - moves[:, :1]).max(axis=(0, 2))
        if apart.max() > 1e-5:
            bad = [names[r] for r, a in zip(new_roots, apart) if a > 1e-5]
            raise AssetError(f"{character.source}: the Blender engines need the rig's root "
                             f"joints to move together; {', '.join(bad[:4])} move apart from "
                             f"{names[new_roots[0]]} (by up to {apart.max():.3f})")
        name = SHARED_ROOT
        while name in names:
            name += "_"
        names = [name] + names
        rest = np.vstack([np.zeros(3), rest])
        par = np.concatenate([[-1], np.where(par < 0, 0, par + 1)])
        ident = np.broadcast_to(Q.identity(), (rot.shape[0], 1, 4))
        rot = np.concatenate([ident, rot], axis=1)
        root_t = moves[:, 0]
        joint_of = joint_of + 1
    return {"joint_names": names, "rest_positions": rest,
            "parents": par, "rotations": rot, "root_translation": root_t,
            "char_verts": m.vertices.astype(np.float64), "char_faces": m.faces.astype(np.int64),
            "char_vcol": m.colours_linear()[:, :3].astype(np.float64),
            "char_joints": joint_of, "char_weights": m.weights.astype(np.float64),
            "char_fmat": np.zeros(len(m.faces), np.int64)}
