"""Test helpers: paths to the read-only reference data in ../shared."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"


def shared_file(relative: str) -> Path:
    """A path under ../shared, skipping the test with a clear reason when absent."""
    path = SHARED / relative
    if not path.exists():
        pytest.skip(f"shared reference data {path} is absent")
    return path
