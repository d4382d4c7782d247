"""One weighted layer over the baked moves: the prototype's "run with a wave".

The layer's clip (a loop, from the library's ``[[layer]]``) plays from its first frame at
the layer's ``start_frame``, at its own fps resampled to the score's; or, for a layer that
declares ``beats`` in a plan with a beat grid, on the beat (``layer_clip_frames``). Every joint's local
rotation is slerped from the move's towards the layer's by

    weight[f, j] = ease[f] x joint weight[j] x hold[f, j]

- the joint weight is the layer's data: its group's weight (``weights``: legs 0, spine
  partly, arms 1, over core.blend.JOINT_GROUPS) or its own (``joints``); the hips (the
  root) are never moved, so the floor path and the legs stay the move's bit for bit;
- ease: a smoothstep in and out over the plan's ``ease_in_frames``/``ease_out_frames``;
- hold: 0 above any joint that is on the floor in the move underneath, and within a
  ramp (the ease, at least HOLD_RAMP_S) of it, rising smoothly after (bake/overlays.py,
  ``hold_off``; those planted contacts are recorded in the layer's ``held_off``); then
  also wherever the layered pose itself would put a joint on or through the floor (a
  swinging arm that would hit the ground: no new contact appears that could slide) or
  make a joint faster than the timeline checks allow (``guarded_blend``).

The slerp is per frame, along the short arc (bake/overlays.py, ``guarded_blend``).
"""
from __future__ import annotations

import numpy as np

from sequencer.core import quat as Q
from sequencer.core.errors import AssetError
from sequencer.bake.overlays import ease_curve, guarded_blend

__all__ = ["apply_layer", "layer_weights", "layer_clip_frames", "HOLD_RAMP_S"]

#: the shortest time over which a layer or look is eased off a contact (and back)
HOLD_RAMP_S = 0.25


def layer_weights(layer: dict, skeleton) -> np.ndarray:
    """(J,) weights of a plan layer: a joint's own (``joints``), else its group's
    (``weights``), else 0; the root always 0."""
    from sequencer.core.blend import JOINT_GROUPS
    own, groups = dict(layer.get("joints") or {}), dict(layer.get("weights") or {})
    for name in own:
        if name not in skeleton.names:
            raise AssetError(f"layer {layer.get('layer')!r}: joints names {name!r}, which the "
                             "skeleton does not have")
    out = np.zeros(skeleton.num_joints)
    for j, name in enumerate(skeleton.names):
        if name in own:
            out[j] = float(own[name])
        else:
            out[j] = next((float(groups[g]) for g, js in JOINT_GROUPS.items()
                           if name in js and g in groups), 0.0)
    out[skeleton.parents < 0] = 0.0
    return np.clip(out, 0.0, 1.0)


def layer_clip_frames(layer: dict, clip, n: int, fps: float,
                      beats_s: np.ndarray | None = None) -> np.ndarray:
    """(n,) clip frames the layer shows on its n frames. As authored: from frame 0 at the
    clip's fps. With ``beats`` in the layer and the grid's beat times (score seconds): one
    cycle per ``beats`` beats along the grid (a drifting grid drifts it), ``beat_frame``
    on the first beat at or after the layer's start, and on every beat a cycle holds."""
    if beats_s is None or not layer.get("beats") or len(beats_s) < 2:
        return np.arange(n, dtype=np.float64) * clip.fps / fps
    t = (int(layer["start_frame"]) + np.arange(n, dtype=np.float64)) / fps
    k = np.arange(len(beats_s), dtype=np.float64)
    b = np.interp(t, beats_s, k)                 # the beat position, linear past the ends
    b = np.where(t < beats_s[0], (t - beats_s[0]) / (beats_s[1] - beats_s[0]), b)
    b = np.where(t > beats_s[-1], k[-1] + (t - beats_s[-1]) / (beats_s[-1] - beats_s[-2]), b)
    cycle = float(clip.num_frames)
    u = float(layer.get("beat_frame", 0)) + (b - np.ceil(b[0] - 1e-9)) * cycle / float(layer["beats"])
    return np.mod(u, cycle)


def apply_layer(layer: dict, clips, skeleton, rot: np.ndarray, root: np.ndarray,
                fps: float, beats_s: np.ndarray | None = None) -> dict:
    """Blend one plan layer into ``rot`` (F, J, 4), in place; returns the layer's dict with
    ``held_off`` (the planted contacts that held it off, see bake/overlays.py)."""
    a, b = int(layer["start_frame"]), int(layer["end_frame"])
    clip = clips.get(layer["clip"])
    if clip is None:
        raise AssetError(f"layer {layer['layer']!r} uses clip {layer['clip']!r}, which the "
                         "library does not have")
    if clip.rotations.shape[1] != skeleton.num_joints:
        raise AssetError(f"layer clip {layer['clip']!r} has {clip.rotations.shape[1]} joints; "
                         f"the skeleton has {skeleton.num_joints}")
    n = b - a
    ease = int(layer.get("ease_in_frames", 0)), int(layer.get("ease_out_frames", 0))
    ramp = max(max(ease), round(HOLD_RAMP_S * fps))
    lo, hi = max(0, a - 2 * ramp - 1), min(rot.shape[0], b + 2 * ramp + 1)   # contacts near it count
    base = Q.normalize(np.asarray(rot[lo:hi], dtype=np.float64))
    t = np.asarray(root[lo:hi], dtype=np.float64)
    w = np.zeros((hi - lo, skeleton.num_joints))
    w[a - lo:b - lo] = ease_curve(n, *ease)[:, None] * layer_weights(layer, skeleton)[None, :]
    layer_rot = np.repeat(base[:1], hi - lo, axis=0)
    u = layer_clip_frames(layer, clip, n, fps, beats_s)
    layer_rot[a - lo:b - lo] = clip.sample(u)[0]
    out, held = guarded_blend(skeleton, base, t, layer_rot, w, ramp, fps, lo)
    moved = np.any(out != base, axis=-1)    # joints with no weight keep their exact values
    rot[lo:hi] = np.where(moved[..., None], out, rot[lo:hi])
    return {**layer, "held_off": held}
