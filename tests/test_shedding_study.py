"""The shedding study (docs/model.md §16): its fit and verdicts, the command's input and files."""

from __future__ import annotations

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from comparison.studies.shedding import INSTANT, Point, SheddingPlan, fit_line, judge

from conftest import run_cli


def _point(part, support, bundle, speed, start, **metrics):
    record = SimpleNamespace(ok=True, metrics=metrics, status="success")
    return Point(part, support, bundle, 30.0, speed, start, record)


def test_the_fit_is_least_squares_with_its_r2():
    sag = np.array([0.2, 0.5, 0.9, 1.3])
    jump = 1.4 * sag - 0.02 + np.array([0.01, -0.02, 0.02, -0.01])
    points = [_point("delta-f", "fixed", "single", INSTANT, 0.5, sag_difference_m=s,
                     jump_at_reporting_station_m=j) for s, j in zip(sag, jump)]
    fit = fit_line("fixed", points)
    slope, intercept = np.polyfit(sag, jump, 1)
    assert fit.slope == pytest.approx(slope) and fit.intercept == pytest.approx(intercept)
    assert fit.r2 == pytest.approx(np.corrcoef(sag, jump)[0, 1] ** 2)
    assert fit.max_residual_m == pytest.approx(np.max(np.abs(jump - slope * sag - intercept)))


def test_verdicts_follow_the_published_trends():
    plan = SheddingPlan(bundles=("single",), speeds=(10.0, 100.0), supports=("fixed", "section"))
    jumps = {  # support -> (instant, mid 10, mid 100, end 10, end 100)
        "fixed": (1.0, 1.3, 1.1, 1.2, 1.0),      # the wave jumps higher: fails
        "section": (2.0, 0.9, 1.6, 0.7, 1.5),    # lower, half when slow, mid worst: holds
    }
    points = []
    for support, (inst, m10, m100, e10, e100) in jumps.items():
        j = "jump_at_reporting_station_m"
        points += [_point("wave", support, "single", INSTANT, 0.5, **{j: inst}),
                   _point("wave", support, "single", 10.0, 0.5, **{j: m10}),
                   _point("wave", support, "single", 100.0, 0.5, **{j: m100}),
                   _point("wave", support, "single", 10.0, 0.0, **{j: e10}),
                   _point("wave", support, "single", 100.0, 0.0, **{j: e100})]
    verdicts = {(v.trend, v.support): v for v in judge(points, (), plan)}
    wave, start = ("propagating jumps less, to ~half when slow",
                   "mid-span start is the worst propagating case")
    assert verdicts[(wave, "fixed")].verdict == "fails"
    assert verdicts[(wave, "section")].verdict == "holds"
    assert "at 10 m/s single 0.45" in verdicts[(wave, "section")].numbers
    assert verdicts[(start, "section")].verdict == "holds"
    assert verdicts[(start, "fixed")].verdict == "holds"


@pytest.mark.parametrize("flags, message", [
    (["--supports", "tower"], "--supports: 'tower' must be one of fixed, section"),
    (["--speeds", "0"], "--speeds: 0.0 must be a number in [0.1, 10000]"),
    (["--segments", "7"], "--segments = 7: must be an even integer >= 2"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, flags, message):
    from comparison.cli import main
    assert main(["shedding", "--out", str(tmp_path), *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_the_command_writes_its_files_and_resumes(tmp_path, capsys):
    flags = ["shedding", "--out", str(tmp_path), "--bundles", "single", "--thicknesses", "10,30",
             "--speeds", "50", "--starts", "0.5", "--supports", "fixed", "--segments", "4",
             "--t-end", "1", "--workers", "1", "--no-progress"]
    code, out, err = run_cli(capsys, *flags)
    assert code == 0, err
    for name in ("shedding.csv", "shedding.png", "shedding.md", "shedding.html"):
        assert (tmp_path / name).stat().st_size > 0
    assert "cross-check fixed single 50 m/s" in out
    code, again, _ = run_cli(capsys, *flags)
    assert code == 0 and "(0 computed" in again
    rows = (tmp_path / "shedding.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 + 2  # header, the Δf part, instant + 50 m/s
    assert math.isfinite(float(rows[1].split(",")[8]))


def test_reproduce_in_the_same_out_quotes_the_study(tmp_path, capsys):
    reproduce = ["reproduce", "--out", str(tmp_path), "--workers", "1", "--method",
                 "reference:LSODA", "--bundles", "twin", "--thicknesses", "20", "--t-end", "0.3",
                 "--no-progress"]
    assert run_cli(capsys, *reproduce)[0] == 0
    report = (tmp_path / "report.md").read_text()
    assert "Not yet produced: run spacer-xcheck shedding --out into this directory" in report

    code, out, err = run_cli(capsys, "shedding", "--out", str(tmp_path), "--bundles", "single",
                             "--thicknesses", "10,30", "--speeds", "50", "--starts", "0.5",
                             "--supports", "fixed", "--segments", "4", "--t-end", "1",
                             "--workers", "1", "--no-progress")
    assert code == 0, err
    summary = json.loads((tmp_path / "shedding_summary.json").read_text())
    assert run_cli(capsys, *reproduce)[0] == 0
    report = (tmp_path / "report.md").read_text()
    assert "## Jump height, the wave and the supports (docs/model.md §16)" in report
    assert "Not yet produced: run spacer-xcheck shedding" not in report
    # The study's own verdict rows, as shedding.md has them, and its figure.
    shedding_md = (tmp_path / "shedding.md").read_text()
    for trend, support, verdict, numbers in summary["verdicts"]:
        row = f"| {trend} | {support} | {verdict} | {numbers} |"
        assert row in report and row in shedding_md
    assert "(shedding.png)" in report


def test_the_study_runs_each_engine_at_its_span_default():
    from comparison.engines import ENGINES
    from comparison.studies.shedding import default_spec
    for engine in ("reference", "multibody"):
        spec = default_spec(SheddingPlan(), engine)
        assert spec.method == ENGINES[engine].default_for("span")
    assert default_spec(SheddingPlan()).method == "Radau"   # not the lumped model's LSODA
