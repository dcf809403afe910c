"""Shared fixtures: seeded generators, the shared data folder, compiled variants."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SHARED = ROOT.parent / "shared"
CWRU = SHARED / "data" / "cwru"


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)
