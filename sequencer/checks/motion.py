"""Speed, acceleration and skating, measured on the motion itself (issue 15).

Real breaking is the yardstick (``../shared/mocap/cmu_85_08_helicopter.bvh``: its fastest
joint moves about 10 m/s, its largest one-frame acceleration is about 245 m/s^2), so every
joint of every clip, bridge and baked timeline is held to the limits of the
``[thresholds]`` table of assets/lint_bands.toml, in seconds so that the fps does not
change them:

    joint speed          |p[f+h] - p[f]| x fps / h                     <= joint_speed_max_m_s
    joint acceleration   |p[f+h] - 2 p[f] + p[f-h]| x (fps / h)^2      <= joint_accel_max_m_s2

read over steps of h = round(fps / motion_read_fps) frames, at least one (``read_step``):
one frame at 24, 25 and 30 fps, two at 50 and 60. The yardstick was measured over 1/30 s
steps, and a motion should read the same figures whatever frame rate it is baked at: the
baker joins clip frames (30 fps) by slerp, so at 60 fps the velocity changes at every
other frame, and a one-frame stencil would read every clip frame's turn as twice the
acceleration (the windmill score: 268 m/s^2 at 30 fps, 610 at 60) for the same path on
screen. Read over 1/30 s it reads 268 at both. A pop is no harder to pass: a joint that
jumps d for one 1/30 s step reads the same figure at either rate.

Skating is found from the motion, not from the contacts a clip declares: a contact is any
effector of the ``[skating]`` table within the ``[contacts.skate]`` gap of the floor (after
its radius) on two or more frames running (``core.contacts.touching``, the one detector);
a contact frame skates when the effector slides across the floor (x, z) faster than
skate_speed_max_m_s, from the previous contact frame (the first frame of a run: to the
next). A *pivot* effector (crown, upper back, shoulders) is measured at its contact
point: the material point of its body surface under the joint at sample k, carried to
sample k + 1 by the world rotation of the bone that ends at the joint (its parent: the
head carries the crown, the clavicle the shoulder's back, not the arm swinging from it).
That step is the finite form of v + w x r (joint velocity plus angular velocity times
the offset to the floor point), exact for a rigid step, so turning on the spot or
rolling over the floor is not sliding, while a surface that scrubs the floor is: dragged,
spun in place like a wheel, or carried round while the body does not roll (a back that
spins in place while its shoulders circle). The skate ratio is
skating frames / contact frames, over all effectors, and at most skate_ratio_max.

Exemptions are data with a reason, in a clip's key file (``load_exemptions``):

    impact = [{ frame = 14, reason = "the body hits the floor" }]
        the speed of the steps into and out of that frame and its acceleration are not
        held to the limits (only that frame)
    sweep = [{ effector = "foot_l", frames = [a, b], reason = "the leg sweeps the floor" }]
        that effector's slide on those frames is not counted (only there)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from sequencer.checks.measures import Violation, runs
from sequencer.checks.thresholds import THRESHOLDS
from sequencer.core import quat as Q
from sequencer.core.contacts import RULES_PATH, ContactRule, contact_rule, touching
from sequencer.core.errors import AssetError
from sequencer.core.files import read_toml
from sequencer.core.speed import joint_accel, joint_speed
from sequencer.core.speed import read_step as core_read_step

__all__ = ["SPEED_MAX", "ACCEL_MAX", "READ_FPS", "read_step", "SKATE_SPEED_MAX", "SKATE_RATIO_MAX", "Skating",
           "skating_setup", "load_skating", "Exemptions", "load_exemptions", "joint_speed",
           "joint_accel", "MotionReading", "read_motion", "speed_violations", "slide_steps", "slide_speeds", "SkateResult", "skating",
           "skate_violations", "timeline_masks"]

SPEED_MAX = THRESHOLDS["joint_speed_max_m_s"]
ACCEL_MAX = THRESHOLDS["joint_accel_max_m_s2"]
SKATE_SPEED_MAX = THRESHOLDS["skate_speed_max_m_s"]
SKATE_RATIO_MAX = THRESHOLDS["skate_ratio_max"]
READ_FPS = THRESHOLDS["motion_read_fps"]


def read_step(fps: float) -> int:
    """Frames per step over which speed and acceleration are read at ``fps`` (module
    docstring): round(fps / motion_read_fps), at least 1."""
    return core_read_step(fps, READ_FPS)


# ------------------------------------------------------------------ data
@dataclass(frozen=True)
class Skating:
    """Which effectors the skating check watches, and when they touch."""
    effectors: tuple[str, ...]
    pivots: frozenset
    rule: ContactRule


def load_skating(path: str | Path = RULES_PATH) -> Skating:
    """The ``[skating]`` table and the ``[contacts.skate]`` rule of ``path``."""
    path = Path(path)
    d = read_toml(path, "band file").get("skating")
    if not isinstance(d, dict):
        raise AssetError(f"{path}: no [skating] table")
    unknown = set(d) - {"effectors", "pivots"}
    if unknown:
        raise AssetError(f"{path}: [skating] unknown key(s) {', '.join(sorted(unknown))}")
    eff, piv = d.get("effectors"), d.get("pivots", [])
    for key, v in (("effectors", eff), ("pivots", piv)):
        if not (isinstance(v, list) and all(isinstance(x, str) for x in v)):
            raise AssetError(f"{path}: [skating] {key} must be a list of joint names")
    if path == RULES_PATH:
        rule = contact_rule("skate")
    else:
        from sequencer.core.contacts import load_contact_rules
        rules = load_contact_rules(path)
        rule = rules["skate"] if "skate" in rules else contact_rule("skate")
    return Skating(tuple(eff), frozenset(piv), rule)


@lru_cache(maxsize=None)
def skating_setup() -> Skating:
    """The built-in skating setup (read once)."""
    return load_skating()


@dataclass(frozen=True)
class Exemptions:
    """A clip's declared exemptions (see the module docstring).

    impact : frame -> reason
    sweep  : ((effector, first, last, reason), ...) inclusive frames
    """
    impact: Mapping[int, str] = field(default_factory=dict)
    sweep: tuple[tuple[str, int, int, str], ...] = ()

    def impact_mask(self, frames: np.ndarray) -> np.ndarray:
        """(N,) bool: which of these clip frame numbers are declared impacts."""
        return np.isin(np.asarray(frames), list(self.impact)) if self.impact else \
            np.zeros(len(frames), bool)

    def sweep_masks(self, frames: np.ndarray) -> dict[str, np.ndarray]:
        """effector -> (N,) bool: which of these clip frame numbers it sweeps on."""
        frames = np.asarray(frames)
        out: dict[str, np.ndarray] = {}
        for eff, a, b, _ in self.sweep:
            m = (frames >= a) & (frames <= b)
            out[eff] = out[eff] | m if eff in out else m
        return out


def _exemptions_of(path: Path, data: dict) -> Exemptions | None:
    imp, sw = data.get("impact"), data.get("sweep")
    if imp is None and sw is None:
        return None
    impact: dict[int, str] = {}
    for i, e in enumerate(imp or []):
        if not (isinstance(e, dict) and set(e) == {"frame", "reason"}
                and isinstance(e["frame"], int) and not isinstance(e["frame"], bool)
                and isinstance(e["reason"], str) and e["reason"].strip()):
            raise AssetError(f"{path}: impact[{i}] must be {{ frame = <whole number>, "
                             "reason = \"...\" }} (the reason is required)")
        impact[int(e["frame"])] = e["reason"]
    sweep = []
    for i, e in enumerate(sw or []):
        ok = (isinstance(e, dict) and set(e) == {"effector", "frames", "reason"}
              and isinstance(e["effector"], str) and isinstance(e["reason"], str)
              and e["reason"].strip() and isinstance(e["frames"], list) and len(e["frames"]) == 2
              and all(isinstance(x, int) and not isinstance(x, bool) for x in e["frames"])
              and e["frames"][0] <= e["frames"][1])
        if not ok:
            raise AssetError(f"{path}: sweep[{i}] must be {{ effector = \"...\", frames = "
                             "[first, last], reason = \"...\" }} (the reason is required)")
        sweep.append((e["effector"], int(e["frames"][0]), int(e["frames"][1]), e["reason"]))
    return Exemptions(impact, tuple(sweep))


def load_exemptions(keys_dir: str | Path | None) -> dict[str, Exemptions]:
    """clip -> Exemptions, from the ``impact`` and ``sweep`` fields of each key file (or
    exemption file) ``<clip>.toml`` in ``keys_dir``; clips that declare none are left out."""
    out: dict[str, Exemptions] = {}
    if keys_dir is None or not Path(keys_dir).is_dir():
        return out
    for p in sorted(Path(keys_dir).glob("*.toml")):
        e = _exemptions_of(p, read_toml(p, "key file"))
        if e is not None:
            out[p.stem] = e
    return out


# ------------------------------------------------------------------ speed and acceleration
# the differences themselves: sequencer.core.speed (joint_speed, joint_accel, re-exported)


def _touched(mask: np.ndarray, lo: int, hi: int, m: int) -> np.ndarray:
    """(m,) bool: entry k is True when mask is True anywhere in samples k+lo .. k+hi."""
    out = np.zeros(m, bool)
    for d in range(lo, hi + 1):
        out |= mask[d:d + m]
    return out


@dataclass(frozen=True)
class MotionReading:
    """Speed and acceleration of N samples of every joint, read over steps of
    ``read_step(fps)`` samples (``read_motion``).

    speed, accel         : the worst figures outside declared impacts (m/s, m/s^2)
    speed_raw, accel_raw : the same with the impacts counted
    speed_peak, accel_peak : (value, joint name (or index), frame) of the worst outside
                           impacts; (0.0, None, None) when there are too few samples
    records              : check 9's violations (one per run of bad samples per joint)
    """
    speed: float
    accel: float
    speed_raw: float
    accel_raw: float
    speed_peak: tuple
    accel_peak: tuple
    records: list


def _worst(values: np.ndarray, frames: np.ndarray, names) -> tuple:
    """(value, joint, frame) of the largest entry of a (samples, joints) array."""
    if not values.size:
        return (0.0, None, None)
    k, j = np.unravel_index(int(np.argmax(values)), values.shape)
    return (float(values[k, j]), names[j] if names is not None else int(j), int(frames[k]))


def read_motion(positions: np.ndarray, fps: float, frames: Sequence[int] | None = None,
                impact: np.ndarray | None = None, names=None, clip: str = "",
                speed_max: float = SPEED_MAX, accel_max: float = ACCEL_MAX) -> MotionReading:
    """Speed and acceleration of every joint over N samples, read over steps of
    ``read_step(fps)`` samples, outside declared impact frames (``MotionReading``).

    frames : (N,) the frame number each sample shows (a loop's samples past its end wrap;
             a timeline's are its own frames); records and peaks name these
    impact : (N,) bool, samples that are declared impacts (exempt: their acceleration and
             the steps into and out of them)
    """
    p = np.asarray(positions)          # float64 per block, in joint_speed / joint_accel
    n = p.shape[0]
    frames = np.arange(n) if frames is None else np.asarray(frames)
    impact = np.zeros(n, bool) if impact is None else np.asarray(impact, bool)
    recs: list[Violation] = []
    none = (0.0, None, None)
    fig = {"v": 0.0, "a": 0.0, "v_raw": 0.0, "a_raw": 0.0, "v_peak": none, "a_peak": none}
    h = read_step(fps)
    if n >= h + 1:
        v = joint_speed(p, fps, h)
        fig["v_raw"] = float(v.max())
        v[_touched(impact, 0, h, n - h)] = 0.0     # in place: no second (N, J) array
        fig["v"], fig["v_peak"] = float(v.max()), _worst(v, frames[h:], names)
        recs += _runs(v, v > speed_max, frames[h:], "joint.speed", speed_max, "m/s", names,
                      clip, "joint faster than real breaking (step into this frame)")
        del v
    if n >= 2 * h + 1:
        a = joint_accel(p, fps, h)
        fig["a_raw"] = float(a.max())
        a[_touched(impact, 1, 2 * h - 1, n - 2 * h)] = 0.0
        fig["a"], fig["a_peak"] = float(a.max()), _worst(a, frames[h:n - h], names)
        recs += _runs(a, a > accel_max, frames[h:n - h], "joint.accel", accel_max, "m/s²",
                      names, clip, "one-frame acceleration beyond real breaking"
                      if h == 1 else f"acceleration beyond real breaking (read over {h} frames)")
    return MotionReading(fig["v"], fig["a"], fig["v_raw"], fig["a_raw"], fig["v_peak"],
                         fig["a_peak"], recs)


def speed_violations(positions: np.ndarray, fps: float, frames: Sequence[int] | None = None,
                     impact: np.ndarray | None = None, names=None, clip: str = "",
                     speed_max: float = SPEED_MAX, accel_max: float = ACCEL_MAX,
                     ) -> tuple[float, float, list[Violation]]:
    """``read_motion``'s (worst speed m/s, worst acceleration m/s^2, records), outside
    declared impact frames."""
    r = read_motion(positions, fps, frames, impact, names, clip, speed_max, accel_max)
    return r.speed, r.accel, r.records


def _runs(values, bad, frames, check, limit, unit, names, clip, message) -> list[Violation]:
    """One record per run of bad samples per joint, at the run's worst sample."""
    out = []
    for j in np.flatnonzero(bad.any(axis=0)):
        for a, b in runs(bad[:, j]):
            k = a + int(np.argmax(values[a:b + 1, j]))
            out.append(Violation(check, clip, int(frames[k]),
                                 names[j] if names is not None else str(j),
                                 float(values[k, j]), limit, unit, message,
                                 (int(frames[a]), int(frames[b]))))
    out.sort(key=lambda r: (r.frame, r.joint))
    return out


# ------------------------------------------------------------------ skating
def slide_steps(positions: np.ndarray, world_rotations: np.ndarray | None, radius: float,
                joint: int, pivot: bool = False, carrier: int | None = None) -> np.ndarray:
    """(N-1, 2) metres: the effector's horizontal (x, z) step from sample k to k + 1. An
    ordinary effector by its joint centre; a pivot by its contact point (module
    docstring): the material point ``radius`` under the joint at sample k, carried to
    sample k + 1 by the world rotation of joint ``carrier`` (default: the joint's own).
    A horizontal shift of the whole body adds to these steps as it is (the footskate
    cleanup of torso contacts, sequencer.authoring.cleanup, relies on that)."""
    p = np.asarray(np.asarray(positions)[:, joint], dtype=np.float64)
    if not pivot or world_rotations is None:
        return np.diff(p[:, [0, 2]], axis=0)
    w = np.asarray(np.asarray(world_rotations)[:, joint if carrier is None else carrier],
                   dtype=np.float64)
    down = np.array([0.0, -float(radius), 0.0])
    local = Q.rotate(Q.inverse(w[:-1]), np.broadcast_to(down, (len(w) - 1, 3)))
    moved = p[1:] + Q.rotate(w[1:], local)
    step = moved - (p[:-1] + down)
    return step[:, [0, 2]]


def slide_speeds(positions: np.ndarray, world_rotations: np.ndarray | None, radius: float,
                 joint: int, fps: float, pivot: bool = False,
                 carrier: int | None = None) -> np.ndarray:
    """(N-1,) m/s: horizontal speed of the effector from sample k to k + 1
    (``slide_steps`` x fps)."""
    return np.linalg.norm(slide_steps(positions, world_rotations, radius, joint, pivot,
                                      carrier), axis=-1) * float(fps)


@dataclass
class SkateResult:
    """Skating over a clip or timeline.

    contact_frames, skating_frames : counts over all watched effectors
    worst : (frame, effector, m/s) of the fastest skating contact frame, or None
    per_effector : effector -> (contact frames, skating frames)
    """
    contact_frames: int = 0
    skating_frames: int = 0
    worst: tuple[int, str, float] | None = None
    per_effector: dict = field(default_factory=dict)

    @property
    def ratio(self) -> float:
        return self.skating_frames / self.contact_frames if self.contact_frames else 0.0


def skating(positions: np.ndarray, world_rotations: np.ndarray | None, skeleton, fps: float,
            counted: int | None = None, frames: Sequence[int] | None = None,
            sweep: Mapping[str, np.ndarray] | None = None,
            setup: Skating | None = None) -> SkateResult:
    """Contacts and their slides (see the module docstring) over N samples.

    counted : only the first ``counted`` samples are counted (a loop passes its F frames
              plus the next cycle's first, so the seam step is judged but frame 0 is not
              counted twice)
    frames  : (N,) frame numbers the records and ``worst`` name
    sweep   : effector -> (N,) bool, declared sweeps: not counted there
    """
    setup = setup or skating_setup()
    p = np.asarray(positions)          # each effector's track is read as float64 on its own
    n = p.shape[0]
    counted = n if counted is None else counted
    frames = np.arange(n) if frames is None else np.asarray(frames)
    out = SkateResult()
    best = -1.0
    for eff in setup.effectors:
        if eff not in skeleton.names:
            continue
        j = skeleton.index(eff)
        touch = touching(p, skeleton.radius, j, setup.rule)
        if not touch.any() or n < 2:
            continue
        par = int(skeleton.parents[j])
        sp = slide_speeds(p, world_rotations, float(skeleton.radius[j]), j, fps,
                          eff in setup.pivots, par if par >= 0 else j)
        prev_ok = np.r_[False, touch[:-1] & touch[1:]]
        next_ok = np.r_[touch[:-1] & touch[1:], False]
        speed = np.where(prev_ok, np.r_[0.0, sp], np.where(next_ok, np.r_[sp, 0.0], 0.0))
        mask = touch.copy()
        if sweep and eff in sweep:
            mask &= ~np.asarray(sweep[eff], bool)
        mask[counted:] = False
        skate = mask & (speed > SKATE_SPEED_MAX)
        c, s = int(mask.sum()), int(skate.sum())
        out.contact_frames += c
        out.skating_frames += s
        out.per_effector[eff] = (c, s)
        if s:
            k = int(np.argmax(np.where(skate, speed, -1.0)))
            if speed[k] > best:
                best = float(speed[k])
                out.worst = (int(frames[k]), eff, best)
    return out


def skate_violations(result: SkateResult, clip: str = "",
                     ratio_max: float = SKATE_RATIO_MAX) -> list[Violation]:
    """One record when the skate ratio is over its bound, at the fastest skating frame."""
    if result.ratio <= ratio_max + 1e-12:
        return []
    frame, eff, speed = result.worst or (None, None, 0.0)
    detail = ", ".join(f"{e} {s}/{c}" for e, (c, s) in sorted(result.per_effector.items()) if s)
    return [Violation("skate", clip, frame, eff, result.ratio * 100, ratio_max * 100, "%",
                      f"of {result.contact_frames} contact frames skate (> {SKATE_SPEED_MAX:g} "
                      f"m/s across the floor; fastest {speed:.2f} m/s; {detail})")]


# ------------------------------------------------------------------ timelines
def timeline_masks(total: int, segments: Sequence[tuple[int, int, str, np.ndarray]],
                   exemptions: Mapping[str, Exemptions]):
    """A timeline's declared exemptions, per frame: (impact (total,) bool, sweep effector ->
    (total,) bool). ``segments``: (start frame, end frame, clip, clip frame shown at each
    of its frames) per segment; a clip frame counts where the timeline frame shows it
    rounded to the nearest frame."""
    impact = np.zeros(total, bool)
    sweep: dict[str, np.ndarray] = {}
    for s0, s1, clip, u in segments:
        ex = exemptions.get(clip)
        if ex is None or s1 <= s0:
            continue
        fr = np.rint(np.asarray(u, float)[:s1 - s0]).astype(np.int64)
        impact[s0:s1] |= ex.impact_mask(fr)
        for eff, m in ex.sweep_masks(fr).items():
            sweep.setdefault(eff, np.zeros(total, bool))[s0:s1] |= m
    return impact, sweep
