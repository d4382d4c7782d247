"""The stage as one vertex-coloured mesh (GL-free): the mat on a floor that reaches the fade.

    floor_mesh(cx, cz, half, spec) -> trimesh.Trimesh

Both engines build their stage from it: the pyrender scene (``render.scene``) draws it
with the lean shader, which fades the floor's alpha with distance from the stage centre
(``scene_spec.floor_fade``: compiled in as the ``FLOOR_FADE`` define) and toward the
horizon (``HORIZON_HAZE``); the Blender worker (``render.bpy_worker``) gets its vertices
and gives it a material that fades the same way. The fade is computed per pixel, not
stored in the mesh (every vertex colour is opaque): vertex alpha over quads ~20 m long
could only fade linearly, and Blender's Workbench ignores it anyway.

The pieces, highest first (the pyrender scene sorts the faces that way, see its header):
grid lines (y 0 .. 1.8 mm), the mat's top (y = 0) and sides, its border, and the floor
(a ring at y = -thickness_m, the mat's underside, from the mat's outline out to a
polygon of ``FLOOR_SIDES`` sides about the fade's end radius). Colours are stored
linear (glTF/pyrender vertex colours are linear).
"""
from __future__ import annotations

import numpy as np

from sequencer.render.scene_spec import StageSpec, floor_fade, hex_to_srgb, srgb_to_linear

__all__ = ["floor_mesh", "FLOOR_SIDES"]

FLOOR_SIDES = 96      # the floor's rim, a multiple of 8 sides: the fade has reached 0 there


def _colour(h: str) -> np.ndarray:
    lin = srgb_to_linear(hex_to_srgb(h))
    return np.append(np.round(lin * 255), 255).astype(np.uint8)


def _floor_ring(cx: float, cz: float, inner: float, radius: float, y: float, col: str):
    """The floor around the mat: flat, facing +Y, from the square of half size ``inner``
    (the mat's outline, border included) out to a polygon circumscribed about ``radius``
    (so the fade, which ends at ``radius``, reaches 0 before the rim). Nothing is drawn
    under the mat, where the floor would only be rasterised to fail the depth test.
    Each rim vertex is joined to the point of the square in the same direction; the
    sides' count is a multiple of 8, so the square's corners are among them and the
    quads tile the ring exactly."""
    import trimesh
    n = FLOOR_SIDES
    t = -2.0 * np.pi * np.arange(n) / n           # clockwise in (x, z): +Y normals
    c, s = np.cos(t), np.sin(t)
    r = radius / np.cos(np.pi / n)
    sq = inner / np.maximum(np.abs(c), np.abs(s))
    outer = np.stack([cx + r * c, np.full(n, y), cz + r * s], axis=1)
    edge = np.stack([cx + sq * c, np.full(n, y), cz + sq * s], axis=1)
    i = np.arange(n)
    j = (i + 1) % n
    faces = np.concatenate([np.stack([i, n + i, n + j], axis=1), np.stack([i, n + j, j], axis=1)])
    m = trimesh.Trimesh(vertices=np.vstack([edge, outer]), faces=faces, process=False)
    m.visual = trimesh.visual.ColorVisuals(m, vertex_colors=np.tile(_colour(col), (2 * n, 1)))
    return m


def floor_mesh(cx: float, cz: float, half: float, spec: StageSpec):
    """The stage as one vertex-coloured trimesh: the mat (a slab with its top at y = 0,
    grid lines, a border) lying on the floor (a ring out to ``scene_spec.floor_fade``'s end)."""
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
    pieces.append(_floor_ring(cx, cz, half + b, floor_fade(half, spec)[1], -spec.thickness_m,
                              spec.floor_colour))
    return trimesh.util.concatenate(pieces)
