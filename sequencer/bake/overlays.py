"""Bake step 5: layers and looks over the baked moves (the plan's ``layers`` and ``looks``,
sequencer.fsm.overlays), after the moves, their blends and their pins, before the final
forward kinematics.

- Layers first, in score order (bake/layers.py), then looks (bake/look.py): a look turns
  the head over whatever the layers left.
- Each is eased in and out by a smoothstep (``ease_curve``) over the frames the plan gave.
- **Planted contacts win** (``hold_off``): on every frame where a joint's body surface is
  on the floor in the pose underneath (within the skating check's contact gap,
  ``[contacts.skate]``), every joint above it in the skeleton (its ancestors: the ones
  whose rotation moves it) keeps the move's rotation, eased back over the overlay's ease
  frames around the contact. So a planted hand, foot or crown is exactly where the move
  put it, and a layer never makes it slide. Where a contact the skating check watches
  (``[skating] effectors``) stops a layer or look, the plan records it (``held_off``: the
  effector, its frames, the joints) and ``sequence check`` warns at the overlay's line.

Returns the rotations and the plan with those records (the timeline keeps that plan).
"""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from sequencer.core import quat as Q
from sequencer.core.contacts import contact_rule
from sequencer.core.skeleton import ancestors
from sequencer.core.speed import joint_accel, joint_speed, read_step

__all__ = ["apply_overlays", "ease_curve", "hold_factor", "hann_smooth", "hold_off", "low_frames",
           "held_off_warnings", "guarded_blend", "too_fast"]


def apply_overlays(plan, clips, skeleton, rot: np.ndarray, root: np.ndarray):
    """(rotations, plan): ``rot`` (F, J, 4) changed in place by the plan's layers and looks;
    the plan with each one's ``held_off`` records. A plan with neither is returned as is."""
    if not plan.layers and not plan.looks:
        return rot, plan
    from sequencer.bake.layers import apply_layer
    from sequencer.bake.look import apply_look
    fps = float(plan.fps)
    grid = (plan.music or {}).get("grid") or {}
    beats_s = (np.asarray(grid["beats"], dtype=np.float64) - float(grid.get("offset", 0.0))
               if len(grid.get("beats", ())) >= 2 else None)     # the grid's beats, score seconds
    layers = tuple(apply_layer(dict(x), clips, skeleton, rot, root, fps, beats_s)
                   for x in plan.layers)
    eyes = director_eyes(plan, skeleton, rot, root)
    looks = tuple(apply_look(dict(x), skeleton, rot, root, fps, eyes) for x in plan.looks)
    return rot, replace(plan, layers=layers, looks=looks)


def director_eyes(plan, skeleton, rot: np.ndarray, root: np.ndarray) -> np.ndarray | None:
    """(F, 3) the director's camera place on every frame (sequencer.core.shot_track, framed
    at TRACK_ASPECT over the pose as it is now: after the layers, before the looks) when
    the plan has shots and a look at the camera; else None (the [look] table's place)."""
    if not plan.shots or not any(x["target"] == "camera" for x in plan.looks):
        return None
    from sequencer.core.kinematics import forward_kinematics
    from sequencer.core.quat import normalize
    from sequencer.core.shot_track import TRACK_ASPECT, shot_track
    pos = forward_kinematics(skeleton, normalize(np.asarray(rot, dtype=np.float64)),
                             np.asarray(root, dtype=np.float64))[0]
    track = shot_track(plan.shots, pos, skeleton.radius, float(plan.fps), TRACK_ASPECT,
                       skeleton.names)
    return track.poses[:, :3, 3]


def ease_curve(n: int, ease_in: int, ease_out: int) -> np.ndarray:
    """(n,) weights: a smoothstep from 0 up to 1 over the first ``ease_in`` frames and back
    down over the last ``ease_out`` (the first and last frames are not quite 0, so an
    overlay of one frame still shows)."""
    i = np.arange(n, dtype=np.float64)
    up = np.clip((i + 1) / (ease_in + 1), 0, 1) if ease_in > 0 else np.ones(n)
    down = np.clip((n - i) / (ease_out + 1), 0, 1) if ease_out > 0 else np.ones(n)
    x = np.minimum(up, down)
    return x * x * (3 - 2 * x)


