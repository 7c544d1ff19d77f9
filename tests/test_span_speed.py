"""The span engine's fast paths against independent routes (issue 21, item 1).

* the right-hand side (preallocated node arrays, one pass) against the forces assembled from
  the post-processing helpers (``link_kinematics``, ``member_kinematics``, ``string_forces``:
  separate broadcasting code) and Newton's third law at the supports;
* the fixed-pattern Jacobian against a fresh COO assembly of scipy and central differences;
* the banded Schur-complement solve of Radau's ``c I - J`` against SuperLU on the full matrix,
  and its half-bandwidth against the hand count 3n + 2;
* BandedRadau against scipy's own Radau (SuperLU) over a short run;
* the run's link histories (one pass over all samples) against the per-sample helpers;
* a span run's BLAS threads, seen from inside its right-hand side.
"""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import sparse
from scipy.integrate import RK45, Radau
from scipy.sparse.linalg import splu
from threadpoolctl import threadpool_info, threadpool_limits

from reference.ode import spacer_law
from reference.scene import preset
from reference.span_banded import BandedRadau, SpanBands
from reference.span_solve import BLAS_THREADS, integrate_phases
from reference.span_ode import (SpanEquations, force_jacobians, jacobian, link_histories,
                                link_kinematics, link_law, link_tensions, member_kinematics,
                                nodal_forces, rhs, string_forces, support_reactions)
from reference.span_system import build_span

SCENES = {
    "quad": ("quad", {"span.segments": 8, "spacer.positions": (0.25, 0.5)}),
    "single": ("single", {"span.segments": 8}),
    "twin linear": ("twin", {"span.segments": 6, "span.link_law": "linear"}),
    "section": ("triple", {"span.segments": 4, "section.spans": 3,
                           "section.insulator_length": 3.0}),
}


def _system(name):
    bundle, changes = SCENES[name]
    return build_span(preset(bundle).with_({"ice.thickness": 0.03, "model.formulation": "span",
                                            **changes}))


def _without_members(system):
    """The same chains with no spacer member at all (a SpanSystem the frame model builds)."""
    return dataclasses.replace(system, members=np.zeros((0, 2), dtype=int),
                               rest_length=np.zeros(0), member_scale=np.zeros(0))


def _state(system, scale, seed=3):
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, scale, 2 * system.n_dof)


def _forces_from_helpers(eq, q, v):
    """Nodal forces from the broadcasting post-processing helpers, element by element."""
    s = eq.system
    forces = np.zeros((s.n, s.segments + 1, 3))  # supports included, dropped at the end
    e, length, rate, _ = link_kinematics(eq, q, v)
    pull = link_law(s, length, rate)[..., None] * e  # on each link's start node
    forces[:, :-1] += pull
    forces[:, 1:] -= pull
    if len(s.members):
        em, _, dl, mrate, _ = member_kinematics(eq, q, v)
        axial = spacer_law(s, dl, s.member_scale)[0] + s.spacer_damping * mrate  # (S, m)
        for k, station in enumerate(s.stations):
            for j, (a, b) in enumerate(s.members):
                forces[a, station] += axial[k, j] * em[k, j]
                forces[b, station] -= axial[k, j] * em[k, j]
    if len(s.string_nodes):
        es, _, st = string_forces(eq, q)
        forces[:, list(s.string_nodes)] -= st[..., None] * es
    vel = v.reshape(s.n, s.n_free, 3)
    drag = s.drag[..., None] * np.array([1.0, 0.0, 1.0]) * np.abs(vel) * vel
    forces[:, 1:-1] += -s.dashpot[..., None] * vel - drag
    forces[:, 1:-1, 2] += s.weight
    return forces[:, 1:-1].ravel()


ELEMENT_CASES = [pytest.mark.parametrize("members", ["members", "none"]),
                 pytest.mark.parametrize("name", list(SCENES)),
                 # links taut; many slack, members past dl_0
                 pytest.mark.parametrize("scale", [1e-3, 0.3])]
"""The states a right-hand side is checked on against :func:`_forces_from_helpers`."""


