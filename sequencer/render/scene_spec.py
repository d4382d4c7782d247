"""What is on screen, as plain GL-free data: the costume palette, the stage, the lights.

The pyrender renderer (sequencer.render.scene) and the bpy renderer both build their
scene from this module, so the two show the same dancer on the same stage. The dancer
itself is the skinned character (assets/character/default.npz, built from
assets/character/body.toml by ``sequencer.character.build``); ``PALETTE`` is its
costume's colours, which the title cards reuse.

Colours are sRGB hex, as people write them; ``srgb_to_linear`` converts them for the
renderer.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["PALETTE", "Light", "StageSpec", "STAGE", "srgb_to_linear", "hex_to_srgb",
           "stage_bounds", "floor_fade", "mat_corner_radius"]

# sRGB hex colours of the costume: a red top, navy trousers, white sneakers, a beanie.
PALETTE: dict[str, str] = {
    "top": "#d0402c",
    "top_dark": "#a8301f",
    "trousers": "#283654",
    "skin": "#c98d68",
    "shoes": "#eeeeea",
    "soles": "#3a3a3a",
    "beanie": "#1d1f24",
    "pads": "#15171a",
}


def hex_to_srgb(h: str) -> np.ndarray:
    """'#rrggbb' -> (3,) float sRGB in [0, 1]."""
    if not _is_hex(h):
        raise ValueError(f"colour {h!r} is not '#rrggbb'")
    h = h.lstrip("#")
    return np.array([int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4)])


def _is_hex(h) -> bool:
    return (isinstance(h, str) and len(h) == 7 and h[0] == "#"
            and all(c in "0123456789abcdefABCDEF" for c in h[1:]))


def srgb_to_linear(c) -> np.ndarray:
    """The sRGB electro-optical transfer function (IEC 61966-2-1), elementwise."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# ---------------------------------------------------------------------------- stage

@dataclass(frozen=True)
class Light:
    """A light.

    kind       : "directional" (at infinity) or "point" (at ``distance_m`` from the stage
                 centre, 1 m above the floor, opposite to ``direction``)
    direction  : (3,) unit vector the light travels along (from it to the scene)
    colour     : sRGB hex
    intensity  : illuminance at the stage centre, pyrender's lux-like units (a point
                 light's own intensity is this times distance_m squared)
    shadows    : casts shadows (the key light only: one shadow map per frame)
    """
    name: str
    kind: str
    direction: tuple
    colour: str
    intensity: float
    shadows: bool = False
    distance_m: float = 12.0


def _unit(*v) -> tuple:
    a = np.asarray(v, dtype=np.float64)
    return tuple((a / np.linalg.norm(a)).tolist())


