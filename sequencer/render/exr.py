"""The EXR layout every engine writes: a multilayer file that compositors read as it is.

Channels, named as Blender's own multilayer EXR names them (``layer.pass.channel``), so
that Blender's Image node exposes Image, Alpha, Depth and the Cryptomatte layers, and
Nuke's Read node shows the same layers:

    ViewLayer.Combined.R/G/B/A   half   premultiplied scene-linear Rec.709 (no clamp)
    ViewLayer.Depth.Z            float  metres along the view axis; 1e10 where empty
    ViewLayer.CryptoObject00.R/G/B/A, ...01...  float  Cryptomatte, ranked (id, coverage)
                                        pairs: R/B are IDs, G/A their coverage; rank 0
                                        is in 00.R/G, rank 1 in 00.B/A, rank 2 in 01.R/G

Cryptomatte follows the open specification (Psyop, "Cryptomatte: ID mattes with
coverage", v1.2): one matte per body part (the character's joint names) and one named
``stage`` for the stage (the mat and the floor around it: its coverage is the floor's
alpha, fading to 0 toward the horizon); an ID is the name's MurmurHash3_x86_32 (seed 0, UTF-8), read as
a float32 with its exponent kept away from 0 and 255; the header carries, under the key
made of the first seven hex digits of the hash of the layer name
(``ViewLayer.CryptoObject`` -> ``542cafa``):

    cryptomatte/542cafa/name        "ViewLayer.CryptoObject"
    cryptomatte/542cafa/hash        "MurmurHash3_32"
    cryptomatte/542cafa/conversion  "uint32_to_float32"
    cryptomatte/542cafa/manifest    {"head": "3f1a....", ...}  (name -> ID bits, hex)

Camera and time (OpenEXR standard attributes, ``ImfStandardAttributes.h``):
``worldToCamera`` and ``worldToNDC`` (M44f, Imath's row-vector convention: a world point
``[x, y, z, 1] @ M``, then divided by w; camera space is RenderMan's, +z forward, x right,
y up; NDC (0, 0) is the display window's top-left corner, (1, 1) its bottom-right),
``framesPerSecond`` (the exact rational, 30000/1001 for 29.97), ``chromaticities``
(Rec.709 / sRGB primaries, D65 white), and ``frame`` (int), ``cameraFovVertical`` and
``cameraFovHorizontal`` (degrees), ``cameraNear``/``cameraFar`` (metres).

MurmurHash3 comes from ``mmh3`` (the hash every Cryptomatte implementation uses); the
rest is numpy. GL-free.
"""
from __future__ import annotations

import json
import math
import struct
from typing import Mapping

import numpy as np

__all__ = ["LAYER", "CRYPTO_TYPE", "CRYPTO_LAYER", "Z_EMPTY", "REC709_CHROMATICITIES",
           "crypto_hash", "crypto_id", "crypto_key", "crypto_manifest", "crypto_channels",
           "crypto_header", "camera_header", "exr_channels", "ranked_ids"]

LAYER = "ViewLayer"
CRYPTO_TYPE = "CryptoObject"
CRYPTO_LAYER = f"{LAYER}.{CRYPTO_TYPE}"
Z_EMPTY = 1e10            # Blender's "no surface"
CRYPTO_LEVELS = 2         # ranks written: one channel set (two ranks) per pair of levels
REC709_CHROMATICITIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


def crypto_hash(name: str) -> int:
    """The 32-bit ID of a name: MurmurHash3_x86_32, seed 0, with the float32 exponent
    moved off 0 and 255 (so the float is neither denormal, inf nor NaN), per the spec."""
    import mmh3
    h = mmh3.hash(name, seed=0, signed=False)
    exp = (h >> 23) & 0xFF
    if exp in (0, 255):
        h ^= 1 << 23
    return h


def crypto_id(name: str) -> float:
    """The float32 ID of a name (crypto_hash's bits)."""
    return struct.unpack("<f", struct.pack("<I", crypto_hash(name)))[0]


def crypto_key(layer_name: str = CRYPTO_LAYER) -> str:
    """The header key of a Cryptomatte layer: the first 7 hex digits of its name's hash."""
    import mmh3
    return f"{mmh3.hash(layer_name, seed=0, signed=False):08x}"[:7]


