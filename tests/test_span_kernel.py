"""The compiled span right-hand side (``reference/span_kernel.py``) against independent routes.

* its forces against the ones assembled element by element from the post-processing helpers
  (``tests/test_span_speed.py``'s independent route) and against the numpy right-hand side, on
  taut and slack states, with and without spacer members, with strings (a section);
* its Jacobian entries against the numpy ones (the same cases) and against central differences
  of the compiled right-hand side (a section with slack and taut links, strings and members);
* its solve of Radau's ``c I - J`` against the full matrix's residual and the numpy banded
  solve (LAPACK), for a real and a complex shift;
* the chains' forces of the span with frames (the right-hand side with unit masses) against
  the element helpers and the numpy nodal forces;
* a whole run with either kernel, of the span and of the span with frames: the same metrics to
  far inside the engine bar, the kernel recorded in the run's settings;
* the choice: an unknown kernel and a compiled one without numba are refused, and the store
  never mixes records made with the two.
"""

import numpy as np
import pytest
from scipy.linalg import lapack

pytest.importorskip("numba")  # the `fast` and `test` extras install it

from comparison import store  # noqa: E402
from reference import kernels, span_solve  # noqa: E402
from reference.result import MethodError  # noqa: E402
from reference.scene import preset  # noqa: E402
from reference.span_banded import SpanBands  # noqa: E402
from reference.span_frame_solve import solve_span_frame  # noqa: E402
from reference.span_frame_system import build_span_frame  # noqa: E402
from reference.span_frame_kernel import chain_arguments  # noqa: E402
from reference.span_kernel import (_band_lu_solve, _span_rhs, banded_solve,  # noqa: E402
                                   jacobian_entries, span_rhs)
from reference.span_ode import SpanEquations, jacobian, nodal_forces, rhs  # noqa: E402
from reference.span_ode import jacobian_entries as numpy_jacobian_entries  # noqa: E402
from reference.span_system import build_span  # noqa: E402
from test_span_speed import (SCENES, _forces_from_helpers, _state, _system,  # noqa: E402
                             element_case, element_cases)


@element_cases
def test_compiled_forces_match_the_element_helpers(name, scale, members):
    system, eq, y, tension = element_case(name, scale, members)
    dof = system.n_dof
    q, v = y[:dof], y[dof:]
    got = span_rhs(eq)(0.0, y)
    np.testing.assert_array_equal(got[:dof], v)
    # Round-off of the link tensions (the numpy path sums the same terms in another order: a
    # few units in the last place), as accelerations.
    round_off = tension * eq.inv_mass
    expected = _forces_from_helpers(eq, q, v) * eq.inv_mass
    assert np.all(np.abs(got[dof:] - expected) < 1e-12 * round_off)
    assert np.all(np.abs(got[dof:] - rhs(0.0, y, eq)[dof:]) < 1e-13 * round_off)


@element_cases
def test_compiled_chain_forces_are_the_nodal_forces(name, scale, members):
    # The span with frames takes its chains' forces from the compiled right-hand side with
    # unit masses (span_frame_kernel.chain_arguments): the forces of nodal_forces, to the
    # same round-off as the accelerations.
    system, eq, y, tension = element_case(name, scale, members)
    dof = system.n_dof
    q, v = y[:dof], y[dof:]
    got = _span_rhs(y, *chain_arguments(eq))[dof:]
    assert got.shape == (dof,)
    assert np.all(np.abs(got - _forces_from_helpers(eq, q, v)) < 1e-12 * tension)
    assert np.all(np.abs(got - nodal_forces(eq, q, v)) < 1e-13 * tension)


