"""Build bridges (and one-shots that start and end on other clips' poses) from key files:
the real poses of two built clips, blended the motion-graph way and shaped by offset and
absolute keys, plants carried by IK, grounded (see ``build_bridge``). Key file format:
assets/clips/keys/README.md.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from sequencer.authoring.core import (FOOT_Y, JOINT_ORDER, PALM_Y, ROOT_ORDER, airborne_mask,
                                      detect_contacts, euler_quat, ground, key_vector,
                                      plant_rotation, smooth_weight)
from sequencer.core import quat as Q
from sequencer.core.clip import Clip
from sequencer.core.errors import AssetError
from sequencer.core.floor import lowest_surface
from sequencer.core.blend import feather_weights
from sequencer.core.ik import CHAINS, solve_chains
from sequencer.core.kinematics import align_on_floor, apply_floor_transform, forward_kinematics, heading_joint, pose_heading

__all__ = ["build_bridge", "smootherstep", "slerp_continuous"]


def _heading(skel, rot, root_t):
    pos, wrot = forward_kinematics(skel, rot[None], root_t[None])
    return float(pose_heading(skel, pos, wrot[:, 0])[0])


def smootherstep(u: np.ndarray) -> np.ndarray:
    """C2 ease 6u^5 - 15u^4 + 10u^3 on [0, 1]: zero first and second derivative at both ends."""
    u = np.clip(np.asarray(u, dtype=np.float64), 0.0, 1.0)
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0)


def slerp_continuous(q0: np.ndarray, q1: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Slerp (F, J, 4) tracks q0 -> q1 by weights (F,) or per joint (F, J), along an arc that stays continuous
    over the frames: the per-frame difference q1 q0^-1 keeps its hemisphere from frame to
    frame (the short arc at the frame where w is nearest 0.5), so two tracks that turn
    against each other never flip to the other way round mid-blend."""
    d = Q.multiply(q1, Q.inverse(q0))
    F = d.shape[0]
    if F > 1:
        s = np.sign(np.sum(d[1:] * d[:-1], axis=-1))
        s[s == 0] = 1.0
        sign = np.concatenate([np.ones((1,) + s.shape[1:]), np.cumprod(s, axis=0)], axis=0)
        d = d * sign[..., None]
    w = np.asarray(w, float)
    w = np.broadcast_to(w[:, None] if w.ndim == 1 else w, d.shape[:2])   # (F,) or (F, J)
    mid = np.argmin(np.abs(w - 0.5), axis=0)                 # per joint
    flip = d[mid, np.arange(d.shape[1]), 0] < 0
    d = d * np.where(flip, -1.0, 1.0)[None, :, None]
    half = np.arccos(np.clip(d[..., 0], -1.0, 1.0))           # (F, J) half angle, 0..pi
    ax = d[..., 1:]
    axn = np.linalg.norm(ax, axis=-1, keepdims=True)
    ax = np.where(axn > 1e-12, ax / np.where(axn > 1e-12, axn, 1.0), np.array([1.0, 0.0, 0.0]))
    part = Q.from_axis_angle(ax, 2.0 * half * w)
    return Q.normalize(Q.multiply(part, q0))


def _contact_track(clip: Clip, eff: str, frames: np.ndarray) -> np.ndarray:
    """(n,) bool: the clip's contact flag for ``eff`` at (rounded) clip frames; loops wrap,
    one-shots clamp."""
    m = clip.contacts.get(eff)
    if m is None:
        return np.zeros(len(frames), bool)
    f = np.round(frames).astype(np.int64)
    f = np.mod(f, clip.num_frames) if clip.loop else np.clip(f, 0, clip.num_frames - 1)
    return np.asarray(m, bool)[f]


def _run_length(mask: np.ndarray) -> int:
    """Length of the leading run of True in a (n,) mask."""
    return int(np.argmin(mask)) if not mask.all() else len(mask)


