"""LSODA through odeint in chunks: accuracy, chunking, and every way a run can stop."""

import math

import numpy as np
import pytest

from reference.odeint_run import HermiteDense, chunk_bounds, integrate_lsoda
from reference.result import Status
from reference.sampling import sample_times


def oscillator(t, y):
    return np.array([y[1], -y[0]])


def test_chunks_cover_the_grid_end_to_end():
    grid = sample_times(60.0)
    bounds = chunk_bounds(grid)
    assert bounds[0][0] == 0 and bounds[-1][1] == len(grid) - 1
    assert all(a[1] == b[0] for a, b in zip(bounds, bounds[1:]))
    assert len(chunk_bounds(sample_times(0.1))) == 1  # inside the impact window: one piece


def test_chunked_run_matches_the_closed_form_on_the_whole_grid():
    grid = sample_times(30.0)
    run = integrate_lsoda(oscillator, None, np.array([1.0, 0.0]), grid, rtol=1e-10, atol=1e-12)
    assert run.status is Status.SUCCESS
    np.testing.assert_array_equal(run.times, grid)
    assert np.max(np.abs(run.states[:, 0] - np.cos(grid))) < 1e-8
    assert run.steps > 0 and run.rhs_calls >= run.steps


def test_runaway_is_stopped_and_kept_up_to_the_blow_up():
    # q'' = q grows as q0 cosh t: it passes the 50 m limit at t* = acosh(50 / q0).
    grid = sample_times(40.0)
    q0 = 1e-3
    run = integrate_lsoda(lambda t, y: np.array([y[1], y[0]]), None, np.array([q0, 0.0]), grid,
                          rtol=1e-9, atol=1e-12)
    t_star = math.acosh(50.0 / q0)
    assert run.status is Status.DIVERGED and "runaway" in run.message
    assert np.max(np.abs(run.states[:, 0])) <= 50.0
    assert t_star - 0.05 < run.times[-1] <= t_star  # within a few coarse samples of the limit
    # The message names the first sample past the limit, the one after the last kept.
    assert f"at t = {run.times[-1] + 2e-3:.6g} s" in run.message


def test_non_finite_right_hand_side_ends_the_run_before_it():
    def f(t, y):
        return oscillator(t, y) if t < 12.5 else np.full(2, np.nan)

    grid = sample_times(30.0)
    run = integrate_lsoda(f, None, np.array([1.0, 0.0]), grid, rtol=1e-8, atol=1e-10)
    assert run.status is Status.DIVERGED
    assert 12.4 < run.times[-1] < 12.5 and np.all(np.isfinite(run.states))
    assert run.message == f"non-finite state at t = {run.times[-1] + 2e-3:.6g} s"


def test_timeout_is_a_status_with_the_finished_chunks():
    def slow(t, y):
        for _ in range(2000):
            pass
        return oscillator(t, y)

    run = integrate_lsoda(slow, None, np.array([1.0, 0.0]), sample_times(60.0), rtol=1e-12,
                          atol=1e-14, timeout=0.05)
    assert run.status is Status.TIMEOUT and "wall-clock limit 0.05 s" in run.message
    assert run.times[-1] < 60.0 and len(run.times) == len(run.states)


def test_solver_failure_is_a_status_with_the_samples_before_it():
    # A finite-time blow-up q' = q^2 (q -> inf at t = 1/q0) with a huge runaway limit: ODEPACK
    # gives up first ("excess work" or repeated error test failures).
    grid = np.linspace(0.0, 2.0, 201)
    run = integrate_lsoda(lambda t, y: np.array([y[0] ** 2, 0.0]), None, np.array([1.0, 0.0]),
                          grid, rtol=1e-8, atol=1e-10, runaway=math.inf)
    assert run.status is Status.SOLVER_STOPPED
    assert run.message.startswith(f"LSODA stopped after t = {run.times[-1]:.6g} s")
    assert 0.95 < run.times[-1] < 1.0 and np.all(np.isfinite(run.states))
    # Where it stopped, the samples still follow the closed form q = 1 / (1 - t).
    early = run.times < 0.9
    assert np.allclose(run.states[early, 0], 1.0 / (1.0 - run.times[early]), rtol=1e-6)


def test_hermite_dense_output_is_exact_for_cubics():
    # A cubic trajectory with its exact slopes is reproduced between samples.
    times = np.array([0.0, 0.5, 1.5])
    q = lambda t: 1 + 2 * t - t**2 + 0.5 * t**3
    dq = lambda t: 2 - 2 * t + 1.5 * t**2
    states = np.array([[q(t), 0.0] for t in times])
    dense = HermiteDense(times, states, lambda t, y: np.array([dq(t), 0.0]))
    for t in (0.1, 0.5, 0.9, 1.2):
        assert dense(t)[0] == pytest.approx(q(t), rel=1e-14)
