"""Bake: from a Plan to a frame-accurate pose Timeline, with root motion, alignment and blending.

Frame k of the timeline shows time k / fps. Every segment covers the plan's frames
[start_frame, end_frame) exactly. Per segment (a loop over segments, never frames):

1. Sampling. Output frame i of an n-frame segment shows clip frame
   ``clip_start + (clip_end - clip_start) * g(i / n)``, where g is the normalised
   integral of the play-rate profile (constant or a linear ramp), so the ends land
   exactly. Clips are sampled by slerp at those fractional frames: clips whose fps
   differs from the score's are resampled, not stretched (the plan's frame counts
   already carry the time). A loop accumulates its per-cycle root delta.
2. Root motion. The segment is aligned by yaw and floor translation to the pose the
   previous segment reaches at its ``clip_end`` (the seed's spine-vector method,
   kinematics.align_on_floor). Height is never changed.
3. Blending. Bridges are authored, so a boundary is normally a clean cut. A segment
   with ``crossfade_frames`` N blends over N frames from the previous segment played on
   past its end (in its own alignment), from its final rate slowing to a stop over the
   fade, so the motion carries its velocity into the fade instead of freezing, and does
   not run away from the pose it fades into (slerp, after alignment). Where N frames
   would move a joint faster than real breaking (two far-apart poses: a headspin falling
   into a bail), the fade takes longer, up to the whole segment (``_crossfade``).

4. Plants across boundaries (footskate cleanup). A hand or foot on the floor on both
   sides of a segment boundary (a contact both clips share: ``core.contacts.touching`` with
   the [contacts.skate] rule, the skating check's) is pinned where the previous segment
   left it for as long as the contact lasts, then eased out over PIN_EASE_FRAMES frames
   (two-bone IK, ``core.ik.solve_chains``), so a cut's small alignment error or a
   crossfade does not slide it. A contact that travels further than PIN_MAX_M in the
   new segment is the new clip's own motion, and is left alone; so is a pin that would
   jolt the body more than it was (a larger one-frame acceleration around it) or make it
   faster (its ease-out catching the clip up: a larger one-frame step).
5. Sliding contacts (footskate cleanup inside segments). A clip played at a rate other
   than its own shows in-between poses its linter never saw, and a hand or foot leaving
   or reaching its spot near the floor is caught sliding there. Each contact run (the
   same detector) with a step faster than the skate limit that stays within PIN_MAX_M is
   held at its stillest spot, eased in and out over PIN_EASE_FRAMES frames, under the
   same guards (``pin_sliding_contacts``).

6. Layers and looks (bake/overlays.py): the plan's ``layers`` (upper-body clips weighted
   per joint) and ``looks`` (the head and neck turned to a target) over the result, held
   off every planted contact; the timeline's plan records where they were held off.

Then forward kinematics over the whole timeline, and the checks (sequencer.checks.timeline).
"""
from __future__ import annotations

from functools import lru_cache
from typing import Any, Mapping

import numpy as np

from sequencer.core import quat as Q
from sequencer.core.blend import blend_poses, crossfade_weights
from sequencer.core.contacts import RULES_PATH, contact_rule, touching
from sequencer.core.files import read_toml
from sequencer.core.ik import CHAINS, solve_chains
from sequencer.core.errors import AssetError
from sequencer.core.rate import as_fps
from sequencer.core.floor import lift_above_floor
from sequencer.core.kinematics import align_on_floor, apply_floor_transform, chain_world, forward_kinematics, heading_joint
from sequencer.core.kinematics import world_arrays
from sequencer.core.plan import Plan, Segment
from sequencer.core.speed import peak_accel, peak_step
from sequencer.bake.overlays import apply_overlays
from sequencer.core.timeline import Timeline

__all__ = ["bake", "rate_profile", "segment_clip_frames", "shown_clip_frames", "pin_shared_contacts",
           "pin_sliding_contacts",
           "PIN_MAX_M", "PIN_EASE_FRAMES"]

PIN_MAX_M = 0.15        # a shared contact travelling further than this is the clip's own motion
PIN_EASE_FRAMES = 3     # frames over which a pin is eased out after its contact ends
#: a crossfade is lengthened until its fastest joint is within this fraction of the limit
CROSSFADE_SPEED_FRACTION = 1.0