def _plant_goals(skel, n, frames, w, ps, ws, pd, wd, S, D, fs, fd, release=None) -> dict:
    """IK goals that keep a hand or foot on the source's own track (played on) while the
    source keeps it planted past the exit, and on the target's (pre-rolled) while the
    target already has it planted before the entry; eased out / in over 4 frames.
    Where both hold the same limb, the goal moves from the source's spot to the target's
    on the blend weight."""
    goals = {}
    release = release or {}
    tt = np.arange(n)
    for chain, (u, m, e, tip) in CHAINS.items():
        Ls = _run_length(_contact_track(S, tip, fs))
        Ld = _run_length(_contact_track(D, tip, fd)[::-1])
        if tip in release:                   # the bridge lifts it off earlier
            Ls = min(Ls, int(release[tip]))
        Ls = Ls if Ls >= 2 else 0            # a foot just leaving the floor is not held
        Ld = Ld if Ld >= 2 else 0
        if Ls == 0 and Ld == 0:
            continue
        ti, ei = skel.index(tip), skel.index(e)
        a_s = smooth_weight(n, -2.0 * n, Ls - 1, 4.0, None) if Ls else np.zeros(n)
        a_d = smooth_weight(n, frames - Ld + 1, 3.0 * n, 4.0, None) if Ld else np.zeros(n)
        if Ls and not Ld:    # only the source plants it: let go as the blend leaves it
            a_s = a_s * (1.0 - smootherstep((w - 0.3) / 0.5))
        if Ld and not Ls:    # only the target plants it: put it down as the blend arrives
            a_d = a_d * smootherstep((w - 0.2) / 0.5)
        # the goal is the clip's own effector (still while it is planted, then moving
        # off with the clip), so letting go carries the clip's velocity
        i_s = i_d = tt
        mix = a_d * w / np.maximum(a_s * (1 - w) + a_d * w, 1e-12)
        tip_goal = ps[i_s, ti] * (1 - mix[:, None]) + pd[i_d, ti] * mix[:, None]
        end_goal = Q.slerp(ws[i_s, ei], wd[i_d, ei], mix)
        goals[chain] = dict(tip=tip_goal, end_world=end_goal, pole=None,
                            weight=np.maximum(a_s, a_d))
    return goals


def build_bridge(name: str, spec: dict, skel, clips: dict, where: str) -> Clip:
    """A bridge (or a one-shot that starts and ends on other clips' poses), built the
    motion-graph way so that both position and velocity carry across its ends.

    With T = ``frames`` and t = 0..T (bridge frames, converted to each clip's own fps):

    1. source played on: the ``from`` clip sampled at exit + t (a loop wraps with its
       cycle delta, root motion included; a one-shot clamps at its last frame);
    2. target pre-rolled: the ``to`` clip sampled at entry - (T - t) (loops wrap back
       with the delta; one-shots clamp at their first frame), moved on the floor so its
       entry pose sits on the source's pose at exit + T (``kinematics.align_on_floor``;
       ``anchor`` puts that joint, e.g. the crown, on the source's instead of the root),
       then by ``place`` (extra yaw about the target's root, offset in the source's
       heading);
    3. pose(t) = slerp(source, target, w(t)) per joint, root lerped, with w a C2
       smootherstep (or the ``blend`` keys' curve, flat at both ends);
    4. additive offset keys (zero at both ends, flat there too);
    5. ``anchor``: the root moves so that joint stays where the source had it;
    6. grounded: the root height follows the lowest body surface so something stays on
       the floor (the ends' own clearance is kept; ``airborne`` frames are only lifted);
       a torso part resting on the floor (crown, back, shoulder, knee) is held by moving
       the body over the floor (``cleanup.pin_torso_contacts``; the target's track moves
       along), kept only where the finished bridge skates less and is no faster;
    7. plants carried: a hand or foot the source keeps planted past its exit, or the
       target already has planted before its entry, holds its spot (two-bone IK), plus
       explicit ``lock`` tables;
    8. the ends are set to the two clips' poses exactly.

    Since the source keeps moving at t = 0 and the target is already moving at t = T, and
    w has zero slope at both ends, the first and last steps equal the clips' own steps."""
    frames = int(spec["frames"])
    fps = float(spec.get("fps", 30))
    n = frames + 1
    src, dst = spec["from"], spec["to"]
    for s in (src, dst):
        if s["clip"] not in clips:
            raise AssetError(f"{where}: clip {s['clip']!r} is not built yet (order in build)")
    S, D = clips[src["clip"]], clips[dst["clip"]]
    tt = np.arange(n, dtype=np.float64)
    fs = float(src["frame"]) + tt * (S.fps / fps)
    fd = float(dst["frame"]) - (frames - tt) * (D.fps / fps)
    rs, ts = S.sample(fs)
    rd, td = D.sample(fd)
    rs, rd = Q.normalize(rs), Q.normalize(rd)
    ps, ws = forward_kinematics(skel, rs, ts)
    rd, td, pd, wd = _place_target(spec, skel, rs, ts, ps, ws, rd, td)
    _check_key_frames(spec, frames, where)
    w = _blend_weight(spec, frames, tt)
    wj = feather_weights(w, skel.names, spec.get("feather", {}), f"{where}: feather")
    rot = slerp_continuous(rs, rd, wj)
    root_t = ts * (1 - wj[:, :1]) + td * wj[:, :1]
    hq = Q.yaw_quat(_heading(skel, rs[0], ts[0]))
    env = smootherstep(np.minimum(tt, frames - tt) / min(3.0, frames / 2.0))  # C2 at the ends
    rot, root_t = _offset_keys(spec, skel, rot, root_t, hq, env, frames, tt, where)
    rot = _absolute_keys(spec, skel, rot, hq, env, frames, where)
    rot = Q.normalize(rot)
    if "anchor" in spec:
        aj = skel.index(spec["anchor"])
        pos, _ = forward_kinematics(skel, rot, root_t)
        corr = ps[0, aj] - pos[:, aj]
        corr[-1] = 0.0
        root_t = root_t + corr
    ref = (1 - w) * lowest_surface(ps, skel.radius) + w * lowest_surface(pd, skel.radius)
    air = airborne_mask(spec, n, where)
    root_t = ground(skel, rot, root_t, ref, air)
    from sequencer.authoring.cleanup import better_motion, pin_torso_contacts

    def finish(root_t, shift):
        return _carry_plants(spec, skel, rot, root_t, n, frames, w, ps, ws, pd + shift, wd,
                             S, D, fs, fd, ref, air, fps, (rs, ts), (rd, td + shift))

    plain = finish(root_t, np.zeros(3))
    pinned = pin_torso_contacts(skel, rot, root_t, fps)      # a back or crown on the floor holds
    if not np.array_equal(pinned, root_t):                   # (x, 0, z): where the body got to
        tried = finish(pinned, pinned[-1] - root_t[-1])
        plain = tried if better_motion(skel, tried, plain, fps) else plain
    rot, root_t = plain
    pos, _ = forward_kinematics(skel, rot, root_t)
    contacts = detect_contacts(skel, pos, None)
    return Clip(name=name, rotations=Q.normalize(rot).astype(np.float32),
                root_translation=root_t.astype(np.float32), fps=fps, loop=False,
                contacts=contacts, exit_frames=(frames,), entry_frame=0)


