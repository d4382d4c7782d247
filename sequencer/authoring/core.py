"""Build sampled clips from key files: keyed clips (root path, joint angles, IK targets,
plants, spin) and bridges (the real poses of two clips, blended, shaped by offset keys).

Key file format: see assets/clips/keys/README.md. Angles are degrees in the files and
radians here. Everything is vectorised over frames; the loops are over joints or keys.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from .. import quat as Q
from ..clip import Clip
from ..errors import AssetError
from ..kinematics import forward_kinematics, floor_heading
from .ik import CHAINS, HINGE_AXIS, two_bone

__all__ = ["build_keyed", "build_bridge", "detect_contacts", "EFFECTORS", "pose_at"]

# effectors whose floor contact a clip declares (auto-detected from the built motion)
EFFECTORS = ("crown", "palm_l", "palm_r", "foot_l", "foot_r", "toe_l", "toe_r",
             "knee_l", "knee_r", "elbow_l", "elbow_r", "spine_4", "spine_5",
             "clavicle_l", "clavicle_r")
CONTACT_GAP_M = 0.02       # |y - radius| at most this to count as touching
CONTACT_STILL_M = 0.008    # horizontal move per frame at most this to count as planted
PALM_Y = 0.03              # height of a planted palm / wrist centre
FOOT_Y = 0.03              # height of a planted foot (ball) joint
SPINE_JOINT = "spine_2"    # heading vector root -> spine_2, as the linter and baker

ROOT_ORDER = "YXZ"         # root_rot = [yaw, pitch, roll]
JOINT_ORDER = "XYZ"        # joint = [x, y, z] local Euler, degrees


# ------------------------------------------------------------------ interpolation
def interp(keys: list[tuple[float, np.ndarray]], n: int, period: int | None,
           where: str) -> np.ndarray:
    """Sample keyed values at frames 0..n-1. keys: (frame, (D,) value), any order.

    Loops (``period``) use a periodic cubic spline (the seam is as smooth as the rest);
    one-shots a monotone PCHIP (no overshoot: a root keyed above the floor stays above).
    """
    keys = sorted(keys, key=lambda kv: kv[0])
    x = np.array([k for k, _ in keys], dtype=np.float64)
    y = np.array([v for _, v in keys], dtype=np.float64)
    if len(set(x.tolist())) != len(x):
        raise AssetError(f"{where}: two keys on the same frame")
    t = np.arange(n, dtype=np.float64)
    if len(x) == 1:
        return np.repeat(y[:1], n, axis=0)
    if period:
        if x[-1] - x[0] >= period:
            raise AssetError(f"{where}: loop keys must lie within one cycle of {period} frames")
        xx = np.append(x, x[0] + period)
        yy = np.vstack([y, y[:1]])
        cs = CubicSpline(xx, yy, bc_type="periodic", axis=0)
        return cs(x[0] + np.mod(t - x[0], period))
    pc = PchipInterpolator(x, y, axis=0)
    return pc(np.clip(t, x[0], x[-1]))


def smooth_weight(n: int, start: float, end: float, ease: float, period: int | None) -> np.ndarray:
    """(n,) weight: 1 on [start, end], smoothstep ramps over ``ease`` frames outside it."""
    t = np.arange(n, dtype=np.float64)
    def dist(a):
        d = t - a
        if period:
            d = (d + period / 2) % period - period / 2
        return d
    if period:
        length = (end - start) % period
        rel = (t - start) % period
        inside = rel <= length
        before = np.abs(np.minimum(0, dist(start)))
        after = np.maximum(0, dist(end))
        gap = np.where(inside, 0.0, np.minimum((start - t) % period, (t - end) % period))
    else:
        inside = (t >= start) & (t <= end)
        gap = np.where(t < start, start - t, np.where(t > end, t - end, 0.0))
    if ease <= 0:
        return inside.astype(float)
    x = np.clip(1.0 - gap / ease, 0.0, 1.0)
    w = x * x * (3 - 2 * x)
    return np.where(inside, 1.0, w)


def _e2q(e_deg: np.ndarray, order: str) -> np.ndarray:
    return Q.from_euler(np.asarray(e_deg, float), order)


def plant_rotation(effector: str, yaw_rad: np.ndarray) -> np.ndarray:
    """World rotation of the end joint (ankle / wrist) that lays the foot or hand flat on
    the floor, toes or fingers pointing at heading ``yaw`` (from +Z towards +X). (F, 4)"""
    if effector.startswith("palm_l") or effector.startswith("wrist_l"):
        return Q.yaw_quat(yaw_rad - np.pi / 2)
    if effector.startswith("palm_r") or effector.startswith("wrist_r"):
        return Q.yaw_quat(yaw_rad + np.pi / 2)
    return Q.yaw_quat(yaw_rad)


# ------------------------------------------------------------------ IK pass
def solve_chains(skel, rot: np.ndarray, root_t: np.ndarray, goals: dict) -> np.ndarray:
    """Apply IK goals to a pose track; returns new local rotations (F, J, 4).

    goals : chain -> dict(tip (F,3) world target of the tip effector, end_world (F,4)
            world rotation of the end joint, pole (F,3) or None, weight (F,) or None)
            weight blends between the FK tip/end orientation (0) and the goal (1).
    """
    rot = rot.copy()
    pos, wrot = forward_kinematics(skel, rot, root_t)
    F = rot.shape[0]
    for chain, g in goals.items():
        u, m, e, tip = (skel.index(n) for n in CHAINS[chain])
        par = int(skel.parents[u])
        w = np.ones(F) if g.get("weight") is None else np.asarray(g["weight"], float)
        fk_tip = pos[:, tip]
        tgt_tip = fk_tip * (1 - w[:, None]) + g["tip"] * w[:, None]
        fk_end = wrot[:, e]
        end_world = Q.slerp(fk_end, g["end_world"], w) if g.get("end_world") is not None else fk_end
        end_target = tgt_tip - Q.rotate(end_world, skel.offsets[tip])
        pole = g.get("pole")
        if pole is None:
            # bulge of the FK pose: the mid joint away from the upper->end line
            a, b, c = pos[:, u], pos[:, m], pos[:, e]
            line = c - a
            ln = np.linalg.norm(line, axis=-1, keepdims=True)
            lh = line / np.where(ln > 1e-9, ln, 1)
            bulge = (b - a) - np.sum((b - a) * lh, axis=-1, keepdims=True) * lh
            pole = b + bulge * 4.0
        fwd = Q.rotate(wrot[:, 0], np.array([0.0, 0.0, 1.0 if chain.startswith("leg") else -1.0]))
        ul, ml, el = two_bone(skel.offsets[m], skel.offsets[e], np.array(HINGE_AXIS[skel.names[m]]),
                              pos[:, u], wrot[:, par], end_target, pole, end_world, fwd)
        rot[:, u], rot[:, m], rot[:, e] = ul, ml, el
    return rot


# ------------------------------------------------------------------ contacts
def detect_contacts(skel, pos: np.ndarray, next_first: np.ndarray | None) -> dict:
    """effector -> (F,) bool: touching the floor (|y - r| <= CONTACT_GAP_M) and still
    (horizontal step to each touching neighbour <= CONTACT_STILL_M). Loops pass
    ``next_first``, frame 0 moved by the cycle delta, so the seam step counts."""
    out = {}
    F = pos.shape[0]
    for name in EFFECTORS:
        j = skel.index(name)
        p = pos[:, j]
        low = np.abs(p[:, 1] - skel.radius[j]) <= CONTACT_GAP_M
        xz = p[:, [0, 2]]
        step_prev = np.full(F, np.inf)
        step_prev[1:] = np.linalg.norm(np.diff(xz, axis=0), axis=-1)
        low_prev = np.zeros(F, bool)
        low_prev[1:] = low[:-1]
        if next_first is not None and F > 1:
            nf = next_first[j]
            step_prev[0] = np.linalg.norm(nf[[0, 2]] - xz[-1])
            low_prev[0] = low[-1]
        step_next = np.roll(step_prev, -1)
        low_next = np.roll(low_prev, -1) if False else np.roll(low, -1)
        if next_first is None:
            step_next[-1] = np.inf
            low_next[-1] = False
        ok_prev = ~low_prev | (step_prev <= CONTACT_STILL_M)
        ok_next = ~low_next | (step_next <= CONTACT_STILL_M)
        planted = low & ok_prev & ok_next
        if planted.any():
            out[name] = planted
    return out


def next_first_pose(skel, rot, root_t, cycle_yaw_deg, cycle_translation):
    """World positions (J, 3) of frame 0 moved by the loop's cycle delta."""
    dq = Q.yaw_quat(np.radians(cycle_yaw_deg))
    r = rot[:1].copy()
    r[0, 0] = Q.multiply(dq, r[0, 0])
    t = Q.rotate(dq, root_t[:1]) + np.asarray(cycle_translation, float)
    return forward_kinematics(skel, r, t)[0][0]


