"""``look at``: the head and neck turned to a target over whatever plays (direct control
of a joint, the prototype's third blend).

Per frame of the look, from the pose underneath (after the layers):

1. The target point: ``audience`` a fixed world point; ``camera`` the director's camera
   on that frame when the plan has shots (sequencer.core.shot_track: the score's camera
   lines and automatic direction, as the render frames them; bake/overlays.py's
   ``director_eyes``), else the follow camera's place, ``distance_m`` from the dancer's
   centroid at its azimuth and elevation (the library's ``[look] camera``); a joint: that
   joint of the same frame.
2. Its direction from the head, in the chest's frame (the neck's parent, spine_5: +Z
   forward, +Y up) as a yaw and a pitch, each clamped to the neck limits (``yaw_deg``
   either side, ``pitch_up_deg``, ``pitch_down_deg``: data, the library's ``[look]``),
   then followed at most ``max_speed_deg_s`` (a target that jumps behind the dancer, or
   a spin, makes the head whip round at that speed, as a dancer spots, never in one frame).
   The director's camera is smoothed over the look's ramp first (a Hann window,
   ``hann_smooth``: zero phase, so a steadily moving camera is followed as it is): at a
   cut the camera moves a metre in one frame, and the head re-finds it with a turn that
   starts and stops smoothly instead of a step on the cut's frame (a cut falls on a
   segment boundary: the timeline's continuity check).
3. The head's forward axis (+Z of the head joint) is swung onto that direction by the
   shortest rotation; the neck takes ``neck_share`` of the swing, the head the rest.
4. Blended in by the ease (a smoothstep in and out) and held off where the crown (or
   any joint above the neck) is on the floor: a headspin's contact never moves
   (bake/overlays.py, ``hold_off``; the look's ``held_off`` records it), nor where the
   turn would put the head on the floor or move it faster than the limits
   (``guarded_blend``).

The look's dict comes back with ``held_off`` and ``clamped_frames`` (frames on which the
neck limits stopped the head short of the target).
"""
from __future__ import annotations

import numpy as np

from sequencer.core import quat as Q
from sequencer.core.kinematics import world_arrays
from sequencer.bake.layers import HOLD_RAMP_S
from sequencer.bake.overlays import ease_curve, guarded_blend, hann_smooth

__all__ = ["apply_look", "look_targets", "swing", "FORWARD"]

FORWARD = np.array([0.0, 0.0, 1.0])   # the head's forward axis, in its own frame


def look_targets(look: dict, skeleton, pos: np.ndarray,
                 eyes: np.ndarray | None = None) -> np.ndarray:
    """(n, 3) world target points of a plan look over positions (n, J, 3); ``eyes`` (n, 3)
    the director's camera over the same frames, for a look at the camera (None: the
    look's own ``camera`` place)."""
    n = pos.shape[0]
    target = look["target"]
    if "point" in look:
        return np.tile(np.asarray(look["point"], dtype=np.float64), (n, 1))
    if target == "camera" and eyes is not None:
        return np.asarray(eyes, dtype=np.float64)
    if "camera" in look:
        c = look["camera"]
        az, el = np.radians(c["azimuth_deg"]), np.radians(c["elevation_deg"])
        d = np.array([np.cos(el) * np.sin(az), np.sin(el), np.cos(el) * np.cos(az)])
        return pos.mean(axis=1) + float(c["distance_m"]) * d
    return np.asarray(pos[:, skeleton.index(target)], dtype=np.float64)


