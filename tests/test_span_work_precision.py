"""The span's work-precision study (comparison.studies.span_work_precision, issue 21 item 2):
its lines are what the engines take, its quick study writes its files, resumes from the store,
and measures every error against a reference that a direct run reproduces."""

from __future__ import annotations

import math

import pytest

from comparison.api import simulate
from comparison.commands.work_precision import LINE_STUDIES, LINE_STUDY_T_END_S, _design
from comparison.studies.span_work_precision import GA_LATE_FACTOR, GA_NEWTON_TOL_N, LINES, SPAN
from conftest import run_cli, run_quick_line_study

CHANGES = {"model.formulation": "span", "span.segments": 4}
SMALL = tuple(word for key, value in CHANGES.items() for word in ("--set", f"{key}={value}"))


def test_every_line_asks_the_engine_for_what_its_method_takes():
    from comparison.engines import check_formulation, check_spec
    for line in LINES:
        for value in line.values:
            spec = line.spec(value, 1.0)
            check_spec(spec)                     # raises on an undeclared setting
            check_formulation(spec, "span")      # and on one the span does not take
    ga = next(line for line in LINES if line.method == "GeneralizedAlpha")
    assert ga.spec(2e-4, 5.0).settings == {"t_end": 5.0, "step": 2e-4,
                                           "late_step": pytest.approx(GA_LATE_FACTOR * 2e-4),
                                           "newton_tol": GA_NEWTON_TOL_N}
    assert ga.label == "multibody:GeneralizedAlpha late_step=25×step newton_tol=0.0001"


def test_the_registered_designs_are_the_studies_and_their_end_time_is_the_help_texts():
    designs = {form: _design(where) for form, where in LINE_STUDIES.items()}
    assert designs["span"] is SPAN and designs["lumped-frame"].name == "frame"
    assert {d.t_end for d in designs.values()} == {LINE_STUDY_T_END_S}


def test_the_force_bar_is_relative_and_the_rotation_bar_absolute():
    reference = {"max_rotation_deg": 100.0, "static_rotation_deg": 80.0,
                 "max_spacer_force_N": 1e4}
    inside = {"max_rotation_deg": 100.049, "static_rotation_deg": 80.0,
              "max_spacer_force_N": 1.0049e4}
    assert SPAN.within_bar(SPAN.relative_errors(inside, reference), reference)
    for key, value in (("max_rotation_deg", 100.051), ("max_spacer_force_N", 1.0051e4)):
        errors = SPAN.relative_errors({**inside, key: value}, reference)
        assert not SPAN.within_bar(errors, reference), key
    assert math.isnan(SPAN.relative_errors({}, reference)["peak_spacer_force"])


def test_the_quick_study_writes_its_files_resumes_and_its_reference_is_a_direct_run(tmp_path,
                                                                                   capsys):
    argv = ("--bundle", "twin", "--ice-mm", "30", *SMALL, "--t-end", "0.2")
    stem = "work_precision_span_twin_30mm"
    rows, out = run_quick_line_study(capsys, tmp_path, stem, *argv)
    assert [r["line"] for r in rows] == ["reference:Radau"] * 2 + [
        "multibody:GeneralizedAlpha late_step=25×step newton_tol=0.0001"] * 2
    assert all(r["status"] == "success" and float(r["cpu_s"]) > 0 for r in rows)
    # Every error is a real difference from the reference, below 1 %, and the finer point of
    # each line is closer on the max rotation.
    for a, b in ((rows[0], rows[1]), (rows[2], rows[3])):
        assert 0 < float(b["max_rotation_err"]) < float(a["max_rotation_err"]) < 1e-2
        assert float(b["peak_spacer_force_err"]) < 1e-2
    assert "4 points (6 runs computed, 0 from the store)" in out
    # The errors again from direct runs of the reference and of the finest GeneralizedAlpha
    # point (the API, not the study's sweep, store or error code).
    reference = simulate(bundle="twin", ice_mm=30, changes=CHANGES, engine="reference",
                         method="Radau", rtol=1e-10, atol=1e-12, t_end=0.2).metrics
    finest = simulate(bundle="twin", ice_mm=30, changes=CHANGES, engine="multibody",
                      method="GeneralizedAlpha", step=2e-4, late_step=GA_LATE_FACTOR * 2e-4,
                      newton_tol=GA_NEWTON_TOL_N, t_end=0.2).metrics
    md = (tmp_path / f"{stem}.md").read_text(encoding="utf-8")
    assert f"max rotation {reference['max_rotation_deg']:.4f}°" in md
    for measure, key in (("max_rotation", "max_rotation_deg"),
                         ("peak_spacer_force", "max_spacer_force_N")):
        direct = abs(finest[key] - reference[key]) / abs(reference[key])
        assert float(rows[3][f"{measure}_err"]) == pytest.approx(direct, rel=1e-3), measure
    _, out = run_quick_line_study(capsys, tmp_path, stem, *argv)
    assert "4 points (0 runs computed, 6 from the store)" in out


@pytest.mark.parametrize("value", ["-1", "0"])
def test_a_bad_end_time_is_one_line(tmp_path, capsys, value):
    code, out, err = run_cli(capsys, "work-precision", "--quick", "--bundle", "twin", *SMALL,
                             "--t-end", value, "--out", str(tmp_path))
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "--t-end" in err