# ------------------------------------------------------------------ keyed clips
def _vec(v, n, where):
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (n,):
        raise AssetError(f"{where}: expected {n} numbers, got {v!r}")
    return a


def build_keyed(name: str, spec: dict, skel, where: str) -> Clip:
    """A clip from a key file's dict (see assets/clips/keys/README.md)."""
    kind = spec.get("kind", "loop")
    loop = kind == "loop"
    frames = int(spec["frames"])
    fps = float(spec.get("fps", 30))
    n = frames if loop else frames + 1
    period = frames if loop else None
    J = skel.num_joints
    keys = spec.get("key", [])
    if not keys:
        raise AssetError(f"{where}: no [[key]] tables")
    chans: dict[str, list] = {}
    for kd in keys:
        f = kd.get("frame")
        if not isinstance(f, (int, float)):
            raise AssetError(f"{where}: a [[key]] has no frame")
        for ch, v in kd.items():
            if ch == "frame":
                continue
            if ch not in ("root", "root_rot") and not ch.startswith(("ik_", "pole_")) \
                    and ch not in skel.names:
                raise AssetError(f"{where}: key at frame {f}: unknown channel {ch!r}")
            chans.setdefault(ch, []).append((float(f), _vec(v, 3, f"{where}: key {ch} at frame {f}")))
    samp = {ch: interp(kv, n, period, f"{where}: channel {ch}") for ch, kv in chans.items()}
    # [cycle] channel = [a, b, c]: added linearly over the clip (an angle that winds)
    for ch, v in spec.get("cycle", {}).items():
        ramp = np.arange(n)[:, None] / frames * _vec(v, 3, f"{where}: cycle {ch}")[None]
        samp[ch] = samp.get(ch, np.zeros((n, 3))) + ramp
    rot = Q.identity((n, J))
    root_t = samp.get("root", np.tile(skel.offsets[0], (n, 1)))
    if "root_rot" in samp:
        rot[:, 0] = _e2q(samp["root_rot"], spec.get("root_order", ROOT_ORDER))
    for ch, v in samp.items():
        if ch in skel.names and ch != skel.names[0]:
            rot[:, skel.index(ch)] = _e2q(v, JOINT_ORDER)
    # spin about a vertical axis through the pivot (applied last; plants are world)
    spin = np.radians(float(spec.get("spin_deg", 0.0)))
    pivot = np.asarray(spec.get("pivot", [0.0, 0.0]), float)
    psi = spin * np.arange(n) / frames
    # anchor: move the root so a joint sits at a point (body space = world before spin)
    if "anchor" in spec:
        aj = skel.index(spec["anchor"])
        at = _vec(spec.get("anchor_at", [pivot[0], skel.radius[aj], pivot[1]]), 3, f"{where}: anchor_at")
        pos, _ = forward_kinematics(skel, rot, root_t)
        root_t = root_t + (at - pos[:, aj])
    # snap: root height so the lowest listed joint's surface touches the floor
    if "snap" in spec:
        sj = skel.indices(spec["snap"])
        pos, _ = forward_kinematics(skel, rot, root_t)
        gap = np.min(pos[:, sj, 1] - skel.radius[sj], axis=1) - float(spec.get("snap_gap", 0.0))
        root_t = root_t.copy()
        root_t[:, 1] -= gap
    # IK goals
    goals = {}
    pos, wrot = forward_kinematics(skel, rot, root_t)
    back = Q.yaw_quat(-psi)  # world -> body space
    for chain, (u, m, e, tip) in CHAINS.items():
        tip_k = samp.get("ik_" + chain)
        pole = samp.get("pole_" + chain)
        plants = [p for p in spec.get("plant", []) if p.get("effector") == tip]
        if tip_k is None and not plants:
            continue
        ti = skel.index(tip)
        base_tip = tip_k if tip_k is not None else pos[:, ti]
        base_end = wrot[:, skel.index(e)]
        if chain.startswith("leg") and tip_k is not None:
            # a keyed foot is flat, toes along the root's heading, then the ankle keys
            ak = samp.get(e)
            flat = Q.yaw_quat(Q.yaw_angle(wrot[:, 0]))
            base_end = Q.multiply(flat, _e2q(ak, JOINT_ORDER)) if ak is not None else flat
        tipw = base_tip.copy()
        endw = base_end.copy()
        for p in plants:
            at = _vec(p["at"], 3, f"{where}: plant {tip} at")
            if "at_frame" in p:  # ``at`` is given in the body's frame at that frame
                c3 = np.array([pivot[0], 0.0, pivot[1]])
                at = Q.rotate(Q.yaw_quat(spin * float(p["at_frame"]) / frames), at - c3) + c3
            w = smooth_weight(n, float(p["start"]), float(p["end"]), float(p.get("ease", 3)), period)
            yaw0 = np.radians(float(p.get("yaw", 0.0)))
            if "at_frame" in p:
                yaw0 = yaw0 + spin * float(p["at_frame"]) / frames
            mid = 0.5 * (float(p["start"]) + float(p["end"]))
            tt = np.arange(n, dtype=float)
            if period:  # the frame nearest the plant, unwrapped across the seam
                tt = mid + np.mod(tt - mid + period / 2, period) - period / 2
            yaw = yaw0 + float(p.get("turn", 0.0)) * spin * (tt - mid) / frames
            # body-space target: undo the spin about the pivot
            bk = Q.yaw_quat(-spin * tt / frames)
            rel = at - np.array([pivot[0], 0.0, pivot[1]])
            tb = Q.rotate(bk, np.broadcast_to(rel, (n, 3))) + np.array([pivot[0], 0.0, pivot[1]])
            eb = Q.multiply(bk, plant_rotation(tip, yaw))
            tipw = tipw * (1 - w[:, None]) + tb * w[:, None]
            endw = Q.slerp(endw, eb, w)
        keyed_end = plants or (chain.startswith("leg") and tip_k is not None)
        goals[chain] = dict(tip=tipw, end_world=endw if keyed_end else None, pole=pole,
                            weight=None)
    if goals:
        rot = solve_chains(skel, rot, root_t, goals)
    if spec.get("lift", False):
        root_t = _lift(skel, rot, root_t, [], keep_ends=False)
    # apply the spin
    if spin:
        sq = Q.yaw_quat(psi)
        c = np.array([pivot[0], 0.0, pivot[1]])
        rot[:, 0] = Q.multiply(sq, rot[:, 0])
        root_t = Q.rotate(sq, root_t - c) + c
    cyc_yaw = float(spec.get("spin_deg", 0.0)) if loop else 0.0
    pos, _ = forward_kinematics(skel, rot, root_t)
    nf = next_first_pose(skel, rot, root_t, cyc_yaw, np.zeros(3)) if loop else None
    contacts = detect_contacts(skel, pos, nf)
    return Clip(name=name, rotations=Q.normalize(rot).astype(np.float32),
                root_translation=root_t.astype(np.float32), fps=fps, loop=loop,
                cycle_yaw_deg=cyc_yaw, contacts=contacts,
                exit_frames=tuple(spec.get("exit_frames", [0] if loop else [frames])),
                entry_frame=int(spec.get("entry_frame", 0)))