def _carry_plants(spec, skel, rot, root_t, n, frames, w, ps, ws, pd, wd, S, D, fs, fd, ref,
                  air, fps, start, end):
    """Steps 7 and 8 of build_bridge on a grounded track: the plants carried (IK, then
    grounded again), near-floor hands and feet settled, the ends set to the two clips'
    poses (``start``, ``end``: their (rotations, root) tracks). (rotations, root)."""
    from sequencer.authoring.cleanup import settle_contacts
    goals = _plant_goals(skel, n, frames, w, ps, ws, pd, wd, S, D, fs, fd,
                         spec.get("release", {}))
    goals.update(_lock_goals(spec, skel, rot, root_t, n))
    root_t = root_t.copy()
    if goals:
        rot = solve_chains(skel, rot, root_t, goals)
        root_t = ground(skel, rot, root_t, ref, air)                # on the floor again
    rot = settle_contacts(skel, rot, root_t, fixed_ends=True, fps=fps)   # near-floor hands and feet stay put
    # the ends are exactly the two clips' poses
    rot[0], root_t[0] = start[0][0], start[1][0]
    rot[-1], root_t[-1] = end[0][-1], end[1][-1]
    return rot, root_t


def _place_target(spec, skel, rs, ts, ps, ws, rd, td):
    """The target's pre-rolled track moved on the floor onto the source's pose at its
    exit + T (step 2 of build_bridge): (rotations, root, positions, world rotations)."""
    pd, wd = forward_kinematics(skel, rd, td)
    sp = heading_joint(skel)
    yaw, shift = align_on_floor(ps[-1], pd[-1], 0, sp, ws[-1, 0], wd[-1, 0])
    rd = rd.copy()
    rd[:, 0], td = apply_floor_transform(yaw, shift, rd[:, 0], td)
    place = spec.get("place", {})
    pyaw = np.radians(float(place.get("yaw", 0.0)))
    off = np.asarray(place.get("offset", [0.0, 0.0]), float)
    h_end = _heading(skel, rs[-1], ts[-1])
    c = np.array([td[-1, 0], 0.0, td[-1, 2]])
    move = Q.rotate(Q.yaw_quat(h_end), np.array([off[0], 0.0, off[1]]))
    rd[:, 0] = Q.multiply(Q.yaw_quat(pyaw), rd[:, 0])
    td = Q.rotate(Q.yaw_quat(pyaw), td - c) + c + move
    if "anchor" in spec:
        aj = skel.index(spec["anchor"])
        pd_ = forward_kinematics(skel, rd[-1:], td[-1:])[0][0, aj]
        td = td + (ps[-1, aj] - pd_) * np.array([1.0, 0.0, 1.0])
    pd, wd = forward_kinematics(skel, rd, td)
    return rd, td, pd, wd


