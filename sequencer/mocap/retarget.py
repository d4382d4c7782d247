"""Retarget a BVH take onto the generic skeleton through world-space orientations.

Method (per mapped joint t with source joint s):

1. **Axes.** The source's body frame is read off its rest pose: *up* is root->head snapped
   to the nearest coordinate axis (so a Z-up file is detected and its floor stays flat),
   *left* is right hip->left hip made perpendicular to up. ``A`` rotates that frame onto
   ours (left +X, up +Y, forward +Z). Source world rotations become A W A^-1, positions A p.
2. **Rest offsets.** For each mapped joint the rest bone direction is measured on both
   rigs, from the joint to the next *mapped* joint down its main chain (skipping zero-length
   and unmapped source joints), or to the source's End Site at a chain end. ``C_t`` is the
   rotation that takes our rest frame (bone direction plus the body axis least parallel to
   it) onto the source's. Then our world rotation is W_t = (A W_s A^-1) C_t: our bone points
   where the source bone points, whatever the rest poses (T-pose vs A-pose).
3. **Locals.** Local rotations follow from the world ones; unmapped joints of ours keep
   their rest relation to their parent (identity local); leaves get identity. Source joints
   between two mapped joints (twist bones, extra spine or neck links) are folded in, since
   their rotation is part of the next mapped joint's world rotation; source joints below the
   last mapped joint of a chain (fingers, eyes) are dropped.
4. **Scale.** Root translation is scaled by our hip height over the source's (root height
   above its lowest rest point), the frame-0 root is put over the origin, and the floor is
   placed under the take frame by frame (``mocap.grounding``): wherever the source is on its
   floor, our lowest body surface is put on y = 0 (a smoothed correction, so the root does
   not jump); one offset for the whole take left standing frames floating where our limbs
   are not the performer's.

**A rest pose that is not anatomical** (legs not hanging, spine not rising, root not above
the feet: ``bodyframe.rest_is_anatomical``; the Bandai Namco dataset keeps every bone along
+-X) cannot give steps 1, 2 or 4. Then the body frame is estimated from the motion
(``bodyframe.frame_from_motion``: up from feet, hips and head over the take, left from the
hips at the most upright frame f0), step 2 takes the pose at f0 as the reference instead
of the rest pose (``bodyframe.reference_corrections``: C_t = W_s(f0)^-1 R_t(f0), where
R_t(f0) puts our bone onto the source's bone at f0), and step 4 scales by our leg length
over the source's (hip -> knee -> ankle, median over the frames). The report says so.

Units and validation (``import_take``, or ``retarget(check=True)``): the standing height is
estimated from the legs and a unit found for it (``bodyframe.detect_unit``; ``scale``
overrides), and every import is measured (``sequencer.mocap.validate``): refused with an
AssetError that gives the figures and what to try, or warned about in the report.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sequencer.core import quat as Q
from sequencer.formats.bvh import BvhTake, read_bvh
from sequencer.core.clip import Clip
from sequencer.core.contacts import contact_rule, floor_contacts
from sequencer.core.errors import AssetError
from sequencer.core.validate import CLIP_FPS_RANGE, MAX_CLIP_S
from sequencer.core.kinematics import forward_kinematics, sample_frames
from sequencer.core.skeleton import Skeleton, is_ancestor, load_skeleton
from sequencer.mocap import bodyframe as BF
from sequencer.mocap import validate as V
from sequencer.mocap.grounding import airborne_frames, ground_take
from sequencer.mocap.rigs import ESSENTIAL, load_user_map, match_rig

__all__ = ["RetargetReport", "retarget", "import_take", "load_take", "PRIMARY_CHILD", "CONTACT_EFFECTORS",
           "FPS_RANGE"]

#: resampling rates ``fps`` may ask for (frames per second), and the longest take imported
#: as one clip (seconds): the input validator's figures (sequencer.core.validate)
FPS_RANGE = CLIP_FPS_RANGE

#: which child carries a joint's bone direction where a joint has several
PRIMARY_CHILD = {"spine_1_base": "spine_2", "spine_5": "neck"}
#: effectors whose floor contacts are detected on import and held by bridges
CONTACT_EFFECTORS = ("foot_l", "foot_r", "palm_l", "palm_r", "crown")

_AXES = np.eye(3)


@dataclass
class RetargetReport:
    """What the retarget did, for the CLI to print.

    rig        : built-in map used ("cmu_motionbuilder", "mixamo", ...) or "guess"/"user"
    mapping    : generic joint -> source joint
    missing    : generic joints with no source joint (they keep their rest relation)
    folded     : source joints between mapped joints, folded into the next mapped joint
    dropped    : source joints below the mapped ones (fingers, eyes, ends), ignored
    up_axis    : the source's up axis as found ("+Y", "+Z", ...)
    scale      : metres per source unit applied to the root translation
    source_hip_height : root height above the source's lowest rest point, source units
    warnings   : anything doubtful
    guessed    : generic joint -> source joint entries that came from the name guess
    frame_source : where the body frame came from: "rest", "given" (--up) or "motion"
    frame_notes  : how the frame was estimated (motion), and why the rest pose was not used
    reference_frame : the take's frame used as the reference pose (motion), else None
    unit       : the source unit found or given ("cm", "m", "given 0.01 m/unit", ...)
    metres_per_unit : that unit in metres
    height_m   : the source's standing height in metres (from its legs)
    measures   : the validation figures (sequencer.mocap.validate.Measure)
    axes       : (3, 3) the rotation from the source's world axes to ours (the body frame)
    """
    rig: str
    mapping: dict[str, str]
    missing: list[str]
    folded: list[str]
    dropped: list[str]
    up_axis: str
    scale: float
    source_hip_height: float
    warnings: list[str] = field(default_factory=list)
    guessed: dict[str, str] = field(default_factory=dict)
    frame_source: str = "rest"
    frame_notes: list[str] = field(default_factory=list)
    reference_frame: int | None = None
    unit: str = ""
    metres_per_unit: float = float("nan")
    height_m: float = float("nan")
    measures: list = field(default_factory=list)
    axes: np.ndarray | None = None

    def lines(self) -> list[str]:
        out = [f"rig: {self.rig}; up axis {self.up_axis}; scale {self.scale:.5f} "
               f"(our size / the source's, per source unit)",
               f"mapped {len(self.mapping)} joints"]
        if self.guessed:
            out.append("guessed from the names (check them; --map overrides): "
                       + ", ".join(f"{k} = {v}" for k, v in self.guessed.items()))
        if self.frame_source == "motion":
            out.append("body frame estimated from the motion, not the rest pose:")
            out += ["  " + n for n in self.frame_notes]
        if self.unit:
            out.append(f"source unit: {self.unit} ({self.metres_per_unit:g} m); standing "
                       f"height {self.height_m:.2f} m")
        if self.missing:
            out.append("missing targets (kept at rest relative to parent): " + ", ".join(self.missing))
        if self.folded:
            out.append("folded into the next mapped joint: " + ", ".join(self.folded))
        if self.dropped:
            out.append(f"dropped {len(self.dropped)} source joints: " + ", ".join(self.dropped))
        out += ["warning: " + w for w in self.warnings]
        if self.measures:
            out.append("checks on arrival:")
            out += [m.line() for m in self.measures]
        return out


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 1e-12, n, 1.0)


def _frame(primary, secondary):
    """Orthonormal frame (3, 3), columns: primary, secondary made perpendicular, cross."""
    x = _unit(primary)
    y = secondary - np.dot(secondary, x) * x
    y = _unit(y)
    return np.stack([x, y, np.cross(x, y)], axis=1)


def _mapping(take: BvhTake, sk: Skeleton, joint_map, user_map):
    """(rig, generic joint -> source joint, warnings, guessed): the given or chosen map
    with the user's MAP.toml on top (it always wins: its entries replace, and its empty
    strings remove, whatever the built-in map or the guess said), pruned to joints both
    rigs have and whose hierarchy agrees."""
    warns: list[str] = []
    guessed: dict[str, str] = {}
    if joint_map is not None:
        rig, mapping = "given", dict(joint_map)
    else:
        rig, mapping, guessed = match_rig(take.names, take.parents)
    user: set[str] = set()
    if user_map is not None:
        um = load_user_map(user_map, sk.names, take.names)
        rig = rig + "+user"
        taken = {v for v in um.values() if v}
        # another joint the built-in map or the guess gave one of the user's source joints
        # loses it: the user's entry wins
        mapping = {k: v for k, v in mapping.items() if k in um or v not in taken}
        for k, v in um.items():
            guessed.pop(k, None)
            if v:
                mapping[k] = v
                user.add(k)
            else:
                mapping.pop(k, None)
    mapping = {k: v for k, v in mapping.items() if k in sk.names and v in take.names}
    if sk.names[0] not in mapping:
        mapping[sk.names[0]] = take.names[0]
    # the hierarchy must agree: a mapped joint's source lies below its mapped ancestor's;
    # where it does not, the entry that is not the user's goes (the ancestor's when only
    # the joint is the user's), and the check runs again
    changed = True
    while changed:
        changed = False
        for t in sk.names[1:]:
            if t not in mapping:
                continue
            j = sk.index(t)
            k = int(sk.parents[j])
            while k >= 0 and sk.names[k] not in mapping:
                k = int(sk.parents[k])
            if k < 0 or is_ancestor(take.parents, take.index(mapping[sk.names[k]]),
                                     take.index(mapping[t])):
                continue
            drop = sk.names[k] if (t in user and sk.names[k] not in user and k > 0) else t
            other = sk.names[k] if drop == t else t
            warns.append(f"{drop} -> {mapping[drop]} does not fit the take's hierarchy with "
                         f"{other} -> {mapping[other]}; {drop} unmapped")
            del mapping[drop]
            changed = True
            break
    missing_ess = [e for e in ESSENTIAL if e in sk.names and e not in mapping]
    if len(missing_ess) > len(ESSENTIAL) // 2:
        raise AssetError(f"{take.path}: cannot map the take's joints onto the generic skeleton "
                         f"(no match for {', '.join(missing_ess)}); pass a joint map with --map")
    guessed = {k: v for k, v in guessed.items() if mapping.get(k) == v}
    return rig, mapping, warns, guessed


def _rest_corrections(take, sk, src, rest_s, rest_t, ends_s, tiny, primary_child) -> dict:
    """joint -> C_t (step 2 of the module docstring): the rotation taking our rest frame of
    each mapped joint onto the source's; joints whose rest offset cannot be measured
    borrow their mapped ancestor's."""
    J = sk.num_joints
    kids = [sk.children(j) for j in range(J)]
    C = {}
    for j in range(J):
        if j not in src:
            continue
        s = src[j]
        d_t = d_s = None
        c = primary_child(j)
        while c is not None:
            if c in src and np.linalg.norm(rest_s[src[c]] - rest_s[s]) > tiny:
                d_t, d_s = rest_t[c] - rest_t[j], rest_s[src[c]] - rest_s[s]
                break
            c = primary_child(c)
        if d_t is None and kids[j]:
            c = primary_child(j)
            # chain end: the source's End Site or its first non-zero child
            cand = [ends_s[s] - 0.0] if not np.isnan(ends_s[s]).any() else []
            cand += [rest_s[k] - rest_s[s] for k in take.children(s)]
            cand = [v for v in cand if np.linalg.norm(v) > tiny]
            if cand:
                d_t, d_s = rest_t[c] - rest_t[j], cand[0]
        if d_t is None:
            continue
        e = _AXES[int(np.argmin(np.abs(_unit(d_t))))]
        C[j] = Q.from_matrix(_frame(d_s, e) @ _frame(d_t, e).T)
    # joints whose rest offset could not be measured borrow their mapped ancestor's
    for j in range(J):
        if j in src and j not in C:
            k = int(sk.parents[j])
            while k >= 0 and k not in C:
                k = int(sk.parents[k])
            C[j] = C[k] if k >= 0 else Q.identity()
    return C


