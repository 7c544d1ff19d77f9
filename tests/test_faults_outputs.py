"""Outputs probed before work and replaced atomically (issue 23): the animation and the
solution file never follow a link at their name and never leave a truncated file; an output
name that is a directory is found before the first run; readings and adequacy clean their dead
temporaries; a stale agreement.csv of an earlier sweep does not stay beside new results.
"""

import os
import socket
import subprocess
import sys

import numpy as np
import pytest

from comparison.output.animation import SectionFrames, write_animation
from tests.conftest import run_cli


def _frames(n_f: int = 4) -> SectionFrames:
    t = np.linspace(0.0, 0.3, n_f)
    pos = np.zeros((n_f, 1, 2, 2))
    pos[:, 0, 1, 0] = 0.5
    pos[:, 0, 1, 1] = 0.1 * np.sin(t)
    return SectionFrames(t, pos, np.array([[0, 1]]), np.ones((n_f, 1, 1)), np.zeros((n_f, 1)),
                         np.array([0.05, 0.03]), 1, ("mid-span",), "test")


def test_the_animation_replaces_a_link_at_its_name_never_the_file_behind_it(tmp_path):
    victim = tmp_path / "precious.txt"
    victim.write_text("keep me")
    target = tmp_path / "out" / "anim.gif"
    target.parent.mkdir()
    target.symlink_to(victim)
    write_animation(_frames(), target)
    assert victim.read_text() == "keep me"
    assert not target.is_symlink() and target.read_bytes()[:3] == b"GIF"


def test_a_failure_while_drawing_leaves_the_old_animation_whole(tmp_path, monkeypatch):
    from matplotlib import animation

    target = tmp_path / "anim.gif"
    write_animation(_frames(), target)
    good = target.read_bytes()
    calls = []
    real = animation.PillowWriter.grab_frame

    def failing(self, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt   # a Ctrl-C mid-drawing
        return real(self, **kwargs)

    monkeypatch.setattr(animation.PillowWriter, "grab_frame", failing)
    with pytest.raises(KeyboardInterrupt):
        write_animation(_frames(8), target)
    assert target.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.gif"]


SWEEP = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01", "--method",
         "reference:LSODA", "--t-end", "0.1", "--workers", "1", "--no-progress"]


@pytest.mark.parametrize("name", ["results.csv", "report.html", "sweep_metrics.png"])
def test_an_output_name_that_is_a_directory_is_found_before_the_first_run(tmp_path, capsys,
                                                                          counted_runs, name):
    (tmp_path / name).mkdir()
    code, _, err = run_cli(capsys, *SWEEP, "--out", str(tmp_path))
    assert code == 2, err
    assert name in err and ".tmp" not in err and "Traceback" not in err
    assert err.count("\n") == 1
    assert counted_runs == []


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


@pytest.mark.parametrize("argv", [
    ["readings", "--bundles", "twin", "--thicknesses", "10", "--t-end", "0.05"],
    ["adequacy", "--bundles", "twin", "--thicknesses", "30", "--span-t-end", "0.05",
     "--lumped-t-end", "0.05", "--segments", "8", "--check-segments", "8"],
], ids=["readings", "adequacy"])
def test_readings_and_adequacy_clean_their_dead_temporaries(tmp_path, capsys, argv):
    host, dead = socket.gethostname(), _dead_pid()
    name = "readings.csv" if argv[0] == "readings" else "adequacy.csv"
    leftover = tmp_path / f".{name}~{host}~{dead}~q1w2e3.tmp"
    users = tmp_path / ".draft.tmp"
    for p in (leftover, users):
        p.write_bytes(b"x")
    code, _, err = run_cli(capsys, *argv, "--workers", "1", "--no-progress", "--out",
                           str(tmp_path), "--store", str(tmp_path / "nonexistent" / "s"))
    # The run itself need not succeed at 50 ms (exit 3): what matters is the directory.
    assert code in (0, 3), err
    assert not leftover.exists() and users.exists()


def test_a_stale_agreement_table_of_an_earlier_sweep_is_removed(tmp_path, capsys):
    two = [*SWEEP[:5], "--method", "reference:LSODA", "--method", "reference:Radau",
           "--t-end", "0.1", "--workers", "1", "--no-progress", "--out", str(tmp_path)]
    assert run_cli(capsys, *two)[0] in (0, 1)
    assert (tmp_path / "agreement.csv").is_file()
    code, _, err = run_cli(capsys, *SWEEP, "--out", str(tmp_path))
    assert code == 0, err
    assert not (tmp_path / "agreement.csv").exists()


def test_a_solution_file_that_is_a_directory_is_found_before_the_run(tmp_path, capsys,
                                                                     monkeypatch):
    from comparison.commands import simulate as simulate_cmd

    calls = []
    monkeypatch.setattr(simulate_cmd, "run", lambda *a, **k: calls.append(1))
    (tmp_path / "sol.txt").mkdir()
    code, _, err = run_cli(capsys, "simulate", "--bundle", "twin", "--engine", "multibody",
                           "--t-end", "0.05", "--solution-file", str(tmp_path / "sol.txt"))
    assert code == 2, err
    assert "--solution-file" in err and "sol.txt" in err and "Traceback" not in err
    assert calls == []


def test_the_solution_file_replaces_a_link_at_its_name(tmp_path, capsys):
    victim = tmp_path / "precious.txt"
    victim.write_text("keep me")
    target = tmp_path / "sol.txt"
    target.symlink_to(victim)
    code, _, err = run_cli(capsys, "simulate", "--bundle", "twin", "--engine", "multibody",
                           "--t-end", "0.05", "--solution-file", str(target))
    assert code == 0, err
    assert victim.read_text() == "keep me"
    assert not target.is_symlink() and target.stat().st_size > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["precious.txt", "sol.txt"]
    assert os.access(target, os.R_OK)
