"""``spacer-xcheck sweep``: a user's grid over scene keys, its outputs, exit codes, bad input."""

import csv
import sys

import pytest

from comparison.commands.sweep import parse_vary
from comparison.errors import ArgumentError
from comparison.output.plots.style import FIGURES_ENV
from comparison.store import Store

from conftest import run_cli

PAIR = ["--method", "reference:LSODA", "--method", "reference:DOP853"]
"""Two independent integrators of the reference engine: fast, and they must agree."""
SCENARIO = """bundle = "quad"
[ice]
thickness = 0.040
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENARIO)
    return str(path)


def test_grid_of_a_range_and_a_list_writes_every_output_and_resumes(tmp_path, capsys, scenario,
                                                                   monkeypatch):
    monkeypatch.setenv(FIGURES_ENV, "1")   # the first run's figures are rendered and read
    out = tmp_path / "out"
    argv = ["sweep", "--scenario", scenario, "--vary", "spacer.damping_ratio=0.1:0.3:2",
            "--vary", "model.cable_law=polynomial,exact", *PAIR, "--t-end", "0.5",
            "--workers", "1", "--no-progress", "--out", str(out)]
    code, stdout, err = run_cli(capsys, *argv)
    assert code == 0, stdout + err
    assert "8 runs (8 computed, 0 from the store) of 4 scenes" in stdout
    assert "spacer.damping_ratio=0.3, model.cable_law=exact: agree" in stdout
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:4] == ["spacer.damping_ratio", "model.cable_law", "engine", "method"]
    assert [(r["spacer.damping_ratio"], r["model.cable_law"], r["method"]) for r in rows[:4]] == [
        ("0.1", "polynomial", "LSODA"), ("0.1", "polynomial", "DOP853"),
        ("0.1", "exact", "LSODA"), ("0.1", "exact", "DOP853")]
    assert {r["status"] for r in rows} == {"success"}
    with open(out / "agreement.csv") as f:
        agreement = list(csv.DictReader(f))
    assert len(agreement) == 4 and {r["verdict"] for r in agreement} == {"agree"}
    report = (out / "report.md").read_text()
    assert "# Parameter study: spacer.damping_ratio x model.cable_law" in report
    assert "Verdicts per scene: 4 agree." in report and "| 0.3 | exact | agree |" in report
    assert "![docs/model.md §8 metrics against spacer.damping_ratio" in report
    assert (out / "sweep_metrics.png").stat().st_size > 10_000
    store = Store(out / "store")
    scenes = [store.get(k).scene for k in store.keys()]
    assert {s["ice.thickness"] for s in scenes} == {0.04}            # the scenario's value
    assert {s["spacer.damping_ratio"] for s in scenes} == {0.1, 0.3}

    monkeypatch.setenv(FIGURES_ENV, "0")
    code, stdout, _ = run_cli(capsys, *argv)
    assert code == 0 and "(0 computed, 8 from the store)" in stdout


def test_one_method_has_no_agreement_table(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = run_cli(capsys, "sweep", "--bundle", "twin", "--vary",
                             "ice.shedding_subconductor=1:2:2", "--method", "reference:LSODA",
                             "--t-end", "0.3", "--workers", "1", "--out", str(out))
    assert code == 0, stdout + err
    assert "ice.shedding_subconductor=1: single run" in stdout
    assert not (out / "agreement.csv").exists() and (out / "results.csv").exists()


def test_exit_1_when_the_methods_disagree(tmp_path, capsys):
    code, stdout, err = run_cli(capsys, "sweep", "--bundle", "twin", "--vary",
                             "ice.thickness=0.03", "--method", "reference:LSODA",
                             "--method", "reference:RK45,rtol=1e-2", "--t-end", "0.5",
                             "--tol-rotation-deg", "0", "--tol-force-rel", "0",
                             "--workers", "1", "--out", str(tmp_path))
    assert code == 1, stdout + err
    assert "ice.thickness=30 mm: disagree" in stdout  # ice in mm where read


def test_a_timed_out_run_is_stored_listed_and_exit_3(tmp_path, capsys):
    argv = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01,0.02", "--method",
            "reference:LSODA", "--timeout", "1e-6", "--workers", "1", "--out", str(tmp_path)]
    code, stdout, err = run_cli(capsys, *argv)
    assert code == 3, stdout + err
    assert err.count("timeout: wall-clock limit") == 2 and "ice.thickness=20 mm" in err
    store = Store(tmp_path / "store")
    assert [store.get(k).status for k in store.keys()] == ["timeout", "timeout"]
    assert "## Failed runs (2)" in (tmp_path / "report.md").read_text()
    code, stdout, _ = run_cli(capsys, *argv)
    assert code == 3 and "(0 computed, 2 from the store)" in stdout   # stored, not retried


BAD = [
    # (extra argv, expected text in the one-line message)
    (["--vary", "ice.thicknes=0.01:0.02:2"], "did you mean 'ice.thickness'"),
    (["--vary", "bundle=twin,hex"], "bundle 'hex' must be one of"),
    (["--vary", "ice.thickness"], "must be KEY=START:STOP:N or KEY=V1,V2"),
    (["--vary", "ice.thickness="], "must be KEY=START:STOP:N or KEY=V1,V2"),
    (["--vary", "=0.01,0.02"], "must be KEY=START:STOP:N or KEY=V1,V2"),
    (["--vary", "ice.thickness=0.01:0.02"], "a range is START:STOP:N (three parts)"),
    (["--vary", "ice.thickness=0.01:0.02:3:4"], "a range is START:STOP:N (three parts)"),
    (["--vary", "ice.thickness=a:0.02:3"], "START and STOP must be numbers"),
    (["--vary", "ice.thickness=0.01:inf:3"], "START and STOP must be finite"),
    (["--vary", "ice.thickness=0.01:0.02:0"], "N = 0 must be an integer >= 1"),
    (["--vary", "ice.thickness=0.01:0.02:-2"], "N = -2 must be an integer >= 1"),
    (["--vary", "ice.thickness=0.01:0.02:2.5"], "N = '2.5' must be an integer >= 1"),
    (["--vary", "ice.thickness=0.01:0.02:x"], "N = 'x' must be an integer >= 1"),
    (["--vary", "ice.thickness=0:0.2:200000"], "more than 100000 points"),
    (["--vary", "model.cable_law=polynomial:exact:2"], "takes names, not a range"),
    (["--vary", "ice.thickness=0.01,,0.02"], "empty value in the list"),
    (["--vary", "ice.thickness=0.01,abc"], "ice.thickness = 'abc': must be a number"),
    (["--vary", "ice.thickness=0.01,0.010"], "values repeat"),
    (["--vary", "ice.thickness=0.02:0.02:3"], "values repeat"),
    (["--vary", "ice.thickness=0.1:0.3:3"], "grid point 3 of 3 (ice.thickness=0.3)"),
    (["--vary", "spacer.damping_ratio=-0.1,0.2"], "spacer.damping_ratio = -0.1: must be >= 0"),
    (["--vary", "model.cable_law=polynomial,cubic"], "must be one of polynomial, exact"),
    (["--vary", "ice.shedding_subconductor=1:5:5"], "must be an integer in 1..4 for a quad"),
    (["--vary", "ice.shedding_subconductor=1:2:3"], "ice.shedding_subconductor = 1.5"),
    (["--vary", "span.bare_sag=10:60:3"], "must be < span.length/4 = 50 m"),
    (["--vary", "ice.thickness=0.01,0.02", "--vary", "ice.thickness=0.03"], "given twice"),
    (["--vary", "ice.thickness=0.01,0.02", "--ice-mm", "30"], "also fixed by --ice-mm"),
    (["--vary", "spacer.damping_ratio=0.1,0.2", "--set", "spacer.damping_ratio=0.3"],
     "also fixed by --set"),
    (["--vary", "ice.thickness=0:0.2:1000", "--vary", "spacer.damping_ratio=0:1:1000"],
     "the grid has 1000000 scenes"),
    (["--vary", "ice.thickness=0.01", "--workers", "0"], "workers (--workers) = 0: must be in [1, 1024]"),
    (["--vary", "ice.thickness=0.01", "--workers", "2", "--scheduler", "tcp://127.0.0.1:9"],
     "not used with --scheduler"),
    (["--vary", "ice.thickness=0.01", "--t-end", "0"],
     "t_end (--t-end) = 0.0: must be a finite number > 0"),
    (["--vary", "ice.thickness=0.01", "--timeout", "nan"], "timeout (--timeout) = nan: must be a finite"),
    (["--vary", "ice.thickness=0.01", "--method", "reference:Nope"], "must be one of RK45"),
    ([], "the following arguments are required: --vary"),
]


@pytest.mark.parametrize("extra, message", BAD, ids=[m for _, m in BAD])
def test_bad_input_is_one_line_exit_2_and_nothing_runs(tmp_path, capsys, extra, message):
    code, stdout, err = run_cli(capsys, "sweep", "--bundle", "quad", *extra, "--out", str(tmp_path))
    assert code == 2, stdout + err
    assert err.count("\n") == 1 and message in err, err
    assert not (tmp_path / "store").exists()


@pytest.mark.parametrize("extra, message", [
    ([], "--bundle: missing; give --bundle {twin,triple,quad} or --scenario FILE"),
    (["--scenario", "no/such/file.toml"], "cannot be read"),
])
def test_a_scene_is_required(tmp_path, capsys, extra, message):
    code, _, err = run_cli(capsys, "sweep", "--vary", "ice.thickness=0.01", *extra,
                        "--out", str(tmp_path))
    assert code == 2 and err.count("\n") == 1 and message in err, err


def test_missing_dask_is_exit_2_with_the_install_hint(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)   # import distributed -> ImportError
    code, _, err = run_cli(capsys, "sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01",
                        "--scheduler", "tcp://127.0.0.1:8786", "--out", str(tmp_path))
    assert code == 2 and err.count("\n") == 1
    assert "install the cluster extra: pip install -e '.[cluster]'" in err


def test_parse_vary_values():
    assert parse_vary("ice.thickness=0.01:0.03:3").values == (0.01, 0.02, 0.03)  # no round-off
    assert parse_vary("ice.thickness=0.02:0.02:1").values == (0.02,)
    assert parse_vary("ice.shedding_subconductor=1:4:4").values == (1, 2, 3, 4)
    assert parse_vary("model.cable_law=polynomial, exact").values == ("polynomial", "exact")
    assert parse_vary("model.fit_half_range=auto,2").values == ("auto", 2.0)
    assert parse_vary(" span.length = 150,200 ").key == "span.length"
    with pytest.raises(ArgumentError, match="N = '1e3'"):
        parse_vary("ice.thickness=0:0.1:1e3")
