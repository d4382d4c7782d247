"""Footskate cleanup of a built clip: hands and feet that touch the floor stay put.

The skating check (sequencer.checks.motion) finds contacts from the motion: any effector
within the [contacts.skate] gap of the floor on two or more frames running. Keyed clips
plant what their keys say, and bridges hold what the two clips hold, but a hand or foot
that only comes near the floor (setting down, lifting off, brushing past) slides there.
``settle_contacts`` finds every such contact run of a palm or foot, the way the checker
finds it (``core.contacts.touching``), and, where the effector drifts no more than
PIN_MAX_M over the run, pins it (x, z) at one spot with the one IK solver
(``core.ik.solve_chains``), eased in and out over EASE_FRAMES frames around the run; its
height and its end joint's orientation are the motion's own. A run that drifts further
travels: it is a hand or foot brushing along the floor, not a plant, and is carried
clear of the floor instead (LIFT_MARGIN_M above the contact gap, eased the same way), as
a dancer lifts a hand to move it. A pin or lift that would make the limb faster than the
speed and acceleration limits is not kept.

The spot is where the effector is slowest in the run; a run that touches a fixed end
(``fixed_ends``: a bridge's first and last samples are the other clips' poses) is pinned
where it is at that end, so the end pose does not change.
"""
from __future__ import annotations

import numpy as np

from sequencer.checks.motion import (ACCEL_MAX, SKATE_SPEED_MAX, SPEED_MAX, joint_accel,
                                     joint_speed, skating_setup, slide_steps)
from sequencer.checks.thresholds import THRESHOLDS
from sequencer.core.contacts import touching
from sequencer.core.floor import lowest_surface
from sequencer.core.ik import CHAINS, solve_chains
from sequencer.core.kinematics import forward_kinematics

__all__ = ["settle_contacts", "pin_torso_contacts", "TORSO_CONTACTS", "PIN_MAX_M", "EASE_FRAMES",
           "LIFT_MARGIN_M"]

PIN_MAX_M = 0.15        # a run drifting further than this (x, z) is not pinned
EASE_FRAMES = 3         # frames of blend into and out of a pin
GROUNDED_MAX_M = THRESHOLDS["grounded_max_m"]
LIFT_MARGIN_M = 0.01    # a travelling hand or foot is carried this far above the contact gap


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), (np.flatnonzero(d == -1) - 1).tolist()))


def _wrapped_runs(mask: np.ndarray, loop: bool) -> list[tuple[int, int]]:
    """Runs of True; in a loop a run across the seam is one run (its last frame may pass
    F - 1: frames wrap)."""
    runs = _runs(mask)
    F = len(mask)
    if loop and len(runs) > 1 and runs[0][0] == 0 and runs[-1][1] == F - 1:
        (a0, b0), (a1, b1) = runs[0], runs[-1]
        runs = [(a1, b0 + F)] + runs[1:-1]
    return runs


def _ease(n: int, a: int, b: int, ease: int, lo: int, hi: int, circular: bool = False,
          ) -> np.ndarray:
    """(n,) weight: 1 on [a, b], a smoothstep down to 0 over ``ease`` frames each side,
    0 outside [lo, hi]; ``circular``: the frames wrap (a loop), [lo, hi] is not used."""
    i = np.arange(n, dtype=np.float64)
    d = np.maximum(a - i, i - b).clip(min=0)
    if circular:
        d = np.minimum(d, np.minimum(np.maximum(a - (i - n), (i - n) - b).clip(min=0),
                                     np.maximum(a - (i + n), (i + n) - b).clip(min=0)))
        lo, hi = 0, n - 1
    d = d / (ease + 1)
    x = np.clip(1 - d, 0, 1)
    w = x * x * (3 - 2 * x)
    w[:lo] = 0.0
    w[hi + 1:] = 0.0
    return w


