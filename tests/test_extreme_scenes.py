"""Physically extreme but valid scenes either solve or fail with a status and a reason."""

import json

import numpy as np
import pytest

from comparison.engines import MethodSpec, run
from reference.result import Status
from reference.scene import preset

from conftest import run_cli

EXTREME = {
    "100 mm ice": {"ice.thickness": 0.100},
    "200 mm ice (the upper bound)": {"ice.thickness": 0.200},
    "10 m span": {"span.length": 10.0, "span.bare_sag": 0.2},
    "very soft spacer": {"spacer.youngs_modulus": 1e6},
    "no damping at all": {"conductor.damping_ratio": 0.0, "spacer.damping_ratio": 0.0,
                          "conductor.drag_coefficient": 0.0},
    "no ice": {"ice.thickness": 0.0},
}


@pytest.mark.parametrize("engine", ["reference", "multibody"])
@pytest.mark.parametrize("name", sorted(EXTREME))
def test_extreme_scene_solves_or_reports(name, engine):
    scene = preset("quad").with_(EXTREME[name])
    outcome = run(scene, MethodSpec(engine, "LSODA" if engine == "reference" else "DOPRI5",
                                    {"t_end": 5.0, "timeout": 60.0}))
    traj = outcome.trajectory
    if traj.status is Status.SUCCESS:
        assert np.all(np.isfinite(traj.coordinates)) and np.all(np.isfinite(traj.member_forces))
        assert np.isfinite(outcome.metrics["max_rotation_deg"])
    else:
        assert traj.message  # a failure always says why


def test_no_ice_means_no_motion():
    outcome = run(preset("twin").with_({"ice.thickness": 0.0}), MethodSpec("reference", "LSODA", {"t_end": 2.0}))
    assert outcome.metrics["max_rotation_deg"] == 0.0 and outcome.metrics["max_spacer_force_N"] == 0.0


def test_runaway_run_is_stopped_by_the_wall_clock_limit(capsys):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "quad", "--ice-mm", "100", "--engine",
                             "multibody", "--uf", "python", "--method", "RK44", "--step", "1e-6",
                             "--timeout", "0.5", "--json")
    record = json.loads(out)
    assert code == 3 and record["status"] == "timeout"
    assert err.startswith("spacer-xcheck simulate: solver failure:") and err.count("\n") == 1
