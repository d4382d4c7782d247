"""The director's camera track: a plan's shots (``Plan.shots``) and the joints into one
camera pose per frame, the same for pyrender, Blender, the .blend, the HUD and the bake's
``look at camera`` (sequencer.bake.look, which is why it lives in core, not render).

    track = shot_track(shots, positions, radius, fps, aspect)      # -> core.camera.CameraPath

(sequencer.render.camera_track.camera_for picks it or one of core.camera's paths for a
render.)

Numpy only, deterministic (a function of the shots and the joints). Each shot is framed
on its own over its frames (and the ease into the next shot):

1. The look-at point: the joints' centroid moved ``bias`` of the way towards the target
   (a joint, the floor contact point, or the body itself), smoothed with a zero-phase
   Gaussian of ``sigma_s`` (a tracking shot) or held at the centre of the shot's travel
   (a locked-off shot: front, side, top).
2. The direction: the shot's azimuth and elevation (an orbit turns once per
   ``orbit_s``); the eye is never under the floor (the elevation is not negative and the
   look-at point is at least 0.1 m up).
3. The distance: per frame the least at which every joint, as a sphere of its body
   radius plus ``PAD_M``, lies inside the frame shrunk by ``FIT_MARGIN``
   (``camera.fit_distance``); spread by a running maximum and smoothed like the look-at
   point (so never below a frame's need), then scaled by the shot's ``slack`` (a wide
   shot stands further back) and never below the frame's need.

A cut switches to the new shot on its first frame. An ease blends look-at point,
direction and distance from the shot before (which goes on being framed through the
ease) with a smoothstep over ``ease_frames``; the blended camera's distance is raised
where it would cut the dancer. So every frame keeps the whole body in view, which
``sequencer.checks.framing`` verifies from the positions and the poses.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sequencer.core.errors import RenderError
from sequencer.core.shots import Shot
from sequencer.core.camera import CameraPath, camera_path, fit_distance, gaussian_smooth, running_max

__all__ = ["ShotStyle", "STYLES", "shot_track", "director_track", "contact_points", "PAD_M", "FIT_MARGIN",
           "YFOV", "TRACK_ASPECT"]

YFOV = np.radians(38.0)
PAD_M = 0.07          # the mesh beyond the joints' body radius (hands, feet, the beanie)
FIT_MARGIN = 0.06     # the frame kept clear on each side, a fraction of the half size
MIN_DISTANCE_M = 1.2
MIN_LOOK_Y = 0.1
TRACK_ASPECT = 16 / 9    # the aspect the bake frames the track at (the render default)


@dataclass(frozen=True)
class ShotStyle:
    """How a shot frames: azimuth and elevation in degrees (azimuth 0 = from +Z, the way
    the rest pose faces; 90 = from +X, the dancer's left), ``slack`` (distance over the
    least that fits), ``sigma_s`` (tracking smoothness; None: locked off), ``bias``
    (towards the target), ``orbit_s`` (seconds a turn; None: no orbit), ``look_cap`` (the
    look-at point no higher than this, metres: with a level camera, a low one)."""
    azimuth: float
    elevation: float
    slack: float
    sigma_s: float | None
    bias: float = 0.0
    orbit_s: float | None = None
    look_cap: float | None = None


STYLES = {       # bias only matters for a target other than the body (its centroid)
    "wide": ShotStyle(28.0, 12.0, 1.55, 1.0, bias=0.3),
    "follow": ShotStyle(28.0, 11.0, 1.1, 0.6, bias=0.5),
    "close": ShotStyle(40.0, 8.0, 1.0, 0.5, bias=0.6),
    "low": ShotStyle(18.0, 1.5, 1.0, 0.45, bias=0.5, look_cap=0.5),
    "orbit": ShotStyle(28.0, 16.0, 1.12, 1.2, bias=0.4, orbit_s=10.0),
    "front": ShotStyle(0.0, 6.0, 1.06, None, bias=0.4),
    "side": ShotStyle(90.0, 6.0, 1.06, None, bias=0.4),
    "top": ShotStyle(28.0, 76.0, 1.08, None, bias=0.4),
}


def contact_points(positions: np.ndarray, radius: np.ndarray, fps: float) -> np.ndarray:
    """(F, 3): the mean of the joints touching the floor each frame (the one contact
    detector, core.contacts, with the linter's measured rule); the lowest joint where
    none touches."""
    from sequencer.core.contacts import contact_rule, touching
    p = np.asarray(positions, dtype=np.float64)
    rule = contact_rule("measured")
    on = np.stack([touching(p, radius, j, rule, fps=fps) for j in range(p.shape[1])], axis=1)
    lowest = np.argmin(p[..., 1] - np.asarray(radius)[None, :], axis=1)
    on[np.arange(len(p)), lowest] |= ~on.any(axis=1)
    return (p * on[..., None]).sum(axis=1) / on.sum(axis=1)[:, None]


@dataclass
class _Raw:
    """One shot framed over its window: look-at (W, 3), azimuth (W,), elevation, distance (W,)."""
    look: np.ndarray
    az: np.ndarray
    el: float
    dist: np.ndarray


def _frame_shot(shot: Shot, pos: np.ndarray, margin: np.ndarray, target: np.ndarray,
                fps: float, aspect: float, yfov_fit: float) -> _Raw:
    """Frame one shot over the window of frames ``pos`` covers (see the module docstring)."""
    st = STYLES[shot.shot]
    W = pos.shape[0]
    centre = pos.mean(axis=1)
    look = centre + st.bias * (target - centre)
    look[:, 1] = np.clip(look[:, 1], MIN_LOOK_Y, st.look_cap or np.inf)
    el = np.radians(st.elevation)
    az = np.full(W, np.radians(st.azimuth))
    if st.orbit_s is not None:
        az = az + 2.0 * np.pi * np.arange(W) / (st.orbit_s * fps)
    if st.sigma_s is None:                      # locked off: the centre of the travel
        flat = pos.reshape(-1, 3)
        c = (flat.min(axis=0) + flat.max(axis=0)) / 2.0
        c = c + st.bias * (target.mean(axis=0) - c)
        c[1] = min(max(c[1], MIN_LOOK_Y), st.look_cap or np.inf)
        look = np.tile(c, (W, 1))
        need = fit_distance(pos, look, az, el, yfov_fit, aspect, margin)
        dist = np.full(W, need.max() * st.slack)
    else:
        sig = st.sigma_s * fps
        look = gaussian_smooth(look, sig)
        need = fit_distance(pos, look, az, el, yfov_fit, aspect, margin)
        h = max(1, int(np.ceil(3.0 * sig)))
        dist = np.maximum(gaussian_smooth(running_max(need, h), sig) * st.slack, need)
    return _Raw(look, az, el, np.maximum(dist, MIN_DISTANCE_M))


def _targets(shots, pos: np.ndarray, radius: np.ndarray, names, fps: float) -> dict:
    out = {"body": pos.mean(axis=1)}
    for s in shots:
        if s.target in out:
            continue
        if s.target == "contact":
            out["contact"] = contact_points(pos, radius, fps)
        elif s.target in names:
            out[s.target] = pos[:, list(names).index(s.target)]
        else:
            raise RenderError(f"the plan's shot {s.label!r} at frame {s.frame}: the skeleton "
                              f"has no joint {s.target!r}")
    return out


def _axes(az: np.ndarray, el: np.ndarray):
    """(F, 3) right, up and back axes for per-frame azimuth and elevation (as
    camera._view_axes, whose elevation is one number)."""
    ce = np.cos(el)
    back = np.stack([ce * np.sin(az), np.sin(el), ce * np.cos(az)], axis=-1)
    right = np.stack([np.cos(az), np.zeros_like(az), -np.sin(az)], axis=-1)
    return right, np.cross(back, right), back


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def shot_track(shots, positions: np.ndarray, radius: np.ndarray, fps: float, aspect: float,
               names=(), yfov: float = YFOV) -> CameraPath:
    """The camera of every frame for a plan's shots (by frame, the last of two at one frame
    kept; the first is taken to start at frame 0). positions (F, J, 3), radius (J,), names
    the joint names; a shot on a joint not among them is a RenderError."""
    pos = np.asarray(positions, dtype=np.float64)
    F = pos.shape[0]
    by_frame = {max(int(s.frame), 0): s for s in sorted(shots, key=lambda s: s.frame)}
    shots = [by_frame[f] for f in sorted(by_frame)] or [Shot(0, "follow", source="auto")]
    margin = np.asarray(radius, dtype=np.float64) + PAD_M
    yfov_fit = 2.0 * np.arctan(np.tan(yfov / 2.0) * (1.0 - FIT_MARGIN))
    targets = _targets(shots, pos, np.asarray(radius, dtype=np.float64), names, fps)
    starts = [0] + [min(max(s.frame, 0), F) for s in shots[1:]]
    ends = starts[1:] + [F]
    look, az, dist = np.zeros((F, 3)), np.zeros(F), np.zeros(F)
    el = np.zeros(F)
    index = np.zeros(F, dtype=np.int32)
    prev: tuple[_Raw, int] | None = None        # the shot before, framed into this one's ease
    for i, s in enumerate(shots):
        a, b = starts[i], ends[i]
        if b <= a:
            continue
        ease = min(s.ease_frames if s.transition == "ease" else 0, b - a) if prev else 0
        nxt = shots[i + 1] if i + 1 < len(shots) else None
        tail = 0 if nxt is None or nxt.transition != "ease" else min(nxt.ease_frames, F - b)
        raw = _frame_shot(s, pos[a:b + tail], margin, targets[s.target][a:b + tail], fps,
                          aspect, yfov_fit)
        n = b - a
        look[a:b], az[a:b], el[a:b], dist[a:b] = raw.look[:n], raw.az[:n], raw.el, raw.dist[:n]
        index[a:b] = i
        if ease and prev is not None:
            p_raw, p_off = prev
            k = np.arange(ease)
            u = _smoothstep(k / ease)[:, None]
            pa = slice(p_off, p_off + ease)
            look[a:a + ease] = (1 - u) * p_raw.look[pa] + u * raw.look[:ease]
            turn = (raw.az[:ease] - p_raw.az[pa] + np.pi) % (2 * np.pi) - np.pi
            az[a:a + ease] = p_raw.az[pa] + u[:, 0] * turn
            el[a:a + ease] = (1 - u[:, 0]) * p_raw.el + u[:, 0] * raw.el
            blend = (1 - u[:, 0]) * p_raw.dist[pa] + u[:, 0] * raw.dist[:ease]
            need = np.array([fit_distance(pos[a + q:a + q + 1], look[a + q:a + q + 1],
                                           az[a + q:a + q + 1], el[a + q], yfov_fit, aspect,
                                           margin)[0] for q in k])
            dist[a:a + ease] = np.maximum(blend, need)
        prev = (raw, n) if tail else None
    right, up, back = _axes(az, el)
    eye = look + dist[:, None] * back
    poses = np.zeros((F, 4, 4))
    poses[:, :3, 0], poses[:, :3, 1], poses[:, :3, 2], poses[:, :3, 3] = right, up, back, eye
    poses[:, 3, 3] = 1.0
    zfar = float(dist.max() * 2.0 + 60.0) if F else 100.0
    return CameraPath(poses=poses, yfov=float(yfov), znear=0.05, zfar=zfar, target=look,
                      shot=index, labels=tuple(s.label for s in shots))


def director_track(timeline, aspect: float) -> CameraPath:
    """The director's camera over a Timeline: its plan's shots (``shot_track``), or for a
    plan without shots (an old timeline's) the follow camera, as before shots existed.
    The one choice the render's ``--camera score`` (render.camera_track.camera_for) and
    the .glb export's camera (formats.export.director_camera) both make."""
    pos = np.asarray(timeline.positions, dtype=np.float64)
    shots = getattr(timeline.plan, "shots", ())
    if not shots:
        return camera_path("follow", pos, timeline.fps, aspect)
    return shot_track(shots, pos, timeline.skeleton.radius, float(timeline.fps), aspect,
                      timeline.skeleton.names)
