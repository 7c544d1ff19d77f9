"""``simulate --out`` and ``--json`` members: every file of one run, checked against the run."""

import csv
import json

import numpy as np
import pytest

from comparison.engines import MethodSpec, run
from comparison.output.plots.run import settling_time
from comparison.output.run_files import member_loads
from reference.scene import preset

from conftest import run_cli

SHORT = ["--t-end", "1.0"]


def test_member_loads_by_hand():
    # Two members, hand-made histories: the peaks, their signs and times are read off directly.
    t = np.array([0.0, 0.1, 0.2, 0.3])
    f = np.array([[0.0, 0.0], [5.0, -2.0], [-3.0, -7.0], [1.0, -1.0]])
    loads = member_loads(t, f, ["1-2", "1-3"], np.array([1.5, -0.5]))
    assert loads["1-2"] == {"peak_tension_N": 5.0, "time_of_peak_tension_s": 0.1,
                            "peak_compression_N": 3.0, "time_of_peak_compression_s": 0.2,
                            "static_force_N": 1.5}
    assert loads["1-3"]["peak_tension_N"] == 0.0          # never in tension
    assert np.isnan(loads["1-3"]["time_of_peak_tension_s"])
    assert loads["1-3"]["peak_compression_N"] == 7.0
    assert str(loads["1-3"]["peak_tension_N"]) == "0.0"   # not "-0.0"
    assert np.isnan(member_loads(t, f, ["a", "b"], None)["a"]["static_force_N"])


def test_settling_time_of_a_decaying_oscillation():
    # theta = exp(-t) cos(2 pi t): the envelope exp(-t) falls below 5 % of 1 at t = ln 20.
    t = np.linspace(0.0, 20.0, 200_001)
    theta = np.exp(-t) * np.cos(2 * np.pi * t)
    assert settling_time(t, theta) == pytest.approx(np.log(20.0), abs=1.0)
    assert settling_time(t, theta) < np.log(20.0) + 1e-9


def test_json_members_match_the_run_and_the_max_metric(capsys):
    code, out, _ = run_cli(capsys, "simulate", "--bundle", "quad", "--ice-mm", "30", *SHORT,
                           "--json")
    assert code == 0
    record = json.loads(out)
    members = record["members"]
    assert list(members) == ["1-2", "1-3", "1-4", "2-3", "2-4", "3-4"]
    # The largest peak over members and signs is the §8 max |force|, at its time.
    peaks = [(max(m["peak_tension_N"], m["peak_compression_N"]), m) for m in members.values()]
    top, m = max(peaks, key=lambda p: p[0])
    assert top == pytest.approx(record["max_spacer_force_N"], rel=1e-12)
    when = (m["time_of_peak_tension_s"] if m["peak_tension_N"] >= m["peak_compression_N"]
            else m["time_of_peak_compression_s"])
    assert when == pytest.approx(record["time_of_max_spacer_force_s"])
    assert max(abs(m["static_force_N"]) for m in members.values()) == pytest.approx(
        record["static_max_spacer_force_N"], rel=1e-12)
    assert record["line"].startswith("Bersfort")


def test_out_writes_every_file_consistent_with_the_run(tmp_path, capsys):
    out = tmp_path / "run"
    code, stdout, _ = run_cli(capsys, "simulate", "--scenario", "docs/examples/drake_line.toml",
                              *SHORT, "--out", str(out))
    assert code == 0
    assert "Drake (ACSR 26/7)" in stdout and "history.csv" in stdout
    for name in ("history.csv", "members.csv", "history.png", "static_positions.png", "run.json"):
        assert (out / name).stat().st_size > 0, name
    with open(out / "history.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["t_s", "theta_deg", "x1_m", "x2_m", "x3_m", "x4_m", "z1_m", "z2_m",
                             "z3_m", "z4_m", "F1-2_N", "F1-3_N", "F1-4_N", "F2-3_N", "F2-4_N",
                             "F3-4_N", "code_version"]
    run_json = json.loads((out / "run.json").read_text())
    theta = np.array([float(r["theta_deg"]) for r in rows])
    forces = np.array([[float(r[f"F{m}_N"]) for m in ("1-2", "1-3", "1-4", "2-3", "2-4", "3-4")]
                       for r in rows])
    force = forces[:, 0]
    assert np.max(np.abs(theta)) == pytest.approx(run_json["max_rotation_deg"], rel=1e-9)
    assert np.max(np.abs(forces)) == pytest.approx(run_json["max_spacer_force_N"], rel=1e-9)
    # z4 starts at the sag difference (the bare cable released from the iced position, §7).
    z4 = np.array([float(r["z4_m"]) for r in rows])
    assert z4[0] == pytest.approx(run_json["sag_difference_m"], rel=1e-9)
    # The jump: how far z4 rose from there (its lowest value), as the history shows it.
    assert run_json["max_jump_m"] == pytest.approx(z4[0] - z4.min(), rel=1e-8)
    with open(out / "members.csv") as f:
        member = next(csv.DictReader(f))
    assert member["member"] == "1-2"
    assert float(member["peak_tension_N"]) == pytest.approx(max(0.0, force.max()), rel=1e-9)
    assert rows[0]["code_version"] == member["code_version"] == run_json["code_version"]


