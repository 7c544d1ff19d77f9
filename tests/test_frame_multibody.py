"""The Exudyn frame model (rigid bodies and joints, docs/model.md §15) against independent routes.

The virtual IEC 61854 stiffness-damping test against the scene's K_theta and loss factor; the
hinge user function against the law's slopes; which Exudyn solvers take joints; the all-iced
statics of Exudyn's static solver against the reference's root solve; and the two engines'
runs within the engine bar, clamp forces through their two routes (Newton's law of the mass in
the reference, the clamp joint's constraint force here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import exudyn as exu
from exudyn.itemInterface import (MarkerNodeCoordinate, Mass1D, Node1D, NodeGenericData,
                                  NodePointGround, ObjectConnectorCoordinateSpringDamperExt)

from comparison.agreement import ENGINE_TOLERANCES, compare_outcomes
from comparison.engines import MethodSpec, run
from multibody.frame_build import build_frame as build_model
from multibody.frame_solve import iced_state, released_model, solve_frame
from multibody.hinge_test import stiffness_damping_test
from multibody.laws import PLAIN_MATH, hinge_law, hinge_resisting_torque
from multibody.methods import JOINT_METHODS, METHODS
from multibody.settings import quiet, silent_settings
from reference.frame_ode import reported_coordinates
from reference.frame_solve import iced_equilibrium
from reference.frame_system import build_frame
from reference.scene import preset

from conftest import run_cli


def frame(bundle="quad", **keys):
    return build_frame(preset(bundle).with_({"spacer.model": "frame", **keys}))


@pytest.mark.parametrize("frequency_hz", [0.5, 1.0, 3.0])
def test_the_virtual_stiffness_damping_test_returns_k_theta_and_the_loss_factor(frequency_hz):
    # IEC 61854 in the model: frame held, arm driven psi = Psi sin(omega t) below the stop; the
    # drive's constraint force (its Lagrange multiplier) gives K_theta from the in-phase part
    # (after the arm's J omega^2) and tan alpha = c_theta omega / K_theta from the quadrature.
    f = frame(**{"spacer.hinge_stiffness": 2500.0, "spacer.hinge_damping": 80.0})
    result = stiffness_damping_test(f, frequency_hz=frequency_hz)
    omega = 2 * math.pi * frequency_hz
    assert result.stiffness == pytest.approx(2500.0, rel=0.01)
    assert result.loss_factor == pytest.approx(80.0 * omega / 2500.0, rel=0.01)
    # The inertia correction is real: without it the in-phase part is K - J omega^2.
    assert result.in_phase / (0.5 * f.block_angle) == pytest.approx(
        2500.0 - result.arm_inertia * omega**2, rel=0.01)


@pytest.mark.parametrize("mode", ["python", "symbolic"])
def test_the_hinge_user_function_is_the_law_with_its_stop(mode):
    f = frame()
    law = hinge_law(f)
    if mode == "python":
        def torque(psi):
            return hinge_resisting_torque(PLAIN_MATH, law, psi, 0.0)
    else:
        model = build_model(f, graphics=False)
        uf = model.keep_alive[-1]                  # the last hinge's recorded expression tree

        def torque(psi):
            return uf.Evaluate(model.mbs, 0.0, 0, psi, 0.0, 0.0, 0.0, 0.0)
    h = 1e-7
    for psi, slope in ((0.5 * f.block_angle, f.hinge_stiffness),
                       (1.3 * f.block_angle, f.hinge_stiffness + f.stop_stiffness),
                       (-1.3 * f.block_angle, f.hinge_stiffness + f.stop_stiffness)):
        assert (torque(psi + h) - torque(psi - h)) / (2 * h) == pytest.approx(slope, rel=1e-5)
    assert hinge_resisting_torque(PLAIN_MATH, law, 0.0, 2.0) == pytest.approx(2.0 * f.hinge_damping)


def test_exudyns_own_limit_stop_connector_is_not_the_hinge_law():
    # Why the hinge law is a user function: CoordinateSpringDamperExt's stops switch on a
    # contact state the solver keeps, not on the coordinate itself.  Read from a given state
    # past the stop it returns the elastomer's force alone.
    f = frame()
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    node = mbs.AddNode(Node1D(referenceCoordinates=[0.0]))
    mbs.AddObject(Mass1D(nodeNumber=node, mass=1.0))
    data = mbs.AddNode(NodeGenericData(initialCoordinates=[0.0] * 3, numberOfDataCoordinates=3))
    markers = [mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n, coordinate=0))
               for n in (ground, node)]
    ext = mbs.AddObject(ObjectConnectorCoordinateSpringDamperExt(
        markerNumbers=markers, nodeNumber=data, stiffness=f.hinge_stiffness,
        useLimitStops=True, limitStopsUpper=f.block_angle, limitStopsLower=-f.block_angle,
        limitStopsStiffness=f.stop_stiffness))
    mbs.Assemble()
    psi = 1.1 * f.block_angle
    mbs.systemData.SetODE2Coordinates([psi], configuration=exu.ConfigurationType.Current)
    native = float(np.ravel(mbs.GetObjectOutput(ext, exu.OutputVariableType.Force))[0])
    law = hinge_resisting_torque(PLAIN_MATH, hinge_law(f), psi, 0.0)
    assert native == pytest.approx(f.hinge_stiffness * psi)
    assert law > 100 * native                     # the law's stop: 5e6 x 0.1 psi_b on top


def test_only_the_implicit_integrators_take_joints():
    # JOINT_METHODS is what Exudyn itself accepts: every other method refuses the frame model.
    for method in METHODS:
        model = released_model(frame("twin"), graphics=False)
        ss = silent_settings(sensors=False)
        ss.timeIntegration.solverType = getattr(exu.DynamicSolverType, method)
        ss.timeIntegration.endTime = 1e-3
        ss.timeIntegration.numberOfSteps = 10
        with quiet():
            if method in JOINT_METHODS:
                model.mbs.SolveDynamic(ss)
            else:
                with pytest.raises(exu.ModelError, match="constraints that cannot be solved"):
                    model.mbs.SolveDynamic(ss)


def test_a_method_that_does_not_take_joints_is_refused_before_any_run(capsys, tmp_path):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "quad", "--engine", "multibody",
                             "--method", "DOPRI5", "--set", "spacer.model=frame",
                             "--out", str(tmp_path / "out"))
    assert code == 2 and "Traceback" not in err
    assert "GeneralizedAlpha, TrapezoidalIndex2" in err and "joint constraints" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_exudyns_static_solver_finds_the_references_iced_state():
    # Two static solvers (Exudyn's Newton on the DAE, scipy's root on the minimal coordinates).
    f = frame()
    _, absolute = iced_state(f)                      # Exudyn frame (x, y up)
    q = iced_equilibrium(f)
    coords, _ = reported_coordinates(f, q, np.zeros_like(q), f.iced_cables)
    x = f.nominal_x + coords[:4]
    z = f.nominal_z + coords[4:]
    assert absolute[:, 0] == pytest.approx(x, abs=1e-9)
    assert -absolute[:, 1] == pytest.approx(z, abs=1e-9)
    assert np.mean(z - f.nominal_z) == pytest.approx(0.01795, abs=5e-5)    # MODEL.md §15


def test_the_engines_agree_on_the_impact_of_the_quad():
    # The first 0.3 s: the release, the arms' first strikes on their stops and the peak clamp
    # force (0.118 s); the clamp forces come through two routes (Newton's law of the mass in
    # the reference, the clamp joint's constraint force in Exudyn).
    scene = preset("quad").with_({"spacer.model": "frame"})
    outcomes = [run(scene, MethodSpec("reference", "LSODA", {"t_end": 0.3})),
                run(scene, MethodSpec("multibody", "GeneralizedAlpha", {"t_end": 0.3}))]
    (pair,) = compare_outcomes(outcomes, ENGINE_TOLERANCES)
    assert pair.passed, pair.failures()
    judged = {m.key for m in pair.metrics if m.verdict != "info"}
    assert {"max_clamp_force_N", "max_hinge_torque_Nm", "max_hinge_rotation_deg"} <= judged
    reference, multibody = (o.metrics for o in outcomes)
    assert reference["max_clamp_force_N"] == pytest.approx(23.66e3, rel=2e-3)
    assert multibody["max_clamp_force_N"] == pytest.approx(reference["max_clamp_force_N"], rel=1e-3)


def test_a_python_user_function_run_is_the_symbolic_one():
    f = frame("triple")
    python = solve_frame(f, t_end=0.02, uf="python")
    symbolic = solve_frame(f, t_end=0.02, uf="symbolic")
    assert python.coordinates == pytest.approx(symbolic.coordinates, abs=1e-12)
    assert python.member_forces == pytest.approx(symbolic.member_forces, rel=1e-9, abs=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
@pytest.mark.parametrize("ice_mm", [10, 30, 60])
def test_the_engines_agree_on_the_frame_model(bundle, ice_mm):
    scene = preset(bundle).with_({"spacer.model": "frame", "ice.thickness": ice_mm / 1000})
    outcomes = [run(scene, MethodSpec("reference", "LSODA", {"t_end": 10.0})),
                run(scene, MethodSpec("multibody", "GeneralizedAlpha", {"t_end": 10.0}))]
    (pair,) = compare_outcomes(outcomes, ENGINE_TOLERANCES)
    assert pair.passed, pair.failures()
