"""Shared pytest configuration for labkit's tests."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator: every test is reproducible."""
    return np.random.default_rng(20261212)


def master_path(number: str):
    """Path of lab ``number``'s master (``instructor/source/NN_name.py``)."""
    from labkit.grading.release import find_masters, find_repo_root

    return find_masters(find_repo_root() / "instructor" / "source")[number]


def master_ipynb(number: str) -> bytes:
    """Lab ``number``'s master as ``.ipynb`` bytes (solutions kept), to grade or execute."""
    from labkit.grading.release import master_notebook_bytes

    return master_notebook_bytes(master_path(number))
