"""``sweep`` as complete as ``reproduce``: the bundle as an axis, units in ranges, the scenario
table, effective settings, every scene key in results.csv, static and history outputs."""

import csv

import pytest

from comparison.commands.sweep import parse_vary
from comparison.errors import ArgumentError
from comparison.studies.parameter_study import Axis, grid_scenes
from reference.scene import KEYS, SceneError, preset

from conftest import run_cli

DRAKE = "docs/examples/drake_line.toml"


def test_bundle_axis_and_its_rules():
    assert parse_vary("bundle=twin,triple,quad") == Axis("bundle", ("twin", "triple", "quad"))
    with pytest.raises(ArgumentError, match="bundle 'hex' must be one of single, twin, triple, quad"):
        parse_vary("bundle=twin,hex")
    with pytest.raises(ArgumentError, match="values repeat"):
        parse_vary("bundle=twin,twin")
    points = grid_scenes(preset("quad").with_({"ice.shedding_subconductor": 1}),
                         [Axis("bundle", ("twin", "triple"))])
    assert [p.scene.n for p in points] == [2, 3]
    # Switching bundle takes that bundle's bottom subconductor as the shedding one
    # (Scene.with_: the base's index may not exist in the other bundle).
    assert [p.scene["ice.shedding_subconductor"] for p in points] == [2, 3]


def test_range_with_units_equals_the_si_range():
    assert parse_vary("ice.thickness=10mm:40mm:4") == parse_vary("ice.thickness=0.01:0.04:4")
    assert parse_vary("span.length=0.2km:0.4km:3").values == (200.0, 300.0, 400.0)


def test_bare_numbers_are_si_and_the_rule_hints_mm():
    axis = parse_vary("ice.thickness=10:40:4")        # metres, as every key's SI unit
    assert axis.values == (10.0, 20.0, 30.0, 40.0)
    with pytest.raises(SceneError, match=r"ice.thickness = 10.0: must be in \[0, 0.2\] m; "
                                         r"did you mean 10 mm\?"):
        grid_scenes(preset("twin"), [axis])


def test_bad_unit_in_a_range_is_one_line():
    with pytest.raises(ArgumentError, match="START and STOP must be numbers"):
        parse_vary("ice.thickness=10kg:40mm:4")


def test_history_at_must_name_a_grid_point(tmp_path, capsys):
    code, _, err = run_cli(capsys, "sweep", "--scenario", DRAKE, "--vary", "bundle=twin,quad",
                           "--history-at", "bundle=triple", "--method", "reference:LSODA",
                           "--t-end", "0.2", "--out", str(tmp_path / "o"))
    assert code == 2 and "no grid point" in err
    code, _, err = run_cli(capsys, "sweep", "--scenario", DRAKE, "--vary", "bundle=twin,quad",
                           "--history-at", "span.length=3", "--method", "reference:LSODA",
                           "--t-end", "0.2", "--out", str(tmp_path / "o"))
    assert code == 2 and "one of the varied keys" in err


def test_drake_sweep_over_bundle_and_ice_writes_everything(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = run_cli(
        capsys, "sweep", "--scenario", DRAKE, "--vary", "bundle=twin,quad",
        "--vary", "ice.thickness=10mm:40mm:2", "--method", "reference:LSODA",
        "--method", "reference:DOP853", "--t-end", "0.6", "--workers", "1", "--no-progress",
        "--set", "spacer.rated_load=5kN", "--history-at", "bundle=quad,ice.thickness=40mm",
        "--out", str(out))
    assert code in (0, 1), stdout + err
    for name in ("results.csv", "agreement.csv", "report.md", "report.html", "sweep_metrics.png",
                 "static_positions.png", "history_point.png", "history_point.csv"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8
    header = list(rows[0])
    assert header[:4] == ["bundle", "ice.thickness", "engine", "method"]
    # Every scene key once, its unit in the column name; the code version on every row.
    for key in KEYS:
        assert sum(h == key or h.startswith(key + " [") for h in header) == 1 \
            or key == "ice.thickness", key
    assert "ice.thickness [m]" in header and header.count("bundle") == 1
    assert {r["conductor.name"] for r in rows} == {"Drake"}
    assert {r["code_version"] for r in rows} != {""}
    assert {r["spacer.rated_load [N]"] for r in rows} == {"5000.0"}
    for r in rows:
        expected = float(r["max_spacer_force_N"]) / 5000.0
        assert float(r["spacer_utilisation"]) == pytest.approx(expected)
    with open(out / "agreement.csv") as f:
        assert "code_version" in next(csv.reader(f))
    with open(out / "history_point.csv") as f:
        hist = list(csv.DictReader(f))
    assert "F3-4_N" in hist[0] and "z4_m" in hist[0]      # the quad point
    report = (out / "report.md").read_text()
    assert "Line: Drake (ACSR 26/7), span 400 m" in report
    assert "## Scenario" in report and "| span.bare_tension_rts | 0.2 |" in report
    # Ice in mm wherever a person reads it (the CSV keeps SI and names its unit).
    assert "| ice.thickness | varied: 10, 40 | mm |" in report
    assert "| ice.thickness [mm] | 10, 40 |" in report
    assert "| quad | 40 | reference:LSODA |" in report
    assert "bundle=quad, ice.thickness=40 mm: " in stdout
    assert "settings (effective)" in report and '"rtol"' in report
    assert "## Assumptions and scope" in report and "subconductor 4" in report
    assert "history_point.png" in report and "static_positions.png" in report
    assert "Drake" in (out / "report.html").read_text()