def element_cases(test):
    """The test parametrized over :data:`ELEMENT_CASES`."""
    for mark in ELEMENT_CASES:
        test = mark(test)
    return test


def element_case(name, scale, members):
    """(system, equations, state, largest link tension [N]) of one :data:`ELEMENT_CASES` case.

    Forces are differences of link tensions of ~1e4-1e5 N: round-off is ~1e-11 of the largest.
    """
    system = _system(name)
    if members == "none":
        system = _without_members(system)
    eq = SpanEquations(system)
    y = _state(system, scale)
    dof = system.n_dof
    tension = np.abs(link_law(system, *link_kinematics(eq, y[:dof], y[dof:])[1:3])).max()
    return system, eq, y, tension


@element_cases
def test_right_hand_side_matches_the_element_helpers(name, scale, members):
    system, eq, y, tension = element_case(name, scale, members)
    dof = system.n_dof
    q, v = y[:dof], y[dof:]
    expected = _forces_from_helpers(eq, q, v)
    got = nodal_forces(eq, q, v)
    assert np.max(np.abs(got - expected)) < 1e-12 * tension
    np.testing.assert_array_equal(rhs(0.0, y, eq)[:dof], v)
    np.testing.assert_allclose(rhs(0.0, y, eq)[dof:], got * eq.inv_mass, rtol=1e-15)
    # The buffers hold no state between calls: a second call is the same.
    np.testing.assert_array_equal(nodal_forces(eq, q, v), got)


