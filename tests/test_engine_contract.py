"""The engine contract: each engine's declaration is the one place its methods and settings
live, and a new engine or formulation plugs in through the registries alone."""

import csv
import dataclasses
import inspect
import re

import pytest

from comparison import engines as engines_mod
from comparison.commands.common import _engine_flags
from comparison.engines import (ENGINES, Engine, MethodSpec, check_spec, from_functions,
                                register_engine, run)
from comparison.errors import EngineError
from comparison.formulations import FORMULATIONS, Formulation, formulation_of, register_formulation
from reference import solve as reference_solve
from reference import statics as reference_statics
from reference.lumping import lump
from reference.result import STATS_KEYS
from reference.scene import preset

from conftest import run_cli


def _toy_solve(system, method, **settings):
    # The reference ODE under another name: a third engine that needs no code of its own.
    return dataclasses.replace(reference_solve.solve(system, method, **settings), engine="toy")


@pytest.fixture
def toy_engine():
    """A third engine, registered for one test and removed after it."""
    engine = Engine("toy", {"LSODA": reference_solve.METHODS["LSODA"]}, "LSODA",
                    tuple(s for s in reference_solve.SETTINGS if s.name != "jac"),
                    {"lumped": lambda: from_functions(_toy_solve,
                                                      reference_statics.static_equilibrium)})
    register_engine(engine)
    yield engine
    del ENGINES["toy"]


def test_compare_runs_a_registered_third_engine(toy_engine, capsys):
    code, out, err = run_cli(capsys, "compare", "--bundle", "twin", "--ice-mm", "30", "--t-end",
                             "1", "--method", "reference:LSODA", "--method", "toy:LSODA")
    assert code == 0, err
    assert "toy:LSODA vs reference:LSODA (baseline)" in out and "verdict: AGREE" in out


def test_a_third_engine_refuses_settings_it_does_not_declare(toy_engine, capsys):
    code, _, err = run_cli(capsys, "compare", "--bundle", "twin", "--method", "reference:LSODA",
                           "--method", "toy:LSODA,jac=fd")
    assert code == 2 and err.count("\n") == 1
    assert "KEY one of rtol, atol, step, t_end, timeout, max_step" in err


def test_sweep_runs_a_registered_third_engine(toy_engine, capsys, tmp_path):
    code, _, err = run_cli(capsys, "sweep", "--bundle", "twin", "--vary", "ice.thickness=0.01,0.03",
                           "--method", "reference:LSODA", "--method", "toy:LSODA", "--t-end", "0.5",
                           "--workers", "1", "--no-progress", "--out", str(tmp_path))
    assert code == 0, err
    with open(tmp_path / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["engine"] for r in rows] == ["reference", "toy"] * 2
    # the same ODE: the same numbers to the last digit
    for ref, toy in zip(rows[::2], rows[1::2]):
        assert ref["max_spacer_force_N"] == toy["max_spacer_force_N"]


@pytest.mark.parametrize("name", ["reference", "multibody"])
def test_declared_settings_are_exactly_the_solve_keywords(name):
    engine = ENGINES[name]
    solve = {"reference": reference_solve.solve}.get(name)
    if solve is None:
        from multibody.solve import solve
    keywords = [p for p, v in inspect.signature(solve).parameters.items()
                if v.kind is inspect.Parameter.KEYWORD_ONLY]
    # The lumped formulation's solver takes exactly the settings declared for it ...
    assert sorted(engine.settings_for("lumped")) == sorted(keywords)
    for s in engine.settings:
        if s.choices and s.name in keywords:  # a named choice's default is its first choice
            assert inspect.signature(solve).parameters[s.name].default == s.choices[0]
    # ... every formulation's solver takes every setting declared for it (a declared setting
    # never reaches a solver as an unexpected keyword), and each declared setting is taken by
    # some formulation.
    taken = set()
    for formulation in engine.implementations:
        run = engine.implementation(formulation).solve
        accepted = {p for p, v in inspect.signature(run).parameters.items()
                    if v.kind is inspect.Parameter.KEYWORD_ONLY}
        assert set(engine.settings_for(formulation)) <= accepted, formulation
        taken |= set(engine.settings_for(formulation))
    assert taken == {s.name for s in engine.settings}