#: frames normalised and put through forward kinematics at a time (float64 within a block)
BAKE_BLOCK_FRAMES = 8192


def rate_profile(n: int, play_rate: Any) -> np.ndarray:
    """g(i / n) for i = 0..n: normalised clip progress (0 at the start, 1 at the end) for a
    constant rate or a linear ramp [r0, r1]. (n + 1,) float64."""
    x = np.arange(n + 1, dtype=np.float64) / max(n, 1)
    if isinstance(play_rate, (list, tuple)) and len(play_rate) == 2:
        r0, r1 = float(play_rate[0]), float(play_rate[1])
        if r0 + r1 <= 0:
            return x
        return (r0 * x + 0.5 * (r1 - r0) * x * x) / (0.5 * (r0 + r1))
    return x


def segment_clip_frames(seg: Segment) -> np.ndarray:
    """Fractional clip frames shown at the segment's frames, plus one more: the pose at
    end_frame (the next segment's first pose). (n + 1,) float64."""
    c0, c1 = float(seg.clip_start), float(seg.clip_end)
    return c0 + (c1 - c0) * rate_profile(seg.frames, seg.play_rate)


def shown_clip_frames(plan: Plan, clips: Mapping[str, Any]) -> list:
    """Which clip frame each timeline frame shows: (start frame, end frame, clip name,
    clip frames (n,) float, wrapped into a loop's cycle) per segment. The checks use it
    to find the frames a clip declares exempt (sequencer.checks.motion.timeline_masks)."""
    out = []
    for seg in plan.segments:
        u = segment_clip_frames(seg)[:-1]
        clip = clips.get(seg.clip)
        if clip is not None and clip.loop:
            u = np.mod(u, clip.num_frames)
        out.append((int(seg.start_frame), int(seg.end_frame), seg.clip, u))
    return out


def bake(plan: Plan, clips: Mapping[str, Any], skeleton) -> Timeline:
    """Bake a plan into a Timeline (which keeps the plan).

    plan     : the Plan (sequencer.core.plan)
    clips    : clip name -> Clip (MoveLibrary.load_clips())
    skeleton : the Skeleton the clips are on
    """
    if not isinstance(plan, Plan):
        raise TypeError(f"bake takes a Plan, not {type(plan).__name__}")
    fps = as_fps(plan.fps)  # an int, or an exact NTSC rate (core.rate)
    segments = plan.segments
    total = int(plan.frames)
    J = skeleton.num_joints
    # hardening (issue 22): the frame count is bounded before any frame array exists, and
    # the frames are stored as float32 (what the timeline keeps), normalised and put
    # through forward kinematics in blocks: a 2-hour take at 60 fps bakes in a few hundred
    # MB instead of 2.6 GB (docs/benchmarks.md, "Memory")
    from sequencer.core.validate import check_frame_count
    check_frame_count(total, fps, "plan", "frames")
    rot = np.empty((total, J, 4), dtype=np.float32)
    root = np.empty((total, 3), dtype=np.float64)
    seg_idx = np.empty(total, dtype=np.int32)
    root_j = 0
    spine_j = heading_joint(skeleton)
    prev_end = None  # (rotations (J,4), root (3,)) of the pose at the previous clip_end
    prev_play = None  # (clip, clip_end, clip frames per output frame at the end, yaw, translation)
    expected_start = 0
    for si, seg in enumerate(segments):
        s0, s1 = int(seg.start_frame), int(seg.end_frame)
        if s0 != expected_start or s1 < s0 or s1 > total:
            raise AssetError(f"plan segment {si} covers [{s0}, {s1}) but should start at {expected_start}")
        expected_start = s1
        if s1 == s0:
            continue
        name = seg.clip
        if name not in clips:
            raise AssetError(f"plan segment {si} uses clip {name!r}, which the library does not have")
        clip = clips[name]
        if clip.rotations.shape[1] != J:
            raise AssetError(f"clip {name!r} has {clip.rotations.shape[1]} joints; the skeleton has {J}")
        u = segment_clip_frames(seg)
        if len(u) > BAKE_BLOCK_FRAMES + 1 and (prev_end is None or not seg.crossfade_frames):
            # a long segment with a clean cut: sampled and moved a block at a time (the same
            # values; an hour of windmill no longer makes a float64 copy of itself)
            prev_end = _bake_long_segment(clip, u, prev_end, rot, root, s0, skeleton, root_j, spine_j)
            seg_idx[s0:s1] = si
            prev_play = (clip, float(u[-1]), float(u[-1] - u[-2]), *prev_end[2:])
            prev_end = prev_end[:2]
            continue
        r, t = clip.sample(u)
        yaw, shift = 0.0, np.zeros(3)
        if prev_end is not None:
            yaw, shift = _alignment(prev_end, r[0], t[0], skeleton, root_j, spine_j)
            r, t = _moved(r, t, yaw, shift)
            nf = min(int(seg.crossfade_frames or 0), len(u) - 1)
            if nf > 0:
                r, t = _crossfade(skeleton, prev_play, r, t, nf, float(fps))
        rot[s0:s1] = r[:-1]
        root[s0:s1] = t[:-1]
        seg_idx[s0:s1] = si
        prev_end = (r[-1], t[-1])
        prev_play = (clip, float(u[-1]), float(u[-1] - u[-2]), yaw, shift)
    if expected_start != total:
        raise AssetError(f"plan segments end at frame {expected_start}, but the plan has {total} frames")
    for a in range(0, total, BAKE_BLOCK_FRAMES):          # unit quaternions, in place
        rot[a:a + BAKE_BLOCK_FRAMES] = Q.normalize(rot[a:a + BAKE_BLOCK_FRAMES])
    rot = pin_shared_contacts(skeleton, rot, root, seg_idx, copy=False)
    rot = pin_sliding_contacts(skeleton, rot, root, float(fps), copy=False)
    rot, plan = apply_overlays(plan, clips, skeleton, rot, root)   # 6. layers and looks
    pos = np.empty((total, J, 3), dtype=np.float32)
    for a in range(0, total, BAKE_BLOCK_FRAMES):          # float64 within a block
        b = min(total, a + BAKE_BLOCK_FRAMES)
        r = Q.normalize(rot[a:b].astype(np.float64))
        pos[a:b] = forward_kinematics(skeleton, r, root[a:b])[0]
        rot[a:b] = r
    return Timeline(fps=fps, skeleton=skeleton, rotations=rot,
                    root_translation=root.astype(np.float32), positions=pos,
                    segment=seg_idx, plan=plan)


