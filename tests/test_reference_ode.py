"""The reference ODE: Jacobian, conservation, symmetry, statics, convergence of the default."""

import numpy as np
import pytest

from comparison.engines import MethodSpec, run
from comparison.metrics import rotation_deg
from reference.lumping import lump
from reference.ode import Equations, jacobian, mechanical_energy, member_forces, rhs
from reference.result import MethodError, Status
from reference.scene import preset
from reference.solve import solve
from reference.statics import static_equilibrium

from conftest import lumped

UNDAMPED = {"conductor.damping_ratio": 0.0, "spacer.damping_ratio": 0.0,
            "conductor.drag_coefficient": 0.0}


def _fd_jacobian(eq, y, rel=1e-7):
    jac = np.empty((len(y), len(y)))
    for k in range(len(y)):
        h = rel * max(1.0, abs(y[k]))
        up, down = y.copy(), y.copy()
        up[k] += h
        down[k] -= h
        jac[:, k] = (rhs(0.0, up, eq) - rhs(0.0, down, eq)) / (2 * h)
    return jac


@pytest.mark.parametrize("bundle,law,transverse", [
    ("twin", "polynomial", "linear"), ("triple", "polynomial", "linear"),
    ("quad", "polynomial", "linear"), ("quad", "exact", "linear"), ("quad", "exact", "exact")])
@pytest.mark.parametrize("scale", [3e-3, 3e-2])  # cubic branch only / members past the knee
def test_analytic_jacobian_matches_finite_differences(bundle, law, transverse, scale):
    s = lumped(bundle, 40, **{"model.cable_law": law, "model.transverse_law": transverse})
    eq = Equations(s)
    rng = np.random.default_rng(1)
    y = np.concatenate([s.q0, s.v0]) + rng.normal(size=2 * s.n_dof) * scale
    analytic = jacobian(0.0, y, eq)
    numeric = _fd_jacobian(eq, y)
    assert np.max(np.abs(analytic - numeric)) <= 1e-6 * np.max(np.abs(analytic))


@pytest.mark.parametrize("bundle,transverse", [("twin", "linear"), ("quad", "linear"),
                                               ("quad", "exact")])
def test_energy_is_conserved_without_damping(bundle, transverse):
    s = lump(preset(bundle).with_({"ice.thickness": 0.03, "model.transverse_law": transverse,
                                   **UNDAMPED}))
    eq = Equations(s)
    drifts = []
    for rtol in (1e-7, 1e-10):
        tr = solve(s, "DOP853", rtol=rtol, atol=rtol * 1e-2, t_end=2.0)
        energy = mechanical_energy(eq, tr.coordinates, tr.velocities)
        drifts.append(np.max(np.abs(energy / energy[0] - 1.0)))
        assert drifts[-1] <= 100 * rtol
    assert drifts[1] < drifts[0]  # the drift is the integrator's, not the model's


def test_damping_only_removes_energy():
    s = lumped("quad", 30)
    tr = solve(s, "DOP853", rtol=1e-10, atol=1e-12, t_end=3.0)
    energy = mechanical_energy(Equations(s), tr.coordinates, tr.velocities)
    assert np.all(np.diff(energy) <= 1e-9 * energy[0])  # dE/dt = -(dissipated power) <= 0
    assert energy[-1] < 0.8 * energy[0]


def test_quad_shedding_from_2_mirrors_shedding_from_4():
    right = solve(lumped("quad", 30), t_end=4.0)
    left_sys = lumped("quad", 30, **{"ice.shedding_subconductor": 2})
    left = solve(left_sys, t_end=4.0)
    th_r = rotation_deg(lumped("quad", 30), right.coordinates)
    th_l = rotation_deg(left_sys, left.coordinates)
    grid = np.linspace(0.0, 4.0, 2001)
    assert np.max(np.abs(th_r)) > 10.0
    assert np.interp(grid, left.times, th_l) == pytest.approx(-np.interp(grid, right.times, th_r), abs=1e-3)
    assert np.max(np.abs(left.member_forces)) == pytest.approx(np.max(np.abs(right.member_forces)), rel=1e-4)