@element_cases
def test_compiled_jacobian_entries_match_the_numpy_ones(name, scale, members):
    system, eq, y, tension = element_case(name, scale, members)
    dof = system.n_dof
    got_q, got_v = jacobian_entries(eq)(y)
    expected_q, expected_v = numpy_jacobian_entries(eq, y[:dof], y[dof:])
    assert got_q.shape == expected_q.shape and got_v.shape == expected_v.shape
    # Entries are link stiffnesses (EA / l_0, ~1e7 N/m) and tension / length terms: round-off
    # of the largest entry.
    np.testing.assert_allclose(got_q, expected_q, rtol=0, atol=1e-12 * np.abs(expected_q).max())
    np.testing.assert_allclose(got_v, expected_v, rtol=0, atol=1e-12 * np.abs(expected_v).max())


def test_compiled_jacobian_matches_central_differences_of_the_compiled_forces():
    # A section: links taut and slack, strings, members inside and past their critical
    # elongation; the Jacobian from the compiled entries against differences of the compiled
    # right-hand side (an independent route through the same forces).
    system = _system("section")
    eq = SpanEquations(system)
    f = span_rhs(eq)
    dof = system.n_dof
    rng = np.random.default_rng(11)
    y = np.concatenate([rng.normal(0.0, 0.02, dof), rng.normal(0.0, 0.3, dof)])
    got_q, got_v = jacobian_entries(eq)(y)
    (rows_q, cols_q), (rows_v, cols_v) = eq.stiffness_entries, eq.damping_entries
    exact = np.zeros((dof, 2 * dof))
    np.add.at(exact, (rows_q, cols_q), got_q)
    np.add.at(exact, (rows_v, dof + cols_v), got_v)
    exact *= eq.inv_mass[:, None]
    numeric = np.empty_like(exact)
    h = 1e-7
    for k in range(2 * dof):
        step = np.zeros(2 * dof)
        step[k] = h
        numeric[:, k] = (f(0.0, y + step)[dof:] - f(0.0, y - step)[dof:]) / (2 * h)
    assert np.max(np.abs(exact - numeric)) < 1e-7 * np.max(np.abs(numeric))


@pytest.mark.parametrize("name", list(SCENES))
@pytest.mark.parametrize("shift", [3.7e3, 2.1e3 + 1.4e3j])   # Radau's real and complex c
def test_compiled_banded_solve_solves_the_shifted_system(name, shift):
    system = _system(name)
    eq = SpanEquations(system)
    y = _state(system, 1e-3)
    factor = SpanBands(eq).jacobian(y).factor(shift)
    rng = np.random.default_rng(4)
    b = rng.normal(size=2 * system.n_dof) + (0.0 if np.isrealobj(shift) else
                                             1j * rng.normal(size=2 * system.n_dof))
    x = banded_solve(factor, b)
    # Independent route: the residual of the full 2-by-2 block system, (c I - J) x = b.
    full = shift * np.eye(2 * system.n_dof) - jacobian(0.0, y, eq).toarray()
    assert np.max(np.abs(full @ x - b)) < 1e-9 * np.max(np.abs(b))
    np.testing.assert_allclose(x, factor.solve(b), rtol=0, atol=1e-12 * np.max(np.abs(x)))


@pytest.mark.parametrize("dtype", [float, complex])
def test_band_lu_solve_is_lapacks_gbtrs_with_row_interchanges(dtype):
    # A random band matrix (not diagonally dominant, unlike Radau's): gbtrf must pivot, so the
    # interchanges are exercised; the independent route is numpy's dense solve.
    rng = np.random.default_rng(5)
    n, lower, upper = 40, 5, 3
    dense = np.zeros((n, n), dtype)
    for i in range(n):
        for j in range(max(0, i - lower), min(n, i + upper + 1)):
            dense[i, j] = rng.normal() + (1j * rng.normal() if dtype is complex else 0.0)
    band = np.zeros((2 * lower + upper + 1, n), dtype, order="F")
    for j in range(n):
        for i in range(max(0, j - upper), min(n, j + lower + 1)):
            band[lower + upper + i - j, j] = dense[i, j]
    lu, pivots, info = (lapack.zgbtrf if dtype is complex else lapack.dgbtrf)(band, lower, upper)
    assert info == 0 and np.any(pivots != np.arange(n))
    b = rng.normal(size=n).astype(dtype)
    x = _band_lu_solve(lu, lower, upper, pivots, b.copy())
    np.testing.assert_allclose(x, np.linalg.solve(dense, b), rtol=1e-10, atol=1e-12)


