"""Shared fixtures: lumped systems of the paper's scenes, built once per session."""

import functools

import pytest

from comparison.cli import main

from reference.lumping import lump
from reference.scene import preset


@functools.lru_cache(maxsize=None)
def lumped(bundle: str, ice_mm: float, **changes):
    """Lumped system of a preset at an ice thickness [mm] (cached: scenes are frozen)."""
    return lump(preset(bundle).with_({"ice.thickness": ice_mm / 1000.0, **changes}))


@pytest.fixture
def quad30():
    return lumped("quad", 30)


def run_cli(capsys, *argv):
    """Run the CLI in-process: (exit code, stdout, stderr); argparse's usage errors arrive as
    SystemExit and are returned as their code."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err
