"""The reference span engine (docs/model.md §13): forces, sparse Jacobian, runs, statics, symmetry."""

import dataclasses
import math

import numpy as np
import pytest

from reference.result import MethodError, Status
from reference.scene import preset
from reference.span_ode import (SpanEquations, energy, jacobian, jacobian_sparsity,
                                link_tensions, member_forces, nodal_forces, rhs,
                                support_reactions)
from reference.span_solve import solve_span, static_span
from reference.span_system import build_span

SMALL = {"span.segments": 6, "spacer.positions": (0.5,)}


def _small(bundle="quad", **changes):
    return build_span(preset(bundle).with_({**SMALL, **changes}))


def _unshed(system):
    """The same chains with no shedding: every node keeps its iced mass and weight."""
    return dataclasses.replace(system, mass=system.mass_iced,
                               weight=system.mass_iced * system.gravity)


def test_sparse_jacobian_matches_central_differences():
    system = _small(**{"spacer.positions": (1 / 3, 0.5)})
    eq = SpanEquations(system)
    rng = np.random.default_rng(7)
    dof = system.n_dof
    # Members past their critical elongation and back, links moving: every branch is seen.
    y = np.concatenate([rng.normal(0.0, 0.02, dof), rng.normal(0.0, 0.3, dof)])
    exact = jacobian(0.0, y, eq).toarray()
    numeric = np.empty_like(exact)
    h = 1e-7
    for k in range(2 * dof):
        step = np.zeros(2 * dof)
        step[k] = h
        numeric[:, k] = (rhs(0.0, y + step, eq) - rhs(0.0, y - step, eq)) / (2 * h)
    assert np.max(np.abs(exact - numeric)) < 1e-7 * np.max(np.abs(numeric))
    pattern = jacobian_sparsity(eq).toarray() != 0
    assert np.all(pattern[np.abs(numeric) > 1e-12 * np.abs(numeric).max()])  # no structural nonzero missing
    assert pattern.mean() < 0.1  # and it is sparse


def test_iced_statics_are_a_rest_state_of_the_forces():
    system = _unshed(build_span(preset("quad").with_({"spacer.positions": (0.25, 0.5, 0.75)})))
    zero = np.zeros(system.n_dof)
    assert np.max(np.abs(nodal_forces(SpanEquations(system), zero, zero))) < 1e-6  # [N]


def test_forces_at_rest_from_the_engine_elements():
    """Support reactions carry each chain's weight and the chain's H; no member is loaded."""
    system = _small()
    eq = SpanEquations(system)
    zero = np.zeros(system.n_dof)
    reactions = support_reactions(eq, zero, zero)
    np.testing.assert_allclose(reactions[..., 2].sum(axis=-1), system.mass_iced.sum(axis=1)
                               * system.gravity, rtol=1e-9)
    np.testing.assert_allclose(reactions[:, 0, 1], system.iced_tension, rtol=1e-9)
    np.testing.assert_allclose(reactions[:, 1, 1], -system.iced_tension, rtol=1e-9)
    np.testing.assert_allclose(member_forces(eq, zero, zero), 0.0, atol=1e-6)
    tension = link_tensions(eq, zero, zero)
    end = math.hypot(system.iced_tension, 0.5 * system.mass_iced[0].sum() * system.gravity)
    assert tension.max() == pytest.approx(end, rel=1e-9)


@pytest.mark.parametrize("method,atol", [("Radau", None), ("DOP853", 1e-11)])
def test_without_shedding_the_chain_stays_at_rest(method, atol):
    system = _unshed(_small())
    # DOP853 at an atol well below the 1e-9 m asked: its error control lets q wander by ~atol.
    trajectory = solve_span(system, method, atol=atol, t_end=5.0)
    assert trajectory.status is Status.SUCCESS
    assert np.max(np.abs(trajectory.coordinates)) < 1e-9


def test_trajectory_layout_follows_the_contract():
    system = _small(**{"spacer.positions": (1 / 3, 2 / 3)})
    trajectory = solve_span(system, "Radau", t_end=0.3)
    n_t = len(trajectory.times)
    assert trajectory.status is Status.SUCCESS
    assert trajectory.coordinates.shape == (n_t, 3 * 4 * 5) == trajectory.velocities.shape
    assert trajectory.member_forces.shape == (n_t, 2 * 6)
    assert trajectory.extras["max_link_tension_N"].shape == (n_t,)
    assert trajectory.extras["support_reactions_N"].shape == (n_t, 4, 2, 3)
    np.testing.assert_allclose(trajectory.coordinates[0], 0.0)
    # Station-major: the first 6 columns are the members of station 2 (s = 1/3 of N = 6).
    q, v = trajectory.coordinates[-1], trajectory.velocities[-1]
    eq = SpanEquations(system)
    np.testing.assert_allclose(trajectory.member_forces[-1], member_forces(eq, q, v))
    np.testing.assert_allclose(trajectory.extras["support_reactions_N"][-1],
                               support_reactions(eq, q, v))
    assert trajectory.extras["max_link_tension_N"][-1] == pytest.approx(link_tensions(eq, q, v).max())
    assert np.all(np.diff(trajectory.times) > 0)


