"""The compiled span right-hand side (``reference/span_kernel.py``) against independent routes.

* its forces against the ones assembled element by element from the post-processing helpers
  (``tests/test_span_speed.py``'s independent route) and against the numpy right-hand side, on
  taut and slack states, with and without spacer members, with strings (a section);
* a whole run with either kernel: the same metrics to far inside the engine bar, the kernel
  recorded in the run's settings;
* the choice: an unknown kernel and a compiled one without numba are refused, and the store
  never mixes records made with the two.
"""

import numpy as np
import pytest

pytest.importorskip("numba")  # the `fast` and `test` extras install it

from comparison import store  # noqa: E402
from reference import span_solve  # noqa: E402
from reference.result import MethodError  # noqa: E402
from reference.scene import preset  # noqa: E402
from reference.span_kernel import span_rhs  # noqa: E402
from reference.span_ode import SpanEquations, link_kinematics, link_law, rhs  # noqa: E402
from reference.span_system import build_span  # noqa: E402
from test_span_speed import SCENES, _forces_from_helpers, _state, _system, _without_members  # noqa: E402


@pytest.mark.parametrize("members", ["members", "none"])
@pytest.mark.parametrize("name", list(SCENES))
@pytest.mark.parametrize("scale", [1e-3, 0.3])   # links taut; many slack, members past dl_0
def test_compiled_forces_match_the_element_helpers(name, scale, members):
    system = _system(name)
    if members == "none":
        system = _without_members(system)
    eq = SpanEquations(system)
    dof = system.n_dof
    y = _state(system, scale)
    q, v = y[:dof], y[dof:]
    got = span_rhs(eq)(0.0, y)
    np.testing.assert_array_equal(got[:dof], v)
    # Forces are differences of link tensions of ~1e4-1e5 N: round-off ~1e-11 of those (the
    # numpy path sums the same terms in another order: a few units in the last place).
    round_off = np.abs(link_law(system, *link_kinematics(eq, q, v)[1:3])).max() * eq.inv_mass
    expected = _forces_from_helpers(eq, q, v) * eq.inv_mass
    assert np.all(np.abs(got[dof:] - expected) < 1e-12 * round_off)
    assert np.all(np.abs(got[dof:] - rhs(0.0, y, eq)[dof:]) < 1e-13 * round_off)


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
    runs = {k: span_solve.solve_span(system, t_end=0.5, kernel=k) for k in span_solve.KERNELS}
    compiled, numpy_run = runs["compiled"], runs["numpy"]
    assert compiled.settings["kernel"] == "compiled" and numpy_run.settings["kernel"] == "numpy"
    assert compiled.status.ok and numpy_run.status.ok
    # The summation order differs, so Radau's step decisions may differ in their last bits:
    # the runs agree to the integrator's tolerance (rtol 1e-5), far inside the engine bar.
    peak = np.max(np.abs(numpy_run.member_forces))
    assert abs(np.max(np.abs(compiled.member_forces)) - peak) < 1e-5 * peak
    assert np.max(np.abs(compiled.coordinates[-1] - numpy_run.coordinates[-1])) < 1e-6


def test_an_unknown_or_unavailable_kernel_is_refused(monkeypatch):
    system = _system("single")
    with pytest.raises(MethodError, match="kernel = 'fortran': must be one of compiled, numpy"):
        span_solve.solve_span(system, t_end=0.01, kernel="fortran")
    monkeypatch.setattr(span_solve, "COMPILED_AVAILABLE", False)
    with pytest.raises(MethodError, match=r"needs numba \(pip install"):
        span_solve.solve_span(system, t_end=0.01, kernel="compiled")


def test_records_of_the_two_kernels_never_share_a_key(monkeypatch):
    store.code_version.cache_clear()
    here = store.code_version()
    other = "numpy" if span_solve.DEFAULT_KERNEL == "compiled" else "compiled"
    monkeypatch.setattr(span_solve, "DEFAULT_KERNEL", other)
    store.code_version.cache_clear()
    try:
        assert store.code_version() != here
    finally:
        monkeypatch.undo()
        store.code_version.cache_clear()
    assert store.code_version() == here