def _bake_long_segment(clip, u, prev_end, rot, root, s0, skeleton, root_j, spine_j):
    """bake's step for one long segment without a crossfade, a block of frames at a time:
    writes rot/root[s0:s0 + len(u) - 1]; returns (end rotations, end root, yaw, shift)."""
    n = len(u) - 1
    yaw, shift = 0.0, np.zeros(3)
    for a in range(0, n, BAKE_BLOCK_FRAMES):
        b = min(n, a + BAKE_BLOCK_FRAMES)
        r, t = clip.sample(u[a:b + 1])
        if prev_end is not None:
            if a == 0:
                yaw, shift = _alignment(prev_end, r[0], t[0], skeleton, root_j, spine_j)
            r, t = _moved(r, t, yaw, shift)
        rot[s0 + a:s0 + b] = r[:-1]
        root[s0 + a:s0 + b] = t[:-1]
    return r[-1], t[-1], yaw, shift


def pin_shared_contacts(skeleton, rot: np.ndarray, root: np.ndarray, segment: np.ndarray,
                        copy: bool = True) -> np.ndarray:
    """Step 4 of the module docstring: rotations (F, J, 4), a new array (``copy=False``:
    ``rot`` itself, changed in place), with each contact shared across a segment boundary
    held where the earlier segment left it."""
    boundaries = np.flatnonzero(np.diff(np.asarray(segment)) != 0) + 1
    rot = np.array(rot, copy=True) if copy else rot
    if not len(boundaries):
        return rot
    rule = contact_rule("skate")
    pos, _ = world_arrays(skeleton, rot, root, rotations_out=False)   # in blocks: no float64 world rotations
    F = rot.shape[0]
    for chain, (_, _, _, tip) in CHAINS.items():
        if tip not in skeleton.names:
            continue
        j = skeleton.index(tip)
        touch = touching(pos, skeleton.radius, j, rule)
        for b in boundaries:
            if not (touch[b - 1] and touch[b]):
                continue
            end = b
            while end + 1 < F and touch[end + 1]:
                end += 1
            spot = pos[b - 1, j, [0, 2]]
            if np.linalg.norm(pos[b:end + 1, j][:, [0, 2]] - spot, axis=-1).max() > PIN_MAX_M:
                continue
            stop = min(F, end + 1 + PIN_EASE_FRAMES)
            x = np.clip(1 - (np.arange(b, stop) - end) / (PIN_EASE_FRAMES + 1), 0, 1)
            weight = x * x * (3 - 2 * x)
            goal = pos[b:stop, j].copy()
            goal[:, 0], goal[:, 2] = spot[0], spot[1]
            tried = solve_chains(skeleton, rot[b:stop], root[b:stop],
                                 {chain: dict(tip=goal, end_world=None, pole=None, weight=weight)})
            a0 = max(0, b - 2)
            new = pos[a0:min(F, stop + 2)].copy()
            new[b - a0:stop - a0], _ = forward_kinematics(skeleton, tried, root[b:stop])
            was = pos[a0:min(F, stop + 2)]
            if (peak_accel(new) <= peak_accel(was) + 1e-9
                    and peak_step(new) <= peak_step(was) + 1e-9):
                rot[b:stop] = tried                 # a pin that adds no jolt of its own
                #                                     and no faster step (its ease-out)
                pos[a0:min(F, stop + 2)] = new
    return rot