@pytest.mark.parametrize("name", list(SCENES))
def test_fixed_pattern_jacobian_matches_a_fresh_assembly(name):
    system = _system(name)
    eq = SpanEquations(system)
    dof = system.n_dof
    y = _state(system, 0.05)
    kq, kv = force_jacobians(eq, y[:dof], y[dof:])
    # A fresh COO assembly of the same entries: scipy sums the duplicates.
    values_q, values_v = _entries(eq, y)
    fresh_q = sparse.coo_matrix((values_q, eq.stiffness_entries), shape=(dof, dof)).toarray()
    fresh_v = sparse.coo_matrix((values_v, eq.damping_entries), shape=(dof, dof)).toarray()
    np.testing.assert_allclose(kq.toarray(), fresh_q, rtol=0, atol=1e-12 * np.abs(fresh_q).max())
    np.testing.assert_allclose(kv.toarray(), fresh_v, rtol=0, atol=1e-12 * np.abs(fresh_v).max())
    full = jacobian(0.0, y, eq).toarray()
    inv_m = eq.inv_mass[:, None]
    np.testing.assert_array_equal(full[:dof, :dof], 0.0)
    np.testing.assert_array_equal(full[:dof, dof:], np.eye(dof))
    np.testing.assert_allclose(full[dof:, :dof], inv_m * fresh_q, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(full[dof:, dof:], inv_m * fresh_v, rtol=1e-13, atol=1e-300)
    # And d(dy/dt)/dq by central differences (every branch of a 0.05 m state).
    numeric = np.empty((2 * dof, dof))
    h = 1e-7
    for k in range(dof):
        step = np.zeros(2 * dof)
        step[k] = h
        numeric[:, k] = (rhs(0.0, y + step, eq) - rhs(0.0, y - step, eq)) / (2 * h)
    assert np.max(np.abs(full[:, :dof] - numeric)) < 1e-6 * np.abs(numeric).max()


def _entries(eq, y):
    from reference.span_ode import jacobian_entries
    dof = eq.system.n_dof
    return jacobian_entries(eq, y[:dof], y[dof:])


@pytest.mark.parametrize("name,chains", [("quad", 4), ("single", 1), ("twin linear", 2),
                                         ("section", 3)])
def test_node_major_half_bandwidth_is_three_n_plus_two(name, chains):
    # Node k of chain i sits at 3(k n + i): a link reaches node k+1 of the same chain, 3n
    # further, and its 3x3 block two more columns; a member stays within node k's 3n.
    bands = SpanBands(SpanEquations(_system(name)))
    assert (bands.lower, bands.upper) == (3 * chains + 2, 3 * chains + 2)


@pytest.mark.parametrize("name", list(SCENES))
@pytest.mark.parametrize("shift", [3.64 / 0.02, (2.68 + 3.05j) / 0.4, 3.64 / 5.0])
def test_banded_solve_matches_superlu_on_the_full_matrix(name, shift):
    system = _system(name)
    eq = SpanEquations(system)
    y = _state(system, 0.05)
    full = shift * sparse.identity(2 * system.n_dof, format="csc") - jacobian(0.0, y, eq)
    rng = np.random.default_rng(11)
    b = rng.normal(size=2 * system.n_dof)
    if np.iscomplexobj(shift):
        b = b + 1j * rng.normal(size=b.size)
    expected = splu(sparse.csc_matrix(full)).solve(b)
    got = SpanBands(eq).jacobian(y).factor(shift).solve(b)
    # Backward error (residual against |matrix| |x|) at round-off, as SuperLU's own; the two
    # solutions then agree to the matrix's conditioning (worst at the longest step, 5 s).
    row_sum = abs(full).sum(axis=1).max()
    for x in (got, expected):
        assert np.max(np.abs(full @ x - b)) < 1e-14 * row_sum * np.max(np.abs(x))
    assert np.max(np.abs(got - expected)) < 1e-9 * np.max(np.abs(expected))


@pytest.mark.parametrize("name", ["quad", "section"])
def test_banded_radau_follows_scipys_radau(name):
    system = _system(name)
    eq = SpanEquations(system)
    y0 = np.zeros(2 * system.n_dof)
    options = {"rtol": 1e-5, "atol": 1e-7}
    plain = Radau(lambda t, y: rhs(t, y, eq), 0.0, y0, 0.3,
                  jac=lambda t, y: jacobian(t, y, eq), **options)
    banded = BandedRadau(lambda t, y: rhs(t, y, eq), 0.0, y0, 0.3, equations=eq, **options)
    for solver in (plain, banded):
        while solver.status == "running":
            solver.step()
        assert solver.status == "finished"
    assert banded.nlu > 0 and banded.njev >= 1
    scale = np.max(np.abs(plain.y))
    assert np.max(np.abs(banded.y - plain.y)) < 1e-8 * scale


@pytest.mark.parametrize("name", ["quad", "section"])
def test_link_histories_match_the_per_sample_helpers(name):
    system = _system(name)
    eq = SpanEquations(system)
    dof = system.n_dof
    rng = np.random.default_rng(5)
    states = rng.normal(0.0, 0.2, (7, 2 * dof))  # slack and taut links, strings both ways
    q, v = states[:, :dof], states[:, dof:]
    peak, low, reactions = link_histories(eq, q, v, chunk=3)  # chunks of 3, 3 and 1
    for k in range(len(states)):
        tension = link_tensions(eq, q[k], v[k])
        assert peak[k] == pytest.approx(tension.max(), rel=1e-14)
        assert low[k] == pytest.approx(tension.min(), rel=1e-14, abs=1e-9)
        np.testing.assert_allclose(reactions[k], support_reactions(eq, q[k], v[k]),
                                   rtol=1e-13, atol=1e-9)


def _blas_threads() -> int:
    return max(pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas")


def test_a_span_run_uses_one_blas_thread_whatever_the_caller_set():
    # The caller asks for two threads; inside the run (seen from the right-hand side) BLAS has
    # BLAS_THREADS, and the caller's setting is back afterwards.
    with threadpool_limits(limits=2, user_api="blas"):
        if _blas_threads() != 2:
            pytest.skip("this BLAS does not take a thread count of 2")
        seen = []

        def decay(t, y):
            seen.append(_blas_threads())
            return -y

        stub = SimpleNamespace(release_instants=lambda t_end: ())
        times, *_ = integrate_phases(stub, "RK45", lambda t0: (RK45, decay, {}), np.ones(2),
                                     np.linspace(0.0, 0.1, 3), 0.1, n_dof=1, rtol=1e-6,
                                     atol=1e-9, max_step=np.inf, timeout=None)
        after = _blas_threads()
    assert times[-1] == 0.1 and seen
    assert set(seen) == {BLAS_THREADS} and after == 2
