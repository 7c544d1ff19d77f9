"""The finite-difference Jacobian on fixed index arrays is scipy's, bit for bit.

Independent route: scipy's own ``num_jac`` with the same sparsity and groups (what Radau and BDF
call when given ``jac_sparsity``), compared entry by entry together with the step factors it
carries to the next call; then whole runs, scipy's solver once with ``jac_sparsity`` and once
with :class:`GroupedDifferences` as ``jac``, compared sample by sample.  A synthetic system
reaches the rare branches: columns whose differences are lost in round-off (num_jac's second
pass), an all-zero column and a column with no entries.
"""

import numpy as np
import pytest
from scipy import sparse
from scipy.integrate import BDF, Radau
from scipy.integrate._ivp.common import num_jac
from scipy.optimize._numdiff import group_columns

from reference.grouped_differences import GroupedDifferences
from reference.scene import preset
from reference.solve import step_loop
from reference.span_frame_ode import SpanFrameEquations, jacobian_sparsity, rhs
from reference.span_frame_solve import iced_equilibrium
from reference.span_frame_system import build_span_frame
from reference.span_ode import SpanEquations
from reference.span_ode import jacobian_sparsity as span_sparsity
from reference.span_ode import rhs as span_rhs
from reference.span_system import build_span

FRAME = {"model.formulation": "span", "spacer.model": "frame", "span.segments": 6}


def _scipy_vectorized(fun):
    # What scipy's OdeSolver builds as fun_vectorized for a function that is not vectorised.
    def vectorized(t, states):
        out = np.empty_like(states)
        for i, state in enumerate(states.T):
            out[:, i] = fun(t, state)
        return out
    return vectorized


class _Counted:
    def __init__(self, fun):
        self.fun, self.calls = fun, 0

    def __call__(self, t, y):
        self.calls += 1
        return self.fun(t, y)


def _assert_scipys_jacobians(fun, pattern, states, atol):
    """Both Jacobians and factors over a sequence of calls (the factor carried along)."""
    counted = _Counted(fun)
    ours = GroupedDifferences(counted, pattern, atol)
    structure = sparse.csc_matrix(pattern)
    groups = group_columns(structure)
    factor = None
    retried = 0
    for y in states:
        before = counted.calls
        theirs, factor = num_jac(_scipy_vectorized(fun), 0.0, y, fun(0.0, y), atol, factor,
                                 (structure, groups))
        mine = ours(0.0, y)
        # f, one right-hand side per group, and any second pass on top.
        retried += counted.calls - before > 1 + groups.max() + 1
        assert np.array_equal(mine.indptr, theirs.indptr)
        assert np.array_equal(mine.indices, theirs.indices)
        assert np.array_equal(mine.data, theirs.data)
        assert np.array_equal(ours.factor, factor)
    return retried


def test_the_span_frame_jacobian_is_scipys():
    system = build_span_frame(preset("quad").with_(FRAME))
    eqf = SpanFrameEquations(system)
    k = eqf.n_minimal
    rng = np.random.default_rng(7)
    rest = iced_equilibrium(system)
    states = [np.concatenate([rest, np.zeros(k)])]
    states += [np.concatenate([rest + 1e-3 * rng.standard_normal(k), 1e-2 * rng.standard_normal(k)])
               for _ in range(4)]
    retried = _assert_scipys_jacobians(lambda t, y: rhs(t, y, eqf), jacobian_sparsity(eqf),
                                       states, 1e-6)
    assert retried >= 1   # the second pass ran on the frames, and matched too


def test_the_rare_columns_are_treated_as_scipy_treats_them():
    # Column 1's entries are all zero, column 4 has none; rows 2-3 of f are large, so the
    # small entries of columns 2-3 are lost in their round-off (the second pass).
    n = 6
    a = np.array([[1.0, 0, 0, 0, 0, 0],
                  [0, 0, 0, 0, 0, 2.0],
                  [3e-12, 0, 1e-9, 0, 0, 0],
                  [0, 0, 2e-10, 1e-13, 0, 0],
                  [0, 0, 0, 0, 0, 5.0],
                  [1.0, 0, 0, 0, 0, 1.0]])
    offset = np.array([0.0, 0.0, 1e8, 1e8, 0.0, 0.0])
    pattern = (np.abs(a) > 0).astype(float)
    pattern[[0, 3], 1] = 1.0                     # structural, but f does not depend on y_1
    rng = np.random.default_rng(2)
    states = [np.zeros(n)] + [rng.standard_normal(n) for _ in range(4)]
    # f_0 = y_0 = 0: scipy's row for the all-zero and the empty column is 0, where f is 0, so
    # their factors stay; another row (f_1 = 2 y_5 != 0) would raise them.
    for y in states:
        y[0] = 0.0
    retried = _assert_scipys_jacobians(lambda t, y: a @ y + offset, pattern, states, 1e-8)
    assert retried >= 1


@pytest.mark.parametrize("solver_class", [Radau, BDF])
def test_a_span_frame_run_with_it_is_the_run_scipy_differences(solver_class):
    system = build_span_frame(preset("twin").with_(FRAME))
    eqf = SpanFrameEquations(system)
    k = eqf.n_minimal

    def f(t, y):
        return rhs(t, y, eqf)

    y0 = np.concatenate([iced_equilibrium(system), np.zeros(k)])
    grid = np.linspace(0.0, 0.3, 31)
    pattern = jacobian_sparsity(eqf)
    runs = [step_loop(solver_class, "run", f, y0, grid, rtol=1e-7, atol=1e-6, max_step=np.inf,
                      timeout=None, n_dof=k, options=options)
            for options in ({"jac_sparsity": pattern},
                            {"jac": GroupedDifferences(f, pattern, 1e-6)})]
    (_, y_scipy, _, status, _, stats_scipy, _), (_, y_ours, _, _, _, stats_ours, _) = runs
    assert status.ok and stats_scipy["jacobians"] > 3
    assert np.array_equal(y_ours, y_scipy)
    assert stats_ours == stats_scipy


def test_a_span_run_on_finite_differences_is_the_run_scipy_differences():
    system = build_span(preset("twin").with_({"model.formulation": "span",
                                              "span.segments": 6}))
    eq = SpanEquations(system)
    n = system.n_dof

    def f(t, y):
        return span_rhs(t, y, eq)

    grid = np.linspace(0.0, 0.5, 26)
    pattern = span_sparsity(eq)
    runs = [step_loop(Radau, "run", f, np.zeros(2 * n), grid, rtol=1e-5, atol=1e-6,
                      max_step=np.inf, timeout=None, n_dof=n, options=options)
            for options in ({"jac_sparsity": pattern},
                            {"jac": GroupedDifferences(f, pattern, 1e-6)})]
    assert runs[0][3].ok and runs[0][5]["jacobians"] > 3
    assert np.array_equal(runs[1][1], runs[0][1])
    assert runs[1][5] == runs[0][5]