def swing(f: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(n, 4) shortest rotations taking unit vectors f (n, 3) onto d (n, 3)."""
    f = f / np.linalg.norm(f, axis=-1, keepdims=True)
    d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    axis = np.cross(f, d)
    s = np.linalg.norm(axis, axis=-1)
    c = np.sum(f * d, axis=-1)
    angle = np.arctan2(s, c)
    other = np.cross(f, np.array([0.0, 1.0, 0.0]))        # opposite vectors: any axis across
    other = np.where(np.linalg.norm(other, axis=-1, keepdims=True) > 1e-6, other,
                     np.cross(f, np.array([1.0, 0.0, 0.0])))
    axis = np.where((s > 1e-9)[:, None], axis, other)
    return Q.from_axis_angle(axis, angle)


def _aim(look: dict, d_chest: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) directions in the chest frame within the neck limits, followed at most at
    the look's top speed; and (n,) bool: clamped by the limits."""
    lim = look["limits"]
    yaw = np.arctan2(d_chest[:, 0], d_chest[:, 2])
    pitch = np.arctan2(d_chest[:, 1], np.hypot(d_chest[:, 0], d_chest[:, 2]))
    ymax = np.radians(lim["yaw_deg"])
    up, down = np.radians(lim["pitch_up_deg"]), np.radians(lim["pitch_down_deg"])
    y_c, p_c = np.clip(yaw, -ymax, ymax), np.clip(pitch, -down, up)
    clamped = (np.abs(y_c - yaw) > 1e-9) | (np.abs(p_c - pitch) > 1e-9)
    step = np.radians(lim["max_speed_deg_s"]) / fps
    for k in range(1, len(y_c)):          # rate limit (a short loop: one look's frames)
        y_c[k] = y_c[k - 1] + np.clip(y_c[k] - y_c[k - 1], -step, step)
        p_c[k] = p_c[k - 1] + np.clip(p_c[k] - p_c[k - 1], -step, step)
    cp = np.cos(p_c)
    return np.stack([cp * np.sin(y_c), np.sin(p_c), cp * np.cos(y_c)], axis=-1), clamped


def apply_look(look: dict, skeleton, rot: np.ndarray, root: np.ndarray, fps: float,
               eyes: np.ndarray | None = None) -> dict:
    """Turn the head and neck of ``rot`` (F, J, 4) in place for one plan look; returns the
    look's dict with ``held_off`` and ``clamped_frames``. ``eyes`` (F, 3): the director's
    camera on every frame (``director_eyes``), or None."""
    a, b = int(look["start_frame"]), int(look["end_frame"])
    neck, head = skeleton.index("neck"), skeleton.index("head")
    chest = int(skeleton.parents[neck])
    ease = int(look.get("ease_in_frames", 0)), int(look.get("ease_out_frames", 0))
    ramp = max(max(ease), round(HOLD_RAMP_S * fps))
    lo, hi = max(0, a - 2 * ramp - 1), min(rot.shape[0], b + 2 * ramp + 1)
    base = Q.normalize(np.asarray(rot[lo:hi], dtype=np.float64))
    pos, wrot = world_arrays(skeleton, base, np.asarray(root[lo:hi], dtype=np.float64))
    sl = slice(a - lo, b - lo)
    seen = None if eyes is None else np.stack(                # a cut re-found smoothly
        [hann_smooth(np.asarray(eyes[a:b], dtype=np.float64)[:, k], ramp) for k in range(3)],
        axis=-1)
    d = look_targets(look, skeleton, pos[sl], seen) - pos[sl, head]
    r_chest = wrot[sl, chest]
    aim, clamped = _aim(look, Q.rotate(Q.inverse(r_chest), d), fps)
    s = swing(Q.rotate(wrot[sl, head], np.broadcast_to(FORWARD, (b - a, 3))),
              Q.rotate(r_chest, aim))
    axis, angle = Q.to_axis_angle(s)
    share = float(look["limits"]["neck_share"])
    neck_world = Q.multiply(Q.from_axis_angle(axis, share * angle), wrot[sl, neck])
    head_world = Q.multiply(s, wrot[sl, head])
    target_rot = base.copy()
    target_rot[sl, neck] = Q.multiply(Q.inverse(r_chest), neck_world)
    target_rot[sl, head] = Q.multiply(Q.inverse(neck_world), head_world)
    w = np.zeros((hi - lo, skeleton.num_joints))
    w[sl, neck] = w[sl, head] = ease_curve(b - a, *ease)
    t = np.asarray(root[lo:hi], dtype=np.float64)
    out, held = guarded_blend(skeleton, base, t, target_rot, w, ramp, fps, lo)
    moved = np.any(out != base, axis=-1)
    rot[lo:hi] = np.where(moved[..., None], out, rot[lo:hi])
    return {**look, "held_off": held, "clamped_frames": int(clamped.sum())}
