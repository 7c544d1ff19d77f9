"""Shared fixtures: lumped systems of the paper's scenes, built once per session."""

import functools

import pytest

from reference.lumping import lump
from reference.scene import preset


@functools.lru_cache(maxsize=None)
def lumped(bundle: str, ice_mm: float, **changes):
    """Lumped system of a preset at an ice thickness [mm] (cached: scenes are frozen)."""
    return lump(preset(bundle).with_({"ice.thickness": ice_mm / 1000.0, **changes}))


@pytest.fixture
def quad30():
    return lumped("quad", 30)
