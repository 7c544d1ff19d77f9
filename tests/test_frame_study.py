"""The frame study (docs/model.md §15, issue 19 item 6): its judgements, the command and its files."""

from __future__ import annotations

import csv
import json
import math
from types import SimpleNamespace

import pytest

from comparison.output.frame_report import SUMMARY_FILE, reproduction_section
from comparison.api import simulate
from comparison.studies.frame_adequacy import (FramePlan, Point, SpikeRow, coordinates,
                                               grid_spike_rows, spike_rows, spike_verdict,
                                               sufficiency)

from conftest import run_cli

SCENE = {"spacer.block_angle_deg": None, "spacer.critical_elongation": 0.01,
         "spacer.arm_length": 0.12}


def _point(part, model, bundle, ice_mm, k=math.nan, psi=math.nan, scene=SCENE,
           formulation="lumped", **metrics):
    record = SimpleNamespace(ok=True, metrics=metrics, status="success", scene=scene)
    return Point(part, model, bundle, ice_mm, k, psi, record, formulation)


def test_the_bars_suffice_within_2_degrees_and_5_percent_of_the_frame():
    points = [_point("grid", "bars", "twin", 10.0, max_rotation_deg=30.0, max_clamp_force_N=100.0),
              _point("grid", "frame", "twin", 10.0, max_rotation_deg=31.9, max_clamp_force_N=104.9),
              _point("grid", "bars", "quad", 30.0, max_rotation_deg=50.0, max_clamp_force_N=100.0),
              _point("grid", "frame", "quad", 30.0, max_rotation_deg=47.9, max_clamp_force_N=94.0)]
    rotation = sufficiency(points, "max_rotation_deg", "rotation")
    assert rotation.within == (("twin", 10.0),)
    assert rotation.outside == (("quad", 30.0, pytest.approx(-2.1)),)
    assert rotation.largest == pytest.approx(2.1) and rotation.total == 2
    force = sufficiency(points, "max_clamp_force_N", "force")
    assert force.within == (("twin", 10.0),)
    assert force.outside[0][:2] == ("quad", 30.0) and force.outside[0][2] == pytest.approx(-0.06)


def test_an_arm_reaches_its_stop_past_the_block_angle_default_or_given():
    # §15's default block angle is Δl_0/a = 0.01/0.12 rad = 4.775 deg.
    assert _point("grid", "frame", "quad", 30.0, max_hinge_rotation_deg=4.80).reached_stop
    assert not _point("grid", "frame", "quad", 30.0, max_hinge_rotation_deg=4.70).reached_stop
    given = dict(SCENE, **{"spacer.block_angle_deg": 10.0})
    # Just past the stop counts (time_blocked_s would not: it waits for 1.01 psi_b).
    assert _point("hinge", "frame", "quad", 30.0, scene=given, max_hinge_rotation_deg=10.05,
                  time_blocked_s=0.0).reached_stop
    assert not _point("hinge", "frame", "quad", 30.0, scene=given,
                      max_hinge_rotation_deg=9.9).reached_stop


def _row(force, stop, bundle="quad"):
    return SpikeRow(bundle, 1e3, 5.0, force, 1000.0, 5.0 if stop else 1.0, stop, 50.0)


@pytest.mark.parametrize("rows, verdict", [
    ([_row(3000, True), _row(800, False)], "survives only where the arm blocks"),
    ([_row(3000, True), _row(1200, False)], "survives:"),
    ([_row(3000, True), _row(960, False)], "survives:"),       # 4 % below: inside the 5 % bar
    ([_row(3000, True), _row(940, False)], "survives only where the arm blocks"),
    ([_row(900, True), _row(800, False)], "does not survive"),
    ([_row(900, True), _row(1800, False)], "depends on the hinge"),
])
def test_the_spike_verdict_says_where_it_survives(rows, verdict):
    text = spike_verdict(rows)
    assert text.startswith(verdict)
    assert "(1 of 2 hinges)" in text and "(1 of 2)" in text
    assert spike_verdict(rows, "triple").startswith("not evaluable")