# ------------------------------------------------------------------ bridges
def pose_at(clip: Clip, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """(local rotations (J, 4), root translation (3,)) of a clip at an integer frame;
    a loop's frame == num_frames is frame 0 moved by the cycle delta."""
    r, t = clip.sample(np.array([float(frame)]))
    return Q.normalize(r[0]), t[0]


def _heading(skel, rot, root_t):
    pos, wrot = forward_kinematics(skel, rot[None], root_t[None])
    return float(floor_heading(pos, 0, skel.index(SPINE_JOINT), wrot[:, 0])[0])


def build_bridge(name: str, spec: dict, skel, clips: dict, where: str) -> Clip:
    """A bridge (or a one-shot that starts and ends on other clips' poses).

    The first sample is ``from`` clip's pose at its frame, unchanged; the last sample is
    ``to`` clip's pose at its frame, moved on the floor (yaw + translation) relative to
    the source's heading by ``place``; every joint is slerped between them on a
    smoothstep, shaped by additive offset keys (zero at both ends), lifted where the body
    would go through the floor, and limbs can be locked where they stand (IK)."""
    frames = int(spec["frames"])
    fps = float(spec.get("fps", 30))
    n = frames + 1
    src, dst = spec["from"], spec["to"]
    for s in (src, dst):
        if s["clip"] not in clips:
            raise AssetError(f"{where}: clip {s['clip']!r} is not built yet (order in build)")
    r0, t0 = pose_at(clips[src["clip"]], int(src["frame"]))
    r1, t1 = pose_at(clips[dst["clip"]], int(dst["frame"]))
    h0 = _heading(skel, r0, t0)
    h1 = _heading(skel, r1, t1)
    place = spec.get("place", {})
    yaw = h0 - h1 + np.radians(float(place.get("yaw", 0.0)))
    dq = Q.yaw_quat(yaw)
    r1 = r1.copy()
    r1[0] = Q.multiply(dq, r1[0])
    t1 = Q.rotate(dq, t1)
    off = np.asarray(place.get("offset", [0.0, 0.0]), float)   # in the source's heading frame
    want = t0[[0, 2]] + Q.rotate(Q.yaw_quat(h0), np.array([off[0], 0.0, off[1]]))[[0, 2]]
    t1[0] += want[0] - t1[0]
    t1[2] += want[1] - t1[2]
    u = np.arange(n) / frames
    period = None
    kb = [(0.0, np.zeros(1)), (float(frames), np.ones(1))]
    kb += [(float(k["frame"]), np.array([float(k["blend"])])) for k in spec.get("key", []) if "blend" in k]
    s = interp(kb, n, None, f"{where}: blend") [:, 0] if len(kb) > 2 else u * u * (3 - 2 * u)
    J = skel.num_joints
    rot = Q.slerp(np.broadcast_to(r0, (n, J, 4)), np.broadcast_to(r1, (n, J, 4)),
                  np.broadcast_to(s[:, None], (n, J)))
    root_t = t0[None] * (1 - s[:, None]) + t1[None] * s[:, None]
    # additive offsets, zero at both ends
    chans: dict[str, list] = {}
    for kd in spec.get("key", []):
        f = float(kd["frame"])
        for ch, v in kd.items():
            if ch in ("frame", "blend"):
                continue
            if ch not in ("root", "root_rot") and ch not in skel.names:
                raise AssetError(f"{where}: key at frame {f}: unknown channel {ch!r}")
            chans.setdefault(ch, []).append((f, _vec(v, 3, f"{where}: key {ch} at frame {f}")))
    hq = Q.yaw_quat(h0)
    for ch, kv in chans.items():
        kv = kv + [(0.0, np.zeros(3)), (float(frames), np.zeros(3))]
        v = interp(kv, n, None, f"{where}: channel {ch}")
        if ch == "root":
            root_t = root_t + Q.rotate(hq, v)
        elif ch == "root_rot":
            e = _e2q(v, ROOT_ORDER)
            rot[:, 0] = Q.multiply(Q.multiply(hq, Q.multiply(e, Q.inverse(hq))), rot[:, 0])
        else:
            j = skel.index(ch)
            rot[:, j] = Q.multiply(rot[:, j], _e2q(v, JOINT_ORDER))
    rot = Q.normalize(rot)
    # anchor: keep a joint (the crown in a headspin) where the source has it
    if "anchor" in spec:
        aj = skel.index(spec["anchor"])
        p0 = forward_kinematics(skel, r0[None], t0[None])[0][0, aj]
        pos, _ = forward_kinematics(skel, rot, root_t)
        root_t = root_t + (p0 - pos[:, aj])
    root_t = _lift(skel, rot, root_t, spec.get("no_lift", []))
    # spin: keep turning through the bridge, from the source's yaw rate to the target's
    sp = spec.get("spin_deg", 0.0)
    if sp:
        def rate(c):
            return (c.cycle_yaw_deg / c.num_frames) * (c.fps / fps) if c.loop else 0.0
        w0, w1 = rate(clips[src["clip"]]), rate(clips[dst["clip"]])
        tt = np.arange(n, dtype=float)
        psi = np.radians(w0 * tt + (w1 - w0) * tt * tt / (2 * frames))
        if sp != "auto":
            psi = psi * float(sp) / max(np.degrees(psi[-1]), 1e-9)
        c3 = np.array([t0[0], 0.0, t0[2]])
        if "anchor" in spec:
            c3 = forward_kinematics(skel, r0[None], t0[None])[0][0, skel.index(spec["anchor"])] * [1, 0, 1]
        sq = Q.yaw_quat(psi)
        rot[:, 0] = Q.multiply(sq, rot[:, 0])
        root_t = Q.rotate(sq, root_t - c3) + c3
        r1 = rot[-1].copy()
        t1 = root_t[-1].copy()
    # locks: hold an effector where it is at a reference frame (IK), easing in and out
    goals = {}
    pos, wrot = forward_kinematics(skel, rot, root_t)
    for lk in spec.get("lock", []):
        eff = lk["effector"]
        chain = next(c for c, v in CHAINS.items() if v[3] == eff)
        e = skel.index(CHAINS[chain][2])
        ref = int(lk.get("ref", lk["start"]))
        P = pos[ref, skel.index(eff)].copy()
        if lk.get("floor", True):
            P[1] = FOOT_Y if eff.startswith("foot") else PALM_Y
        Ow = wrot[ref, e]
        if lk.get("flat", True):
            d = Q.rotate(Ow, {"palm_l": [1, 0, 0], "palm_r": [-1, 0, 0]}.get(eff, [0, 0, 1]))
            Ow = plant_rotation(eff, np.arctan2(d[0], d[2]))
        w = smooth_weight(n, float(lk["start"]), float(lk["end"]), float(lk.get("ease", 3)), None)
        goals[chain] = dict(tip=np.broadcast_to(P, (n, 3)), end_world=np.broadcast_to(Ow, (n, 4)),
                            pole=None, weight=w)
    if goals:
        rot = solve_chains(skel, rot, root_t, goals)
        root_t = _lift(skel, rot, root_t, spec.get("no_lift", []), keep_ends=True)
    # the ends are exactly the two clips' poses
    rot[0], root_t[0] = r0, t0
    rot[-1], root_t[-1] = r1, t1
    pos, _ = forward_kinematics(skel, rot, root_t)
    contacts = detect_contacts(skel, pos, None)
    return Clip(name=name, rotations=Q.normalize(rot).astype(np.float32),
                root_translation=root_t.astype(np.float32), fps=fps, loop=False,
                contacts=contacts, exit_frames=(frames,), entry_frame=0)


def _lift(skel, rot, root_t, skip, keep_ends=True):
    """Raise the root where the body surface would go below the floor (smoothly)."""
    from scipy.ndimage import maximum_filter1d, uniform_filter1d
    pos, _ = forward_kinematics(skel, rot, root_t)
    js = [j for j in range(skel.num_joints) if skel.names[j] not in skip]
    d = np.maximum(0.0, -np.min(pos[:, js, 1] - skel.radius[js], axis=1) - 0.005)
    if not d.any():
        return root_t
    ds = uniform_filter1d(maximum_filter1d(d, 5, mode="nearest"), 3, mode="nearest")
    ds = np.maximum(ds, d)
    if keep_ends:
        ds[0], ds[-1] = d[0], d[-1]
    out = root_t.copy()
    out[:, 1] += ds
    return out
