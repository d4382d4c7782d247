"""What is on screen, as plain GL-free data: the dancer's parts, the stage, the lights.

The pyrender renderer (sequencer.render.scene) and a future bpy renderer both build
their scene from this module, so the two show the same dancer on the same stage.

The character is **rigid parts**, not a skinned mesh. Each part rides one joint of the
generic skeleton: its vertices are stored in that joint's local frame, and a frame's
pose is one 4x4 matrix per joint (``scene.set_pose``), so nothing is uploaded to the GPU
after the first frame. pyrender has no GPU skinning; numpy skinning would re-upload
~25k vertices a frame, which costs more on llvmpipe than the whole shading pass, and
the stylised "mannequin in clothes" look reads well in motion. Cracks at bent knees
and elbows are avoided by construction: a limb is a tapered capsule, the convex hull of
two spheres centred on its two joints, and the next limb starts with a sphere of the
same radius on the same joint, so the joint is always a full sphere.

Points are given as (anchor joint, offset in metres) in the skeleton's rest pose
(T-pose facing +Z, Y-up, the dancer's left is +X; every rest rotation is the identity,
so rest-local and world axes agree). Colours are sRGB hex, as people write them;
``srgb_to_linear`` converts them for the renderer.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Part", "CHARACTER_PARTS", "PALETTE", "Light", "StageSpec", "STAGE",
           "srgb_to_linear", "hex_to_srgb", "resolve_point", "character_joints",
           "stage_bounds"]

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


@dataclass(frozen=True)
class Part:
    """One rigid piece of the dancer.

    name   : unique part name (also the glTF mesh name and the ID-channel label)
    joint  : skeleton joint that carries the part
    shape  : "capsule"   tapered capsule from ``a`` to ``b``, radii (r_a, r_b) metres
             "ellipsoid" centred on ``a``, semi-axes ``radii`` (x, y, z) metres in the
                         rest frame
             "sphere"    centred on ``a``, radius ``radii[0]``
    a, b   : (anchor joint name, (dx, dy, dz) metres) points in the rest pose
    colour : key into PALETTE
    """
    name: str
    joint: str
    shape: str
    a: tuple
    radii: tuple
    colour: str
    b: tuple | None = None


def _p(joint: str, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> tuple:
    return (joint, (dx, dy, dz))


def _limb(side: str) -> list[Part]:
    s = 1.0 if side == "l" else -1.0
    j = lambda n: f"{n}_{side}"  # noqa: E731
    return [
        # legs: trousers over a full sphere at the knee; knee pads, as breakers wear
        Part(j("thigh"), j("pelvis"), "capsule", _p(j("pelvis")), (0.082, 0.058), "trousers",
             _p(j("knee"))),
        Part(j("shin"), j("knee"), "capsule", _p(j("knee")), (0.058, 0.047), "trousers",
             _p(j("ankle"), dy=0.03)),
        Part(j("kneepad"), j("knee"), "ellipsoid", _p(j("knee"), dz=0.018), (0.058, 0.07, 0.052),
             "pads"),
        # sneakers: a heel-to-ball body on the ankle, a toe cap on the foot joint
        Part(j("shoe"), j("ankle"), "ellipsoid", _p(j("ankle"), dy=-0.012, dz=0.035),
             (0.052, 0.05, 0.115), "shoes"),
        Part(j("sole"), j("ankle"), "ellipsoid", _p(j("ankle"), dy=-0.042, dz=0.04),
             (0.054, 0.02, 0.12), "soles"),
        Part(j("toecap"), j("foot"), "ellipsoid", _p(j("foot"), dy=0.01, dz=0.03),
             (0.048, 0.032, 0.06), "shoes"),
        # arms: a sleeve on the upper arm, bare forearm, a hand in two pieces
        Part(j("collar"), j("clavicle"), "capsule", _p(j("clavicle")), (0.06, 0.06), "top",
             _p(j("shoulder"))),
        Part(j("upperarm"), j("shoulder"), "capsule", _p(j("shoulder")), (0.06, 0.045),
             "top", _p(j("elbow"))),
        Part(j("forearm"), j("elbow"), "capsule", _p(j("elbow")), (0.043, 0.032), "skin",
             _p(j("wrist"))),
        Part(j("hand"), j("wrist"), "ellipsoid", _p(j("wrist"), dx=s * 0.05), (0.06, 0.024, 0.045),
             "skin"),
        Part(j("fingers"), j("palm"), "ellipsoid", _p(j("palm"), dx=s * 0.04), (0.055, 0.018, 0.042),
             "skin"),
    ]


CHARACTER_PARTS: tuple[Part, ...] = tuple([
    # torso: stacked ellipsoids, one per spine joint, hips to shoulders
    Part("hips", "spine_1_base", "ellipsoid", _p("spine_1_base", dy=-0.03), (0.165, 0.115, 0.115),
         "trousers"),
    Part("belly", "spine_2", "ellipsoid", _p("spine_2", dy=0.04), (0.148, 0.12, 0.105), "top"),
    Part("waist", "spine_3", "ellipsoid", _p("spine_3", dy=0.04), (0.16, 0.12, 0.11), "top"),
    Part("chest", "spine_4", "ellipsoid", _p("spine_4", dy=0.03, dz=0.01), (0.185, 0.13, 0.12),
         "top"),
    Part("shoulders", "spine_5", "ellipsoid", _p("spine_5", dy=0.0), (0.19, 0.075, 0.105),
         "top"),
    Part("neck", "neck", "capsule", _p("neck", dy=-0.04), (0.05, 0.048), "skin", _p("head")),
    # head: a skull, a nose that shows which way the face points, a beanie
    Part("head", "head", "ellipsoid", _p("head", dy=0.055, dz=0.01), (0.082, 0.105, 0.097), "skin"),
    Part("nose", "head", "ellipsoid", _p("head", dy=0.045, dz=0.1), (0.016, 0.024, 0.02), "skin"),
    Part("beanie", "head", "ellipsoid", _p("head", dy=0.09, dz=-0.008), (0.089, 0.085, 0.099),
         "beanie"),
] + _limb("l") + _limb("r"))


def character_joints(parts=CHARACTER_PARTS) -> list[str]:
    """Joint names that carry at least one part, in first-use order."""
    out: list[str] = []
    for p in parts:
        if p.joint not in out:
            out.append(p.joint)
    return out


def resolve_point(point: tuple, rest_positions: dict) -> np.ndarray:
    """(anchor joint, offset) -> (3,) rest-pose position in metres."""
    joint, off = point
    return np.asarray(rest_positions[joint], dtype=np.float64) + np.asarray(off, dtype=np.float64)


def hex_to_srgb(h: str) -> np.ndarray:
    """'#rrggbb' -> (3,) float sRGB in [0, 1]."""
    h = h.lstrip("#")
    return np.array([int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4)])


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
    """A square dance mat with grid lines, lit by a key (with shadows), a fill and a rim.

    The mat covers the dancer's travel plus ``margin_m`` on each side, at least
    ``min_half_size_m`` from its centre, snapped outwards to the grid. Beyond it is the
    background: a vertical gradient from ``bg_top`` to ``bg_bottom`` (sRGB hex).
    Grid lines every ``grid_step_m``; every ``major_every``-th line is a major line.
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
    bg_top: str = "#1b2130"
    bg_bottom: str = "#4a5366"
    ambient: str = "#3a3f4a"   # ambient light colour (sRGB), already scaled
    lights: tuple = field(default_factory=lambda: (
        Light("key", "directional", _unit(-0.45, -1.0, -0.55), "#fff4e6", 3.2, shadows=True),
        Light("fill", "point", _unit(0.7, -0.45, -0.35), "#d6e2ff", 1.1),
        Light("rim", "point", _unit(0.2, -0.5, 1.0), "#ffffff", 1.3),
    ))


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