def crypto_manifest(names) -> dict[str, str]:
    """{name: ID bits as 8 hex digits}."""
    return {n: f"{crypto_hash(n):08x}" for n in sorted(set(names))}


def crypto_header(names, layer_name: str = CRYPTO_LAYER) -> dict[str, str]:
    k = f"cryptomatte/{crypto_key(layer_name)}/"
    return {k + "name": layer_name, k + "hash": "MurmurHash3_32",
            k + "conversion": "uint32_to_float32",
            k + "manifest": json.dumps(crypto_manifest(names), sort_keys=True,
                                       separators=(",", ":"))}


def ranked_ids(ids: np.ndarray, alpha: np.ndarray, names: Mapping[int, str]):
    """Rank 0 of each pixel from an ID image and the beauty's antialiased alpha.

    ids   : (H, W) integer codes (``names`` maps them; codes missing from ``names``, and
            code 0, are 'nothing'): an unmixed ID pass, whose multisampled edge pixels
            (two parts mixed) read 0 and are given their nearest part
    alpha : (H, W) coverage of everything drawn (the beauty's alpha, 0..1)
    -> (H, W) float32 IDs and (H, W) float32 coverage (0 where nothing is drawn)."""
    from scipy.ndimage import distance_transform_edt
    ids = np.asarray(ids)
    alpha = np.clip(np.asarray(alpha, dtype=np.float32), 0.0, 1.0)
    known = np.isin(ids, [k for k in names if k != 0])
    if known.any() and not known.all():
        # every pixel takes the nearest pixel that has an ID (edges, mixed samples)
        _, (iy, ix) = distance_transform_edt(~known, return_indices=True)
        ids = ids[iy, ix]
    lut = {int(k): crypto_id(v) for k, v in names.items() if k != 0}
    out = np.zeros(ids.shape, dtype=np.float32)
    for k, f in lut.items():
        out[ids == k] = f
    cov = np.where((alpha > 0) & (out != 0), alpha, 0.0).astype(np.float32)
    return np.where(cov > 0, out, 0.0).astype(np.float32), cov


def crypto_channels(rank_ids, rank_cov, levels: int = CRYPTO_LEVELS,
                    layer_name: str = CRYPTO_LAYER) -> dict[str, np.ndarray]:
    """Channels ``<layer>00.R/G/B/A``... from ranks: rank_ids, rank_cov are lists of
    (H, W) arrays, highest coverage first (missing ranks are zeros)."""
    shape = np.asarray(rank_ids[0]).shape
    zero = np.zeros(shape, dtype=np.float32)
    out = {}
    for level in range(0, levels, 2):
        pair = []
        for r in (level, level + 1):
            pair += [np.asarray(rank_ids[r], np.float32) if r < len(rank_ids) else zero,
                     np.asarray(rank_cov[r], np.float32) if r < len(rank_cov) else zero]
        for c, a in zip("RGBA", pair):
            out[f"{layer_name}{level // 2:02d}.{c}"] = np.ascontiguousarray(a)
    return out


def camera_header(camera_pose: np.ndarray, yfov: float, size: tuple[int, int], znear: float,
                  zfar: float, frame: int, fps) -> dict:
    """The camera and time attributes of one frame.

    camera_pose : (4, 4) camera-to-world, OpenGL convention (looks down -Z, Y up), as
                  sequencer.render.camera gives it; yfov radians; size (width, height)."""
    from fractions import Fraction
    from sequencer.core.rate import fps_parts
    w, h = size
    aspect = w / h
    pose = np.asarray(camera_pose, dtype=np.float64)
    view = np.linalg.inv(pose)                            # world -> GL camera (column vectors)
    flip = np.diag([1.0, 1.0, -1.0, 1.0])                 # GL camera -> RenderMan (+z forward)
    w2c = flip @ view
    t = 1.0 / math.tan(yfov / 2.0)
    # RenderMan camera -> NDC (column vectors, before the divide by w = z):
    # x_ndc = (x * t / aspect / z + 1) / 2, y_ndc = (1 - y * t / z) / 2
    c2n = np.array([[0.5 * t / aspect, 0.0, 0.5, 0.0],
                    [0.0, -0.5 * t, 0.5, 0.0],
                    [0.0, 0.0, 1.0, 0.0],
                    [0.0, 0.0, 1.0, 0.0]])
    w2n = c2n @ w2c
    num, den = fps_parts(fps)
    xfov = 2.0 * math.atan(math.tan(yfov / 2.0) * aspect)
    return {
        "worldToCamera": np.ascontiguousarray(w2c.T, dtype=np.float32),   # row-vector form
        "worldToNDC": np.ascontiguousarray(w2n.T, dtype=np.float32),
        "cameraFovVertical": float(math.degrees(yfov)),
        "cameraFovHorizontal": float(math.degrees(xfov)),
        "cameraNear": float(znear), "cameraFar": float(zfar),
        "frame": int(frame), "framesPerSecond": Fraction(num, den),
        "chromaticities": REC709_CHROMATICITIES,
    }


