"""Loops, blend points and automatic bridges for mocap clips (seed pipeline steps 3-5).

All three compare poses after *root extraction*: each pose is moved on the floor so that
its root sits over the origin and its heading (``kinematics.pose_heading``: root ->
spine_2 on the floor, the linter's and baker's alignment) points along +Z. The distance between two such poses is the mean
joint distance in metres, plus ``VEL_WEIGHT`` x the mean joint velocity difference in
metres per frame, so poses match in motion as well as in shape (motion-graph style).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sequencer.checks.thresholds import THRESHOLDS
from sequencer.core import quat as Q
from sequencer.core.clip import Clip
from sequencer.core.errors import AssetError
from sequencer.core.floor import lift_above_floor
from sequencer.core.kinematics import align_on_floor, apply_floor_transform, forward_kinematics, heading_joint, pose_heading
from sequencer.core.ik import CHAINS, chain_of, solve_chains
from sequencer.mocap.retarget import CONTACT_EFFECTORS

__all__ = ["LoopResult", "BlendPoint", "pose_features", "find_loop", "blend_points",
           "build_bridge", "floor_fit", "VEL_WEIGHT"]

VEL_WEIGHT = 2.0
#: a loop window whose per-frame joint steps (95th percentile) stay under this is still,
#: not a loop (the dancer standing before the move)
LOOP_MIN_STEP_M = 0.005
#: how high a bridge lifts a contact it carries from its start point to its end point
STEP_LIFT_M = 0.08
PLANT_MAX_HEIGHT_M = THRESHOLDS["plant_max_height_m"]


def pose_features(positions: np.ndarray, world_rot: np.ndarray, skeleton) -> np.ndarray:
    """Root-extracted poses (F, J, 3): each frame moved so its root is over the origin and
    its heading faces +Z (height kept)."""
    h = pose_heading(skeleton, positions, world_rot[:, 0])
    rq = Q.yaw_quat(-h)
    rel = positions - positions[:, :1] * np.array([1.0, 0.0, 1.0])
    return Q.rotate(rq[:, None, :], rel)


def _features_and_velocity(clip: Clip, skeleton):
    pos, wrot = forward_kinematics(skeleton, clip.rotations, clip.root_translation)
    feat = pose_features(pos, wrot, skeleton)
    # velocity in each frame's own heading frame, central differences
    h = pose_heading(skeleton, pos, wrot[:, 0])
    v = np.gradient(pos, axis=0) if len(pos) > 1 else np.zeros_like(pos)
    vel = Q.rotate(Q.yaw_quat(-h)[:, None, :], v)
    return feat, vel


def _pair_distance(fa, va, fb, vb) -> np.ndarray:
    """(Fa, Fb) mean joint distance + VEL_WEIGHT x mean velocity difference."""
    d = np.linalg.norm(fa[:, None] - fb[None], axis=-1).mean(-1)
    dv = np.linalg.norm(va[:, None] - vb[None], axis=-1).mean(-1)
    return d + VEL_WEIGHT * dv


def floor_fit(target: np.ndarray, source: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The floor transforms (yaw about +Y, translation with y = 0) that put each ``source``
    pose best onto its ``target`` pose, over all joints (least squares on the floor plane:
    2-D Procrustes about the joints' mean). target, source: (..., J, 3); returns yaw (...)
    radians and translation (..., 3), applied as p' = R_yaw p + t. Unlike the heading
    (root -> spine_2 on the floor), it is well defined for an upright or rolling torso."""
    a = np.asarray(target, dtype=np.float64)
    b = np.asarray(source, dtype=np.float64)
    ca, cb = a.mean(-2), b.mean(-2)
    ax, az = a[..., 0] - ca[..., None, 0], a[..., 2] - ca[..., None, 2]
    bx, bz = b[..., 0] - cb[..., None, 0], b[..., 2] - cb[..., None, 2]
    # R_yaw maps (x, z) to (x cos + z sin, -x sin + z cos)
    yaw = np.arctan2((bz * ax - bx * az).sum(-1), (bx * ax + bz * az).sum(-1))
    c, s = np.cos(yaw), np.sin(yaw)
    t = np.zeros(ca.shape)
    t[..., 0] = ca[..., 0] - (c * cb[..., 0] + s * cb[..., 2])
    t[..., 2] = ca[..., 2] - (-s * cb[..., 0] + c * cb[..., 2])
    return yaw, t


