"""Design checks: utilisation against spacer.rated_load, roll-over against the rotation limit."""

import csv
import json
import math

import pytest

from comparison.design import (NO_RATED_LOAD, describe_checks, design_checks,
                               rotation_limit_deg)
from reference.scene import SceneError, parse_value, preset

from conftest import run_cli


def _scene(bundle, **values):
    return {**preset(bundle).to_dict(), **values}


@pytest.mark.parametrize("bundle, limit", [("twin", 90.0), ("triple", 120.0), ("quad", 90.0)])
def test_bundle_limits_and_override(bundle, limit):
    assert rotation_limit_deg(_scene(bundle)) == limit
    assert rotation_limit_deg(_scene(bundle, **{"model.rotation_limit_deg": 45.0})) == 45.0


def test_checks_by_hand():
    metrics = {"max_rotation_deg": 135.0, "max_spacer_force_N": 6000.0}
    c = design_checks(_scene("quad", **{"spacer.rated_load": 4000.0}), metrics)
    assert c["rotation_utilisation"] == 1.5 and c["rolls_over"] == "yes"
    assert c["spacer_utilisation"] == 1.5 and c["spacer_check"] == "fail"
    # 135 deg rolls a quad over (limit 90) but not a triple (limit 120).
    c = design_checks(_scene("triple", **{"spacer.rated_load": 6000.0}),
                      {"max_rotation_deg": 110.0, "max_spacer_force_N": 6000.0})
    assert c["rolls_over"] == "no" and c["rotation_utilisation"] == 110.0 / 120.0
    assert c["spacer_check"] == "pass"                     # exactly at the rated load passes
    c = design_checks(_scene("quad"), metrics)
    assert c["spacer_check"] == NO_RATED_LOAD and math.isnan(c["spacer_utilisation"])
    assert c["spacer_rated_load_N"] is None
    assert c["check_formulation"] == "lumped"


def test_transient_and_permanent_roll_over_apart():
    # The Drake quad of docs/examples/drake_line.toml: max 168 deg, static 113 deg (limit 90):
    # it rolls over and stays over; a swing to 135 deg that settles at 45 deg only rolls over.
    quad = _scene("quad")
    c = design_checks(quad, {"max_rotation_deg": 168.0, "static_rotation_deg": -112.5})
    assert (c["rolls_over"], c["stays_over"]) == ("yes", "yes")
    assert c["static_rotation_utilisation"] == 1.25          # |-112.5| / 90
    c = design_checks(quad, {"max_rotation_deg": 135.0, "static_rotation_deg": 45.0})
    assert (c["rolls_over"], c["stays_over"]) == ("yes", "no")
    assert c["static_rotation_utilisation"] == 0.5
    c = design_checks(quad, {"max_rotation_deg": 135.0, "static_rotation_deg": math.nan})
    assert c["stays_over"] == ""                               # failed static solve: no verdict
    span = design_checks(_scene("quad", **{"model.formulation": "span"}),
                         {"max_rotation_deg": 10.0, "static_rotation_deg": 5.0})
    assert span["check_formulation"] == "span"
    text = describe_checks(span | {"spacer_rated_load_N": None})
    assert [t.split(":")[0] for t in text] == ["roll-over, transient (span)",
                                               "roll-over, permanent (span)", "spacer (span)"]


def test_scene_keys_units_and_plausible_ranges():
    assert preset("quad")["spacer.rated_load"] is None
    assert preset("quad")["model.rotation_limit_deg"] is None
    assert parse_value("spacer.rated_load", "25 kN") == 25000.0
    with pytest.raises(SceneError, match=r"plausible range.*did you mean 25 kN"):
        preset("quad").with_({"spacer.rated_load": 25.0})
    with pytest.raises(SceneError, match=r"model.rotation_limit_deg.*\[10, 360\]"):
        preset("quad").with_({"model.rotation_limit_deg": 1000.0})


def test_keys_command_lists_both(capsys):
    code, out, _ = run_cli(capsys, "keys")
    assert code == 0 and "spacer.rated_load" in out and "model.rotation_limit_deg" in out


def test_simulate_prints_and_returns_the_checks(capsys):
    argv = ["simulate", "--bundle", "quad", "--ice-mm", "40", "--t-end", "1.5",
            "--set", "spacer.rated_load=1kN"]
    code, out, _ = run_cli(capsys, *argv, "--json")
    r = json.loads(out)
    assert r["spacer_utilisation"] == pytest.approx(r["max_spacer_force_N"] / 1000.0)
    assert r["spacer_check"] == ("pass" if r["max_spacer_force_N"] <= 1000.0 else "fail")
    assert r["rolls_over"] == ("yes" if r["max_rotation_deg"] > 90.0 else "no")
    code, text, _ = run_cli(capsys, *argv)
    assert "design check, roll-over, transient (lumped): max rotation" in text
    assert "design check, roll-over, permanent (lumped): static rotation" in text
    assert "of the rated load 1000 N" in text
    code, text, _ = run_cli(capsys, "simulate", "--bundle", "quad", "--t-end", "0.2")
    assert "no rated load given" in text


def test_results_csv_appends_the_check_columns(tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, err = run_cli(capsys, "reproduce", "--bundles", "twin", "--thicknesses", "20",
                                "--method", "reference:LSODA", "--t-end", "0.5", "--workers",
                                "1", "--no-progress", "--out", str(out))
    assert code in (0, 1), stdout + err
    with open(out / "results.csv") as f:
        header = next(csv.reader(f))
    # The existing columns keep their places; the new ones follow them.
    from comparison.formulations import get_formulation
    keys = get_formulation("lumped").metric_keys   # §8, the jump, the clamp force (§15)
    status = header.index("status")
    assert header[:status + 1] == ["engine", "method", *keys, "wall_time_s", "status"]
    assert header[status + 1:status + 11] == ["rotation_limit_deg", "rotation_utilisation",
                                              "rolls_over", "spacer_rated_load_N",
                                              "spacer_utilisation", "spacer_check",
                                              "static_rotation_utilisation", "stays_over",
                                              "check_formulation", "code_version"]
    report = (out / "report.md").read_text()
    assert "## Assumptions and scope" in report and "No conductor torsion" in report
