"""The adequacy study (lumped vs span) on a tiny grid: outputs, resume, the N check, findings;
the full study behind -m slow."""

import csv
import json

import pytest

from comparison.output.adequacy_report import SUMMARY_FILE, metric_table, reproduction_section
from comparison.store import Store
from comparison.studies import adequacy as study

from conftest import run_cli

TINY = ("--bundles", "quad", "--thicknesses", "20,30", "--segments", "8", "--check-segments", "12",
        "--span-t-end", "0.4", "--lumped-t-end", "0.4", "--workers", "1", "--no-progress")


def test_tiny_adequacy_writes_tables_figures_report_and_resumes(capsys, tmp_path):
    code, out, err = run_cli(capsys, "adequacy", "--out", str(tmp_path), *TINY)
    assert code == 0, err
    # 2 scenes x (1 lumped + 4 span variants) + 4 span variants at N = 12 on 30 mm only.
    assert out.startswith("14 runs (14 computed, 0 from the store)")
    for name in ("adequacy.md", "adequacy.html", "adequacy.csv", SUMMARY_FILE,
                 "adequacy_max_rotation.png", "adequacy_static_rotation.png",
                 "adequacy_peak_force.png", "adequacy_histories_30mm.png",
                 "adequacy_theta_along_span.png"):
        assert (tmp_path / name).stat().st_size > 0, name
    report = (tmp_path / "adequacy.md").read_text()
    assert "## peak spacer member force [kN]" in report and "N8−N12" in report
    assert "The paper's claims (docs/model.md §11) in each model" in report
    # The lumped peak at quad 30 mm is the impact spike, which the span does not show.
    assert "impact spike" in report
    rows = list(csv.DictReader(open(tmp_path / "adequacy.csv")))
    assert len(rows) == 14 and {r["status"] for r in rows} == {"success"}

    # A second run computes nothing and writes the same findings.
    summary = (tmp_path / SUMMARY_FILE).read_text()
    code, out, err = run_cli(capsys, "adequacy", "--out", str(tmp_path), *TINY)
    assert code == 0 and out.startswith("14 runs (0 computed, 14 from the store)")
    assert (tmp_path / SUMMARY_FILE).read_text() == summary
    # The reproduction report's section quotes the findings.
    section = reproduction_section(tmp_path)
    assert ("list", json.loads(summary)["findings"]) in section


def test_tables_carry_the_runs_values_and_the_discretisation_error(tmp_path):
    result = study.run_adequacy(["twin"], [30.0], store=Store(tmp_path), segments=8,
                                check_segments=12, span_t_end=0.3, lumped_t_end=0.3, workers=1,
                                progress=False)
    header, rows = metric_table(result, "max_rotation_deg", 1.0)
    (row,) = rows
    assert header[2] == "lumped" and row[2] == f"{result.value('lumped', 'twin', 30, 'max_rotation_deg'):.2f}"
    main = study.VARIANTS[1].name
    n8 = result.value(main, "twin", 30, "max_rotation_deg")
    n12 = result.value(main, "twin", 30, "max_rotation_deg", check=True)
    assert result.discretisation_error(main, "twin", 30, "max_rotation_deg") == abs(n8 - n12)
    assert row[4] == f"{abs(n8 - n12):.2f}"
    # The verdict mark follows the pair's verdict against the 2 deg tolerance.
    assert row[3].endswith("✓" if abs(n8 - row_value(row[2])) <= 2.0 else "✗")
    # The one-spacer, lumped-equivalent run differs from the three-spacer one (not a copy).
    assert result.value(study.VARIANTS[3].name, "twin", 30, "max_rotation_deg") != n8


def row_value(text: str) -> float:
    return float(text.split()[0])


def test_segments_that_cannot_hold_three_spacers_are_exit_2(capsys, tmp_path):
    code, out, err = run_cli(capsys, "adequacy", "--out", str(tmp_path), "--segments", "6")
    assert code == 2 and "segments (--segments) = 6: must be a multiple of 4" in err


@pytest.mark.slow
def test_full_adequacy_study(capsys, tmp_path):
    # The paper grid at N = 20 with the N = 40 check at 30 mm (~5 min on 2 cores).
    code, out, err = run_cli(capsys, "adequacy", "--out", str(tmp_path), "--no-progress")
    assert code == 0, err
    result_rows = list(csv.DictReader(open(tmp_path / "adequacy.csv")))
    assert len(result_rows) == 18 * 5 + 3 * 4
    # Issue 10's convergence bar on quad 30 mm: N = 20 vs 40 within 1 deg and 3 %.
    by = {(r["variant"], r["bundle"], r["ice_mm"], r["segments"]): r for r in result_rows}
    main = study.VARIANTS[1].name
    n20, n40 = by[(main, "quad", "30", "20")], by[(main, "quad", "30", "40")]
    assert abs(float(n20["max_rotation_deg"]) - float(n40["max_rotation_deg"])) < 1.0
    assert abs(float(n20["max_spacer_force_N"]) / float(n40["max_spacer_force_N"]) - 1) < 0.03


SHORT = ("--segments", "8", "--check-segments", "12", "--span-t-end", "0.4",
         "--lumped-t-end", "0.4", "--workers", "1", "--no-progress")


def test_adequacy_on_your_own_line_says_what_it_covered(capsys, tmp_path):
    code, out, err = run_cli(capsys, "adequacy", "--scenario", "docs/examples/drake_line.toml",
                             "--set", "ice.thickness=20mm", "--out", str(tmp_path), *SHORT)
    assert code == 0, err
    # The line's own bundle at the (set) ice thickness: 1 lumped + 4 span + 4 at N = 12.
    assert out.startswith("9 runs (9 computed, 0 from the store)")
    rows = list(csv.DictReader(open(tmp_path / "adequacy.csv")))
    assert {(r["bundle"], r["ice_mm"]) for r in rows} == {("quad", "20")}
    report = (tmp_path / "adequacy.md").read_text()
    assert ("Scenes: Drake (ACSR 26/7), span 400 m; quad; ice thickness 20 mm, span length "
            "400 m") in report
    # Outside the paper's study: the 400 m span and the Δf of this line at 20 mm.
    assert "lie outside the range of the paper's study" in report
    assert "span length 400 m (covered 200 m)" in report and "(covered 0.23-2.00 m)" in report
    assert "| option scenario | docs/examples/drake_line.toml |" in report
    assert "Judged on the paper's sweep only" in report            # no claims on one scene
    store = Store(tmp_path / "store")     # every run is of the scenario's line
    assert {store.get(k).scene["span.length"] for k in store.keys()} == {400.0}


def test_the_paper_grid_lies_inside_its_own_coverage(tmp_path):
    from comparison.output.adequacy_report import coverage_blocks

    result = study.run_adequacy(["quad"], [20.0], store=Store(tmp_path), segments=8,
                                check_segments=12, check_thicknesses_mm=(), span_t_end=0.2,
                                lumped_t_end=0.2, workers=1, progress=False)
    (_, (_, text)) = coverage_blocks(result)
    assert "lie inside the range of the paper's study" in text
    assert result.coverage().ranges["span length"] == (200.0, 200.0)
