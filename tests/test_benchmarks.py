"""Every benchmark in ``benchmarks/`` still runs: a smoke run of each at tiny sizes.

The benchmarks are run by hand and print timings nobody asserts; without a run in the suite
they rot silently when an API they call changes (``bench_span`` called a function that had
been removed).  Each test imports the script as a module and runs its ``main`` with arguments
that make it take a second or two, then checks that it printed its report, not its numbers.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

from reference.kernels import COMPILED_AVAILABLE

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"benchmark_{name}", BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_benchmark_has_a_smoke_run_here():
    tested = {"bench_frame", "bench_lsoda", "bench_multibody", "bench_reference", "bench_span",
              "bench_studies"}
    assert {p.stem for p in BENCHMARKS.glob("*.py")} == tested


def test_bench_frame(capsys):
    assert _load("bench_frame").main(["--t-end", "0.01", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "reference  frame/bars" in out and "multibody  frame/bars" in out


def test_bench_frame_on_the_span(capsys):
    bench = _load("bench_frame")
    assert bench.main(["--t-end", "0.005", "--repeat", "1", "--formulation", "span",
                       "--segments", "4", "--bundle", "twin"]) == 0
    out = capsys.readouterr().out
    assert "span" in out and "reference  frame/bars" in out and "multibody  frame/bars" in out


def test_bench_lsoda(capsys):
    _load("bench_lsoda").main(["--repeats", "1", "--bundle", "twin", "--t-end", "0.2"])
    out = capsys.readouterr().out
    assert "twin 40 mm, t_end 0.2 s" in out
    assert all(f"\n{way} " in out for way in ("engine", "solve_ivp", "odeint", "ode"))


def test_bench_reference(capsys):
    _load("bench_reference").main(["--repeats", "1", "--thicknesses-mm", "10", "--t-end", "0.1"])
    out = capsys.readouterr().out
    assert "3-run paper sweep, reference LSODA defaults: median" in out
    assert "quad 30 mm: lumping" in out and "inside the integration" in out


def test_bench_multibody(capsys):
    _load("bench_multibody").main(["--repeat", "1", "--t-end", "0.1", "--thicknesses-mm", "10",
                                   "--sweeps", "1"])
    out = capsys.readouterr().out
    assert "python / symbolic = " in out and "symbolic end-to-end, medians [ms]" in out
    assert "3-run paper sweep, multibody DOPRI5 defaults" in out and "fine phase 0-" in out


def test_bench_span(capsys):
    bench = _load("bench_span")
    t_end = 2 * bench.span_solve.FINE_WINDOW_S   # both phases of an adaptive run
    bench.main(["--repeat", "1", "--segments", "2", "--t-end", f"{t_end:g}"])
    out = capsys.readouterr().out
    assert "quad 30 mm, N = 2" in out and "multibody DOPRI5 symbolic: wall" in out
    assert "harness multibody:" in out and "multibody run, medians of wall time [s]" in out
    assert "reference run, numpy right-hand side, where the CPU goes" in out
    # With numba installed the compiled right-hand side is the default, broken down as well.
    assert ("reference run, compiled right-hand side" in out) == COMPILED_AVAILABLE
    assert ("Newton iterations " in out) == COMPILED_AVAILABLE
    assert all(f"{part} " in out for part in ("right-hand sides", "LU factorisations",
                                               "linear solves", "rest"))
    assert "none of the three" in out


def test_bench_studies(capsys, monkeypatch):
    bench = _load("bench_studies")
    # A one-run sweep stands in for a study: the same subprocess, --out, --workers and timing.
    monkeypatch.setitem(bench.STUDIES, "tiny", ["sweep", "--bundle", "twin", "--vary",
                                                "ice.thickness=0.01", "--method",
                                                "reference:LSODA", "--t-end", "0.1"])
    bench.main(["--workers", "1", "--only", "tiny"])
    out = capsys.readouterr().out
    (row,) = [line for line in out.splitlines() if " tiny " in line]
    assert "exit" not in row                     # the command exited 0 (else its error is shown)
    assert len(row.split()) >= 4 and "total" in out
