"""Design checks: utilisation against spacer.rated_load, roll-over against the rotation limit."""

import csv
import json
import math

import pytest

from comparison.design import NO_RATED_LOAD, design_checks, rotation_limit_deg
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
    assert "design check, rotation:" in text and "of the rated load 1000 N" in text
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
    # The existing columns keep their places; the new ones follow them (the metrics are the
    # lumped bars model's: §8 and, since docs/model.md §15, max_clamp_force_N).
    from comparison.frame_metrics import BARS_KEYS
    status = header.index("status")
    assert header[:status + 1] == ["engine", "method", *BARS_KEYS, "wall_time_s", "status"]
    assert header[status + 1:status + 8] == ["rotation_limit_deg", "rotation_utilisation",
                                             "rolls_over", "spacer_rated_load_N",
                                             "spacer_utilisation", "spacer_check",
                                             "code_version"]
    report = (out / "report.md").read_text()
    assert "## Assumptions and scope" in report and "No conductor torsion" in report