def test_each_call_returns_its_own_array():
    # scipy keeps f(t, y) of an accepted step: a reused buffer would change it under it.
    system = _system("quad")
    f = span_rhs(SpanEquations(system))
    first = f(0.0, _state(system, 1e-3, seed=1))
    kept = first.copy()
    f(0.0, _state(system, 1e-3, seed=2))
    np.testing.assert_array_equal(first, kept)


def test_a_run_is_the_same_with_either_kernel():
    system = build_span(preset("quad").with_({"ice.thickness": 0.03,
                                              "model.formulation": "span", "span.segments": 6}))
    runs = {k: span_solve.solve_span(system, t_end=0.5, kernel=k) for k in kernels.KERNELS}
    compiled, numpy_run = runs["compiled"], runs["numpy"]
    assert compiled.settings["kernel"] == "compiled" and numpy_run.settings["kernel"] == "numpy"
    assert compiled.status.ok and numpy_run.status.ok
    # The summation order differs, so Radau's step decisions may differ in their last bits:
    # the runs agree to the integrator's tolerance (rtol 1e-5), far inside the engine bar.
    peak = np.max(np.abs(numpy_run.member_forces))
    assert abs(np.max(np.abs(compiled.member_forces)) - peak) < 1e-5 * peak
    assert np.max(np.abs(compiled.coordinates[-1] - numpy_run.coordinates[-1])) < 1e-6


def test_a_span_frame_run_is_the_same_with_either_kernel():
    system = build_span_frame(preset("twin").with_({
        "ice.thickness": 0.03, "model.formulation": "span", "spacer.model": "frame",
        "span.segments": 6}))
    runs = {k: solve_span_frame(system, t_end=0.3, kernel=k) for k in kernels.KERNELS}
    compiled, numpy_run = runs["compiled"], runs["numpy"]
    assert compiled.settings["kernel"] == "compiled" and numpy_run.settings["kernel"] == "numpy"
    assert compiled.status.ok and numpy_run.status.ok
    # The chains' forces differ in their last bits (the test above), so may Radau's steps:
    # the clamp forces agree to the integrator's tolerance (rtol 1e-7).
    peak = np.max(np.abs(numpy_run.member_forces))
    assert abs(np.max(np.abs(compiled.member_forces)) - peak) < 1e-6 * peak
    np.testing.assert_allclose(compiled.extras["hinge_rotation_deg"],
                               numpy_run.extras["hinge_rotation_deg"], rtol=0, atol=1e-5)


def test_an_unknown_or_unavailable_kernel_is_refused(monkeypatch):
    system = _system("single")
    frames = build_span_frame(preset("twin").with_({
        "model.formulation": "span", "spacer.model": "frame", "span.segments": 4}))
    for solve, scene in ((span_solve.solve_span, system), (solve_span_frame, frames)):
        with pytest.raises(MethodError,
                           match="kernel = 'fortran': must be one of compiled, numpy"):
            solve(scene, t_end=0.01, kernel="fortran")
    monkeypatch.setattr(span_solve, "COMPILED_AVAILABLE", False)
    for solve, scene in ((span_solve.solve_span, system), (solve_span_frame, frames)):
        with pytest.raises(MethodError, match=r"needs numba \(pip install"):
            solve(scene, t_end=0.01, kernel="compiled")


def test_records_of_the_two_kernels_never_share_a_key(monkeypatch):
    store.code_version.cache_clear()
    here = store.code_version()
    other = "numpy" if kernels.DEFAULT_KERNEL == "compiled" else "compiled"
    monkeypatch.setattr(kernels, "DEFAULT_KERNEL", other)
    store.code_version.cache_clear()
    try:
        assert store.code_version() != here
    finally:
        monkeypatch.undo()
        store.code_version.cache_clear()
    assert store.code_version() == here