def test_each_formulation_judges_its_own_bars_against_its_own_frame():
    # The same scene in both formulations: the lumped pair agrees, the span pair does not.
    points = [_point("grid", "bars", "quad", 30.0, max_rotation_deg=50.0, max_clamp_force_N=100.0),
              _point("grid", "frame", "quad", 30.0, max_rotation_deg=51.0, max_clamp_force_N=101.0),
              _point("grid", "bars", "quad", 30.0, formulation="span", max_rotation_deg=40.0,
                     max_clamp_force_N=200.0),
              _point("grid", "frame", "quad", 30.0, formulation="span", max_rotation_deg=43.0,
                     max_clamp_force_N=700.0, max_hinge_rotation_deg=5.0)]
    assert sufficiency(points, "max_rotation_deg", "rotation").within == (("quad", 30.0),)
    span = sufficiency(points, "max_rotation_deg", "rotation", formulation="span")
    assert span.within == () and span.outside == (("quad", 30.0, pytest.approx(3.0)),)
    force = sufficiency(points, "max_clamp_force_N", "force", formulation="span")
    assert force.outside == (("quad", 30.0, pytest.approx(2.5)),)
    (row,) = grid_spike_rows(points, "span")
    assert row.ratio == pytest.approx(3.5) and row.reached_stop and row.ice_mm == 30.0
    assert grid_spike_rows(points)[0].ratio == pytest.approx(1.01)
    assert spike_verdict([row], counted="thicknesses").startswith(
        "survives: where an arm reaches its stop (1 of 1 thicknesses) the peak clamp force is "
        "3.50 times the bars'")


def test_the_plan_runs_the_grid_per_formulation_and_the_hinge_sweep_lumped():
    plan = FramePlan(bundles=("quad",), thicknesses_mm=(30.0,), sweep_bundles=("quad",),
                     hinge_stiffnesses=(100.0,), block_angles_deg=(3.0,),
                     formulations=("lumped", "span"))
    assert [c[:4] for c in coordinates(plan)] == [
        ("grid", "lumped", "bars", "quad"), ("grid", "lumped", "frame", "quad"),
        ("grid", "span", "bars", "quad"), ("grid", "span", "frame", "quad"),
        ("hinge", "lumped", "bars", "quad"), ("hinge", "lumped", "frame", "quad")]
    assert FramePlan().formulations == ("lumped",)


def test_spike_rows_take_the_bars_run_of_their_own_bundle():
    points = [_point("hinge", "bars", "quad", 30.0, max_clamp_force_N=3000.0),
              _point("hinge", "bars", "triple", 30.0, max_clamp_force_N=2000.0),
              _point("hinge", "frame", "triple", 30.0, 100.0, 3.0, max_clamp_force_N=5000.0,
                     max_hinge_rotation_deg=1.0, max_rotation_deg=80.0)]
    (row,) = spike_rows(points)
    assert row.bundle == "triple" and row.ratio == pytest.approx(2.5) and not row.reached_stop


TINY = ["--bundles", "twin,quad", "--thicknesses", "60", "--sweep-bundles", "quad",
        "--hinge-stiffnesses", "10000", "--block-angles", "10", "--t-end", "0.3", "--no-progress"]


def test_the_frame_command_writes_everything_and_resumes(tmp_path, capsys):
    code, out, err = run_cli(capsys, "frame", "--out", str(tmp_path), "--workers", "1", *TINY)
    assert code == 0, out + err
    # twin and quad at 60 mm with both spacers, the sweep's bars run and its one hinge.
    assert out.startswith("6 points (6 runs computed, 0 from the store)")
    for name in ("frame.csv", "frame.png", "frame.md", "frame.html", SUMMARY_FILE):
        assert (tmp_path / name).stat().st_size > 0, name
    with open(tmp_path / "frame.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["part"], r["model"], r["bundle"]) for r in rows] == [
        ("grid", "bars", "twin"), ("grid", "frame", "twin"), ("grid", "bars", "quad"),
        ("grid", "frame", "quad"), ("hinge", "bars", "quad"), ("hinge", "frame", "quad")]
    assert all(r["status"] == "success" for r in rows)
    summary = json.loads((tmp_path / SUMMARY_FILE).read_text())
    assert list(summary["formulations"]) == ["lumped"]
    lumped = summary["formulations"]["lumped"]
    assert [row[0] for row in lumped["sufficiency"]] == ["max rotation", "static rotation",
                                                         "peak clamp force"]
    assert "claim 3b: bars not reproduced, frame not reproduced" in out
    # The report section quotes the summary's rows.
    section = reproduction_section(tmp_path)
    tables = [b for b in section if b[0] == "table"]
    assert tables[0][2] == lumped["sufficiency"]

    code, out, _ = run_cli(capsys, "frame", "--out", str(tmp_path), "--workers", "1", *TINY)
    assert code == 0 and out.startswith("6 points (0 runs computed, 6 from the store)")


