"""The compiled right-hand side of the span with frames (``reference/span_frame_kernel.py``).

Independent routes: the float code of ``reference/span_frame_scalar.py`` (itself held to the
array form of Lagrange's equations in ``tests/test_span_frame.py``) with the chains' forces of
the span's compiled right-hand side, composed here, to the bit; the numpy path (the chains'
forces of ``nodal_forces``) to round-off; whole runs, sample for sample, against the composed
path; one memory layout compiled.
"""

import numpy as np
import pytest

pytest.importorskip("numba")  # the `fast` and `test` extras install it

from reference.scene import preset  # noqa: E402
from reference.solve import step_loop  # noqa: E402
from reference.span_frame_kernel import _span_frame_rhs, chain_arguments  # noqa: E402
from reference.span_frame_ode import SpanFrameEquations, rhs  # noqa: E402
from reference.span_frame_solve import iced_equilibrium, solve_span_frame  # noqa: E402
from reference.span_frame_system import build_span_frame  # noqa: E402
from reference.span_kernel import _span_rhs  # noqa: E402
from scipy.integrate import Radau  # noqa: E402

FRAME = {"model.formulation": "span", "spacer.model": "frame", "span.segments": 6}


def _system(bundle, **changes):
    return build_span_frame(preset(bundle).with_({**FRAME, **changes}))


def _float_frames_compiled_chains(eqf):
    """f(t, y) as reference.span_frame_ode.accelerations computes it, with the chains' forces
    of the compiled span right-hand side (unit masses) in place of nodal_forces."""
    chain = chain_arguments(eqf.chain_equations)
    dof, k = eqf.system.chains.n_dof, eqf.n_minimal

    def f(t, y):
        q, u = y[:k], y[k:]
        q_full, v_full = eqf.node_buffers
        q_full[eqf.kept], v_full[eqf.kept] = q[:eqf.n_kept], u[:eqf.n_kept]
        eqf.stations.place(q.tolist(), u.tolist(), q_full, v_full)
        force = _span_rhs(np.concatenate((q_full, v_full)), *chain)[dof:]
        return np.concatenate([u, force[eqf.kept] * eqf.inv_mass_kept,
                               eqf.stations.accelerations(force)])
    return f


def _states(eqf, rng, count=6):
    # Random states with arms on both sides of their stops (both hinge branches).
    system, k = eqf.system, eqf.n_minimal
    branches, states = set(), []
    for _ in range(count):
        q, u = rng.normal(0.0, 0.02, k), rng.normal(0.0, 0.5, k)
        frames = q[eqf.n_kept:].reshape(system.n_stations, system.n + 3)
        frames[:, 3:] += (rng.choice([-1.0, 1.0], frames[:, 3:].shape) * 1.05
                          * system.frame.block_angle)
        psi = frames[:, 3:] - frames[:, 2:3]
        branches |= set((np.abs(psi) > system.frame.block_angle).ravel().tolist())
        states.append(np.concatenate([q, u]))
    assert branches == {True, False}
    return states


@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
def test_the_compiled_frames_are_the_float_code_to_the_bit(bundle):
    system = _system(bundle, **{"spacer.positions": (1 / 3, 2 / 3)})
    compiled = SpanFrameEquations(system, "compiled")
    composed = _float_frames_compiled_chains(SpanFrameEquations(system, "numpy"))
    numpy_path = SpanFrameEquations(system, "numpy")
    for y in _states(compiled, np.random.default_rng(5)):
        got = rhs(0.0, y, compiled)
        assert np.array_equal(got, composed(0.0, y))
        # Against nodal_forces' chains: their summation order, a few units in the last place
        # of the largest link tension's acceleration.
        expected = rhs(0.0, y, numpy_path)
        assert np.max(np.abs(got - expected)) < 1e-12 * np.max(np.abs(expected))


def test_a_run_on_it_is_the_run_on_the_float_code():
    system = _system("triple")
    eqf = SpanFrameEquations(system, "compiled")
    k = eqf.n_minimal
    y0 = np.concatenate([iced_equilibrium(system), np.zeros(k)])
    grid = np.linspace(0.0, 0.15, 16)
    runs = [step_loop(Radau, "run", f, y0, grid, rtol=1e-7, atol=1e-6, max_step=np.inf,
                      timeout=None, n_dof=k, options={})
            for f in (lambda t, y: rhs(t, y, eqf),
                      _float_frames_compiled_chains(SpanFrameEquations(system, "numpy")))]
    assert runs[0][3].ok and runs[0][5]["steps"] > 50
    assert np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][5] == runs[1][5]


def test_the_kernel_is_compiled_for_one_memory_layout():
    # The finite-difference Jacobian differences strided columns of a 2-D array, a phase starts
    # from a row of the history before it: the wrapper passes every state C-ordered.
    run = solve_span_frame(_system("twin"), t_end=0.1)
    assert run.status.ok and run.settings["kernel"] == "compiled"
    assert {str(signature[0]) for signature in _span_frame_rhs.signatures} == {
        "array(float64, 1d, C)"}