def _seam_costs(pos: np.ndarray, lo: int, hi: int, first: int, last: int):
    """For every window [s, s + L] inside frames first..last with lo <= L <= hi: the seam
    cost (mean joint distance after ``floor_fit`` + VEL_WEIGHT x mean velocity difference,
    metres per frame) and the window's motion scale (95th percentile of its per-frame joint
    steps). Returns a list of (cost / scale, cost, L, s)."""
    vel = np.gradient(pos, axis=0)
    step = np.linalg.norm(np.diff(pos, axis=0), axis=-1).max(-1)        # (F-1,)
    out = []
    for L in range(lo, hi + 1):
        s = np.arange(first, last - L + 1)
        if s.size == 0:
            continue
        yaw, t = floor_fit(pos[s + L], pos[s])
        rq = Q.yaw_quat(yaw)[:, None, :]
        moved = Q.rotate(rq, pos[s]) + t[:, None, :]
        d = np.linalg.norm(moved - pos[s + L], axis=-1).mean(-1)
        dv = np.linalg.norm(Q.rotate(rq, vel[s]) - vel[s + L], axis=-1).mean(-1)
        cost = d + VEL_WEIGHT * dv
        scale = np.array([np.percentile(step[a:a + L], 95) for a in s])
        for i in range(len(s)):
            ratio = cost[i] / scale[i] if scale[i] >= LOOP_MIN_STEP_M else np.inf
            out.append((float(ratio), float(cost[i]), L, int(s[i])))
    return out


# ----------------------------------------------------------------------------- loops
@dataclass(frozen=True)
class LoopResult:
    """The best loop window [start, start + length) of a take.

    seam_error_m      : pose+velocity distance between frame start+length and frame start
    seam_jump_m       : largest joint jump across the seam of the finished loop clip
    cycle_yaw_deg     : per-cycle root yaw delta, degrees about +Y
    cycle_translation : (3,) per-cycle floor translation, metres, in the clip's frame
    clip              : the loop clip (seam error spread over the cycle so it closes)
    """
    start: int
    length: int
    seam_error_m: float
    seam_jump_m: float
    cycle_yaw_deg: float
    cycle_translation: np.ndarray
    clip: Clip


def find_loop(clip: Clip, skeleton, min_len: int, max_len: int, cycles: int = 1,
              name: str | None = None, first: int = 0, last: int | None = None) -> LoopResult:
    """Find the window of ``min_len..max_len`` frames (times ``cycles``), within frames
    ``first..last`` of the take, whose end pose best continues into its start pose, and
    cut it into a loop clip.

    The seam cost compares the end pose with the start pose moved on the floor onto it
    (``floor_fit``, all joints), in position and velocity, and is judged against the
    window's own motion (the 95th percentile of its per-frame joint steps, as the linter's
    seam check does): a window that hardly moves (a dancer standing before the move) is
    not a loop (under LOOP_MIN_STEP_M a frame it is not considered, unless nothing in the
    range moves). The shortest window within 1 % of the best wins, so a periodic take gives
    its period rather than a multiple of it. The residual at the seam is spread over the
    cycle (rotations by slerp, root height by lerp) so the loop closes.
    """
    F = clip.num_frames
    cycles = max(1, int(cycles))
    first = max(0, int(first))
    last = F - 1 if last is None else min(F - 1, int(last))
    lo, hi = int(min_len) * cycles, int(max_len) * cycles
    hi = min(hi, last - first)
    if lo < 2 or lo > hi:
        raise AssetError(f"clip {clip.name!r} (frames {first}..{last} of {F}) is too short for "
                         f"a loop of {min_len}..{max_len} frames x {cycles}")
    pos, _ = forward_kinematics(skeleton, clip.rotations, clip.root_translation)
    best = _seam_costs(np.asarray(pos, dtype=np.float64), lo, hi, first, last)
    if not np.isfinite(min(b[0] for b in best)):     # nothing moves: judge the cost alone
        best = [(b[1], b[1], b[2], b[3]) for b in best]
    rmin = min(b[0] for b in best)
    _, err, L, s = min((b for b in best if b[0] <= rmin * 1.01 + 1e-9), key=lambda b: (b[2], b[0]))
    return _cut_loop(clip, skeleton, s, L, err, name or f"{clip.name}.loop")


