"""The render loop's speed-ups keep their pixels: each fast path is compared with the
plain formula it replaces (the speeds themselves are measured in bench/, not here)."""
from __future__ import annotations

import numpy as np
import pytest


def _reference_over(rgba: np.ndarray, bg: np.ndarray) -> np.ndarray:
    """Premultiplied over, the plain way: rgb + round(bg (255 - a) / 255), clipped."""
    a = rgba[..., 3:4].astype(np.int64)
    v = rgba[..., :3].astype(np.int64) + (bg.astype(np.int64) * (255 - a) + 127) // 255
    return np.minimum(v, 255).astype(np.uint8)


@pytest.mark.parametrize("case", ["mixed", "opaque", "clear", "one_row", "binary", "binary_flipped",
                                  "empty_with_colour"])
def test_composite_over_matches_the_plain_formula(case):
    from sequencer.render.scene import background_gradient, composite_over
    rng = np.random.default_rng(7)
    h, w = 90, 160
    rgba = rng.integers(0, 256, (h, w, 4)).astype(np.uint8)
    rgba[..., :3] = np.minimum(rgba[..., :3], rgba[..., 3:4])    # premultiplied
    rgba[60:, :, 3] = 255                                        # the mat's rows
    rgba[:5, :, 3] = 0
    rgba[3, 7] = (255, 255, 255, 254)                            # rounds past 255: clipped
    if case == "opaque":
        rgba[..., 3] = 255
    elif case == "clear":
        rgba[...] = 0
    elif case == "one_row":
        rgba[..., 3] = 255
        rgba[40, 10:20, 3] = 3
    elif case.startswith("binary") or case == "empty_with_colour":
        # a render without MSAA: every pixel empty (all zero) or opaque (the word path)
        empty = rng.random((h, w)) < 0.5
        rgba[..., 3] = 255
        rgba[empty] = 0
        if case == "binary_flipped":
            rgba = rgba[::-1]                                    # as the read-back gives it
        if case == "empty_with_colour":
            rgba[0, 0] = (9, 0, 0, 0)                            # not premultiplied: planes
    bg = background_gradient(w, h)
    noisy = bg + rng.integers(0, 2, bg.shape).astype(np.uint16)  # any background, not rows
    for b in (bg, noisy, noisy):                                 # the second noisy: cached
        got = composite_over(rgba, b)
        assert got.dtype == np.uint8 and got.shape == (h, w, 3) and got.flags.c_contiguous
        np.testing.assert_array_equal(got, _reference_over(rgba, b))
