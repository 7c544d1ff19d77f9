"""The compiled Newton iteration of the span's Radau (``reference/span_radau.py``).

* the step: :class:`CompiledRadau`'s copy of scipy's ``Radau._step_impl``, with scipy's own
  iteration plugged in, steps bit for bit as scipy's Radau (the banded solves and Jacobian
  entries the same compiled ones);
* the iteration: one compiled call returns what scipy's ``solve_collocation_system`` returns on
  the same arguments (converged, iterations, rate, stages to round-off), on a step it takes, one
  too long for it, and one whose right-hand side is not finite;
* the dense output: the same interpolant as scipy's, bit for bit, at one time and at many;
* one compile: the kernels are only ever called with one memory layout, also in a run of
  several phases;
* the counts: the right-hand sides of the compiled iteration are counted in ``nfev``.
"""

import numpy as np
import pytest

pytest.importorskip("numba")  # the `fast` and `test` extras install it

from scipy.integrate._ivp import radau  # noqa: E402

from reference.scene import preset  # noqa: E402
from reference.span_banded import BandedRadau  # noqa: E402
from reference.span_kernel import banded_solve, jacobian_entries, span_rhs  # noqa: E402
from reference.span_ode import SpanEquations  # noqa: E402
from reference.span_radau import CompiledRadau, LeanDenseOutput  # noqa: E402
from reference.span_system import build_span  # noqa: E402


@pytest.fixture(scope="module")
def equations():
    system = build_span(preset("quad").with_({"ice.thickness": 0.03, "model.formulation": "span",
                                              "span.segments": 6}))
    return SpanEquations(system)


def _solver(cls, eq, **extra):
    y0 = np.zeros(2 * eq.system.n_dof)
    return cls(span_rhs(eq), 0.0, y0, 0.5, equations=eq, rtol=1e-5, atol=1e-7, **extra)


class _ScipyIteration(CompiledRadau):
    """The copied step with scipy's own Python iteration in it."""

    def collocation(self, t, y, h, Z0, scale, LU_real, LU_complex):
        return radau.solve_collocation_system(self.fun, t, y, h, Z0, scale, self.newton_tol,
                                              LU_real, LU_complex, self.solve_lu)


def _run(solver):
    states = []
    while solver.status == "running":
        solver.step()
        states.append(solver.y.copy())
    return np.array(states)


def test_the_copied_step_steps_as_scipys_radau(equations):
    scipy_step = _solver(BandedRadau, equations, banded_solve=banded_solve,
                         jacobian_entries=jacobian_entries(equations))
    copied_step = _solver(_ScipyIteration, equations)
    expected, got = _run(scipy_step), _run(copied_step)
    assert len(expected) > 50  # the impact and its rebounds: accepted, rejected, new Jacobians
    np.testing.assert_array_equal(got, expected)
    for count in ("nfev", "njev", "nlu"):
        assert getattr(copied_step, count) == getattr(scipy_step, count)


def _iteration_cases(eq):
    """A solver 30 steps into the impact, whose next step the iteration is tried on."""
    solver = _solver(CompiledRadau, eq)
    for _ in range(30):
        solver.step()
    return solver


# The next step as Radau chose it (2 iterations), 7 times longer (6, the most scipy allows:
# 6.5-7.5 times all take 6), 8 times longer (given up at the 3rd: its rate 0.13 predicts no
# convergence in time) and 200 times (diverges: rate > 1).
@pytest.mark.parametrize("stretch, converges", [(1.0, True), (7.0, True), (8.0, False),
                                                (200.0, False)])
def test_the_compiled_iteration_returns_scipys_answer(equations, stretch, converges):
    solver = _iteration_cases(equations)
    t, y, h = solver.t, solver.y, solver.h_abs * stretch
    Z0 = solver.sol(t + h * radau.C).T - y
    scale = solver.atol + np.abs(y) * solver.rtol
    lu_real = solver.lu(radau.MU_REAL / h * solver.I - solver.J)
    lu_complex = solver.lu(radau.MU_COMPLEX / h * solver.I - solver.J)
    before = solver.nfev
    got = solver.collocation(t, y, h, Z0, scale, lu_real, lu_complex)
    counted = solver.nfev - before
    calls, increments = [], []

    def fun(t, y):
        calls.append(t)
        return solver.fun_single(t, y)

    def solve_lu(lu, b):
        increments.append(solver.solve_lu(lu, b))
        return increments[-1]

    expected = radau.solve_collocation_system(fun, t, y, h, Z0, scale, solver.newton_tol,
                                              lu_real, lu_complex, solve_lu)
    assert got[:2] == expected[:2]
    assert counted == len(calls) == 3 * expected[1]
    assert got[0] is converges
    if expected[3] is None:
        assert got[3] is None
    else:
        assert got[3] == pytest.approx(expected[3], rel=_rate_round_off(expected[2], increments,
                                                                        scale))
    np.testing.assert_allclose(got[2], expected[2], rtol=0,
                               atol=1e-12 * np.max(np.abs(expected[2])))


