"""Shared test fixtures and options."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

# librosa's kernels are numba functions cached beside librosa's sources. Two pytest-xdist
# workers filling an empty cache at once can pair a guvectorize wrapper's file from one
# process with the kernel's file from the other (numba/numba#10128, open), and every later
# process that loads the pair segfaults: on a fresh clone CI crashed in test_music's beat
# tracker nine times over (each restarted worker loaded the same bad pair). Each worker
# therefore gets its own cache folder (set before anything imports numba; a test's
# `sequence` subprocess inherits it and runs while its worker waits); a NUMBA_CACHE_DIR
# the user set is kept.
# (the controller's choice reaches the workers through the environment: each replaces it)
_NUMBA_PREFIX = os.path.join(tempfile.gettempdir(), f"sequencer-numba-{os.getuid()}-")
if os.environ.get("NUMBA_CACHE_DIR", _NUMBA_PREFIX).startswith(_NUMBA_PREFIX):
    os.environ["NUMBA_CACHE_DIR"] = _NUMBA_PREFIX + os.environ.get("PYTEST_XDIST_WORKER", "main")

# CI (CI=true) runs every hypothesis test on a fixed, derandomised set of examples so a
# green main stays green; a developer's run keeps random examples, which find new cases
# (a NUL byte in a track name was found that way), and `make fuzz` runs the long search.
from hypothesis import settings as _hyp_settings  # noqa: E402

_hyp_settings.register_profile("ci", derandomize=True)
if os.environ.get("CI") == "true":
    _hyp_settings.load_profile("ci")


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="regenerate golden images and timelines instead of comparing")


@pytest.fixture
def update_goldens(request) -> bool:
    return bool(request.config.getoption("--update-goldens")) or os.environ.get("SEQUENCER_UPDATE_GOLDENS") == "1"


@pytest.fixture(autouse=True)
def _interrupt_state():
    """Each test starts with no pending interrupt and pytest's own signal handlers: a test
    that runs `sequence` in this process installs sequencer.core.interrupt's handler, and a
    test that interrupts a render (``_thread.interrupt_main``) leaves its flag set, which
    would make the next in-process render raise KeyboardInterrupt and end the session."""
    import signal
    from sequencer.core import interrupt
    old = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM))
    yield
    interrupt.requested.clear()
    signal.signal(signal.SIGINT, old[0])
    signal.signal(signal.SIGTERM, old[1])


# The built-in skeleton and library, for the move tests (test_vocab_*, test_helicopter):
# a test module that needs another skeleton or library defines its own fixture of that name.
@pytest.fixture(scope="module")
def sk():
    from sequencer.core.skeleton import load_skeleton
    return load_skeleton()


@pytest.fixture(scope="module")
def library():
    from sequencer.library.manifest import DEFAULT_LIBRARY_PATH, load_library
    return load_library(DEFAULT_LIBRARY_PATH)


# `make test` runs the suite on two pytest-xdist workers with --dist loadgroup (Makefile).
# Each test file is one group, so a file's module fixtures (a Dask cluster, reference
# renders, a linted library) are set up once, on one worker, as in a one-process run; the
# two files that read the showreel's resolve (tests/score_cache.py, ~40 s) share a group,
# so it is resolved once. Without xdist (a single file, `pytest -q` alone) nothing changes.
_SHARED_GROUPS = {"test_showreel.py": "showreel", "test_scores_quality.py": "showreel"}


def pytest_collection_modifyitems(config, items):
    if config.getoption("dist", default="no") != "loadgroup":
        return
    for item in items:
        name = item.path.name
        item.add_marker(pytest.mark.xdist_group(_SHARED_GROUPS.get(name, name)))