def pin_sliding_contacts(skeleton, rot: np.ndarray, root: np.ndarray, fps: float,
                         copy: bool = True) -> np.ndarray:
    """Step 5 of the module docstring: rotations (F, J, 4), a new array (``copy=False``:
    ``rot`` itself), with each hand or foot contact run that slides (a step faster than
    the skate limit) but stays within PIN_MAX_M held at its stillest spot, eased in and
    out over PIN_EASE_FRAMES frames (two-bone IK); a pin that adds a jolt or a faster
    step is not kept. A clip played at a rate other than its own shows in-between poses
    its linter never saw: a foot leaving or reaching its spot near the floor is caught
    sliding there."""
    rot = np.array(rot, copy=True) if copy else rot
    F = rot.shape[0]
    if F < 3:
        return rot
    rule = contact_rule("skate")
    limit = _threshold("skate_speed_max_m_s") / fps          # metres per frame
    pos, _ = world_arrays(skeleton, rot, root, rotations_out=False)
    for chain, (_, _, _, tip) in CHAINS.items():
        if tip not in skeleton.names:
            continue
        j = skeleton.index(tip)
        touch = touching(pos, skeleton.radius, j, rule)
        d = np.diff(np.concatenate([[0], touch.astype(np.int8), [0]]))
        for a, b in zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1):
            xz = pos[a:b + 1, j][:, [0, 2]]
            step = np.linalg.norm(np.diff(xz, axis=0), axis=-1)
            if b <= a or step.max() <= limit:
                continue
            k = int(np.argmin(np.r_[step[:1], np.minimum(step[:-1], step[1:]), step[-1:]]))
            if np.linalg.norm(xz - xz[k], axis=-1).max() > PIN_MAX_M:
                continue
            s0, s1 = max(0, a - PIN_EASE_FRAMES), min(F, b + 1 + PIN_EASE_FRAMES)
            i = np.arange(s0, s1)
            x = np.clip(1 - np.maximum(a - i, i - b).clip(min=0) / (PIN_EASE_FRAMES + 1), 0, 1)
            goal = pos[s0:s1, j].copy()
            goal[:, 0], goal[:, 2] = xz[k, 0], xz[k, 1]
            tried = solve_chains(skeleton, rot[s0:s1], root[s0:s1], {chain: dict(
                tip=goal, end_world=None, pole=None, weight=x * x * (3 - 2 * x))})
            a0, a1 = max(0, s0 - 2), min(F, s1 + 2)
            new = pos[a0:a1].copy()
            new[s0 - a0:s1 - a0], _ = forward_kinematics(skeleton, tried, root[s0:s1])
            was = pos[a0:a1]
            if (peak_accel(new) <= peak_accel(was) + 1e-9
                    and peak_step(new) <= peak_step(was) + 1e-9):
                rot[s0:s1] = tried
                pos[a0:a1] = new
    return rot