def settle_contacts(skel, rot: np.ndarray, root_t: np.ndarray, fixed_ends: bool = False,
                    loop: bool = False, fps: float = 30.0, keep_down=()) -> np.ndarray:
    """Local rotations (F, J, 4), a new array, with the palms' and feet's floor contacts
    pinned (see the module docstring). ``fixed_ends``: the first and last frames are not
    changed. ``loop``: neither are they, and a run across the seam is left alone (its two
    halves lie a cycle apart). A pin is kept only if the limb it bends stays within the
    speed and acceleration limits (or no faster than it was): pinning must not trade a
    slide for a pop, nor leave the body with nothing on the floor. ``keep_down``:
    effectors never lifted (the contacts the move must make, e.g. a headspin's ticks)."""
    setup = skating_setup()
    rot = np.array(rot, dtype=np.float64, copy=True)
    pos, _ = forward_kinematics(skel, rot, root_t)
    F = rot.shape[0]
    lo, hi = (2, F - 3) if fixed_ends else (1, F - 2) if loop else (0, F - 1)
    grounded = lowest_surface(pos, skel.radius) <= GROUNDED_MAX_M
    for chain, (u, m, e, tip) in CHAINS.items():
        j = skel.index(tip)
        limb = skel.indices([m, e, tip, *[c for c in skel.names
                                          if c in ("toe_l", "toe_r") and c.endswith(tip[-2:])
                                          and tip.startswith("foot")]])
        touch = touching(pos, skel.radius, j, setup.rule)
        for a, b in _wrapped_runs(touch, loop):
            seam = loop and (a == 0 or b >= F - 1)
            xz = pos[np.arange(a, b + 1) % F, j][:, [0, 2]]
            if fixed_ends and a == 0:
                k = 0
            elif fixed_ends and b == F - 1:
                k = b - a
            else:
                step = np.linalg.norm(np.diff(xz, axis=0), axis=-1)
                sp = np.r_[step[:1], np.minimum(step[:-1], step[1:]), step[-1:]] \
                    if len(step) else np.zeros(1)
                k = int(np.argmin(sp))
            spot = xz[k]
            w = _ease(F, a, b, EASE_FRAMES, lo, hi)
            if not w.any():
                continue
            goal = pos[:, j].copy()
            if not seam and np.linalg.norm(xz - spot, axis=-1).max() <= PIN_MAX_M:
                goal[:, 0], goal[:, 2] = spot[0], spot[1]
                tried = solve_chains(skel, rot, root_t, {chain: dict(
                    tip=goal, end_world=None, pole=None, weight=w)})
                new_pos, _ = forward_kinematics(skel, tried, root_t)
                if _no_faster(pos[:, limb], new_pos[:, limb], fps, a, b):
                    rot, pos = tried, new_pos
                    continue
            if tip in keep_down:
                continue
            # not a plant: it travels along the floor; carry it clear of the floor instead
            # (a loop's lift wraps round its seam: the weight is periodic)
            if seam:
                w = _ease(F, a, b, EASE_FRAMES, lo, hi, circular=True)
            clear = setup.rule.gap_m + LIFT_MARGIN_M + skel.radius[j]
            goal = pos[:, j].copy()
            goal[:, 1] = np.maximum(goal[:, 1], clear)
            tried = solve_chains(skel, rot, root_t, {chain: dict(
                tip=goal, end_world=None, pole=None, weight=w)})
            new_pos, _ = forward_kinematics(skel, tried, root_t)
            still = ~grounded | (lowest_surface(new_pos, skel.radius) <= GROUNDED_MAX_M)
            if still.all() and _no_faster(pos[:, limb], new_pos[:, limb], fps, a, b):
                rot, pos = tried, new_pos
    return rot


def _no_faster(before: np.ndarray, after: np.ndarray, fps: float, a: int, b: int) -> bool:
    """Whether the limb's joints (F, K, 3) stay within the limits (or no faster than
    before) around frames a..b."""
    s0, s1 = max(0, a - EASE_FRAMES - 2), b + EASE_FRAMES + 3
    v0, v1 = joint_speed(before[s0:s1], fps), joint_speed(after[s0:s1], fps)
    a0, a1 = joint_accel(before[s0:s1], fps), joint_accel(after[s0:s1], fps)
    ok_v = v1.max(initial=0) <= max(v0.max(initial=0), 0.9 * SPEED_MAX)
    ok_a = a1.max(initial=0) <= max(a0.max(initial=0), 0.9 * ACCEL_MAX)
    return bool(ok_v and ok_a)


# ------------------------------------------------------------------ torso contacts
#: the body parts only the whole body can hold still: no limb's IK reaches them
TORSO_CONTACTS = ("crown", "spine_4", "spine_5", "shoulder_l", "shoulder_r", "knee_l", "knee_r")
#: the fraction of the speed and acceleration limits a torso pin may take the body up to
#: (a margin for the IK and grounding that follow it)
TORSO_LIMIT = 0.95


def _torso_steps(skel, pos, wrot, setup):
    """The torso contact each step k -> k + 1 bears on, as (F-1, 2) slide steps of it
    (metres; zero where none) and (F-1,) bool: a watched torso part within the contact gap
    at both k and k + 1, the lowest one there."""
    F = pos.shape[0]
    best = np.full(F - 1, np.inf)
    steps = np.zeros((F - 1, 2))
    for eff in TORSO_CONTACTS:
        if eff not in skel.names or eff not in setup.effectors:
            continue
        j = skel.index(eff)
        touch = touching(pos, skel.radius, j, setup.rule)
        on = touch[:-1] & touch[1:]
        if not on.any():
            continue
        par = int(skel.parents[j])
        st = slide_steps(pos, wrot, float(skel.radius[j]), j, eff in setup.pivots,
                         par if par >= 0 else j)
        gap = np.abs(pos[:-1, j, 1] - skel.radius[j])
        take = on & (gap < best)
        best[take], steps[take] = gap[take], st[take]
    return steps, np.isfinite(best)


