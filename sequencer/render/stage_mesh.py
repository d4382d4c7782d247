"""The stage as one vertex-coloured mesh (GL-free): the mat on a floor that reaches the fade.

    floor_mesh(cx, cz, half, spec) -> trimesh.Trimesh

Both engines build their stage from it: the pyrender scene (``render.scene``) draws it
with the lean shader, which fades the floor's alpha with distance from the stage centre
(``scene_spec.floor_fade``: compiled in as the ``FLOOR_FADE`` define); the Blender
worker (``render.bpy_worker``) gets its vertices and gives it a material that fades the
same way. The mesh itself has no alpha: every vertex colour is opaque, so the two
engines share one description of where the floor ends.

The pieces, highest first (the pyrender scene sorts the faces that way, see its header):
grid lines (y 0 .. 1.8 mm), the mat's top (y = 0) and sides, its border, and the floor
(a disc of ``FLOOR_SIDES`` sides at y = -thickness_m, the mat's underside, out to the
fade's end radius). Colours are stored linear (glTF/pyrender vertex colours are linear).
"""
from __future__ import annotations

import numpy as np

from sequencer.render.scene_spec import StageSpec, floor_fade, hex_to_srgb, srgb_to_linear

__all__ = ["floor_mesh", "FLOOR_SIDES"]

FLOOR_SIDES = 96      # the floor disc's sides: its rim is where the fade has reached 0


def _colour(h: str) -> np.ndarray:
    lin = srgb_to_linear(hex_to_srgb(h))
    return np.append(np.round(lin * 255), 255).astype(np.uint8)


def _disc(cx: float, cz: float, radius: float, y: float, col: str):
    """A flat disc facing +Y (a triangle fan), circumscribed about ``radius`` so that the
    fade (which ends at ``radius``) reaches 0 before the rim, even between its corners."""
    import trimesh
    n = FLOOR_SIDES
    r = radius / np.cos(np.pi / n)
    t = -2.0 * np.pi * np.arange(n) / n           # clockwise in (x, z): +Y normals
    rim = np.stack([cx + r * np.cos(t), np.full(n, y), cz + r * np.sin(t)], axis=1)
    verts = np.vstack([[cx, y, cz], rim])
    faces = np.stack([np.zeros(n, np.int64), 1 + np.arange(n), 1 + (np.arange(n) + 1) % n], axis=1)
    m = trimesh.Trimesh(vertices=verts, faces=faces, process=False)
    m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=np.tile(_colour(col), (n + 1, 1)))
    return m


def floor_mesh(cx: float, cz: float, half: float, spec: StageSpec):
    """The stage as one vertex-coloured trimesh: the mat (a slab with its top at y = 0,
    grid lines, a border) lying on the floor disc (``scene_spec.floor_fade``'s end)."""
    import trimesh

    pieces = []

    def box(x0, x1, z0, z1, y0, y1, col):
        m = trimesh.creation.box(extents=[x1 - x0, y1 - y0, z1 - z0])
        m.apply_translation([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
        m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=np.tile(_colour(col), (8, 1)))
        pieces.append(m)

    b = spec.border_m
    box(cx - half - b, cx + half + b, cz - half - b, cz + half + b, -spec.thickness_m, -0.0005,
        spec.edge_colour)
    box(cx - half, cx + half, cz - half, cz + half, -spec.thickness_m, 0.0, spec.mat_colour)
    step = spec.grid_step_m
    n = int(round(half / step))
    lift = 0.0012
    for i in range(-n, n + 1):
        major = (i % spec.major_every) == 0
        w = (spec.major_line_width_m if major else spec.line_width_m) / 2
        col = spec.major_line_colour if major else spec.line_colour
        x = cx + i * step
        z = cz + i * step
        box(x - w, x + w, cz - half, cz + half, 0.0, lift, col)
        box(cx - half, cx + half, z - w, z + w, 0.0, lift * 1.5, col)
    pieces.append(_disc(cx, cz, floor_fade(half, spec)[1], -spec.thickness_m, spec.floor_colour))
    return trimesh.util.concatenate(pieces)
