"""Build sampled clips from key files: keyed clips (root path, joint angles, IK targets,
plants, spin), and what bridges (sequencer.authoring.bridge) share with them: key
interpolation, plant weights and rotations, contacts and grounding.

Key file format: see assets/clips/keys/README.md. Angles are degrees in the files and
radians here. Everything is vectorised over frames; the loops are over joints or keys.
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator

from sequencer.core import quat as Q
from sequencer.core.clip import Clip
from sequencer.core.contacts import contact_rule, floor_contacts
from sequencer.core.errors import AssetError
from sequencer.core.floor import lift_above_floor, lowest_surface
from sequencer.core.kinematics import forward_kinematics
from sequencer.core.ik import CHAINS, solve_chains

__all__ = ["build_keyed", "detect_contacts", "EFFECTORS", "ground", "airborne_mask", "interp",
           "smooth_weight", "plant_rotation", "euler_quat", "key_vector", "next_first_pose"]

# effectors whose floor contact a clip declares (auto-detected from the built motion)
EFFECTORS = ("crown", "palm_l", "palm_r", "foot_l", "foot_r", "toe_l", "toe_r",
             "knee_l", "knee_r", "elbow_l", "elbow_r", "spine_4", "spine_5",
             "clavicle_l", "clavicle_r")
PALM_Y = 0.03              # height of a planted palm / wrist centre
FOOT_Y = 0.03              # height of a planted foot (ball) joint
LIFT_TOLERANCE_M = 0.005  # ``lift = true``: a body surface may sink this far before the root rises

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
    # flat at both ends (guard keys repeat the end values): a one-shot starts and ends at
    # rest, so a bridge's still pre-roll or play-on meets it without a velocity jump
    xx = np.concatenate([[x[0] - 1.0], x, [x[-1] + 1.0]])
    yy = np.vstack([y[:1], y, y[-1:]])
    pc = PchipInterpolator(xx, yy, axis=0)
    return pc(np.clip(t, x[0], x[-1]))


def smooth_weight(n: int, start: float, end: float, ease: float, period: int | None) -> np.ndarray:
    """(n,) weight: 1 on [start, end], smoothstep ramps over ``ease`` frames outside it."""
    t = np.arange(n, dtype=np.float64)
    if period:
        length = (end - start) % period
        rel = (t - start) % period
        inside = rel <= length
        gap = np.where(inside, 0.0, np.minimum((start - t) % period, (t - end) % period))
    else:
        inside = (t >= start) & (t <= end)
        gap = np.where(t < start, start - t, np.where(t > end, t - end, 0.0))
    if ease <= 0:
        return inside.astype(float)
    x = np.clip(1.0 - gap / ease, 0.0, 1.0)
    w = x * x * (3 - 2 * x)
    return np.where(inside, 1.0, w)


def euler_quat(e_deg: np.ndarray, order: str) -> np.ndarray:
    return Q.from_euler(np.asarray(e_deg, float), order)


def plant_rotation(effector: str, yaw_rad: np.ndarray) -> np.ndarray:
    """World rotation of the end joint (ankle / wrist) that lays the foot or hand flat on
    the floor, toes or fingers pointing at heading ``yaw`` (from +Z towards +X). (F, 4)"""
    if effector.startswith("palm_l") or effector.startswith("wrist_l"):
        return Q.yaw_quat(yaw_rad - np.pi / 2)
    if effector.startswith("palm_r") or effector.startswith("wrist_r"):
        return Q.yaw_quat(yaw_rad + np.pi / 2)
    return Q.yaw_quat(yaw_rad)


# ------------------------------------------------------------------ contacts
def detect_contacts(skel, pos: np.ndarray, next_first: np.ndarray | None) -> dict:
    """effector -> (F,) bool: the contacts a built clip declares, on ``EFFECTORS``, by the
    ``declared`` rule of ``core.contacts``. Loops pass ``next_first``, frame 0 moved by the
    cycle delta, so the seam step counts."""
    return floor_contacts(pos, skel, EFFECTORS, contact_rule("declared"), next_first)


def next_first_pose(skel, rot, root_t, cycle_yaw_deg, cycle_translation):
    """World positions (J, 3) of frame 0 moved by the loop's cycle delta."""
    dq = Q.yaw_quat(np.radians(cycle_yaw_deg))
    r = rot[:1].copy()
    r[0, 0] = Q.multiply(dq, r[0, 0])
    t = Q.rotate(dq, root_t[:1]) + np.asarray(cycle_translation, float)
    return forward_kinematics(skel, r, t)[0][0]


# ------------------------------------------------------------------ keyed clips
def key_vector(v, n, where):
    a = np.asarray(v, dtype=np.float64)
    if a.shape != (n,):
        raise AssetError(f"{where}: expected {n} numbers, got {v!r}")
    return a