def _alignment(prev_end, r0, t0, skeleton, root_j, spine_j) -> tuple[float, np.ndarray]:
    """The floor transform (yaw, translation) that puts pose (r0 (J,4), t0 (3,)) onto
    prev_end, by kinematics.align_on_floor."""
    pr, pt = prev_end
    rots, roots = np.stack([pr, r0]), np.stack([pt, t0])
    spine, _ = chain_world(skeleton, rots, roots, spine_j)
    pos = np.stack([roots, spine], axis=1)  # (2 poses, [root, spine], 3)
    return align_on_floor(pos[0], pos[1], 0, 1,
                          target_root_rot=rots[0, root_j], source_root_rot=rots[1, root_j])


def _moved(r, t, yaw, shift):
    """A sampled track (r (n,J,4), t (n,3)) moved by a floor transform; new arrays."""
    r = r.copy()
    r[:, 0], t = apply_floor_transform(yaw, shift, r[:, 0], t)
    return r, t


def _lift_above_floor(skeleton, r, t, n):
    """Blended poses can push a limb through the floor that neither clip does: raise the
    root of the first n frames just enough that no body surface (joint height minus its
    radius) is below y = 0. Authored frames are left alone (the linter keeps them clean)."""
    t = t.copy()
    t[:n] = lift_above_floor(skeleton, r[:n], t[:n])
    return t


def _crossfade(skeleton, prev_play, r, t, nf: int, fps: float):
    """Step 3: the segment's track (r, t) blended in from the previous clip played on.
    The clip played on slows to a stop over the fade (its rate falls linearly to 0), so
    it leaves with its own velocity but does not run away from the pose it fades into (a
    spin played on at full rate drew ever further from a bail, the blend catching up at
    30 m/s). The fade takes ``nf`` frames, or longer where that would move a joint faster
    than real breaking: the fewest frames, up to the whole segment, whose fastest joint
    stays within CROSSFADE_SPEED_FRACTION of the speed limit (or no faster than the two
    clips themselves); else the slowest. (rotations, root), new arrays."""
    own = _fastest(skeleton, r, t, fps)
    best = None
    for n in [nf] + list(range(nf + 2, len(t) - 1, 2)) + [len(t) - 1]:
        if n < nf or (best is not None and n == best[0]):
            continue
        a_rot, a_root = _played_on(prev_play, len(t), stop=n)
        own_a = _fastest(skeleton, a_rot, a_root, fps)
        w = crossfade_weights(len(t), n)
        br, bt = blend_poses(a_rot, a_root, r, t, w[:, None])
        bt = _lift_above_floor(skeleton, br, bt, n)
        peak = _fastest(skeleton, br[:n + 2], bt[:n + 2], fps)
        if best is None or peak < best[1]:
            best = (n, peak, br, bt)
        if peak <= max(own, own_a, CROSSFADE_SPEED_FRACTION * _speed_limit()):
            break
    return best[2], best[3]


def _fastest(skeleton, r, t, fps: float) -> float:
    """The fastest joint (m/s) of a sampled track."""
    pos, _ = forward_kinematics(skeleton, Q.normalize(r), t)
    return peak_step(pos) * fps


@lru_cache(maxsize=None)
def _threshold(name: str) -> float:
    """A limit of the [thresholds] table of assets/lint_bands.toml (bake may not import
    sequencer.checks, which reads the same table)."""
    return float(read_toml(RULES_PATH, "band file")["thresholds"][name])


def _speed_limit() -> float:
    """The joint speed limit, m/s."""
    return _threshold("joint_speed_max_m_s")


def _played_on(prev_play, n, stop: int | None = None):
    """The previous segment's clip continued for n frames past its end at its final rate,
    in the previous segment's alignment: (rotations (n,J,4), root (n,3)). ``stop``: the
    rate falls linearly to 0 over that many frames (then the clip holds)."""
    clip, u_end, du, yaw, shift = prev_play
    k = np.arange(n, dtype=np.float64)
    if stop:
        k = np.minimum(k, stop)
        k = k - k * k / (2.0 * stop)
    r, t = clip.sample(u_end + du * k)
    return _moved(r, t, yaw, shift)