def _report(take, sk, rig, mapping, kids, up_label, scale, hip_s, warns) -> RetargetReport:
    """What the retarget did: which source joints were folded in or dropped, which of ours
    had no source."""
    mapped_src = {take.index(s) for s in mapping.values()}
    body_root = take.index(mapping[sk.names[0]])
    folded, dropped = [], []
    for s in range(take.num_joints):
        if s in mapped_src:
            continue
        # above the body root (a ground-level root): dropped; between mapped joints: folded
        below = is_ancestor(take.parents, body_root, s) and any(
            is_ancestor(take.parents, s, m) for m in mapped_src)
        (folded if below else dropped).append(take.names[s])
    missing = [n for n in sk.names if n not in mapping and kids[sk.index(n)]]
    return RetargetReport(rig=rig, mapping=dict(mapping), missing=missing, folded=folded,
                           dropped=dropped, up_axis=up_label, scale=scale, source_hip_height=hip_s,
                           warnings=warns + list(take.warnings))


def _check_fps(fps, take: BvhTake) -> None:
    """fps within FPS_RANGE, and the resampled frame count within the reader's bounds."""
    if fps is None:
        fps = take.fps
    lo, hi = FPS_RANGE
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and lo <= fps <= hi):
        raise AssetError(f"fps {fps!r} is outside {lo:g}..{hi:g} frames per second")
    seconds = take.num_frames * take.frame_time
    if seconds > MAX_CLIP_S:
        raise AssetError(f"{take.path}: {seconds:.0f} s long; a take becomes one clip of at most "
                         f"{MAX_CLIP_S:.0f} s (cut it first)")


