"""Comparing a rebuilt asset with the committed one.

The builds (clips from their keys, the default character from its profile) are
deterministic on one machine: the same inputs give the same bytes, and tests check that
by building twice. Across machines they are not bit for bit: numpy's and the meshers'
SIMD kernels round the last bit differently on different CPUs (seen: 2.5e-16 in a clip's
quaternions, 7.5e-9 m in the character's float32 vertices, between an Intel build and an
AMD rebuild). So a rebuild is compared with the committed asset exactly where the values
are discrete (topology, joints, contacts, exit frames, names) and within these
tolerances where they are floats, far below anything a frame or a linter could see.
"""
from __future__ import annotations

import numpy as np

#: float64 clip channels: quaternion components and metres
CLIP_ATOL = 1e-9
#: float32 mesh channels: metres, unit normals, skin weights
MESH_ATOL = 1e-6


def assert_same_clip(rebuilt, committed, name: str = "") -> None:
    """A rebuilt Clip against the committed one."""
    np.testing.assert_allclose(rebuilt.rotations, committed.rotations, rtol=0, atol=CLIP_ATOL,
                               err_msg=name)
    np.testing.assert_allclose(rebuilt.root_translation, committed.root_translation, rtol=0,
                               atol=CLIP_ATOL, err_msg=name)
    assert sorted(rebuilt.contacts) == sorted(committed.contacts), name
    assert tuple(rebuilt.exit_frames) == tuple(committed.exit_frames), name


def assert_same_arrays(rebuilt: dict, committed: dict, atol: float = MESH_ATOL) -> None:
    """Two mappings of arrays (an .npz's entries): same keys, shapes and dtypes; equal
    where integer, text or bool; within ``atol`` where float."""
    assert sorted(rebuilt) == sorted(committed)
    for k in committed:
        a, b = np.asarray(rebuilt[k]), np.asarray(committed[k])
        assert a.shape == b.shape and a.dtype == b.dtype, k
        if a.dtype.kind in "fc":
            np.testing.assert_allclose(a, b, rtol=0, atol=atol, err_msg=k)
        else:
            np.testing.assert_array_equal(a, b, err_msg=k)