def _check_key_frames(spec, frames, where) -> None:
    """Every ``[[key]]`` of a bridge names a frame strictly inside it (its first frame is the
    ``from`` clip's pose and its last the ``to`` clip's, fixed by step 8, so they cannot be
    keyed), and no channel is keyed twice at one frame: an AssetError naming the file and
    the key, not the interpolator's traceback."""
    ends = {0: f"the first frame is the 'from' clip's pose ({spec['from'].get('clip')!r})",
            frames: f"the last frame is the 'to' clip's pose ({spec['to'].get('clip')!r})"}
    seen: dict[tuple[bool, str, float], int] = {}
    for i, kd in enumerate(spec.get("key", []), 1):
        at = f"{where}: [[key]] {i}"
        if not isinstance(kd, dict) or "frame" not in kd:
            raise AssetError(f"{at}: needs a frame = f")
        f = kd["frame"]
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not np.isfinite(f):
            raise AssetError(f"{at}: frame must be a number, got {f!r}")
        if f in ends:
            raise AssetError(f"{at} at frame {f}: {ends[f]} and cannot be keyed; "
                             f"key frames 1-{frames - 1}")
        if not 0 < f < frames:
            raise AssetError(f"{at} at frame {f}: outside the bridge (frames 1-{frames - 1} "
                             f"can be keyed; 0 and {frames} are the clips' poses)")
        for ch in kd:
            if ch in ("frame", "absolute"):
                continue
            k = (bool(kd.get("absolute")) and ch not in ("root", "blend"), ch, float(f))
            if k in seen:
                raise AssetError(f"{at} at frame {f}: {ch} is keyed at this frame already "
                                 f"(key {seen[k]})")
            seen[k] = i


def _blend_weight(spec, frames, tt) -> np.ndarray:
    """(n,) blend weight of a bridge: its ``blend`` keys' curve (flat at both ends), else a
    C2 smootherstep."""
    kb = [(float(k["frame"]), np.array([float(k["blend"])])) for k in spec.get("key", []) if "blend" in k]
    if kb:
        kb += [(-1.0, np.zeros(1)), (0.0, np.zeros(1)), (float(frames), np.ones(1)),
               (float(frames + 1), np.ones(1))]
        return np.clip(PchipInterpolator(*map(np.array, zip(*sorted([(x, v[0]) for x, v in kb]))))(tt), 0, 1)
    return smootherstep(tt / frames)


def _offset_keys(spec, skel, rot, root_t, hq, env, frames, tt, where):
    """A bridge's additive offset keys (not ``absolute``), zero (and flat) at both ends, in
    the source's heading at its exit (``hq``), eased by ``env``: (rotations, root)."""
    chans: dict[str, list] = {}
    for kd in spec.get("key", []):
        f = float(kd["frame"])
        for ch, v in kd.items():
            if ch in ("frame", "blend", "absolute") or (kd.get("absolute") and ch != "root"):
                continue
            if ch not in ("root", "root_rot") and ch not in skel.names:
                raise AssetError(f"{where}: key at frame {f}: unknown channel {ch!r}")
            chans.setdefault(ch, []).append((f, key_vector(v, 3, f"{where}: key {ch} at frame {f}")))
    for ch, kv in chans.items():
        z = np.zeros(3)
        kv = kv + [(-1.0, z), (0.0, z), (float(frames), z), (float(frames + 1), z)]
        v = PchipInterpolator(np.array([k for k, _ in sorted(kv, key=lambda a: a[0])]),
                              np.array([x for _, x in sorted(kv, key=lambda a: a[0])]), axis=0)(tt)
        v = v * env[:, None]
        if ch == "root":
            root_t = root_t + Q.rotate(hq, v)
        elif ch == "root_rot":
            e = euler_quat(v, ROOT_ORDER)
            rot[:, 0] = Q.multiply(Q.multiply(hq, Q.multiply(e, Q.inverse(hq))), rot[:, 0])
        else:
            j = skel.index(ch)
            rot[:, j] = Q.multiply(rot[:, j], euler_quat(v, JOINT_ORDER))
    return rot, root_t