def test_command_line_flags_come_from_the_declarations():
    from multibody.methods import USER_FUNCTIONS
    assert _engine_flags() == {"jac": ("reference",), "uf": ("multibody",)}
    assert ENGINES["reference"].setting("jac").choices == reference_solve.JACOBIANS
    assert ENGINES["multibody"].setting("uf").choices == USER_FUNCTIONS


@pytest.mark.parametrize("spec,match", [
    (MethodSpec("reference", "RK99"), "reference method = 'RK99': must be one of RK45"),
    (MethodSpec("multibody", "DOPRI5", {"jac": "fd"}), "multibody setting 'jac': must be one of"),
    (MethodSpec("multibody", "DOPRI5", {"uf": "c"}), "uf (--uf) = 'c': must be one of symbolic, python"),
    (MethodSpec("reference", "LSODA", {"rtol": -1.0}), "rtol (--rtol) = -1.0: must be a finite number > 0"),
])
def test_check_spec_refuses_before_any_solve(spec, match):
    with pytest.raises(EngineError, match=re.escape(match)):
        check_spec(spec)


@pytest.mark.parametrize("spec", [MethodSpec("reference", "Radau", {"t_end": 0.2}),
                                  MethodSpec("reference", "RK4", {"t_end": 0.05}),
                                  MethodSpec("multibody", "DOPRI5", {"t_end": 0.2}),
                                  MethodSpec("multibody", "GeneralizedAlpha", {"t_end": 0.05})])
def test_every_engine_reports_every_stats_key(spec):
    stats = run(preset("twin"), spec).trajectory.stats
    assert set(STATS_KEYS) <= set(stats)
    assert stats["steps"] > 0  # a count every engine knows


def test_formulation_is_lumped_while_scenes_name_none():
    assert formulation_of(preset("quad")) == "lumped"
    assert formulation_of(preset("quad").with_({"model.formulation": "span"})) == "span"
    assert formulation_of(preset("quad").with_({"spacer.model": "frame"})) == "lumped-frame"
    span_frame = preset("quad").with_({"model.formulation": "span", "spacer.model": "frame"})
    assert formulation_of(span_frame) == "span-frame"
    assert list(FORMULATIONS) == ["lumped", "span", "lumped-frame", "span-frame"]


def test_a_spacer_model_no_formulation_takes_is_refused_not_run_as_bars(monkeypatch):
    # Without a formulation that selects it, span + frame must not fall back to the span's
    # bars: the registry without its span-frame entry refuses the scene.
    monkeypatch.delitem(FORMULATIONS, "span-frame")
    scene = preset("quad").with_({"model.formulation": "span", "spacer.model": "frame"})
    with pytest.raises(EngineError, match="no formulation takes model.formulation = 'span', "
                                          "spacer.model = 'frame'"):
        formulation_of(scene)


def test_a_formulation_plugs_in_through_its_registry(monkeypatch):
    # A second formulation (here the lumped system measured by one metric only) and an engine
    # that implements only it: run() builds, integrates and measures through them alone.
    def metrics(system, trajectory, static):
        return {"final_time_s": float(trajectory.times[-1])}

    monkeypatch.setitem(FORMULATIONS, "toy", Formulation("toy", lump, metrics, ("final_time_s",)))
    monkeypatch.setitem(ENGINES, "toy", Engine(
        "toy", reference_solve.METHODS, "LSODA", reference_solve.SETTINGS,
        {"toy": lambda: from_functions(_toy_solve, reference_statics.static_equilibrium)}))
    monkeypatch.setattr(engines_mod, "formulation_of", lambda scene: "toy")
    outcome = run(preset("twin"), MethodSpec("toy", "LSODA", {"t_end": 0.1}))
    assert outcome.metrics == {"final_time_s": 0.1} and outcome.ok
    with pytest.raises(EngineError, match="does not implement the 'toy' formulation"):
        run(preset("twin"), MethodSpec("reference", "LSODA", {"t_end": 0.1}))
    with pytest.raises(EngineError, match="already registered"):
        register_formulation(Formulation("lumped", lump, metrics, ()))
