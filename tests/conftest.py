"""Shared fixtures."""

from pathlib import Path

import pytest

DEV_HOUSES = Path(__file__).resolve().parents[1].parent / "shared" / "datasets" / "procthor" / "dev.jsonl.gz"


@pytest.fixture(scope="session")
def dev_houses_path() -> Path:
    """Path of the 109 dev ProcTHOR houses; tests that need it are skipped where it is absent."""
    if not DEV_HOUSES.exists():
        pytest.skip(f"dev houses not present at {DEV_HOUSES}")
    return DEV_HOUSES