def _lock_goals(spec, skel, rot, root_t, n) -> dict:
    """IK goals of a bridge's explicit ``[[lock]]`` tables: hold an effector where it is at
    a reference frame (on the floor and flat unless told otherwise)."""
    goals = {}
    pos, wrot = forward_kinematics(skel, rot, root_t)
    for lk in spec.get("lock", []):
        eff = lk["effector"]
        chain = next(c for c, v in CHAINS.items() if v[3] == eff)
        e = skel.index(CHAINS[chain][2])
        rf = int(lk.get("ref", lk["start"]))
        P = pos[rf, skel.index(eff)].copy()
        if lk.get("floor", True):
            P[1] = FOOT_Y if eff.startswith("foot") else PALM_Y
        Ow = wrot[rf, e]
        if lk.get("flat", True):
            d = Q.rotate(Ow, {"palm_l": [1, 0, 0], "palm_r": [-1, 0, 0]}.get(eff, [0, 0, 1]))
            Ow = plant_rotation(eff, np.arctan2(d[0], d[2]))
        wl = smooth_weight(n, float(lk["start"]), float(lk["end"]), float(lk.get("ease", 3)), None)
        goals[chain] = dict(tip=np.broadcast_to(P, (n, 3)), end_world=np.broadcast_to(Ow, (n, 4)),
                            pole=None, weight=wl)
    return goals


def _absolute_keys(spec, skel, rot, hq, env, frames, where) -> np.ndarray:
    """``absolute = true`` keys: their ``root_rot`` is the hips' orientation there
    ([yaw, pitch, roll] in the source's heading at its exit) and their joint channels the
    joints' local orientations (Euler XYZ), not offsets. Each becomes a rotation offset from
    the blended pose at that frame (the root's on the left, in the world; a joint's on the
    right, local); the offsets are interpolated as rotation vectors (PCHIP, zero and flat
    at both ends, eased in over the first and last 3 frames like the additive keys), so a
    bridge can take an authored path (a sit, a shoulder roll) and still meet both clips
    with their own velocity. Their ``root`` stays an additive offset."""
    abs_keys = sorted((kd for kd in spec.get("key", []) if kd.get("absolute")),
                      key=lambda kd: float(kd["frame"]))
    if not abs_keys:
        return rot
    rot = rot.copy()
    n = rot.shape[0]
    tt = np.arange(n, dtype=np.float64)
    chans: dict[str, list] = {}
    for kd in abs_keys:
        f = float(kd["frame"])
        if not 0 < f < frames or f != int(f):
            raise AssetError(f"{where}: absolute key at frame {f} must be a whole frame inside the bridge")
        for ch, v in kd.items():
            if ch in ("frame", "absolute", "blend", "root"):
                continue
            if ch != "root_rot" and ch not in skel.names:
                raise AssetError(f"{where}: key at frame {f}: unknown channel {ch!r}")
            chans.setdefault(ch, []).append((int(f), key_vector(v, 3, f"{where}: key {ch} at frame {f}")))
    for ch, kv in chans.items():
        j = 0 if ch == "root_rot" else skel.index(ch)
        offs, prev = [], Q.identity()
        for f, e in kv:
            if ch == "root_rot":
                d = Q.multiply(Q.multiply(hq, euler_quat(e, ROOT_ORDER)), Q.inverse(rot[f, 0]))
            else:
                d = Q.multiply(Q.inverse(rot[f, j]), euler_quat(e, JOINT_ORDER))
            d = Q.normalize(d)
            if np.dot(d, prev) < 0:            # keep consecutive offsets on one hemisphere
                d = -d
            prev = d
            sv = float(np.linalg.norm(d[1:]))
            offs.append(d[1:] / max(sv, 1e-12) * 2.0 * np.arctan2(sv, d[0]))
        z = np.zeros(3)
        xs = np.array([-1.0, 0.0] + [float(f) for f, _ in kv] + [float(frames), float(frames + 1)])
        ys = np.array([z, z] + offs + [z, z])
        rv = PchipInterpolator(xs, ys, axis=0)(tt) * env[:, None]
        ang = np.linalg.norm(rv, axis=-1)
        dq = Q.from_axis_angle(rv / np.where(ang > 1e-12, ang, 1.0)[:, None], ang)
        rot[:, j] = Q.multiply(dq, rot[:, j]) if j == 0 else Q.multiply(rot[:, j], dq)
    return rot