@dataclass(frozen=True)
class StageSpec:
    """A square dance mat with grid lines on a studio floor that fades into the backdrop,
    lit by a key (with shadows), a fill and a rim.

    The mat covers the dancer's travel plus ``margin_m`` on each side, at least
    ``min_half_size_m`` from its centre, snapped outwards to the grid; it is a slab
    ``thickness_m`` thick lying on the floor. Grid lines every ``grid_step_m``; every
    ``major_every``-th line is a major line.

    The floor (``floor_colour``) lies around the mat, as far as the fade reaches: its
    coverage (alpha) is 1 out to ``fade_start_m`` beyond the mat's corners and falls
    (smoothstep in 1 / distance from the stage centre) to 0 at ``fade_end_m`` beyond
    them (``floor_fade``), and it is also hazed out toward the horizon: the stage's
    coverage falls to 0 as the view's angle below the horizon goes from
    ``horizon_haze_deg`` to 0 (so a low camera, which sees the whole fade in a few rows,
    still gets a soft horizon). Behind everything is the backdrop, a vertical gradient from
    ``bg_top`` to ``bg_bottom`` (sRGB hex), composited under the frame, so the floor
    melts into it and the only line left is a soft horizon (a studio's cyclorama); no
    camera sees an edge of the mat against the void.

    Every field is checked when a spec is made (ValueError naming the field).
    """
    mat_colour: str = "#8d8f93"
    line_colour: str = "#a9abb0"
    major_line_colour: str = "#c9cbd0"
    edge_colour: str = "#2b2d31"
    grid_step_m: float = 0.5
    major_every: int = 2
    line_width_m: float = 0.016
    major_line_width_m: float = 0.026
    border_m: float = 0.15
    thickness_m: float = 0.04
    margin_m: float = 2.5
    min_half_size_m: float = 3.0
    floor_colour: str = "#555a66"
    fade_start_m: float = 1.5
    fade_end_m: float = 22.0
    horizon_haze_deg: float = 2.0
    bg_top: str = "#1b2130"
    bg_bottom: str = "#4a5366"
    ambient: str = "#3a3f4a"   # ambient light colour (sRGB), already scaled
    lights: tuple = field(default_factory=lambda: (
        Light("key", "directional", _unit(-0.45, -1.0, -0.55), "#fff4e6", 3.2, shadows=True),
        Light("fill", "point", _unit(0.7, -0.45, -0.35), "#d6e2ff", 1.1),
        Light("rim", "point", _unit(0.2, -0.5, 1.0), "#ffffff", 1.3),
    ))

    def __post_init__(self) -> None:
        for name in ("mat_colour", "line_colour", "major_line_colour", "edge_colour",
                     "floor_colour", "bg_top", "bg_bottom", "ambient"):
            if not _is_hex(getattr(self, name)):
                raise ValueError(f"StageSpec.{name}: {getattr(self, name)!r} is not '#rrggbb'")
        for name in ("grid_step_m", "line_width_m", "major_line_width_m", "thickness_m",
                     "min_half_size_m", "fade_end_m", "horizon_haze_deg"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"StageSpec.{name}: {v!r} must be a number above 0")
        for name in ("border_m", "margin_m", "fade_start_m"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"StageSpec.{name}: {v!r} must be a number, 0 or more")
        if not self.fade_start_m < self.fade_end_m:
            raise ValueError(f"StageSpec.fade_end_m ({self.fade_end_m}) must be beyond "
                             f"fade_start_m ({self.fade_start_m})")
        if not (isinstance(self.major_every, int) and self.major_every >= 1):
            raise ValueError(f"StageSpec.major_every: {self.major_every!r} must be a whole number >= 1")
        for light in self.lights:
            if not isinstance(light, Light) or light.kind not in ("directional", "point") \
                    or not _is_hex(light.colour):
                raise ValueError(f"StageSpec.lights: {light!r} is not a directional or point "
                                 f"Light with a '#rrggbb' colour")


STAGE = StageSpec()


def stage_bounds(root_xz: np.ndarray, spec: StageSpec = STAGE) -> tuple[float, float, float]:
    """Centre and half size of the square mat for a path.

    root_xz : (F, 2) floor positions (x, z) metres the dancer visits (joints or root)
    returns : (centre_x, centre_z, half_size) metres, snapped to the grid
    """
    p = np.asarray(root_xz, dtype=np.float64).reshape(-1, 2)
    if p.size == 0:
        p = np.zeros((1, 2))
    lo, hi = p.min(axis=0), p.max(axis=0)
    step = spec.grid_step_m
    centre = np.round((lo + hi) / 2 / step) * step
    half = max(float(np.max(np.maximum(hi - centre, centre - lo))) + spec.margin_m,
               spec.min_half_size_m)
    half = float(np.ceil(half / step) * step)
    return float(centre[0]), float(centre[1]), half


def floor_fade(half: float, spec: StageSpec = STAGE) -> tuple[float, float]:
    """(start, end) radii, metres from the stage centre, of the floor's fade for a mat of
    half size ``half``: alpha 1 inside start, 0 at end (and the floor's mesh ends there).
    Both are measured from the mat's corners (border included), so the mat and the
    dancer on it are never faded."""
    corner = mat_corner_radius(half, spec)
    return corner + spec.fade_start_m, corner + spec.fade_end_m


def mat_corner_radius(half: float, spec: StageSpec = STAGE) -> float:
    """How far the mat (border included) reaches from the stage centre, metres: beyond
    it lies only the floor."""
    return (float(half) + spec.border_m) * float(np.sqrt(2.0))