def _spread(d: np.ndarray, have: np.ndarray, ease: int) -> np.ndarray:
    """(n, 2) per-step corrections: ``d`` on the steps that ``have`` one, and each run's
    first / last value eased in before it and out after it over ``ease`` steps (a
    weighted mean where two runs' ramps meet), so the body slows onto the contact
    instead of stopping in one frame."""
    n = len(d)
    out = np.where(have[:, None], d, 0.0)
    num, den = np.zeros((n, 2)), np.zeros(n)
    i = np.arange(n)
    for a, b in _runs(have):
        for edge, side in ((a, i < a), (b, i > b)):
            x = np.clip(1 - np.abs(i - edge) / (ease + 1), 0, 1)
            w = np.where(side & ~have, x * x * (3 - 2 * x), 0.0)
            num += w[:, None] * d[edge]
            den += w
    fill = ~have & (den > 0)
    out[fill] = num[fill] / np.maximum(den[fill], 1.0)[:, None]
    return out


def pin_torso_contacts(skel, rot: np.ndarray, root_t: np.ndarray, fps: float = 30.0,
                       ease: int = EASE_FRAMES) -> np.ndarray:
    """Root translations (F, 3), a new array: a torso part on the floor (TORSO_CONTACTS:
    the crown, the upper back, a shoulder, a knee) is held where it touches by moving
    the whole body over the floor, since no limb's IK can hold it. A blend between two
    poses carries the body's root along a straight lerp while the pose turns, so a back
    or a crown resting on the floor in between slides across it; here each step of the
    root takes away the contact point's slide (``checks.motion.slide_steps``: a rolling
    back or a crown turning on its spot does not slide, so it moves nothing), eased in
    and out over ``ease`` frames around each contact. The first and last steps are not
    changed and the shift eases in from each end over ``ease`` + 1 steps (a bridge's ends
    carry the two clips' own velocities); the
    last frame may end displaced (the caller moves the target's track along: a bridge
    ends where its body got to). The shift is scaled down (halved up to 4 times, else
    dropped) where the whole body would get faster (TORSO_LIMIT) than the speed and acceleration
    limits (or than it was)."""
    setup = skating_setup()
    root_t = np.array(root_t, dtype=np.float64, copy=True)
    F = root_t.shape[0]
    if F < 2 * ease + 5:
        return root_t
    pos, wrot = forward_kinematics(skel, rot, root_t)
    steps, have = _torso_steps(skel, pos, wrot, setup)
    slides = np.linalg.norm(steps, axis=-1) * fps > SKATE_SPEED_MAX
    if not (have & slides).any():
        return root_t
    d = _spread(-steps, have, ease)
    k = np.arange(F - 1, dtype=np.float64)
    x = np.clip(np.minimum(k, F - 2 - k) / (ease + 1), 0, 1)
    d *= (x * x * (3 - 2 * x))[:, None]
    c = np.zeros((F, 3))
    c[1:, [0, 2]] = np.cumsum(d, axis=0)
    v0, a0 = joint_speed(pos, fps).max(), joint_accel(pos, fps).max()
    for scale in (1.0, 0.8, 0.6, 0.45, 0.3, 0.2, 0.1):
        p1 = pos + scale * c[:, None, :]
        v1, a1 = joint_speed(p1, fps).max(), joint_accel(p1, fps).max()
        if v1 <= max(v0, TORSO_LIMIT * SPEED_MAX) and a1 <= max(a0, TORSO_LIMIT * ACCEL_MAX):
            return root_t + scale * c
    return root_t


def _cost(skel, track, fps: float) -> tuple[float, float]:
    """(how far the worst joint goes past the speed and acceleration limits, as a fraction
    of them; the skate ratio) of a (rotations, root) track."""
    from sequencer.checks.motion import skating
    pos, wrot = forward_kinematics(skel, *track)
    over = max(joint_speed(pos, fps).max(initial=0) / SPEED_MAX,
               joint_accel(pos, fps).max(initial=0) / ACCEL_MAX, 1.0) - 1.0
    return over, skating(pos, wrot, skel, fps).ratio


def better_motion(skel, tried, plain, fps: float) -> bool:
    """Whether track ``tried`` (rotations, root) skates less than ``plain`` and goes no
    further past the speed and acceleration limits (a cleanup is kept only then)."""
    (o1, s1), (o0, s0) = _cost(skel, tried, fps), _cost(skel, plain, fps)
    return o1 <= o0 + 1e-9 and s1 < s0 - 1e-9
