"""Shared fixtures."""

import os
from pathlib import Path

import pytest

# Where the 109 dev ProcTHOR houses may be: $VORONAV_DEV_HOUSES, next to the checkout (the
# workspace layout), or the workspace's fixed place (for clones elsewhere, e.g. CI's).
_CANDIDATES = [
    os.environ.get("VORONAV_DEV_HOUSES"),
    Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "procthor" / "dev.jsonl.gz",
    "/work/shared/datasets/procthor/dev.jsonl.gz",
]


@pytest.fixture(scope="session")
def dev_houses_path() -> Path:
    """Path of the 109 dev ProcTHOR houses; tests that need it are skipped where it is absent."""
    for candidate in _CANDIDATES:
        if candidate and Path(candidate).exists():
            return Path(candidate)
    pytest.skip(f"dev houses not found (set VORONAV_DEV_HOUSES); looked in {[str(c) for c in _CANDIDATES if c]}")