def _keyed_goals(spec, skel, samp, rot, root_t, n, frames, period, spin, pivot, where) -> dict:
    """IK goals of a keyed clip (``solve_chains``): its ``ik_<chain>`` / ``pole_<chain>``
    channels and ``[[plant]]`` tables, in body space (before the spin)."""
    goals = {}
    pos, wrot = forward_kinematics(skel, rot, root_t)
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
            base_end = Q.multiply(flat, euler_quat(ak, JOINT_ORDER)) if ak is not None else flat
        tipw = base_tip.copy()
        endw = base_end.copy()
        for p in plants:
            at = key_vector(p["at"], 3, f"{where}: plant {tip} at")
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
    return goals


def cycle_translation(spin_rad: float, pivot, travel=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The per-cycle floor translation of a keyed loop (the Clip's ``cycle_translation``:
    frame F is frame 0 turned by the cycle yaw about the origin, then moved by this).

    The body is spun by ``spin_rad`` about the vertical through ``pivot`` ([x, z]) and
    travels ``travel`` (body space, before the spin) a cycle, so its root at frame F is
    R (t0 + travel - c) + c, which is R t0 + ct with ct = R (travel - c) + c: zero for whole
    turns about any pivot, or any spin about the origin; otherwise the shift that keeps the
    pivot still. Rounding noise below 1e-12 m is cleared so whole turns stay exactly 0."""
    c = np.array([float(pivot[0]), 0.0, float(pivot[1])])
    ct = Q.rotate(Q.yaw_quat(float(spin_rad)), np.asarray(travel, float) - c) + c
    ct[1] = 0.0
    ct[np.abs(ct) < 1e-12] = 0.0
    return ct


def _body_travel(spec: dict, where: str) -> np.ndarray:
    """A loop's travel a cycle in body space: its ``[cycle] root`` winding (none when an
    ``anchor`` holds a joint at a point, which takes the winding out again)."""
    v = spec.get("cycle", {}).get("root")
    if v is None or "anchor" in spec:
        return np.zeros(3)
    d = key_vector(v, 3, f"{where}: cycle root")
    if abs(d[1]) > 1e-9:
        raise AssetError(f"{where}: a loop's [cycle] root cannot climb (its y must be 0)")
    return d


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
            chans.setdefault(ch, []).append((float(f), key_vector(v, 3, f"{where}: key {ch} at frame {f}")))
    samp = {ch: interp(kv, n, period, f"{where}: channel {ch}") for ch, kv in chans.items()}
    # [cycle] channel = [a, b, c]: added linearly over the clip (an angle that winds)
    for ch, v in spec.get("cycle", {}).items():
        ramp = np.arange(n)[:, None] / frames * key_vector(v, 3, f"{where}: cycle {ch}")[None]
        samp[ch] = samp.get(ch, np.zeros((n, 3))) + ramp
    rot = Q.identity((n, J))
    root_t = samp.get("root", np.tile(skel.offsets[0], (n, 1)))
    if "root_rot" in samp:
        rot[:, 0] = euler_quat(samp["root_rot"], spec.get("root_order", ROOT_ORDER))
    for ch, v in samp.items():
        if ch in skel.names and ch != skel.names[0]:
            rot[:, skel.index(ch)] = euler_quat(v, JOINT_ORDER)
    # spin about a vertical axis through the pivot (applied last; plants are world)
    spin = np.radians(float(spec.get("spin_deg", 0.0)))
    pivot = np.asarray(spec.get("pivot", [0.0, 0.0]), float)
    psi = spin * np.arange(n) / frames
    # anchor: move the root so a joint sits at a point (body space = world before spin)
    if "anchor" in spec:
        aj = skel.index(spec["anchor"])
        at = key_vector(spec.get("anchor_at", [pivot[0], skel.radius[aj], pivot[1]]), 3, f"{where}: anchor_at")
        pos, wr = forward_kinematics(skel, rot, root_t)
        pt = pos[:, aj]
        if "anchor_offset" in spec:         # a point carried by the anchor joint's bone
            off = key_vector(spec["anchor_offset"], 3, f"{where}: anchor_offset")
            pt = pt + Q.rotate(wr[:, aj], np.broadcast_to(off, (n, 3)))
        root_t = root_t + (at - pt)
    # snap: root height so the lowest listed joint's surface touches the floor
    if "snap" in spec:
        sj = skel.indices(spec["snap"])
        pos, _ = forward_kinematics(skel, rot, root_t)
        gap = np.min(pos[:, sj, 1] - skel.radius[sj], axis=1) - float(spec.get("snap_gap", 0.0))
        root_t = root_t.copy()
        root_t[:, 1] -= gap
    goals = _keyed_goals(spec, skel, samp, rot, root_t, n, frames, period, spin, pivot, where)
    if goals:
        rot = solve_chains(skel, rot, root_t, goals)
    if spec.get("lift", False):
        root_t = lift_above_floor(skel, rot, root_t, tolerance_m=LIFT_TOLERANCE_M, smooth=True)
    if spec.get("ground", False):
        # the lowest body surface on the floor on every frame not declared airborne (then
        # the IK once more, so planted hands and feet stay exactly on their marks)
        for _ in range(3 if goals else 1):
            root_t = ground(skel, rot, root_t, np.zeros(n), airborne_mask(spec, n, where),
                            ends=False, loop=loop)
            if goals:
                rot = solve_chains(skel, rot, root_t, goals)
        root_t = ground(skel, rot, root_t, np.zeros(n), np.ones(n, bool), ends=False,
                        loop=loop)                                  # out of the floor
    # apply the spin
    if spin:
        sq = Q.yaw_quat(psi)
        c = np.array([pivot[0], 0.0, pivot[1]])
        rot[:, 0] = Q.multiply(sq, rot[:, 0])
        root_t = Q.rotate(sq, root_t - c) + c
    cyc_yaw = float(spec.get("spin_deg", 0.0)) if loop else 0.0
    cyc_t = cycle_translation(spin, pivot, _body_travel(spec, where)) if loop else np.zeros(3)
    from sequencer.authoring.cleanup import settle_contacts
    rot = settle_contacts(skel, rot, root_t, loop=loop, fps=fps,   # near-floor hands and feet
                          keep_down=_expected_contacts(name))       # stay put
    pos, _ = forward_kinematics(skel, rot, root_t)
    nf = next_first_pose(skel, rot, root_t, cyc_yaw, cyc_t) if loop else None
    contacts = detect_contacts(skel, pos, nf)
    return Clip(name=name, rotations=Q.normalize(rot).astype(np.float32),
                root_translation=root_t.astype(np.float32), fps=fps, loop=loop,
                cycle_yaw_deg=cyc_yaw, cycle_translation=cyc_t, contacts=contacts,
                exit_frames=tuple(spec.get("exit_frames", [0] if loop else [frames])),
                entry_frame=int(spec.get("entry_frame", 0)))


def _expected_contacts(state: str) -> set:
    """The effectors the linter expects this state to put on the floor (its [expect]
    table in assets/lint_bands.toml): the cleanup never lifts them."""
    from sequencer.checks.lint import load_expectations
    exp = load_expectations().get(state)
    if exp is None:
        return set()
    return {e for e, _ in exp.each} | {e for group, _ in exp.any for e in group}


def airborne_mask(spec: dict, n: int, where: str) -> np.ndarray:
    """(n,) bool from a key file's ``airborne = [[first, last], ...]`` (inclusive frame
    ranges that may leave the floor: a hop, a jump)."""
    m = np.zeros(n, bool)
    for r in spec.get("airborne", []):
        if not (isinstance(r, list) and len(r) == 2):
            raise AssetError(f"{where}: airborne entries must be [first, last] frame pairs")
        a, b = int(r[0]), int(r[1])
        m[max(a, 0):min(b, n - 1) + 1] = True
    return m


GROUND_SLACK_M = 0.012     # grounding may leave the lowest surface this far above its mark ...
GROUND_SINK_M = 0.004      # ... or this far under it, to keep the root's height smooth


def ground(skel, rot, root_t, ref, airborne, ends: bool = True, loop: bool = False) -> np.ndarray:
    """Keep the body on the floor: move the root height so the lowest body surface
    (y - radius) sits at ``ref`` (F,), the clearance the clips being blended have of their
    own at that frame (so both ends stay exact). On ``airborne`` frames the root is only
    raised (out of the floor), never pulled down. ``ends``: leave the first and last
    frames alone (a bridge's ends are other clips' poses); ``loop``: the track wraps.

    The exact correction jumps where the lowest body part changes (a foot lifts, the hip
    takes over), so the root would bounce; the correction used is the smoothest curve
    found (repeated Gaussian smoothing, projected back each time) that stays within
    GROUND_SLACK_M above and GROUND_SINK_M under the exact one."""
    from scipy.ndimage import gaussian_filter1d
    pos, _ = forward_kinematics(skel, rot, root_t)
    c = lowest_surface(pos, skel.radius) - np.asarray(ref, float)
    hi = c + GROUND_SINK_M                                     # never sink more than this
    lo = np.where(airborne, np.minimum(c, 0.0) - 10.0, c - GROUND_SLACK_M)
    hi = np.where(airborne, np.minimum(c, 0.0) + GROUND_SINK_M, hi)
    cf = np.where(airborne, np.minimum(c, 0.0), c)
    if ends:        # the first and last two frames exact: the ends' velocity carries on
        k = min(2, len(c) // 2)
        lo[:k], hi[:k] = c[:k] * 0, c[:k] * 0
        lo[-k:], hi[-k:] = c[-k:] * 0, c[-k:] * 0
        lo[1], hi[1], lo[-2], hi[-2] = cf[1], cf[1], cf[-2], cf[-2]
    for _ in range(40):
        cf = gaussian_filter1d(cf, 1.5, mode="wrap" if loop else "nearest")
        cf = np.clip(cf, lo, hi)
    out = root_t.copy()
    out[:, 1] -= cf
    return out