def test_energy_is_conserved_without_damping():
    system = _small(**{"conductor.damping_ratio": 0.0, "conductor.drag_coefficient": 0.0,
                       "spacer.damping_ratio": 0.0, "span.axial_damping_ratio": 0.0})
    assert np.all(system.dashpot == 0) and np.all(system.drag == 0) and system.link_damping == 0
    rtol = 1e-9
    trajectory = solve_span(system, "DOP853", rtol=rtol, atol=1e-11, t_end=1.0)
    eq = SpanEquations(system)
    e = energy(eq, trajectory.coordinates, trajectory.velocities)
    kinetic = 0.5 * np.sum(np.repeat(system.mass.ravel(), 3) * trajectory.velocities**2, axis=1)
    assert kinetic.max() > 1e3  # the shedding really moves the chains [J]
    # Within the integrator's tolerance: the drift stays below 10 rtol of the energy that moves.
    assert np.max(np.abs(e - e[0])) < 10 * rtol * kinetic.max()


def test_explicit_and_implicit_methods_agree():
    system = _small()
    a = solve_span(system, "Radau", rtol=1e-8, atol=1e-10, t_end=1.0)
    b = solve_span(system, "DOP853", rtol=1e-8, atol=1e-10, t_end=1.0)
    c = solve_span(system, "BDF", rtol=1e-8, atol=1e-10, t_end=1.0, jac="fd")
    for other in (b, c):
        assert other.times.shape == a.times.shape or other.times[-1] == a.times[-1]
        assert np.max(np.abs(other.coordinates[-1] - a.coordinates[-1])) < 1e-5


def test_mirror_symmetry_of_quad_shedding_from_2_and_4():
    """Shedding from bottom-left (2) and bottom-right (4) are mirror images about x = l_s/2."""
    left = _small(**{"ice.shedding_subconductor": 2})
    right = _small(**{"ice.shedding_subconductor": 4})
    # 0.5 s: past the impact peak (at 17 ms here) and the first swing of every subconductor.
    a = solve_span(left, "Radau", rtol=1e-8, atol=1e-10, t_end=0.5)
    b = solve_span(right, "Radau", rtol=1e-8, atol=1e-10, t_end=0.5)
    mirror = [2, 3, 0, 1]  # subconductor i of one is mirror[i] of the other
    qa = a.coordinates[-1].reshape(4, 5, 3)
    qb = b.coordinates[-1].reshape(4, 5, 3)[mirror]
    np.testing.assert_allclose(qa[..., 0], -qb[..., 0], atol=1e-6)
    np.testing.assert_allclose(qa[..., 1:], qb[..., 1:], atol=1e-6)
    assert np.max(np.abs(a.member_forces)) == pytest.approx(np.max(np.abs(b.member_forces)),
                                                            rel=1e-5)


def test_static_solve_finds_the_iced_rest_state_and_a_balanced_shed_state():
    system = _unshed(_small())
    rng = np.random.default_rng(3)
    q, forces = static_span(system, rng.normal(0.0, 0.05, system.n_dof))
    assert np.max(np.abs(q)) < 1e-6 and np.max(np.abs(forces)) < 1e-2
    shed = _small()
    q1, f1 = static_span(shed, np.zeros(shed.n_dof))
    q2, f2 = static_span(shed, rng.normal(0.0, 0.05, shed.n_dof))
    zero = np.zeros(shed.n_dof)
    assert np.max(np.abs(nodal_forces(SpanEquations(shed), q1, zero))) <= 1e-3
    np.testing.assert_allclose(q1, q2, atol=1e-6)
    assert np.max(np.abs(f1)) > 10.0  # the bare chain hangs on the spacer


def test_bad_method_and_settings_are_method_errors():
    system = _small()
    for kwargs in ({"method": "Euler"}, {"jac": "numeric"}, {"t_end": -1.0}, {"rtol": 0.0}):
        with pytest.raises(MethodError):
            solve_span(system, **kwargs)


def test_timeout_is_a_status():
    trajectory = solve_span(_small(), "DOP853", t_end=20.0, timeout=0.05)
    assert trajectory.status is Status.TIMEOUT and "wall-clock limit" in trajectory.message
