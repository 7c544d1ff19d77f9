"""Physically extreme but valid scenes: each one's expected status, and a physical property
that follows from the scene's change, not from a number recorded from a previous run."""

import functools
import json

import pytest

from comparison.engines import MethodSpec, run
from reference.result import Status
from reference.scene import preset

from conftest import run_cli

T_END = 5.0
METHOD = {"reference": "LSODA", "multibody": "DOPRI5"}


@functools.lru_cache(maxsize=None)
def metrics(engine: str, **changes) -> dict:
    """Metrics of the quad (30 mm unless changed) over 5 s; asserts the run succeeded."""
    outcome = run(preset("quad").with_(changes), MethodSpec(engine, METHOD[engine],
                                                            {"t_end": T_END}))
    assert outcome.trajectory.status is Status.SUCCESS, outcome.trajectory.message
    assert outcome.static_message == "converged"
    return outcome.metrics


def check_heavy_ice(engine):
    # 100 mm is far past the paper's 60 mm, where the quad already settles at ~90 deg: the
    # settled bundle must lie past its 90 deg limit, and the swing overshoots the settled angle.
    m = metrics(engine, **{"ice.thickness": 0.100})
    assert m["static_rotation_deg"] > 90.0
    assert m["max_rotation_deg"] > m["static_rotation_deg"]


def check_heaviest_ice(engine):
    # More ice, more rotation and a harder impact than at 100 mm (monotone in the load).
    m, lighter = metrics(engine, **{"ice.thickness": 0.200}), metrics(engine, **{"ice.thickness": 0.100})
    assert m["max_rotation_deg"] > lighter["max_rotation_deg"]
    assert m["max_spacer_force_N"] > lighter["max_spacer_force_N"]


def check_short_span(engine):
    # Sag difference scales with span^2: a 10 m span (sag 0.2 m) moves a tiny fraction as much.
    m, full = metrics(engine, **{"span.length": 10.0, "span.bare_sag": 0.2}), metrics(engine)
    assert m["sag_difference_m"] < full["sag_difference_m"] / 100
    assert m["max_rotation_deg"] < 1.0


def check_soft_spacer(engine):
    # A spacer 1000x softer rings slower and hits softer: the force peak leaves the 15-55 ms
    # impact window of the stiff spacer (docs/model.md §8) and is lower.
    m, stiff = metrics(engine, **{"spacer.youngs_modulus": 1e6}), metrics(engine)
    assert m["time_of_max_spacer_force_s"] > 0.055
    assert m["max_spacer_force_N"] < stiff["max_spacer_force_N"]


def check_no_damping(engine):
    # Damping takes energy out but cannot move the equilibrium: the same static state, a
    # larger swing.
    m = metrics(engine, **{"conductor.damping_ratio": 0.0, "spacer.damping_ratio": 0.0,
                           "conductor.drag_coefficient": 0.0})
    damped = metrics(engine)
    assert m["static_rotation_deg"] == pytest.approx(damped["static_rotation_deg"], abs=1e-6)
    assert m["max_rotation_deg"] > damped["max_rotation_deg"]


def check_no_ice(engine):
    # Nothing sheds, so nothing moves.
    m = metrics(engine, **{"ice.thickness": 0.0})
    assert m["max_rotation_deg"] == 0.0 and m["max_spacer_force_N"] == 0.0


EXTREME = {
    "100 mm ice": check_heavy_ice,
    "200 mm ice (the upper bound)": check_heaviest_ice,
    "10 m span": check_short_span,
    "very soft spacer": check_soft_spacer,
    "no damping at all": check_no_damping,
    "no ice": check_no_ice,
}


@pytest.mark.parametrize("engine", ["reference", "multibody"])
@pytest.mark.parametrize("name", sorted(EXTREME))
def test_extreme_scene_succeeds_with_its_physics(name, engine):
    EXTREME[name](engine)


def test_runaway_run_is_stopped_by_the_wall_clock_limit(capsys):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "quad", "--ice-mm", "100", "--engine",
                             "multibody", "--uf", "python", "--method", "RK44", "--step", "1e-6",
                             "--timeout", "0.5", "--json")
    record = json.loads(out)
    assert code == 3 and record["status"] == "timeout"
    assert err.startswith("spacer-xcheck simulate: solver failure (lumped):") and err.count("\n") == 1
