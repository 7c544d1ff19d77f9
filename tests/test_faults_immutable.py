"""An immutable output file is found before any run (issue 23: outputs found impossible after the
run): chattr +i makes a file that neither root nor a rename can replace."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from conftest import run_cli


def _immutable(path) -> bool:
    if shutil.which("chattr") is None:
        return False
    done = subprocess.run(["chattr", "+i", str(path)], capture_output=True)
    return done.returncode == 0


@pytest.mark.parametrize("command, name", [
    (["simulate", "--bundle", "twin", "--t-end", "0.05"], "history.csv"),
    (["reproduce", "--bundles", "twin", "--thicknesses", "10", "--method", "reference:LSODA",
      "--t-end", "0.05", "--workers", "1", "--no-progress"], "results.csv")])
def test_an_immutable_output_file_is_refused_before_any_run(capsys, tmp_path, command, name):
    out = tmp_path / "out"
    out.mkdir()
    target = out / name
    target.write_text("a user's file\n")
    if not _immutable(target):
        pytest.skip("chattr +i is not available here")
    try:
        code, stdout, err = run_cli(capsys, *command, "--out", str(out))
        assert code == 2, stdout + err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert name in err and "cannot be replaced" in err
        assert not (out / "store").exists() or not any((out / "store").glob("*.json"))
        assert target.read_text() == "a user's file\n"
    finally:
        subprocess.run(["chattr", "-i", str(target)], capture_output=True)
