"""Shared test fixtures.

Real public data lives outside the repository, in ``../shared/data`` beside
the checkout (or where ``VIKPATH_SHARED_DATA`` points); tests that need it
skip with a reason when it is absent.
"""

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("VIKPATH_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The folder of real public data, or skip the test."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"public data not found at {SHARED_DATA} (set VIKPATH_SHARED_DATA)")
    return SHARED_DATA