def test_without_the_study_the_report_says_how_to_get_it(tmp_path):
    (text,) = [b[1] for b in reproduction_section(tmp_path) if b[0] == "p"]
    assert "run spacer-xcheck frame --out" in text


@pytest.mark.parametrize("flags, message", [
    (["--bundles", "single"], "--bundles: 'single' has no spacer; use twin, triple or quad"),
    (["--sweep-bundles", "pentagon"], "--sweep-bundles: 'pentagon' must be one of"),
    (["--hinge-stiffnesses", "0"], "--hinge-stiffnesses: 0.0 must be a number in [1, 1e+06]"),
    (["--block-angles", "x"], "--block-angles = 'x': must be numbers separated by commas"),
    (["--sweep-ice-mm", "0"], "--sweep-ice-mm = 0.0: must be a number in (0, 200] mm"),
    (["--t-end", "-1"], "--t-end = -1.0: must be a number > 0 [s]"),
    (["--formulations", "lumped,exact"], "--formulations: 'exact' must be one of lumped, span"),
    (["--span-segments", "5"], "--span-segments = 5: span.segments = 5: must be an even integer"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, flags, message):
    code, out, err = run_cli(capsys, "frame", "--out", str(tmp_path), *flags)
    assert code == 2 and out == ""
    assert message in err and err.strip().count("\n") == 0


SPAN_TINY = ["--bundles", "twin", "--thicknesses", "60", "--sweep-bundles", "none",
             "--span-segments", "4", "--t-end", "0.3", "--no-progress", "--workers", "1"]


def test_the_span_part_is_stored_apart_and_reports_the_single_runs(tmp_path, capsys):
    code, out, err = run_cli(capsys, "frame", "--out", str(tmp_path), "--formulations", "span",
                             *SPAN_TINY)
    assert code == 0, out + err
    assert out.startswith("2 points (2 runs computed, 0 from the store)")
    # The lumped runs of the same scenes are new work: a span record never stands in for one.
    code, out, err = run_cli(capsys, "frame", "--out", str(tmp_path), "--formulations",
                             "lumped,span", *SPAN_TINY)
    assert code == 0, out + err
    assert out.startswith("4 points (2 runs computed, 2 from the store)")
    assert " span:\n" in out and " lumped:\n" in out
    with open(tmp_path / "frame.csv") as f:
        rows = {(r["formulation"], r["model"]): r for r in csv.DictReader(f)}
    assert sorted(rows) == [("lumped", "bars"), ("lumped", "frame"), ("span", "bars"),
                            ("span", "frame")]
    # Independent route: each span row is what a single simulate of its scene measures.
    for model in ("bars", "frame"):
        run = simulate(bundle="twin", ice_mm=60, t_end=0.3, changes={
            "model.formulation": "span", "span.segments": 4, "spacer.model": model})
        for key in ("max_rotation_deg", "static_rotation_deg", "max_clamp_force_N"):
            assert float(rows[("span", model)][key]) == pytest.approx(run.metrics[key],
                                                                      rel=1e-5), (model, key)
        assert float(rows[("span", model)]["max_clamp_force_N"]) != pytest.approx(
            float(rows[("lumped", model)]["max_clamp_force_N"]), rel=1e-3)
    summary = json.loads((tmp_path / SUMMARY_FILE).read_text())
    assert list(summary["formulations"]) == ["lumped", "span"]
    span = summary["formulations"]["span"]
    ratio = (float(rows[("span", "frame")]["max_clamp_force_N"])
             / float(rows[("span", "bars")]["max_clamp_force_N"]))
    ((bundle, sentence),) = span["grid_spike"]
    assert bundle == "twin" and f"it is {ratio:.2f} times" in sentence
    markdown = (tmp_path / "frame.md").read_text()
    assert "Span formulation (a frame at every spacer station)" in markdown
    section = reproduction_section(tmp_path)
    assert [b[2] for b in section if b[0] == "table" and b[1][0] == "metric"] == [
        summary["formulations"]["lumped"]["sufficiency"], span["sufficiency"]]