def hold_factor(touch: np.ndarray, ramp: int) -> np.ndarray:
    """(n,) factors: 0 on touching frames and within ``ramp`` frames of them, then rising
    smoothly to 1 over the next ``ramp`` frames (the frames free of contact, smoothed by a
    Hann window of 2 ramp + 1 frames: no kink even between two contacts close together,
    where a gap shorter than 2 ramp frames stays at 0). 1 everywhere when none touches."""
    touch = np.asarray(touch, bool)
    n = len(touch)
    if not touch.any():
        return np.ones(n)
    r = max(int(ramp), 1)
    near = np.convolve(touch.astype(np.float64), np.ones(2 * r + 1), mode="same") > 0.5
    out = hann_smooth((~near).astype(np.float64), r)
    out[near & (out < 1e-12)] = 0.0
    return np.clip(out, 0.0, 1.0)


def hann_smooth(x: np.ndarray, r: int) -> np.ndarray:
    """(n,) ``x`` smoothed by a Hann window of 2 r + 1 frames (weights summing to 1, the
    ends held: edge padding). Zero phase: a value moving steadily is left as it is; a
    step becomes an S over the window; each output is a weighted mean of its inputs, so
    it stays within their range and a per-frame step never grows."""
    x = np.asarray(x, dtype=np.float64)
    r = max(int(r), 1)
    k = np.hanning(2 * r + 3)[1:-1]
    return np.convolve(np.pad(x, r, mode="edge"), k / k.sum(), mode="valid")


def low_frames(skeleton, pos: np.ndarray) -> np.ndarray:
    """(n, J) bool: each joint's body surface within the contact gap of the floor (the
    skating check's ``[contacts.skate]`` gap; any single frame counts)."""
    gap = contact_rule("skate").gap_m
    return (np.asarray(pos)[..., 1] - skeleton.radius[None, :]) <= gap


@lru_cache(maxsize=4)
def _bands() -> dict:
    from sequencer.core.contacts import RULES_PATH
    from sequencer.core.files import read_toml
    return read_toml(RULES_PATH, "band file")


def _watched() -> frozenset:
    """The effectors the skating check watches (``[skating]`` of assets/lint_bands.toml)."""
    return frozenset(_bands().get("skating", {}).get("effectors", ()))


def too_fast(pos: np.ndarray, base: np.ndarray, fps: float) -> np.ndarray:
    """(n,) bool: frames where some joint of ``pos`` (n, J, 3) is faster or accelerates
    harder than the timeline checks allow ([thresholds] of assets/lint_bands.toml, read
    over the same steps: core.speed) and than the same joint in ``base`` (the move
    underneath: its own figures are its own)."""
    th = _bands()["thresholds"]
    vmax, amax = float(th["joint_speed_max_m_s"]), float(th["joint_accel_max_m_s2"])
    h = read_step(fps, float(th["motion_read_fps"]))
    n = len(pos)
    bad = np.zeros(n, bool)
    if n < 2 * h + 1:
        return bad
    v, v0 = joint_speed(pos, fps, h), joint_speed(base, fps, h)
    step = ((v > vmax) & (v > v0 + 1e-6)).any(axis=1)      # the step from k to k + h
    for d in range(h + 1):
        bad[d:n - h + d] |= step
    a, a0 = joint_accel(pos, fps, h), joint_accel(base, fps, h)
    bad[h:n - h] |= ((a > amax) & (a > a0 + 1e-6)).any(axis=1)
    return bad


#: how many times ``guarded_blend`` looks again after holding an overlay off somewhere
GUARD_PASSES = 6