def _frame_of(take, idx, rest_s, pos_raw, up_axis):
    """(BodyFrame, anatomical?): from the rest pose when it is anatomical, else the motion."""
    up = BF.parse_axis(up_axis) if up_axis else None
    ok, why = BF.rest_is_anatomical(rest_s, idx, up)
    if ok:
        return BF.frame_from_rest(rest_s, idx, up_axis), True
    bf = BF.frame_from_motion(pos_raw, idx, up_axis)
    if isinstance(bf, str):
        raise AssetError(f"{take.path}: the rest pose is not anatomical ({why}) and {bf}; "
                         "try --up, or --map")
    bf.notes.insert(0, f"rest pose not anatomical: {why}")
    return bf, False


def _unit_of(take, idx, pos_raw, rest_t, sk, scale):
    """(metres per unit, unit name, standing height m, source leg length in units)."""
    leg_s = BF.leg_length(pos_raw, idx)
    leg_t = BF.leg_length(rest_t[None], {n: sk.index(n) for n in idx})
    top_t = float(rest_t[:, 1].max())
    if leg_s is None or leg_t is None:
        return float("nan"), "", float("nan"), leg_s
    h_units = leg_s * top_t / leg_t
    if scale is not None:
        if not (np.isfinite(scale) and scale > 0):
            raise AssetError(f"--scale {scale!r}: metres per source unit must be a positive number")
        return float(scale), f"given, {scale:g} m per unit", h_units * scale, leg_s
    found = BF.detect_unit(h_units)
    if found is None:
        return float("nan"), f"none fits ({h_units:.3g} source units tall)", float("nan"), leg_s
    return found[0], found[1], h_units * found[0], leg_s