def exr_channels(rgba: np.ndarray, depth: np.ndarray, crypto: dict | None = None) -> dict:
    """The channel dict of one frame: rgba (H, W, 4) premultiplied linear float, depth
    (H, W) metres (<= 0 or non-finite: empty), crypto from crypto_channels (or None)."""
    rgba = np.asarray(rgba)
    ch = {f"{LAYER}.Combined.{c}": np.ascontiguousarray(rgba[..., i], dtype=np.float16)
          for i, c in enumerate("RGBA")}
    z = np.asarray(depth, dtype=np.float32)
    ch[f"{LAYER}.Depth.Z"] = np.ascontiguousarray(
        np.where(np.isfinite(z) & (z > 0) & (z < 1e9), z, Z_EMPTY), dtype=np.float32)
    if crypto:
        ch.update(crypto)
    return ch


def frame_exr(rgba: np.ndarray, depth: np.ndarray, *, ids: np.ndarray | None = None,
              id_names: Mapping[int, str] | None = None, crypto: dict | None = None,
              names=None, camera: dict | None = None) -> tuple[dict, dict]:
    """(header, channels) of one frame in this layout.

    rgba     : (H, W, 4) premultiplied scene-linear float
    depth    : (H, W) metres along the view axis (<= 0: empty)
    ids, id_names : an ID pass and its names (code 0 is nothing): Cryptomatte rank 0 from
               it with the alpha as coverage (ranked_ids); or
    crypto, names : Cryptomatte channels made already (a Blender render's own) and the
               names of its manifest
    camera   : camera_header's attributes (None: no camera metadata)"""
    import OpenEXR
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
              "chromaticities": REC709_CHROMATICITIES}
    if camera:
        header.update(camera)
    if ids is not None and id_names:
        r0, c0 = ranked_ids(ids, np.asarray(rgba)[..., 3], id_names)
        crypto = crypto_channels([r0], [c0])
        names = [v for k, v in id_names.items() if k != 0]
    if crypto:
        header.update(crypto_header(names or ()))
    return header, exr_channels(rgba, depth, crypto)


def write_frame(path, header: dict, channels: dict) -> None:
    import OpenEXR
    with OpenEXR.File(header, channels) as f:
        f.write(str(path))


class FrameIds:
    """The ID pass and camera attributes of a timeline's frames, from the pyrender scene
    of the same camera path and character, for an engine that has no per-part ID of its
    own (Blender: its Cryptomatte would name objects and materials, not body parts). The
    coverage still comes from that engine's own antialiased alpha (``ranked_ids``); an
    edge pixel the two renderers disagree on takes the nearest part. Needs a GL context
    (EGL), as pyrender does."""

    def __init__(self, timeline, options):
        from dataclasses import replace
        from sequencer.render.loop import TimelineFrames
        self.frames = TimelineFrames(timeline, replace(options, format="png", msaa=0, hud=False,
                                                       still=None, progress=False))
        self.names = self.frames.id_names()

    def __call__(self, k: int):
        """(ids (H, W), id_names, camera_header) of timeline frame k."""
        _, payload = next(iter(self.frames.render([k], ids=True)))
        return payload["ids"], self.names, self.frames.exr_camera(k)

    def close(self) -> None:
        self.frames.close()
