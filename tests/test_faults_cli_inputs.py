"""CLI inputs that used to be resolved silently or crash (issue 23): every command's --help,
empty strings for path and address flags, duplicates and contradictions (exit 2 naming both).
"""

import pytest

from comparison.cli import build_parser
from comparison.commands import COMMANDS
from tests.conftest import run_cli


def _names():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return list(sub.choices)


@pytest.mark.parametrize("command", _names())
def test_every_command_prints_its_help(capsys, command):
    code, out, err = run_cli(capsys, command, "--help")
    assert code == 0, err
    assert "usage: spacer-xcheck " + command in out and "Traceback" not in err
    assert len(COMMANDS) == len(_names())


def _refused(capsys, *argv):
    code, _, err = run_cli(capsys, *argv)
    assert code == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


SWEEP = ["sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01", "--method",
         "reference:LSODA", "--t-end", "0.1", "--workers", "1", "--no-progress"]


@pytest.mark.parametrize("argv,flag", [
    ([*SWEEP, "--out", ""], "--out"),
    ([*SWEEP, "--store", ""], "--store"),
    ([*SWEEP, "--scheduler", ""], "--scheduler"),
    ([*SWEEP, "--history-at", ""], "--history-at"),
    (["simulate", "--bundle", "twin", "--t-end", "0.1", "--out", ""], "--out"),
    (["simulate", "--scenario", "", "--bundle", "twin", "--t-end", "0.1"], "--scenario"),
    (["simulate", "--bundle", "twin", "--engine", "multibody", "--t-end", "0.1",
      "--solution-file", ""], "--solution-file"),
    (["reproduce", "--bundles", "twin", "--thicknesses", "10", "--t-end", "0.1",
      "--history-scene", ""], "--history-scene"),
    (["stability", "--bundle", "twin", "--quick", "--out", ""], "--out"),
    (["work-precision", "--bundle", "twin", "--quick", "--out", ""], "--out"),
    (["readings", "--bundles", "twin", "--thicknesses", "10", "--store", ""], "--store"),
    (["adequacy", "--bundles", "twin", "--thicknesses", "30", "--out", ""], "--out"),
], ids=["sweep-out", "sweep-store", "scheduler", "history-at", "simulate-out", "scenario",
        "solution-file", "history-scene", "stability-out", "wp-out", "readings-store",
        "adequacy-out"])
def test_an_empty_path_or_address_is_an_error_not_a_default(tmp_path, capsys, monkeypatch,
                                                            counted_runs, argv, flag):
    monkeypatch.chdir(tmp_path)
    err = _refused(capsys, *argv)
    assert flag in err and "empty" in err
    assert counted_runs == []
    assert list(tmp_path.iterdir()) == []   # nothing written into the current directory


@pytest.mark.parametrize("argv,named", [
    # the same method twice (also in another case) in sweep and reproduce
    ([*SWEEP[:5], "--method", "reference:LSODA", "--method", "reference:LSODA", "--t-end", "0.1"],
     ["reference:LSODA"]),
    ([*SWEEP[:5], "--method", "reference:Radau", "--method", "reference:radau", "--t-end", "0.1"],
     ["reference:Radau", "reference:radau"]),
    (["reproduce", "--bundles", "twin", "--thicknesses", "10", "--method", "multibody:DOPRI5",
      "--method", "multibody", "--t-end", "0.1"], ["multibody:DOPRI5", "multibody"]),
    # work-precision scenes given twice
    (["work-precision", "--bundle", "twin", "twin", "--quick"], ["twin"]),
    (["work-precision", "--bundle", "twin", "--ice-mm", "10", "10.0", "--quick"], ["10"]),
    # case-insensitive names in a --vary list
    (["sweep", "--bundle", "twin", "--vary", "conductor.name=Drake,drake", "--t-end", "0.1"],
     ["Drake", "drake"]),
    # --vary of one bare-state key beside another one fixed
    (["sweep", "--bundle", "twin", "--set", "span.bare_tension=20000", "--vary",
      "span.bare_sag=5,6", "--t-end", "0.1"], ["span.bare_sag", "span.bare_tension"]),
    # --vary conductor.name over explicit conductor keys
    (["sweep", "--bundle", "twin", "--set", "conductor.diameter=0.03", "--vary",
      "conductor.name=Drake,Cardinal", "--t-end", "0.1"], ["conductor.name", "conductor.diameter"]),
    # --vary bundle over an explicit shedding subconductor
    (["sweep", "--bundle", "twin", "--set", "ice.shedding_subconductor=1", "--vary",
      "bundle=twin,quad", "--t-end", "0.1"], ["bundle", "ice.shedding_subconductor"]),
], ids=["sweep-method-twice", "sweep-method-case", "reproduce-default-twice", "wp-bundle-twice",
        "wp-ice-twice", "vary-name-case", "vary-bare-state", "vary-name-over-keys",
        "vary-bundle-over-shedding"])
def test_duplicates_and_contradictions_are_exit_2_naming_both(tmp_path, capsys, counted_runs,
                                                              argv, named):
    err = _refused(capsys, *argv, "--out", str(tmp_path))
    for name in named:
        assert name in err, err
    assert counted_runs == []


def test_a_scenarios_conductor_keys_are_not_replaced_by_a_conductor_name_flag(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text('bundle = "twin"\n[conductor]\nname = "Drake"\ndiameter = 0.03\n')
    err = _refused(capsys, "explain", "--scenario", str(path), "--set", "conductor.name=Cardinal")
    assert "conductor.name" in err and "conductor.diameter" in err


def test_an_error_of_check_thicknesses_names_that_flag(tmp_path, capsys):
    err = _refused(capsys, "adequacy", "--bundles", "twin", "--thicknesses", "30",
                   "--check-thicknesses", "30,30", "--out", str(tmp_path))
    assert "--check-thicknesses" in err
    err = _refused(capsys, "adequacy", "--bundles", "twin", "--thicknesses", "30",
                   "--check-thicknesses", "500", "--out", str(tmp_path))
    assert "--check-thicknesses" in err