def retarget(take: BvhTake, skeleton: Skeleton | None = None, joint_map: dict[str, str] | None = None,
             user_map: str | Path | None = None, fps: float | None = None, name: str | None = None,
             up_axis: str | None = None, ground: bool = True, scale: float | None = None,
             check: bool = False) -> tuple[Clip, RetargetReport]:
    """Retarget a take onto ``skeleton`` (the generic one by default).

    joint_map : {generic joint: source joint}; default: ``rigs.match_rig``
    user_map  : a MAP.toml applied on top of the chosen map (see sequencer.mocap.rigs)
    fps       : resample to this rate (slerp), within FPS_RANGE; default: the take's own
    up_axis   : force the source's up axis ("Y", "z", "-Z", ...); default: detected
    ground    : put the floor under the take (see the module docstring)
    scale     : metres per source unit (default: detected from the standing height)
    check     : validate on arrival (sequencer.mocap.validate): an AssetError with the
                figures when implausible; the figures go in ``report.measures``
    returns   : (Clip with contacts detected on CONTACT_EFFECTORS by the ``mocap`` rule of
                core.contacts, RetargetReport)
    """
    sk = skeleton or load_skeleton()
    _check_fps(fps, take)
    rig, mapping, warns, guessed = _mapping(take, sk, joint_map, user_map)
    idx = {n: take.index(s) for n, s in mapping.items()}
    rest_s = take.rest_positions()
    pos_raw, wrot_raw = take.forward_kinematics()
    bf, anatomical = _frame_of(take, idx, rest_s, pos_raw, up_axis)
    A = bf.A
    qA = Q.from_matrix(A)
    wrot_s = Q.multiply(Q.multiply(qA, wrot_raw), Q.inverse(qA))
    pos_s = pos_raw @ A.T
    rest_s = rest_s @ A.T
    ends_s = take.end_sites @ A.T                  # offsets from their joints
    has_end = ~np.isnan(ends_s).any(axis=1)
    ends_pos = (rest_s + np.nan_to_num(ends_s))[has_end]

    rest_t = sk.rest_positions()
    src = {sk.index(t): take.index(s) for t, s in mapping.items()}
    F, J = take.num_frames, sk.num_joints
    kids = [sk.children(j) for j in range(J)]

    def primary_child(j):
        if not kids[j]:
            return None
        pc = PRIMARY_CHILD.get(sk.names[j])
        return sk.index(pc) if pc in sk.names and sk.index(pc) in kids[j] else kids[j][0]

    extent = np.ptp(np.concatenate([rest_s, ends_pos, pos_s[0]]), axis=0).max()
    tiny = 1e-6 * max(extent, 1e-9)
    if anatomical:
        C = _rest_corrections(take, sk, src, rest_s, rest_t, ends_s, tiny, primary_child)
    else:
        C = BF.reference_corrections(sk, src, pos_s, wrot_s, bf.reference_frame, primary_child, tiny)

    rot = _local_rotations(sk, src, kids, wrot_s, C, F)
    k, hip_s = _root_scale(take, sk, idx, rest_s, ends_pos, rest_t, pos_s, bf, anatomical, tiny)
    root = pos_s[:, src[0]] * k
    root[:, [0, 2]] -= root[0, [0, 2]]
    rot = Q.normalize(rot)
    rot, root, out_fps = _resample(rot, root, take.fps, fps)
    rot = Q.canonical(rot)
    if ground:     # per frame, from the lowest body surface (mocap.grounding)
        low_s = _resample_track(pos_s[..., 1].min(axis=1), take.fps, out_fps)
        root = ground_take(sk, rot, root, airborne_frames(low_s * k), out_fps)
    clip_name = name or Path(take.path).stem
    pos_t = forward_kinematics(sk, rot, root)[0]
    contacts = floor_contacts(pos_t, sk, CONTACT_EFFECTORS, contact_rule("mocap"), fps=out_fps)
    clip = Clip(clip_name, rot, root, out_fps, contacts=contacts)

    report = _report(take, sk, rig, mapping, kids, bf.up_label, k, hip_s, warns)
    report.guessed = guessed
    report.frame_source, report.frame_notes = bf.source, list(bf.notes)
    report.reference_frame = bf.reference_frame
    report.axes = A
    u, unit, height_m, _ = _unit_of(take, idx, pos_raw, rest_t, sk, scale)
    report.unit, report.metres_per_unit, report.height_m = unit, u, height_m
    if check:
        _validate(take, report, pos_s, pos_raw, idx, sk, pos_t, out_fps, ground, u, height_m,
                  unit, scale is not None, tiny, up_axis)
    return clip, report