def test_static_solve_agrees_with_the_end_of_a_long_run():
    s = lumped("triple", 40)
    tr = solve(s, t_end=60.0)
    q, forces = static_equilibrium(s, tr.final_coordinates)
    assert np.max(np.abs(q - tr.final_coordinates)) < 1e-6
    assert abs(rotation_deg(s, q) - rotation_deg(s, tr.final_coordinates)) < 1e-4
    # from a state still swinging (t = 2 s) the solve still lands on the same equilibrium
    swinging = solve(s, t_end=2.0).final_coordinates
    assert np.max(np.abs(swinging - q)) > 1e-2
    q_swing, _ = static_equilibrium(s, swinging)
    assert np.max(np.abs(q_swing - q)) < 1e-8
    assert np.all(np.isfinite(forces))


@pytest.mark.parametrize("bundle,mm", [("twin", 30), ("triple", 60), ("quad", 10), ("quad", 60)])
def test_default_settings_are_converged(bundle, mm):
    scene = preset(bundle).with_({"ice.thickness": mm / 1000})
    default = run(scene, MethodSpec("reference", "LSODA", {}))
    tight = run(scene, MethodSpec("reference", "LSODA", {"rtol": 1e-8, "atol": 1e-10}))
    a, b = default.metrics, tight.metrics
    assert abs(a["max_rotation_deg"] - b["max_rotation_deg"]) < 0.01
    assert abs(a["static_rotation_deg"] - b["static_rotation_deg"]) < 0.01
    assert abs(a["max_spacer_force_N"] / b["max_spacer_force_N"] - 1) < 1e-3


def test_force_peak_is_refined_between_samples():
    s = lumped("triple", 30)
    tr = solve(s, t_end=0.2)
    forces = np.abs(tr.member_forces).max(axis=1)
    k = int(np.argmax(forces))
    assert 0.015 <= tr.times[k] <= 0.055  # the impact peak of docs/model.md §8
    # the peak sample is off the regular grid: it was located on the dense output
    assert not np.isclose(tr.times[k] / 5e-5, round(tr.times[k] / 5e-5), atol=1e-6)
    assert forces[k] >= forces[k - 1] and forces[k] >= forces[k + 1]


def test_default_lsoda_through_odeint_matches_scipys_lsoda_stepper():
    # The engine runs LSODA through odeint (reference/odeint_run.py); scipy's LSODA class driven
    # by solve_ivp is the same ODEPACK code stepped from Python: an independent route.
    from scipy.integrate import solve_ivp

    s = lumped("quad", 40)
    eq = Equations(s)
    tr = solve(s, t_end=3.0)
    ivp = solve_ivp(rhs, (0.0, 3.0), np.concatenate([s.q0, s.v0]), method="LSODA", args=(eq,),
                    jac=jacobian, rtol=1e-10, atol=1e-12, dense_output=True)
    expected = ivp.sol(tr.times)[: s.n_dof].T
    assert tr.status is Status.SUCCESS and tr.stats["steps"] > 0
    assert np.max(np.abs(tr.coordinates - expected)) < 1e-5 * np.max(np.abs(expected))
    peak = np.abs(member_forces(eq, expected, ivp.sol(tr.times)[s.n_dof:].T)).max()
    assert abs(np.abs(tr.member_forces).max() / peak - 1) < 1e-5


def test_every_method_runs_and_reports_statistics():
    s = lumped("quad", 20)
    for method in ("RK45", "DOP853", "Radau", "BDF", "LSODA"):
        tr = solve(s, method, rtol=1e-5, atol=1e-7, t_end=1.0)
        assert tr.status is Status.SUCCESS and tr.stats["steps"] > 0 and tr.stats["rhs_calls"] > 0
    fd = solve(s, "Radau", rtol=1e-5, atol=1e-7, t_end=1.0, jac="fd")
    assert fd.status is Status.SUCCESS and fd.settings["jacobian"] == "fd"


