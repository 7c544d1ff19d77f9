"""The integrators' plain-float right-hand side and Jacobian equal the array form of reference.ode."""

import numpy as np
import pytest

from reference.ode import (Equations, force_jacobians, jacobian, member_kinematics, nodal_forces,
                           rhs)

from conftest import lumped


def _array_rhs(eq, y):
    n2 = eq.system.n_dof
    q, v = y[:n2], y[n2:]
    return np.concatenate([v, nodal_forces(eq, q, v) * eq.inv_mass])


def _array_jacobian(eq, y):
    n2 = eq.system.n_dof
    kq, kv = force_jacobians(eq, y[:n2], y[n2:])
    inv_m = eq.inv_mass[:, None]
    return np.block([[np.zeros((n2, n2)), np.eye(n2)], [inv_m * kq, inv_m * kv]])


def _states(system, scale, count=8):
    rng = np.random.default_rng(7)
    base = np.concatenate([system.q0, system.v0])
    return [base + rng.normal(size=base.size) * scale for _ in range(count)]


def _reading(law="polynomial", transverse="linear", **more):
    return {"model.cable_law": law, "model.transverse_law": transverse, **more}


@pytest.mark.parametrize("bundle,changes", [
    ("twin", _reading()), ("triple", _reading()), ("quad", _reading()),
    ("twin", _reading("exact")), ("quad", _reading("exact")),
    ("twin", _reading(transverse="exact")), ("triple", _reading("exact", "exact")),
    ("quad", _reading(transverse="exact")),
    ("quad", _reading(**{"spacer.diagonal_constants": "member-length"})),
    ("quad", _reading(**{"model.ice_stiffness": "composite"}))])
@pytest.mark.parametrize("scale", [3e-3, 3e-2])  # cubic branch only / members past the knee
def test_plain_float_path_equals_the_array_form(bundle, changes, scale):
    s = lumped(bundle, 40, **changes)
    eq = Equations(s)
    branches = set()
    for y in _states(s, scale):
        expected = _array_rhs(eq, y)
        np.testing.assert_allclose(rhs(0.0, y, eq), expected, rtol=0,
                                   atol=1e-12 * np.max(np.abs(expected)))
        expected_jac = _array_jacobian(eq, y)
        np.testing.assert_allclose(jacobian(0.0, y, eq), expected_jac, rtol=0,
                                   atol=1e-12 * np.max(np.abs(expected_jac)))
        elongation = member_kinematics(eq, y[:s.n_dof], y[s.n_dof:])[3]
        branches.update((np.abs(elongation) < s.critical_elongation).tolist())
    # The states reach the spacer-law branch the scale is meant to reach.
    assert (True in branches) if scale < 1e-2 else (False in branches)