def _local_rotations(sk, src, kids, wrot_s, C, F):
    """Step 3: our local rotations from the source's world rotations and the corrections."""
    J = sk.num_joints
    wt = np.empty((F, J, 4))
    rot = np.empty((F, J, 4))
    for j in range(J):
        p = int(sk.parents[j])
        if j in src and kids[j]:
            wt[:, j] = Q.multiply(wrot_s[:, src[j]], C[j])
        else:
            wt[:, j] = wt[:, p] if p >= 0 else Q.identity((F,))
        rot[:, j] = wt[:, j] if p < 0 else Q.multiply(Q.inverse(wt[:, p]), wt[:, j])
    return rot


def _root_scale(take, sk, idx, rest_s, ends_pos, rest_t, pos_s, bf, anatomical, tiny):
    """(k, source hip height): step 4's scale, from the rest hip height (anatomical rest) or
    from the legs (hip -> knee -> ankle) over the take."""
    hip_t = float(rest_t[0, 1] - rest_t[:, 1].min())
    if anatomical:
        body = [j for j in range(take.num_joints)       # the body: the mapped root and below
                if j == idx["spine_1_base"] or is_ancestor(take.parents, idx["spine_1_base"], j)]
        ends_body = rest_s[body] + np.nan_to_num(take.end_sites[body] @ bf.A.T)
        ends_body = ends_body[~np.isnan(take.end_sites[body]).any(axis=1)]
        low_s = float(np.min(np.concatenate([rest_s[body, 1], ends_body[:, 1]])))
        hip_s = float(rest_s[idx["spine_1_base"], 1] - low_s)
        if hip_s <= tiny:
            raise AssetError(f"{take.path}: the root is not above the feet in the rest pose; "
                             "cannot scale (is the up axis right? try --up)")
        return hip_t / hip_s, hip_s
    leg_s = BF.leg_length(pos_s, idx)
    leg_t = BF.leg_length(rest_t[None], {n: sk.index(n) for n in idx})
    if not leg_s or not leg_t:
        raise AssetError(f"{take.path}: no full leg (hip, knee, ankle) to scale the take by; "
                         "try --map")
    f0 = bf.reference_frame
    feet = [idx[k] for k in ("ankle_l", "ankle_r", "foot_l", "foot_r") if k in idx]
    hip_s = float(pos_s[f0, idx["spine_1_base"], 1] - pos_s[f0, feet, 1].min())
    bf.notes.append(f"scale from the legs: {leg_s:.4g} source units hip -> knee -> ankle "
                    f"against our {leg_t:.3f} m")
    return leg_t / leg_s, hip_s


