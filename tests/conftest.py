"""Shared test configuration: floating point errors raise, a seeded rng fixture."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _raise_on_fp_errors():
    old = np.seterr(all="raise", under="ignore")
    yield
    np.seterr(**old)


@pytest.fixture
def rng():
    """A seeded random generator so that every test is reproducible."""
    return np.random.default_rng(20261212)
