"""Shared test fixtures and options."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="regenerate golden images and timelines instead of comparing")


@pytest.fixture
def update_goldens(request) -> bool:
    return bool(request.config.getoption("--update-goldens")) or os.environ.get("SEQUENCER_UPDATE_GOLDENS") == "1"
