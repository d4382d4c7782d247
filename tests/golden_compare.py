"""Golden-image comparison with documented tolerances (used by tests/test_golden.py).

Two measures, both on 8-bit sRGB RGB images of the same size:

* MAE: the mean absolute difference over all pixels and channels, in 8-bit levels.
* Hot fraction: the fraction of pixels where any channel differs by more than
  HOT_LEVEL levels.

An image passes when MAE <= max_mae and hot fraction <= max_hot. The goldens are made
on this machine kind (Mesa llvmpipe through EGL), where rendering is deterministic, so
a CPU run normally matches exactly; the slack absorbs a Mesa or driver update moving
single edge pixels. A GPU run (NVIDIA through EGL) rasterises and filters differently
at edges and in the shadow map: set SEQUENCER_GOLDEN_PROFILE=gpu to compare with the
looser GPU tolerances, which still catch a moved limb, camera or light (see the
"deliberate change" tests).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

HOT_LEVEL = 24

PROFILES = {
    # llvmpipe: deterministic on the same machine; tiny slack for driver updates
    "cpu": {"max_mae": 0.6, "max_hot": 0.002},
    # a GPU's rasteriser and shadow filtering differ at edges: looser, still catches changes
    "gpu": {"max_mae": 2.5, "max_hot": 0.015},
}


def profile() -> dict:
    return PROFILES[os.environ.get("SEQUENCER_GOLDEN_PROFILE", "cpu")]


@dataclass
class Comparison:
    mae: float
    hot: float
    ok: bool

    def describe(self, tol: dict) -> str:
        return (f"MAE {self.mae:.3f} levels (max {tol['max_mae']}), "
                f"{self.hot * 100:.3f}% pixels over {HOT_LEVEL} levels (max {tol['max_hot'] * 100:.2f}%)")


def compare(expected: np.ndarray, actual: np.ndarray, tol: dict | None = None) -> Comparison:
    tol = tol or profile()
    if expected.shape != actual.shape:
        return Comparison(float("inf"), 1.0, False)
    d = np.abs(expected.astype(np.int16) - actual.astype(np.int16))
    mae = float(d.mean())
    hot = float((d.max(axis=-1) > HOT_LEVEL).mean())
    return Comparison(mae, hot, mae <= tol["max_mae"] and hot <= tol["max_hot"])


def write_failure(folder: Path, name: str, expected: np.ndarray, actual: np.ndarray) -> Path:
    """expected, actual and an 8x amplified difference image in folder/name-*.png."""
    folder.mkdir(parents=True, exist_ok=True)
    Image.fromarray(expected).save(folder / f"{name}-expected.png")
    Image.fromarray(actual).save(folder / f"{name}-actual.png")
    if expected.shape == actual.shape:
        d = np.abs(expected.astype(np.int16) - actual.astype(np.int16)) * 8
        Image.fromarray(np.clip(d, 0, 255).astype(np.uint8)).save(folder / f"{name}-diff-x8.png")
    return folder


def load_rgb(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"))
