"""The reproduce command end to end on a reduced grid, and the §11 claim checks on known data."""

import csv
import dataclasses

import pytest

from comparison.studies.claims import claims
from comparison.store import Store

from conftest import run_cli

PAIR = ["--method", "reference:LSODA", "--method", "reference:DOP853"]
"""Two independent integrators of the reference engine: fast, and they must agree."""


def test_reproduce_writes_every_output_and_resumes(tmp_path, capsys):
    out = tmp_path / "out"
    (tmp_path / "out").mkdir()
    (out / "stability_quad.png").write_bytes(_tiny_png())  # as the stability command would
    argv = ["reproduce", "--out", str(out), "--bundles", "quad", "--thicknesses", "10,60",
            "--t-end", "3", "--workers", "1", "--no-progress", *PAIR]
    code, stdout, err = run_cli(capsys, *argv)
    assert code == 0, stdout + err
    for name in ("fig5_static_positions.png", "fig6_rotation.png", "fig7_peak_spacer_force.png",
                 "history_quad_60mm.png", "results.csv", "agreement.csv", "report.md",
                 "report.html"):
        assert (out / name).stat().st_size > 0, name
    report = (out / "report.md").read_text()
    assert "| # | paper | this run | verdict |" in report
    for number in ("1", "2a", "2b", "2c", "3a", "3b", "4"):
        assert f"\n| {number} | " in report
    assert "quad max rotation 10 mm" in report               # claim 2b evaluated from the runs
    assert "not evaluable" in report                         # twin/triple claims without their runs
    assert "![Stability map of the quad bundle](stability_quad.png)" in report
    assert "work_precision_quad_40mm.png in this directory" in report
    assert "numpy" in report and "scipy" in report and "exudyn" in report
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 5 and "<table>" in html
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and {r["method"] for r in rows} == {"LSODA", "DOP853"}
    assert "max_spacer_force_N" in rows[0] and rows[0]["status"] == "success"
    with open(out / "agreement.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["verdict"] for r in rows] == ["agree", "agree"]
    assert "4 computed" in stdout and "quad      60 mm  agree" in stdout

    code, stdout, _ = run_cli(capsys, *argv)
    assert code == 0 and "0 computed, 4 from the store" in stdout


def test_reproduce_exit_1_on_disagreement(tmp_path, capsys):
    argv = ["reproduce", "--out", str(tmp_path), "--bundles", "twin", "--thicknesses", "20",
            "--t-end", "2", "--workers", "1", "--no-progress", "--method", "reference:LSODA",
            "--method", "reference:RK45,rtol=1e-3,atol=1e-3", "--tol-force-rel", "0",
            "--tube-force-rel", "0"]
    code, stdout, _ = run_cli(capsys, *argv)
    assert code == 1 and "disagree" in stdout
    with open(tmp_path / "agreement.csv") as f:
        assert next(csv.DictReader(f))["max_spacer_force_N_verdict"] == "fail"


@pytest.mark.parametrize("extra, message", [
    (["--bundles", "hexa"], "--bundles: 'hexa'"),
    (["--thicknesses", "10,x"], "comma-separated"),
    (["--thicknesses", "500"], "in [0, 200] mm"),
    (["--history-scene", "quad:45"], "not in the sweep"),
    (["--history-scene", "quad"], "BUNDLE:MM"),
    (["--workers", "0"], "workers (--workers) = 0: must be in [1, 1024]"),
    (["--t-end", "-1"], "t_end (--t-end) = -1.0"),
    (["--method", "reference:Nope"], "must be one of"),
])
def test_reproduce_bad_input_exit_2(tmp_path, capsys, extra, message):
    code, _, err = run_cli(capsys, "reproduce", "--out", str(tmp_path), *extra)
    assert code == 2 and message in err


def _tiny_png() -> bytes:
    import base64
    return base64.b64decode("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNkYPhf"
                            "DwAChwGA60e6kgAAAABJRU5ErkJggg==")


def _fake(records, bundle, ice_mm, **metrics):
    """A stored-record lookalike with chosen metrics (only what the claims read)."""
    base = records[0]
    shed = {"twin": 2, "triple": 3, "quad": 4}[bundle]    # a valid scene of that bundle
    return dataclasses.replace(base, scene={**base.scene, "bundle": bundle,
                                            "ice.thickness": ice_mm / 1000.0,
                                            "ice.shedding_subconductor": shed},
                               metrics={**base.metrics, **metrics})


@pytest.fixture(scope="module")
def one_record(tmp_path_factory):
    from comparison.engines import MethodSpec
    from comparison.sweep import plan, run_sweep
    from reference.scene import preset
    tasks = plan([preset("quad")], [MethodSpec("reference", "LSODA", {"t_end": 0.3})])
    return list(run_sweep(tasks, Store(tmp_path_factory.mktemp("s")), workers=1, progress=False).records)


def test_claims_follow_the_data(one_record):
    paper_like = []
    for mm, (tw, tr, qu) in {10: (40, 30, 15), 30: (110, 95, 50), 50: (140, 130, 95),
                             60: (150, 145, 110)}.items():
        for bundle, rot, force, static in (("twin", tw, 2.5e3, 88), ("triple", tr, 3e3, 115),
                                           ("quad", qu, 2e3, 89)):
            paper_like.append(_fake(one_record, bundle, mm, max_rotation_deg=rot,
                                    max_spacer_force_N=force, static_rotation_deg=static))
    found = claims(paper_like)
    assert {c.number: c.verdict for c in found} == {
        "1": "reproduced", "2a": "reproduced", "2b": "reproduced", "2c": "reproduced",
        "3a": "reproduced", "3b": "reproduced", "4": "reproduced"}
    assert not any(c.mechanism for c in found)          # nothing fails, nothing to explain

    # Swap the quad and the triple: claims 2a, 3a, 3b and 4 must now fail, from the data alone.
    rename = {"quad": "triple", "triple": "quad"}
    swapped = [_fake(paper_like, rename.get(r.bundle, r.bundle), r.ice_mm) for r in paper_like]
    swapped = [dataclasses.replace(s, metrics=r.metrics) for s, r in zip(swapped, paper_like)]
    verdicts = {c.number: c.verdict for c in claims(swapped)}
    assert verdicts["2a"] == "not reproduced" and verdicts["3a"] == "not reproduced"
    assert verdicts["3b"] == "not reproduced" and verdicts["4"] == "not reproduced"
    assert verdicts["2b"] == "partly reproduced"  # the new "quad" exceeds 90 deg from 30 mm on


def test_claim1_partly_when_one_bundle_falls_short(one_record):
    recs = [_fake(one_record, b, 60, static_rotation_deg=s)
            for b, s in (("twin", 86.6), ("triple", 98.8), ("quad", 91.4))]
    (c1,) = [c for c in claims(recs) if c.number == "1"]
    assert c1.verdict == "partly reproduced" and "82% of 120°" in c1.result


def test_reproduce_default_engines_on_one_scene(tmp_path, capsys):
    """Both engines (reference LSODA, multibody DOPRI5) at their defaults agree on quad 40 mm
    (~5 s: the one cross-engine check of the default suite)."""
    pytest.importorskip("exudyn")
    code, stdout, err = run_cli(capsys, "reproduce", "--out", str(tmp_path), "--bundles", "quad",
                             "--thicknesses", "40", "--workers", "2", "--no-progress")
    assert code == 0, stdout + err


def test_reproduce_when_every_run_fails_still_writes_everything(tmp_path, capsys):
    argv = ["reproduce", "--out", str(tmp_path), "--bundles", "twin", "--thicknesses", "10",
            "--workers", "1", "--no-progress", "--method", "reference:RK45,timeout=1e-9",
            "--method", "reference:DOP853,timeout=1e-9"]
    code, stdout, err = run_cli(capsys, *argv)
    assert code == 3 and "failed" in err
    for name in ("fig5_static_positions.png", "fig6_rotation.png", "results.csv",
                 "agreement.csv", "report.md", "report.html"):
        assert (tmp_path / name).is_file(), name
    report = (tmp_path / "report.md").read_text()
    claim_rows = [line for line in report.splitlines() if line.startswith(("| 1 |", "| 2", "| 3", "| 4 |"))]
    assert len(claim_rows) == 7
    assert all(row.rstrip(" |").endswith("not evaluable (every method)") for row in claim_rows)
    assert "run failed" in report


def test_claims_with_missing_results_say_incomplete(one_record):
    recs = [_fake(one_record, b, 60, static_rotation_deg=s)
            for b, s in (("twin", 86.6), ("triple", float("nan")), ("quad", 91.4))]
    (c1,) = [c for c in claims(recs) if c.number == "1"]
    assert c1.verdict == "reproduced (incomplete)" and "triple: no result" in c1.result