def _rate_round_off(Z, increments, scale):
    """How far round-off can move the rate ||dW_k|| / ||dW_k-1||, relative.

    Each increment solves for the residual F T^-1 - (mu/h) W, whose terms are of the size of
    the transformed stages W; the two paths sum them in different orders (BLAS against loops),
    so an increment carries an error of about n eps (||W|| + ||dW||), n the state's size, and
    the rate the sum of its two increments' relative errors.  Six iterations in, dW_k is 4e-7
    of W and the rate differs in its ninth digit between CPUs (1.9e-9 seen on one, < 1e-9 on
    another); on the step Radau chose it is 1e-12.
    """
    def increment_norm(real, complex_):
        return radau.norm(np.array([real, complex_.real, complex_.imag]) / scale)

    last, before = increment_norm(*increments[-2:]), increment_norm(*increments[-4:-2])
    w = radau.norm(radau.TI.dot(Z) / scale)
    n_eps = scale.size * np.finfo(float).eps
    return n_eps * (2 + w / last + w / before)


def test_a_non_finite_right_hand_side_stops_the_iteration(equations):
    solver = _iteration_cases(equations)
    t, y, h = solver.t, solver.y.copy(), solver.h_abs
    y[0] = np.nan
    Z0 = np.zeros((3, y.size))
    scale = solver.atol + np.abs(solver.y) * solver.rtol
    lu_real = solver.lu(radau.MU_REAL / h * solver.I - solver.J)
    lu_complex = solver.lu(radau.MU_COMPLEX / h * solver.I - solver.J)
    converged, iterations, _, rate = solver.collocation(t, y, h, Z0, scale, lu_real, lu_complex)
    assert (converged, iterations, rate) == (False, 1, None)


def test_the_lean_dense_output_is_scipys_interpolant(equations):
    solver = _iteration_cases(equations)
    lean = solver.sol
    assert isinstance(lean, LeanDenseOutput)
    scipy_output = radau.RadauDenseOutput(lean.t_old, lean.t, lean.y_old, lean.Q)
    inside = lean.t_old + np.array([0.0, 0.3, 0.77, 1.0]) * lean.h
    beyond = lean.t + radau.C * lean.h  # the next step's first guess extrapolates
    for t in (inside, beyond, np.float64(inside[1]), inside[2]):
        np.testing.assert_array_equal(lean(t), scipy_output(t))
    assert lean(inside[1]).shape == (solver.n,)


def test_the_kernels_are_compiled_for_one_memory_layout():
    # scipy's first guess is C-ordered before the first step and F-ordered after it, and a
    # phase's first state is a row of the history before it; numba would compile each kernel
    # (the iteration: 7.5 s) once per layout, so they are always passed C-ordered. A wave that
    # releases the ice span by span runs in phases (docs/model.md §16).
    from reference import span_kernel
    from reference.scene import Scene
    from reference.span_solve import solve_span
    system = build_span(Scene("twin", {
        "model.formulation": "span", "span.segments": 8, "section.spans": 3,
        "section.insulator_length": 3.0, "shedding.mode": "propagating",
        "shedding.speed": 100.0}))
    run = solve_span(system, t_end=1.0)
    assert run.status.ok and run.settings["release_instants"] >= 2
    for kernel in (span_kernel._span_rhs, span_kernel._jacobian_entries,
                   span_kernel._collocation):
        assert {str(signature[0]) for signature in kernel.signatures} == {
            "array(float64, 1d, C)"}, kernel
    layouts = {str(signature[2]) for signature in span_kernel._collocation.signatures}
    assert layouts == {"array(float64, 2d, C)"}