def test_unwritable_out_is_exit_2_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, stdout, err = run_cli(capsys, "simulate", "--bundle", "twin", *SHORT,
                                "--out", str(blocker / "sub"))
    assert code == 2 and "--out" in err and stdout == ""


def test_span_formulation_writes_every_file(tmp_path):
    from comparison.output.run_files import RUN_FILES, write_run_files
    from comparison.run_summary import run_sections

    scene = preset("quad").with_({"model.formulation": "span", "span.segments": 8,
                                  "spacer.positions": (0.25, 0.5, 0.75)})
    outcome = run(scene, MethodSpec("reference", "Radau", {"t_end": 0.3}))
    record = {**run_sections(outcome)}
    written = write_run_files(outcome, record, tmp_path, title="t")
    assert written == list(RUN_FILES) and all((tmp_path / f).is_file() for f in RUN_FILES)
    # Members: every spacer's, the reporting (mid-span) station's first.
    labels = list(record["members"])
    assert len(labels) == 3 * 6 and labels[0] == "s0.5:1-2" and labels[6] == "s0.25:1-2"
    # Static forces: the static solver's, station-major in system.stations order (0.25, 0.5,
    # 0.75), so the mid-span spacer's are its second block of six.
    by_station = outcome.static_forces.reshape(3, 6)
    assert [record["members"][f"s0.5:{m}"]["static_force_N"]
            for m in ("1-2", "1-3", "1-4", "2-3", "2-4", "3-4")] == list(by_station[1])
    assert record["members"]["s0.75:3-4"]["static_force_N"] == by_station[2][5]
    # The largest member peak is the §8 peak spacer force (over every spacer's members).
    peaks = [max(m["peak_tension_N"], m["peak_compression_N"]) for m in record["members"].values()]
    assert max(peaks) == pytest.approx(outcome.metrics["max_spacer_force_N"], rel=1e-12)
    with open(tmp_path / "history.csv") as f:
        header = f.readline().strip().split(",")
    assert header[:2] == ["t_s", "theta_deg"] and "z4_m" in header and "Fs0.75:3-4_N" in header


def test_the_history_of_a_propagating_shed_shows_the_wave(tmp_path, capsys, monkeypatch):
    """simulate --out on a wave (docs/model.md §16): history.png carries the share of the
    shedding span already bare, at the release times of §16's rule: the node whose static
    position along the span is y_j is bare from |y_j - L/2| / v_s on."""
    from comparison.output.plots import run as plots
    from reference.span_system import build_span

    drawn = []
    monkeypatch.setattr(plots, "_draw_wave", lambda ax, wave, t_max: drawn.append(wave))
    code, out, err = run_cli(capsys, "simulate", "--bundle", "single", "--ice-mm", "30",
                             "--set", "model.formulation=span", "--set", "span.segments=8",
                             "--set", "shedding.mode=propagating", "--set", "shedding.speed=50",
                             "--t-end", "1.5", "--out", str(tmp_path))
    assert code == 0, err
    assert (tmp_path / "history.png").is_file() and len(drawn) == 2   # both rotation panels
    times, share = drawn[0]
    chain = build_span(preset("single").with_({"ice.thickness": 0.03, "span.segments": 8,
                                               "model.formulation": "span"}))
    y = chain.free_static_positions[0, :, 1]                       # the 7 free nodes [m]
    assert np.allclose(times, np.sort(np.abs(y - 100.0) / 50.0), atol=1e-9)
    assert share.tolist() == [100.0 * k / 7 for k in range(1, 8)]
    assert "roll-over (span): not applicable (a single conductor" in out