def _cut_loop(clip, skeleton, s, L, err, name) -> LoopResult:
    """Cut frames [s, s + L] into a loop. The per-cycle delta is the floor transform that
    puts the start pose best onto the end pose (``floor_fit``). The seam is closed the
    motion-graph way where the take has frames before the window: over the last K frames
    (K = min(s, L / 2)) the window crossfades (smootherstep; slerp, root lerp) into the
    take's own frames s - K .. s moved by the delta, the motion that really leads into
    frame s; so the loop's last frames run into the next cycle's first in position and
    velocity. A window at the take's start spreads the residual over the cycle instead."""
    rot_all = np.asarray(clip.rotations, dtype=np.float64)
    tr_all = np.asarray(clip.root_translation, dtype=np.float64)
    rot, tr = rot_all[s:s + L + 1].copy(), tr_all[s:s + L + 1].copy()
    pw, _ = forward_kinematics(skeleton, rot, tr)
    # per-cycle delta, its yaw counted in whole turns as the body really turned (the
    # frame-to-frame fits summed)
    yaw, ct = floor_fit(pw[-1], pw[0])
    yaw = float(yaw)
    turned = float(floor_fit(pw[1:], pw[:-1])[0].sum())
    yaw += 2.0 * np.pi * round((turned - yaw) / (2.0 * np.pi))
    rq = Q.yaw_quat(yaw)
    K = min(int(s), L // 2)
    if K >= 2:
        pre_r = rot_all[s - K:s + 1].copy()
        pre_r[:, 0] = Q.multiply(rq, pre_r[:, 0])
        pre_t = Q.rotate(rq, tr_all[s - K:s + 1]) + ct
        u = np.arange(K + 1) / K
        w = u * u * u * (u * (6.0 * u - 15.0) + 10.0)
        seg = slice(L - K, L + 1)
        rot[seg] = Q.slerp(rot[seg], pre_r, np.broadcast_to(w[:, None], pre_r.shape[:2]))
        tr[seg] = tr[seg] * (1 - w)[:, None] + pre_t * w[:, None]
    else:
        # spread the seam residual over the cycle: target end = start moved by the delta
        u = (np.arange(L + 1) / L)[:, None]
        want_end = rot[0].copy()
        want_end[0] = Q.multiply(rq, rot[0, 0])
        corr = Q.multiply(want_end, Q.inverse(rot[-1]))       # (J, 4), applied on the left
        corr_t = Q.slerp(Q.identity(corr.shape[:-1]), corr[None],
                         np.broadcast_to(u, (L + 1, corr.shape[0])))
        rot = Q.multiply(corr_t, rot)
        tr = tr + u * ((Q.rotate(rq, tr[0]) + ct) - tr[-1])[None]
    loop_clip = Clip(name, Q.canonical(Q.normalize(rot[:L])), tr[:L], clip.fps, loop=True,
                     cycle_yaw_deg=float(np.degrees(yaw)), cycle_translation=ct,
                     contacts={k: v[s:s + L] for k, v in clip.contacts.items()},
                     exit_frames=(0,))
    nr, nt = loop_clip.sample(np.array([float(L)]))
    p_next = forward_kinematics(skeleton, nr, nt)[0]
    p_prev = forward_kinematics(skeleton, *loop_clip.sample(np.array([float(L - 1)])))[0]
    jump = float(np.linalg.norm(p_next - p_prev, axis=-1).max())
    return LoopResult(int(s), int(L), float(err), jump, float(np.degrees(yaw)), ct, loop_clip)


# ----------------------------------------------------------------------------- blend points
@dataclass(frozen=True)
class BlendPoint:
    """A frame pair where leaving ``a`` at frame_a for ``b`` at frame_b looks least abrupt."""
    frame_a: int
    frame_b: int
    distance_m: float


def blend_points(a: Clip, b: Clip, skeleton, k: int = 5, frames_a=None, frames_b=None,
                 min_separation: int = 3) -> list[BlendPoint]:
    """The ``k`` best (frame_a, frame_b) pairs by pose + velocity distance after floor
    alignment, best first. ``frames_a`` / ``frames_b`` restrict the candidates (e.g. a
    state's exit frames); pairs closer than ``min_separation`` frames to a better one in
    both clips are skipped, so the list shows distinct places."""
    fa, va = _features_and_velocity(a, skeleton)
    fb, vb = _features_and_velocity(b, skeleton)
    ia = np.arange(a.num_frames) if frames_a is None else np.asarray(list(frames_a), dtype=np.int64)
    ib = np.arange(b.num_frames) if frames_b is None else np.asarray(list(frames_b), dtype=np.int64)
    ia = ia[(ia >= 0) & (ia < a.num_frames)]
    ib = ib[(ib >= 0) & (ib < b.num_frames)]
    if ia.size == 0 or ib.size == 0:
        raise AssetError("blend_points: no candidate frames")
    D = _pair_distance(fa[ia], va[ia], fb[ib], vb[ib])
    order = np.argsort(D, axis=None, kind="stable")
    out: list[BlendPoint] = []
    for flat in order:
        i, j = divmod(int(flat), D.shape[1])
        fa_, fb_ = int(ia[i]), int(ib[j])
        if any(abs(p.frame_a - fa_) < min_separation and abs(p.frame_b - fb_) < min_separation for p in out):
            continue
        out.append(BlendPoint(fa_, fb_, float(D[i, j])))
        if len(out) >= k:
            break
    return out


# ----------------------------------------------------------------------------- bridges
def _smooth(u):
    return u * u * (3.0 - 2.0 * u)


def _planted(clip: Clip, frame: int, eff: str) -> bool:
    """Does ``clip`` declare ``eff`` planted at ``frame`` (a loop wraps, a one-shot clamps)?"""
    c = clip.contacts.get(eff)
    if c is None or not len(c):
        return False
    return bool(c[int(frame) % len(c)] if clip.loop else c[min(max(int(frame), 0), len(c) - 1)])


def _holds(a: Clip, frame_a: int, b: Clip, frame_b: int, skeleton, n: int,
           pos_a0: np.ndarray, pos_bn: np.ndarray) -> dict:
    """effector -> (joint, target (n+1, 3), IK weight (n+1,), held mask (n+1,)) for each
    contact planted at the bridge's start (in ``a``) or end (in ``b``); see build_bridge."""
    t = np.arange(n + 1, dtype=np.float64)
    # contacts planted at both ends step one after another, so one stays on the floor
    both = [e for e in CONTACT_EFFECTORS if e in skeleton.names
            and _planted(a, frame_a, e) and _planted(b, frame_b, e)]

    holds = {}
    for eff in CONTACT_EFFECTORS:
        if eff not in skeleton.names:
            continue
        j = skeleton.index(eff)
        sa, sb = _planted(a, frame_a, eff), _planted(b, frame_b, eff)
        if not (sa or sb):
            continue
        target = np.zeros((n + 1, 3))
        weight = np.zeros(n + 1)
        mask = np.zeros(n + 1, dtype=bool)
        if sa and sb:
            # a step: held at the start point, carried to the end point over its window
            # (smoothstep on the floor, lifted in an arc of STEP_LIFT_M; the windows of
            # several such contacts follow one another within the middle 70 % of the
            # bridge), then held there; the IK weight stays 1, so the
            # effector never jumps (a target that switched at the midpoint under an
            # eased weight moved feet 30 m/s in one frame)
            k, c = both.index(eff), len(both)
            lo, hi = n * (0.15 + 0.7 * k / c), n * (0.15 + 0.7 * (k + 1) / c)
            v = np.clip((t - lo) / max(hi - lo, 1.0), 0.0, 1.0)
            u = _smooth(np.clip((v - 0.2) / 0.6, 0.0, 1.0))    # it lifts, then travels
            travel = np.linalg.norm(pos_a0[j] - pos_bn[j])
            target = pos_a0[j] * (1 - u)[:, None] + pos_bn[j] * u[:, None]
            if travel >= 0.01:
                target[:, 1] += STEP_LIFT_M * np.sin(np.pi * v)
                u = v
            else:
                target[:] = pos_a0[j]
            weight = np.ones(n + 1)
            mask = (u <= 0.0) | (u >= 1.0) if travel >= 0.01 else np.ones(n + 1, dtype=bool)
        elif sa:
            target[:] = pos_a0[j]
            weight = np.clip(1.0 - _smooth(np.clip((t - 0.4 * n) / (0.3 * n), 0, 1)), 0, 1)
            mask = weight >= 1.0
        else:
            target[:] = pos_bn[j]
            weight = np.clip(_smooth(np.clip((t - 0.3 * n) / (0.3 * n), 0, 1)), 0, 1)
            mask = weight >= 1.0
        holds[eff] = (j, target, weight, mask)
    return holds


def build_bridge(a: Clip, frame_a: int, b: Clip, frame_b: int, skeleton, frames: int | None = None,
                 name: str | None = None) -> Clip:
    """An automatic bridge clip from ``a`` at ``frame_a`` to ``b`` at ``frame_b``.

    The bridge has ``frames`` + 1 samples (default: 0.5 s). Sample 0 is exactly ``a``'s pose
    at frame_a; the last is ``b``'s pose at frame_b moved on the floor (so the baker's
    alignment joins them). In between: ``a`` plays on from frame_a and ``b`` plays up to
    frame_b (aligned onto ``a`` at the bridge's midpoint), crossfaded with a smoothstep
    (slerp per joint, lerp of the root). Effectors planted at the start (in ``a``) or at the
    end (in ``b``) are held where they were planted with two-bone IK (feet and hands,
    ``core.ik.solve_chains``), or by
    moving the root (crown); a contact planted at both ends is held at the start point,
    stepped to the end point (lifted ``STEP_LIFT_M``) and held there, several such
    contacts stepping one after another within the middle 70 % of the bridge. The bridge declares the contacts it holds on the floor (within the
    linter's ``plant_max_height_m``, so a declared plant passes check 3's height).
    """
    n = int(frames) if frames else max(2, int(round(0.5 * a.fps)))
    fps = a.fps
    t = np.arange(n + 1, dtype=np.float64)
    ra, ta = a.sample(frame_a + t * (a.fps / fps))
    tb_frames = frame_b - (n - t) * (b.fps / fps)
    rb, tb = b.sample(tb_frames)
    pa, wa = forward_kinematics(skeleton, ra, ta)
    pb, wb = forward_kinematics(skeleton, rb, tb)
    sp = heading_joint(skeleton)
    m = n // 2
    yaw, off = align_on_floor(pa[m], pb[m], 0, sp, wa[m, 0], wb[m, 0])
    rb = rb.copy()
    rb[:, 0], tb = apply_floor_transform(yaw, off, rb[:, 0], tb)
    w = _smooth(t / n)
    rot = Q.slerp(ra, rb, np.broadcast_to(w[:, None], ra.shape[:2]))
    root = ta * (1 - w)[:, None] + tb * w[:, None]
    rot[0], root[0] = ra[0], ta[0]
    rot[-1], root[-1] = rb[-1], tb[-1]

    pos_a0 = forward_kinematics(skeleton, ra[:1], ta[:1])[0][0]
    pos_bn = forward_kinematics(skeleton, rb[-1:], tb[-1:])[0][0]
    holds = _holds(a, frame_a, b, frame_b, skeleton, n, pos_a0, pos_bn)
    contacts: dict[str, np.ndarray] = {}
    root = lift_above_floor(skeleton, rot, root, between_ends=True)
    # crown: move the root so the crown stays put
    if "crown" in holds:
        j, target, weight, mask = holds.pop("crown")
        p, _ = forward_kinematics(skeleton, rot, root)
        root = root + weight[:, None] * (target - p[:, j])
        if mask.any():
            contacts["crown"] = mask
    goals = {}
    for eff, (j, target, weight, mask) in holds.items():
        chain = chain_of(eff)
        if chain is None or not all(c in skeleton.names for c in CHAINS[chain]):
            continue
        goals[chain] = dict(tip=target, end_world=None, pole=None, weight=weight)
        if mask.any():
            contacts[eff] = mask
    if goals:       # the end joints keep their world orientation (a held foot stays flat)
        rot = solve_chains(skeleton, rot, root, goals)
    # keep the ends exact
    rot[0], root[0] = ra[0], ta[0]
    rot[-1], root[-1] = rb[-1], tb[-1]
    root = lift_above_floor(skeleton, rot, root, between_ends=True)
    p = forward_kinematics(skeleton, rot, root)[0]
    for eff in list(contacts):
        j = skeleton.index(eff)
        ok = np.abs(p[:, j, 1] - skeleton.radius[j]) <= PLANT_MAX_HEIGHT_M
        contacts[eff] = contacts[eff] & ok
        if not contacts[eff].any():
            del contacts[eff]
    return Clip(name or f"{a.name}.to.{b.name}", Q.canonical(Q.normalize(rot)), root, fps,
                contacts=contacts, exit_frames=(n,), entry_frame=0)