def test_failures_are_statuses_not_exceptions(monkeypatch):
    s = lumped("quad", 30)
    timed_out = solve(s, "RK45", rtol=1e-12, atol=1e-14, timeout=0.05)
    assert timed_out.status is Status.TIMEOUT and "wall-clock limit" in timed_out.message
    assert 0 < timed_out.times[-1] < 60.0  # partial history kept

    import reference.solve as solve_module
    from reference.ode import rhs as real_rhs

    def poisoned(t, y, eq):  # a model that turns NaN after 10 ms
        return real_rhs(t, y, eq) * (np.nan if t > 0.01 else 1.0)

    monkeypatch.setattr(solve_module, "rhs", poisoned)
    stopped = solve(s, "RK45", t_end=1.0)
    assert stopped.status is Status.SOLVER_STOPPED and "step size" in stopped.message
    diverged = solve(s, "LSODA", t_end=1.0)
    assert diverged.status is Status.DIVERGED and "non-finite" in diverged.message
    assert np.all(np.isfinite(diverged.coordinates))

    def exploding(t, y, eq):  # finite but growing like exp(50 t): a runaway, not a NaN
        return 50.0 * y + 1.0

    monkeypatch.setattr(solve_module, "rhs", exploding)
    runaway = solve(s, "RK45", t_end=60.0)
    assert runaway.status is Status.DIVERGED and "runaway state at t" in runaway.message
    assert runaway.times[-1] < 1.0  # stopped when it ran away, not at t_end
    with pytest.raises(MethodError, match="must be one of RK45, DOP853"):
        solve(s, "Euler")
    with pytest.raises(MethodError, match="rtol"):
        solve(s, rtol=-1.0)


@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
@pytest.mark.parametrize("angle", [10.0, -35.0, 170.0])
def test_rotation_angle_of_a_rigidly_rotated_bundle(bundle, angle):
    """theta of the nominal shape turned rigidly by a known angle, ccw seen with z up."""
    s = lumped(bundle, 30)
    assert rotation_deg(s, _rigidly_rotated(s, angle)) == pytest.approx(angle, abs=1e-9)
    # the bare cable of the twin rising (z decreasing) turns the spacer counter-clockwise
    if bundle == "twin":
        lifted = np.zeros(4)
        lifted[3] = -0.1 - s.z_shift[1]  # subconductor 2 (right) 0.1 m above nominal
        assert rotation_deg(s, lifted) > 0


def _rigidly_rotated(s, angle_deg):
    """Coordinates of the nominal shape turned by ``angle_deg`` ccw (z up) about its centroid."""
    phi = np.radians(angle_deg)
    cx, cz = s.nominal_x.mean(), s.nominal_z.mean()
    x, y = s.nominal_x - cx, -(s.nominal_z - cz)
    xr, yr = np.cos(phi) * x - np.sin(phi) * y, np.sin(phi) * x + np.cos(phi) * y
    return np.concatenate([cx + xr - s.nominal_x, (cz - yr) - s.nominal_z - s.z_shift])


def test_static_angle_stays_on_the_branch_of_the_history():
    """A bundle turning through 180 deg to 200 deg: the static angle is 200, not -160."""
    from comparison.metrics import compute_metrics
    from reference.result import Trajectory
    s = lumped("quad", 30)
    angles = np.linspace(0.0, 200.0, 401)
    q = np.array([_rigidly_rotated(s, a) for a in angles])
    tr = Trajectory("synthetic", "none", {}, angles / 100.0, q, np.zeros_like(q),
                    np.zeros((len(q), 6)), Status.SUCCESS, "made by hand")
    metrics = compute_metrics(s, tr, q[-1], np.zeros(6))
    assert metrics["max_rotation_deg"] == pytest.approx(200.0, abs=1e-9)
    assert metrics["static_rotation_deg"] == pytest.approx(200.0, abs=1e-9)
