"""Every headline number names its formulation: the span twin beside a lumped run, the caveat
without it, the adequacy study's covered range, and the line statics of every run."""

import json

import pytest

from comparison.line_statics import line_statics
from comparison.studies.adequacy import coverage, paper_coverage
from reference.scene import from_toml, preset

from conftest import run_cli

DRAKE = "docs/examples/drake_line.toml"
QUAD = ["--bundle", "quad", "--ice-mm", "30", "--t-end", "0.5", "--set", "spacer.rated_load=5kN"]


def test_check_formulation_prints_both_and_judges_on_the_span(capsys):
    code, out, err = run_cli(capsys, "simulate", *QUAD, "--check-formulation", "--json")
    assert code == 0, err
    record = json.loads(out)
    check = record["formulation_check"]
    # The span side is the run `simulate --set model.formulation=span` makes on its own.
    code, alone, err = run_cli(capsys, "simulate", *QUAD, "--set", "model.formulation=span",
                               "--json")
    span = json.loads(alone)
    assert check["span"]["max_spacer_force_N"] == span["max_spacer_force_N"]
    assert check["span"]["method"] == span["method"] == "Radau"
    assert check["lumped"]["max_spacer_force_N"] == record["max_spacer_force_N"]
    # The design checks of the record are the span run's, and say so.
    assert record["check_formulation"] == "span" and check["design_checks_judged_on"] == "span"
    assert record["spacer_utilisation"] == pytest.approx(span["max_spacer_force_N"] / 5000.0)
    assert check["lumped"]["spacer_utilisation"] == pytest.approx(
        record["max_spacer_force_N"] / 5000.0)
    # Each verdict follows from its difference and the adequacy tolerance (2 deg, 5 %).
    rows = {m["key"]: m for m in check["metrics"]}
    rot = rows["max_rotation_deg"]
    assert rot["difference"] == pytest.approx(span["max_rotation_deg"] - record["max_rotation_deg"])
    assert rot["verdict"] == ("pass" if abs(rot["difference"]) <= 2.0 else "fail")
    force = rows["max_spacer_force_N"]
    assert force["verdict"] == ("pass" if abs(force["relative"]) <= 0.05 else "fail")
    assert check["verdict"] == ("within" if all(m["verdict"] != "fail" for m in rows.values())
                                else "outside")
    assert "formulation_note" not in record
    code, text, _ = run_cli(capsys, "simulate", *QUAD, "--check-formulation")
    assert "formulation check: lumped (reference:LSODA) against span (reference:Radau)" in text
    assert "design check, spacer (span):" in text and "(not judged) spacer (lumped):" in text


def test_check_formulation_out_writes_the_twin_beside(tmp_path, capsys):
    code, out, err = run_cli(capsys, "simulate", *QUAD, "--check-formulation", "--out",
                             str(tmp_path))
    assert code == 0, err
    assert (tmp_path / "run.json").is_file() and (tmp_path / "span" / "members.csv").is_file()
    assert "span/history.png" in out
    assert json.loads((tmp_path / "run.json").read_text())["formulation_check"]["verdict"]


def test_lumped_run_without_the_twin_carries_the_caveat(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--scenario", DRAKE, "--t-end", "0.3", "--json")
    note = json.loads(out)["formulation_note"]
    assert note.startswith("formulation: lumped")
    # Where the Drake line lies outside the paper's line the study covered (400 m, Δf 3.00 m).
    assert "span length 400 m (covered 200 m)" in note and "Δf 3.00 m (covered 0.23-2.00 m)" in note
    assert "--check-formulation" in note
    code, out, _ = run_cli(capsys, "simulate", *QUAD, "--set", "model.formulation=span", "--json")
    assert json.loads(out)["formulation_note"] is None        # the span run is the better model


def test_coverage_of_the_paper_grid():
    c = paper_coverage()
    assert c.bundles == ("twin", "triple", "quad") and c.ranges["ice thickness"] == (10.0, 60.0)
    assert c.ranges["span length"] == (200.0, 200.0)
    # Δf at the ends: the twin's sag difference at 10 and 60 mm (explain prints the same).
    assert c.ranges["Δf"] == pytest.approx((0.2290, 2.0047), abs=1e-3)
    for bundle in ("twin", "triple", "quad"):
        for mm in (10, 35, 60):
            assert c.outside(preset(bundle).with_({"ice.thickness": mm / 1000})) == []
    outside = c.outside(preset("quad").with_({"ice.thickness": 0.08}))
    assert outside[0].startswith("ice thickness 80 mm (covered 10-60 mm)")
    one = coverage([from_toml(DRAKE)])
    assert one.outside(from_toml(DRAKE)) == []


def test_line_statics_by_hand():
    s = line_statics(from_toml(DRAKE))
    rts, h0, span = 138.8e3, 0.2 * 138.8e3, 400.0
    w_bare = 1.627 * 9.81                                   # Drake 1627 kg/km, N/m
    assert s["bare_tension_N"] == pytest.approx(h0)
    assert s["bare_tension_rts_percent"] == pytest.approx(20.0)
    assert s["bare_sag_m"] == pytest.approx(w_bare * span ** 2 / (8 * h0), rel=1e-9)
    assert s["iced_tension_rts_percent"] == pytest.approx(100 * s["iced_tension_N"] / rts)
    assert s["sag_difference_m"] == pytest.approx(s["iced_sag_m"] - s["bare_sag_m"], rel=1e-9)
    span_twin = line_statics(from_toml(DRAKE).with_({"model.formulation": "span"}))
    assert span_twin == s