def guarded_blend(skeleton, base: np.ndarray, root: np.ndarray, target: np.ndarray,
                  weights: np.ndarray, ramp: int, fps: float, first_frame: int):
    """Blend ``target`` (n, J, 4) into ``base`` by ``weights`` (n, J), kept off the floor's
    contacts and inside the speed limits (module docstring): (rotations (n, J, 4), the
    held-off records). Joints whose weight stays 0 keep ``base`` exactly.

    1. ``hold_off`` above every joint that is low in ``base`` (recorded: planted contacts);
    2. blend (a slerp per frame along the short arc: a layer's pose is not a spin, and
       core.blend's arc kept continuous over the frames would turn a joint whose
       quaternion changes hemisphere a whole turn); then wherever the blend puts a joint low that was not (a swinging arm that
       would hit the floor, a head turned into it), or makes a joint faster than the limits
       (and than ``base``), hold off there too, and blend again, until neither happens."""
    from sequencer.core.kinematics import world_arrays
    pos0, _ = world_arrays(skeleton, base, root, rotations_out=False)
    low0 = low_frames(skeleton, pos0)
    w, held = hold_off(skeleton, low0, weights, ramp, first_frame)
    for _ in range(GUARD_PASSES):
        out = Q.slerp(base, target, w)
        pos, _ = world_arrays(skeleton, out, root, rotations_out=False)
        fresh = low_frames(skeleton, pos) & ~low0
        fast = too_fast(pos, pos0, fps)
        if not fresh.any() and not fast.any():
            break
        w, _ = hold_off(skeleton, fresh, w, ramp, first_frame, record=False)
        w = w * hold_factor(fast, ramp)[:, None]
    else:                                 # still not clean: nothing of it there
        w = w * hold_factor(fresh.any(axis=1) | fast, 2 * ramp)[:, None]
        out = Q.slerp(base, target, w)
    return np.where((w > 0)[..., None], out, base), held


def hold_off(skeleton, low: np.ndarray, weights: np.ndarray, ramp: int, first_frame: int,
             record: bool = True) -> tuple[np.ndarray, list[dict]]:
    """Weights (n, J) held off the ancestors of every low joint (module docstring), and the
    records of the watched effectors that held an overlay off (frames are timeline frames:
    ``first_frame`` is row 0). ``low``: (n, J) bool from ``low_frames``."""
    w = np.array(weights, dtype=np.float64, copy=True)
    records = []
    watched = _watched() if record else frozenset()
    for e in range(skeleton.num_joints):
        touch = low[:, e]
        if not touch.any():
            continue
        chain = ancestors(skeleton.parents, e)
        if not chain:                      # the root: no overlay ever moves it
            continue
        before = w[:, chain].max(axis=1)
        if not (before > 0).any():
            continue
        w[:, chain] *= hold_factor(touch, ramp)[:, None]
        fought = touch & (before > 1e-9)
        name = skeleton.names[e]
        if name in watched and fought.any():
            frames = np.flatnonzero(fought)
            moved = [skeleton.names[j] for j in chain if (weights[:, j] > 0).any()]
            records.append({"effector": name, "frames": int(len(frames)),
                            "first_frame": int(first_frame + frames[0]),
                            "last_frame": int(first_frame + frames[-1]),
                            "joints": sorted(moved)})
    return w, records


def held_off_warnings(plan) -> tuple:
    """One PlanWarning per planted contact that held a layer or look off (the baked plan's
    ``held_off`` records), at the overlay's line, naming its column, the effector, the
    frames and the joints kept on the move."""
    from sequencer.core.plan import PlanWarning
    out = []
    for kind, rows in (("layer", plan.layers), ("look", plan.looks)):
        for row in rows:
            what = f"layer {row['layer']!r}" if kind == "layer" else f"look at {row['target']!r}"
            for h in row.get("held_off", ()):
                out.append(PlanWarning(
                    f"col {row['col']}: {what} fights the planted {h['effector']} on frames "
                    f"{h['first_frame']}-{h['last_frame']} ({h['frames']} frames): held off "
                    f"{', '.join(h['joints'])} there, so the contact does not slide",
                    row.get("line")))
    return tuple(out)