def _resample(rot, root, take_fps, fps):
    if fps is None or abs(fps - take_fps) <= 1e-9:
        return rot, root, take_fps
    F = len(rot)
    n = int(np.floor((F - 1) * fps / take_fps)) + 1
    t = np.arange(n) * (take_fps / fps)
    rot, root = sample_frames(rot, root, t)
    return rot, root, float(fps)


def _resample_track(values: np.ndarray, take_fps: float, fps: float) -> np.ndarray:
    """A per-frame scalar track at the take's rate, linearly resampled as ``_resample`` does."""
    if abs(fps - take_fps) <= 1e-9:
        return np.asarray(values, dtype=np.float64)
    n = int(np.floor((len(values) - 1) * fps / take_fps)) + 1
    t = np.arange(n) * (take_fps / fps)
    return np.interp(t, np.arange(len(values)), values)


def _validate(take, report, pos_s, pos_raw, idx, sk, pos_t, fps, ground, u, height_m, unit,
              unit_given, tiny, up_axis):
    """Measure the import (sequencer.mocap.validate) into report.measures; refuse when any
    check refuses."""
    m_per = u if np.isfinite(u) else 1.0
    pos_m = pos_s * m_per
    ms = V.measure_source(pos_m, take.names, take.parents, idx["spine_1_base"], height_m,
                          unit, unit_given)
    degenerate = []   # a limb or the head on top of its mapped parent: no bone to follow
    for t, s in idx.items():
        if t not in ESSENTIAL or t == "spine_1_base":
            continue
        j = sk.index(t)
        p = int(sk.parents[j])
        while p >= 0 and sk.names[p] not in idx:
            p = int(sk.parents[p])
        if p >= 0 and np.linalg.norm(pos_s[:, s] - pos_s[:, idx[sk.names[p]]],
                                                        axis=-1).max() <= tiny:
            degenerate.append(f"{t} ({take.names[s]})")
    used = np.linalg.inv(report.axes) @ np.array([0.0, 1.0, 0.0])      # our +Y, in source axes
    rest_raw = take.rest_positions()
    ms.insert(0, V.measure_up(used, up_axis is not None, BF.rest_up(rest_raw, idx),
                              BF.motion_up(pos_raw, idx)))
    source_moves = any(m.check == "motion" and m.verdict == "ok" for m in ms)
    ms += V.measure_result(pos_t, fps, source_moves, ground, degenerate)
    report.measures = ms
    msg = V.refusal(take.path, ms)
    if msg:
        raise AssetError(msg)


def load_take(path: str | Path) -> BvhTake:
    """A BVH file, or an FBX file converted by Blender in a child process (mocap.fbx)."""
    path = Path(path)
    if path.suffix.lower() == ".fbx":
        from sequencer.mocap.fbx import fbx_to_bvh
        import tempfile
        with tempfile.TemporaryDirectory() as d:
            take = read_bvh(fbx_to_bvh(path, Path(d) / (path.stem + ".bvh")))
            object.__setattr__(take, "path", str(path))
            return take
    return read_bvh(path)


def import_take(path: str | Path, name: str | None = None, user_map: str | Path | None = None,
                fps: float | None = None, skeleton: Skeleton | None = None,
                up_axis: str | None = None, scale: float | None = None,
                check: bool = True) -> tuple[Clip, RetargetReport]:
    """Read a BVH or FBX file (``load_take``), retarget it and validate it on arrival."""
    path = Path(path)
    return retarget(load_take(path), skeleton, user_map=user_map, fps=fps, name=name or path.stem,
                    up_axis=up_axis, scale=scale, check=check)
