"""Radau's linear systems through the Schur complement, banded (``reference/schur_radau.py``).

Independent routes: the full system ``(c I - J) x = b`` solved dense by numpy (LAPACK's getrf on
the whole 2k matrix), for a real and a complex shift, on the finite-difference Jacobian of the
span with frames; whole runs against scipy's own Radau on the same Jacobians, to the
integration tolerance; a structure that is not [[0, I], [A, B]] refused.
"""

import numpy as np
import pytest
from scipy import sparse
from scipy.integrate import Radau

from reference import span_frame_solve
from reference.grouped_differences import GroupedDifferences
from reference.scene import preset
from reference.schur_radau import SchurRadau, SecondOrderBlocks
from reference.solve import step_loop
from reference.span_frame_ode import SpanFrameEquations, jacobian_sparsity, rhs
from reference.span_frame_solve import iced_equilibrium, solve_span_frame
from reference.span_frame_system import build_span_frame

FRAME = {"model.formulation": "span", "spacer.model": "frame", "span.segments": 6}


def _system(bundle="quad", **changes):
    return build_span_frame(preset(bundle).with_({**FRAME, **changes}))


def _problem(bundle="quad", kernel="numpy", **changes):
    system = _system(bundle, **changes)
    eqf = SpanFrameEquations(system, kernel)
    k = eqf.n_minimal

    def f(t, y):
        return rhs(t, y, eqf)

    y0 = np.concatenate([iced_equilibrium(system), np.zeros(k)])
    return f, y0, jacobian_sparsity(eqf), k


@pytest.mark.parametrize("bundle", ["twin", "quad"])
def test_the_reduced_solve_is_the_full_systems(bundle):
    f, y0, pattern, k = _problem(bundle, **{"spacer.positions": (1 / 3, 2 / 3)})
    rng = np.random.default_rng(4)
    y = y0 + np.concatenate([1e-3 * rng.standard_normal(k), 1e-2 * rng.standard_normal(k)])
    jac = GroupedDifferences(f, pattern, 1e-6)(0.0, y)
    blocks = SecondOrderBlocks(jac)
    # Finite differences of y' = U in U are 1 to round-off: the reduced solve takes them as
    # exactly 1, so the full matrix compared against has the exact identity there.
    full = jac.toarray()
    full[:k, k:] = np.eye(k)
    split = blocks.split(jac)
    for c in (3.6e3, 2.7e3 + 1.6e3j):              # Radau's shifts mu / h at h ~ 1e-3 s
        b = rng.standard_normal(2 * k)
        if not np.isrealobj(c):
            b = b + 1j * rng.standard_normal(2 * k)
        got = split.factor(c).solve(b)
        expected = np.linalg.solve(c * np.eye(2 * k) - full, b)
        assert np.max(np.abs(got - expected)) < 1e-11 * np.max(np.abs(expected))


def test_the_renumbering_narrows_the_quad_spans_band():
    # The module's figure: 227 coordinates at N = 20, 30 sub- and super-diagonals (in the
    # chains' own order, frames last, 202 of each).
    eqf = SpanFrameEquations(build_span_frame(preset("quad").with_(
        {"model.formulation": "span", "spacer.model": "frame"})))
    blocks = SecondOrderBlocks(sparse.csc_matrix(jacobian_sparsity(eqf)))
    assert blocks.k == 227 and (blocks.lower, blocks.upper) == (30, 30)


def test_a_structure_that_is_not_second_order_is_refused():
    f, y0, pattern, k = _problem("twin")
    jac = GroupedDifferences(f, pattern, 1e-6)(0.0, y0)
    blocks = SecondOrderBlocks(jac)
    bad = sparse.csc_matrix(jac + sparse.eye(2 * k))            # a diagonal in [0, I]'s 0
    with pytest.raises(ValueError, match=r"not \[\[0, I\], \[A, B\]\]"):
        SecondOrderBlocks(bad)
    with pytest.raises(ValueError, match="changed between calls"):
        blocks.split(bad)


def test_a_run_agrees_with_scipys_radau_on_the_same_jacobians():
    pytest.importorskip("numba")          # the compiled right-hand side: a tenth of the CPU
    f, y0, pattern, k = _problem("triple", kernel="compiled")
    grid = np.linspace(0.0, 0.12, 13)                # the impact and the arms' first strikes
    runs = [step_loop(cls, "run", f, y0, grid, rtol=1e-7, atol=1e-6, max_step=np.inf,
                      timeout=None, n_dof=k, options={"jac": GroupedDifferences(f, pattern, 1e-6)})
            for cls in (Radau, SchurRadau)]
    (_, y_scipy, _, status, _, stats_scipy, _), (_, y_schur, _, status_schur, _, stats, _) = runs
    assert status.ok and status_schur.ok
    # Another summation order: Radau's decisions flip in their last bits and the steps differ
    # by a few. Every coordinate and the chains' velocities agree to 1e-6 of their largest
    # values (rtol 1e-7); the frames' velocities to 1e-3: an arm's rate jumps while it strikes
    # its stop, so the strike's instant, shifted by the tolerance, shows there.
    assert abs(stats["steps"] - stats_scipy["steps"]) <= 0.1 * stats_scipy["steps"]
    n_kept = SpanFrameEquations(_system("triple")).n_kept
    difference = np.max(np.abs(y_schur - y_scipy), axis=0)
    assert np.max(difference[:k]) < 1e-6 * np.max(np.abs(y_scipy[:, :k]))
    assert np.max(difference[k:k + n_kept]) < 1e-6 * np.max(np.abs(y_scipy[:, k:k + n_kept]))
    assert np.max(difference[k + n_kept:]) < 1e-3 * np.max(np.abs(y_scipy[:, k + n_kept:]))


def test_the_span_frames_radau_is_the_schur_one(monkeypatch):
    made = []

    class Recorded(SchurRadau):
        def __init__(self, *args, **kwargs):
            made.append(self)
            super().__init__(*args, **kwargs)

    monkeypatch.setattr(span_frame_solve, "SchurRadau", Recorded)
    run = solve_span_frame(_system("twin"), "Radau", t_end=0.05)
    assert run.status.ok and len(made) == 1
    assert run.stats["lu_decompositions"] == made[0].nlu > 0
