"""Camera paths over a whole timeline (numpy only): follow, orbit, front and side.

Every path is computed at once from the timeline's world joint positions, so smoothing
is zero-phase (a Gaussian applied forwards and backwards in time: no lag) and the
framing can look ahead. The follow camera's guarantee:

1. The target is the joints' centroid, smoothed with a Gaussian of ``sigma_s``.
2. The framing radius r_k is the largest distance of any joint from the *smoothed*
   target plus ``margin_m`` (body thickness, headroom). Because it is measured from the
   smoothed target, whatever the smoothing leaves out of the target is in the radius.
3. r is spread by a running maximum over the Gaussian's support, then smoothed by the
   same Gaussian, so the smoothed radius is never below any frame's r: every joint of
   every frame lies in a sphere that the view frustum contains.
4. The distance puts that sphere inside the narrower of the two fields of view.

Poses are camera-to-world 4x4 matrices in the OpenGL convention (the camera looks down
its -Z axis, +Y up), as pyrender and glTF use; Blender cameras use the same axes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CameraPath", "CAMERA_KINDS", "camera_path", "look_at", "gaussian_smooth",
           "running_max"]

CAMERA_KINDS = ("follow", "orbit", "front", "side")


@dataclass(frozen=True)
class CameraPath:
    """poses : (F, 4, 4) float64 camera-to-world; yfov : radians; znear, zfar : metres;
    target : (F, 3) the point looked at."""
    poses: np.ndarray
    yfov: float
    znear: float
    zfar: float
    target: np.ndarray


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


def _fit_distance(radius: np.ndarray, yfov: float, aspect: float) -> np.ndarray:
    half = min(yfov / 2.0, float(np.arctan(aspect * np.tan(yfov / 2.0))))
    return np.asarray(radius) / np.sin(half)


def _framing(positions: np.ndarray, sigma: float, margin_m: float, min_radius_m: float,
             ) -> tuple[np.ndarray, np.ndarray]:
    centroid = positions.mean(axis=1)
    target = gaussian_smooth(centroid, sigma)
    r = np.linalg.norm(positions - target[:, None, :], axis=-1).max(axis=1) + margin_m
    h = max(1, int(np.ceil(3.0 * sigma)))
    radius = gaussian_smooth(running_max(r, h), sigma)
    return target, np.maximum(radius, min_radius_m)


def camera_path(kind: str, positions: np.ndarray, fps: float, aspect: float,
                yfov: float = np.radians(38.0), *, sigma_s: float = 0.6,
                azimuth: float = np.radians(28.0), elevation: float = np.radians(11.0),
                orbit_period_s: float = 24.0, margin_m: float = 0.22,
                min_radius_m: float = 0.85) -> CameraPath:
    """The camera for every frame of a timeline.

    kind      : "follow" | "orbit" | "front" | "side"
    positions : (F, J, 3) world joint positions, metres
    fps       : frames per second (smoothing and orbit speed are in seconds)
    aspect    : image width / height
    yfov      : vertical field of view, radians
    follow    : fixed world azimuth (three-quarter front, from the dancer's left), the
                zero-phase target and radius above
    orbit     : the same framing, smoothed twice as much, turning once per orbit_period_s
    front/side: one fixed pose that frames every joint of every frame, from +Z / +X
    """
    if kind not in CAMERA_KINDS:
        raise ValueError(f"unknown camera {kind!r} (choose from {', '.join(CAMERA_KINDS)})")
    pos = np.asarray(positions, dtype=np.float64)
    F = pos.shape[0]
    sigma = sigma_s * fps
    if kind in ("follow", "orbit"):
        target, radius = _framing(pos, sigma if kind == "follow" else 2 * sigma,
                                  margin_m, min_radius_m)
        if kind == "follow":
            az = np.full(F, azimuth)
        else:
            az = azimuth + 2.0 * np.pi * np.arange(F) / (orbit_period_s * fps)
        el = elevation if kind == "follow" else np.radians(16.0)
    else:
        flat = pos.reshape(-1, 3)
        lo, hi = flat.min(axis=0), flat.max(axis=0)
        c = (lo + hi) / 2.0
        r = float(np.linalg.norm(flat - c, axis=-1).max()) + margin_m
        target = np.tile(c, (F, 1))
        radius = np.full(F, max(r, min_radius_m))
        az = np.full(F, 0.0 if kind == "front" else np.pi / 2.0)
        el = np.radians(6.0)
    dist = _fit_distance(radius, yfov, aspect)
    eye = target + dist[:, None] * _direction(az, el)
    eye[:, 1] = np.maximum(eye[:, 1], 0.25)
    zfar = float(dist.max() * 2.0 + 60.0)
    return CameraPath(poses=look_at(eye, target), yfov=float(yfov), znear=0.05, zfar=zfar,
                      target=target)
