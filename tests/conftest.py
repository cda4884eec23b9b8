"""Shared test fixtures: where the real data sets live, and a skip when they are absent."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA_DIR = Path(os.environ.get("SHARECAST_DATA", ROOT.parent / "shared" / "data"))


def data_file(*parts: str) -> Path:
    """Path of a file under ``../shared/data``; skips the test with a clear reason if absent."""
    p = DATA_DIR.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"real data set not available: {p} (expected ../shared/data beside the repo)")
    return p


def sha256_of(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@pytest.fixture
def data_dir() -> Path:
    if not DATA_DIR.is_dir():
        pytest.skip(f"real data folder not available: {DATA_DIR}")
    return DATA_DIR
