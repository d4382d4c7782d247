"""Camera paths over a whole timeline (numpy only): follow, orbit, front and side (the
director's shots, ``camera "score"``, are sequencer.core.shot_track's, framed the same way).

Every path is computed at once from the timeline's world joint positions, so smoothing
is zero-phase (a Gaussian applied forwards and backwards in time: no lag) and the
framing can look ahead. The follow camera's guarantee:

1. The target is the joints' centroid, smoothed with a Gaussian of ``sigma_s``.
2. Each frame needs a distance d_k: the smallest at which every joint, measured from
   the *smoothed* target and grown by ``margin_m`` (body thickness, headroom), lies in
   the frustum. Whatever the smoothing leaves out of the target is in d_k.
3. d is spread by a running maximum over the Gaussian's support, then smoothed by the
   same Gaussian, so the smoothed distance is never below any frame's need: every joint
   of every frame is in view, and the zoom breathes slowly instead of jittering.

Poses are camera-to-world 4x4 matrices in the OpenGL convention (the camera looks down
its -Z axis, +Y up), as pyrender and glTF use; Blender cameras use the same axes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CameraPath", "CAMERA_KINDS", "RENDER_CAMERAS", "camera_path", "fit_distance",
           "look_at", "gaussian_smooth", "running_max"]

CAMERA_KINDS = ("follow", "orbit", "front", "side")
"""The paths ``camera_path`` makes, each one camera over the whole timeline."""
RENDER_CAMERAS = ("score",) + CAMERA_KINDS
"""What a render's ``camera`` may be: "score" (the plan's shots, the score's camera lines
and automatic direction: sequencer.core.shot_track) or one of CAMERA_KINDS."""


@dataclass(frozen=True)
class CameraPath:
    """poses : (F, 4, 4) float64 camera-to-world; yfov : radians; znear, zfar : metres;
    target : (F, 3) the point looked at; shot : (F,) the index of each frame's shot in
    ``labels`` (the shots' names, for the HUD and the .blend markers), or None for a
    path with no shots."""
    poses: np.ndarray
    yfov: float
    znear: float
    zfar: float
    target: np.ndarray
    shot: np.ndarray | None = None
    labels: tuple = ()


def look_at(eye: np.ndarray, target: np.ndarray, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """(F, 3) eyes and targets -> (F, 4, 4) camera-to-world matrices (looking down -Z)."""
    eye = np.atleast_2d(np.asarray(eye, dtype=np.float64))
    target = np.atleast_2d(np.asarray(target, dtype=np.float64))
    f = target - eye
    f /= np.maximum(np.linalg.norm(f, axis=-1, keepdims=True), 1e-12)
    up = np.broadcast_to(np.asarray(up, dtype=np.float64), f.shape)
    x = np.cross(f, up)
    bad = np.linalg.norm(x, axis=-1) < 1e-9          # looking straight up or down
    if np.any(bad):
        x[bad] = np.cross(f[bad], np.array([0.0, 0.0, -1.0]))
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(x, f)
    m = np.zeros(f.shape[:-1] + (4, 4))
    m[..., :3, 0] = x
    m[..., :3, 1] = y
    m[..., :3, 2] = -f
    m[..., :3, 3] = eye
    m[..., 3, 3] = 1.0
    return m


def _gauss_kernel(sigma: float) -> np.ndarray:
    h = max(1, int(np.ceil(3.0 * sigma)))
    x = np.arange(-h, h + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / max(sigma, 1e-9)) ** 2)
    return k / k.sum()


def gaussian_smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    """Zero-phase Gaussian smoothing along axis 0, edges padded by reflection.

    x : (F, ...) -> same shape. sigma_frames <= 0 returns a copy.
    """
    x = np.asarray(x, dtype=np.float64)
    if sigma_frames <= 0 or x.shape[0] < 2:
        return x.copy()
    k = _gauss_kernel(sigma_frames)
    h = len(k) // 2
    flat = x.reshape(x.shape[0], -1)
    pad = np.pad(flat, ((h, h), (0, 0)), mode="reflect" if x.shape[0] > h else "edge")
    win = np.lib.stride_tricks.sliding_window_view(pad, len(k), axis=0)  # (F, C, K)
    return (win @ k).reshape(x.shape)


def running_max(x: np.ndarray, half_window: int) -> np.ndarray:
    """Maximum over [k - half_window, k + half_window] of a (F,) array, edges clamped."""
    x = np.asarray(x, dtype=np.float64)
    if half_window <= 0 or len(x) < 2:
        return x.copy()
    pad = np.pad(x, (half_window, half_window), mode="edge")
    return np.lib.stride_tricks.sliding_window_view(pad, 2 * half_window + 1).max(axis=-1)


def _direction(azimuth: np.ndarray, elevation: float) -> np.ndarray:
    """Unit vectors from the target towards the eye; azimuth 0 = +Z, pi/2 = +X."""
    azimuth = np.asarray(azimuth, dtype=np.float64)
    ce = np.cos(elevation)
    return np.stack([ce * np.sin(azimuth), np.full_like(azimuth, np.sin(elevation)),
                     ce * np.cos(azimuth)], axis=-1)


def _view_axes(azimuth: np.ndarray, elevation: float):
    """(F, 3) right, up and back (towards the eye) axes of a camera at azimuth/elevation."""
    w = _direction(azimuth, elevation)
    right = np.stack([np.cos(azimuth), np.zeros_like(azimuth), -np.sin(azimuth)], axis=-1)
    up = np.cross(w, right)
    return right, up, w


def fit_distance(pos: np.ndarray, target: np.ndarray, azimuth: np.ndarray, elevation: float,
                 yfov: float, aspect: float, margin_m) -> np.ndarray:
    """The smallest distance per frame at which every joint (grown by margin_m: a number,
    or (J,) one per joint) is inside the frustum: a joint at depth offset w towards the
    camera and lateral offset x is in view when d >= w + |x| / tan(half fov)."""
    right, up, back = _view_axes(azimuth, elevation)
    o = pos - target[:, None, :]
    x = np.abs(np.einsum("fjc,fc->fj", o, right)) + margin_m
    y = np.abs(np.einsum("fjc,fc->fj", o, up)) + margin_m
    w = np.einsum("fjc,fc->fj", o, back) + margin_m
    tv = np.tan(yfov / 2.0)
    th = aspect * tv
    return np.maximum(w + x / th, w + y / tv).max(axis=1)


def camera_path(kind: str, positions: np.ndarray, fps: float, aspect: float,
                yfov: float = np.radians(38.0), *, sigma_s: float = 0.6,
                azimuth: float = np.radians(28.0), elevation: float = np.radians(11.0),
                orbit_period_s: float = 24.0, margin_m: float = 0.25,
                min_distance_m: float = 2.0) -> CameraPath:
    """The camera for every frame of a timeline.

    kind      : "follow" | "orbit" | "front" | "side"
    positions : (F, J, 3) world joint positions, metres
    fps       : frames per second (smoothing and orbit speed are in seconds)
    aspect    : image width / height
    yfov      : vertical field of view, radians
    follow    : fixed world azimuth (three-quarter front, from the dancer's left), the
                zero-phase target and distance above
    orbit     : the same framing, smoothed twice as much, turning once per orbit_period_s
    front/side: one fixed pose that frames every joint of every frame, from +Z / +X
    """
    if kind not in CAMERA_KINDS:
        raise ValueError(f"unknown camera path {kind!r} (choose from {', '.join(CAMERA_KINDS)})")
    pos = np.asarray(positions, dtype=np.float64)
    F = pos.shape[0]
    sigma = sigma_s * fps
    if kind in ("follow", "orbit"):
        sig = sigma if kind == "follow" else 2.0 * sigma
        target = gaussian_smooth(pos.mean(axis=1), sig)
        if kind == "follow":
            az = np.full(F, azimuth)
            el = elevation
        else:
            az = azimuth + 2.0 * np.pi * np.arange(F) / (orbit_period_s * fps)
            el = np.radians(16.0)
        need = fit_distance(pos, target, az, el, yfov, aspect, margin_m)
        # spread, then smooth: the smoothed distance is never below any frame's need
        h = max(1, int(np.ceil(3.0 * sig)))
        dist = gaussian_smooth(running_max(need, h), sig)
    else:
        flat = pos.reshape(-1, 3)
        c = (flat.min(axis=0) + flat.max(axis=0)) / 2.0
        target = np.tile(c, (F, 1))
        az = np.full(F, 0.0 if kind == "front" else np.pi / 2.0)
        el = np.radians(6.0)
        need = fit_distance(pos, target, az, el, yfov, aspect, margin_m)
        dist = np.full(F, need.max())
    dist = np.maximum(dist, min_distance_m)
    eye = target + dist[:, None] * _direction(az, el)
    eye[:, 1] = np.maximum(eye[:, 1], 0.25)
    zfar = float(dist.max() * 2.0 + 60.0)
    return CameraPath(poses=look_at(eye, target), yfov=float(yfov), znear=0.05, zfar=zfar,
                      target=target)
