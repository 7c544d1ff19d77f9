"""Shared helpers: lumped systems of the paper's scenes (built once), the in-process CLI, the
hypothesis profiles (few examples by default, more under ``CI=true``), and figures unrendered
unless a test asks for them (:func:`rendered_figures`)."""

import functools
import os
import resource
import signal

import pytest
from hypothesis import settings

from comparison.output.plots.style import FIGURES_ENV

from comparison.cli import main

from reference.lumping import lump
from reference.scene import preset

# The property tests draw random scenario files: 50 examples keep the inner loop short, CI
# (which sets CI=true) draws 200.
settings.register_profile("dev", max_examples=50, deadline=None)
settings.register_profile("ci", max_examples=200, deadline=None)
settings.load_profile("ci" if os.environ.get("CI", "").lower() == "true" else "dev")

# Rendering PNGs is most of the cost of the commands' outputs and almost no test reads the
# pixels: save_figure writes a 1 x 1 stand-in (every file, link and name still checked) unless
# a test takes the rendered_figures fixture.  Set here, before any test, so that the CLI
# subprocesses the tests start inherit it; SPACER_XCHECK_FIGURES=1 pytest renders everything.
os.environ.setdefault(FIGURES_ENV, "0")


@pytest.fixture
def rendered_figures(monkeypatch):
    """Figures rendered for real in this test (and in the subprocesses it starts)."""
    monkeypatch.setenv(FIGURES_ENV, "1")


@functools.lru_cache(maxsize=None)
def lumped(bundle: str, ice_mm: float, **changes):
    """Lumped system of a preset at an ice thickness [mm] (cached: scenes are frozen)."""
    return lump(preset(bundle).with_({"ice.thickness": ice_mm / 1000.0, **changes}))


def run_cli(capsys, *argv):
    """Run the CLI in-process: (exit code, stdout, stderr); argparse's usage errors arrive as
    SystemExit and are returned as their code."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def run_quick_line_study(capsys, out_dir, stem: str, *argv) -> tuple[list[dict], str]:
    """``work-precision --quick`` of a line study (comparison/studies/line_study.py) into
    ``out_dir``: checks that it exits 0 and writes its four files, and returns the rows of
    ``<stem>.csv`` and what it printed."""
    import csv

    code, out, err = run_cli(capsys, "work-precision", "--quick", *argv, "--out", str(out_dir),
                             "--workers", "1", "--no-progress")
    assert code == 0, out + err
    path = out_dir / stem
    for suffix in (".csv", ".png", ".md", ".html"):
        assert path.with_suffix(suffix).stat().st_size > 0, suffix
    with open(path.with_suffix(".csv")) as f:
        return list(csv.DictReader(f)), out


def cpu_limited(seconds: float, *, default_sigint: bool = False):
    """``preexec_fn`` for a subprocess: the kernel stops it after ``seconds`` of CPU time.

    The tests' guard against a child that spins forever: it counts the CPU the child burns, so
    a loaded machine, which stretches wall time at will, cannot trip it.  ``default_sigint``
    gives the child SIGINT's default action, as a shell does: a pytest-xdist worker ignores
    SIGINT and its children inherit that, so a test that sends SIGINT would test nothing.
    """
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_CPU, (int(seconds), int(seconds) + 1))
        if default_sigint:
            signal.signal(signal.SIGINT, signal.SIG_DFL)
    return limit


@pytest.fixture
def counted_runs(monkeypatch):
    """Every run made in this process, by the API or a sweep (its label): the fault tests assert
    that a refused input ran nothing."""
    from comparison import api, sweep

    calls = []
    real = api.run

    def counting(scene, spec, **kwargs):
        calls.append(spec.label)
        return real(scene, spec, **kwargs)

    monkeypatch.setattr(api, "run", counting)
    monkeypatch.setattr(sweep, "run", counting)
    return calls
