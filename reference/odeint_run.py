"""LSODA through ``scipy.integrate.odeint``, in chunks, with the engine's stops kept.

``odeint`` runs ODEPACK's LSODA with its own loop in Fortran and samples the output grid
with ODEPACK's interpolant, so Python runs only the right-hand side and Jacobian.  On the
default run (quad 40 mm, 60 s, rtol 1e-7) one bare call took 0.037 s, this module's run
with everything below 0.070 s, scipy's ``LSODA`` class stepped by ``solve_ivp`` 0.093 s,
at the same accuracy (``benchmarks/bench_lsoda.py``, one run, medians of 15).  What a
Python step loop gives for free is kept here:

* **wall-clock limit and runaway stop.**  Every :data:`GUARD_EVERY`-th right-hand side checks
  the clock and the size of the state it is asked about; either stops the run by an exception
  that leaves ``odeint``.  A runaway chunk is then integrated again, unguarded, up to the
  time of the stop (LSODA's steps do not depend on the output times, so it retraces the same
  path), so the history is kept up to the blow-up as before.  After a timeout the history
  ends at the last finished chunk.
* **partial histories and solver failures.**  The grid is integrated in chunks (the impact
  window, then :data:`CHUNK_S` pieces), each restarting LSODA from the last sample; a
  non-finite sample or an ODEPACK failure ends the run with the samples before it.
  Restarts cost steps (1848 in one piece, 2129 in 10 s pieces on the default run) but not
  time; 2 s pieces doubled the time.
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Callable

import numpy as np
from scipy.integrate import ODEintWarning, odeint

from reference.common import RUNAWAY_DISPLACEMENT_M, runaway_reason
from reference.hermite import cubic_hermite
from reference.result import IntegratorRun, Status
from reference.sampling import IMPACT_WINDOW_S

CHUNK_S = 10.0
"""Simulated time per ``odeint`` call after the impact window [s]."""

GUARD_EVERY = 32
"""Right-hand-side calls between two checks of the clock and of the state's size."""



class _Stop(Exception):
    """Raised from inside the right-hand side to leave ``odeint``."""

    def __init__(self, status: Status, t: float, reason: str) -> None:
        super().__init__(reason)
        self.status, self.t, self.reason = status, t, reason


def chunk_bounds(grid: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) grid indices of each chunk; consecutive chunks share their end sample."""
    edges = [IMPACT_WINDOW_S, *np.arange(IMPACT_WINDOW_S + CHUNK_S, grid[-1], CHUNK_S)]
    cuts = sorted({int(np.searchsorted(grid, e)) for e in edges} - {0} | {len(grid) - 1})
    cuts = [c for c in cuts if 0 < c <= len(grid) - 1]
    return list(zip([0, *cuts[:-1]], cuts))


def integrate_lsoda(f: Callable, jac: Callable | None, y0: np.ndarray, grid: np.ndarray, *,
                    rtol: float, atol: float, max_step: float = math.inf,
                    timeout: float | None = None,
                    runaway: float = RUNAWAY_DISPLACEMENT_M) -> IntegratorRun:
    """Integrate ``y' = f(t, y)`` with LSODA over ``grid``, stopping as the engine's loop does.

    Parameters
    ----------
    f : callable
        ``f(t, y) -> dy/dt``.
    jac : callable or None
        ``jac(t, y) -> df/dy``; None for ODEPACK's finite differences.
    y0 : numpy.ndarray, shape (d,)
        State at ``grid[0]``; its first half are the coordinates the runaway check reads.
    grid : numpy.ndarray
        Increasing output times [s].
    rtol, atol : float
        Tolerances.
    max_step : float
        Largest step [s] (inf: none).
    timeout : float, optional
        Wall-clock limit [s].
    runaway : float
        Largest plausible |coordinate| [m].

    Returns
    -------
    IntegratorRun
        Steps, right-hand-side calls and Jacobians summed over the chunks (ODEPACK's counts).
    """
    half = len(y0) // 2
    start = time.perf_counter()
    calls = 0

    def guarded(t: float, y: np.ndarray) -> np.ndarray:
        nonlocal calls
        calls += 1
        if calls % GUARD_EVERY == 0:
            if timeout is not None and time.perf_counter() - start > timeout:
                raise _Stop(Status.TIMEOUT, t, f"wall-clock limit {timeout:g} s reached at "
                                                f"t = {t:.6g} s")
            peak = float(np.max(np.abs(y[:half])))
            if not peak <= runaway:  # also NaN
                raise _Stop(Status.DIVERGED, t, runaway_reason(y[:half], t, limit=runaway))
        return f(t, y)

    options = dict(Dfun=jac, rtol=rtol, atol=atol, hmax=0.0 if math.isinf(max_step) else max_step,
                   tfirst=True, full_output=True)
    chunks, y = [np.asarray(y0, dtype=float)[None, :]], np.asarray(y0, dtype=float)
    status, message = Status.SUCCESS, "reached t_end"
    steps = rhs_calls = jacobians = 0
    reached = 0  # index of the last grid sample kept
    for first, last in chunk_bounds(grid):
        ts = grid[first:last + 1]
        try:
            out, info, failed = _odeint(guarded, y, ts, options)
        except _Stop as stop:
            status, message = stop.status, stop.reason
            if stop.status is Status.DIVERGED:
                # Retrace the chunk, unguarded, up to the blow-up, to keep its samples; the
                # first sample past the limit (if one is) names where it blew up.
                before = ts[ts < stop.t]
                if len(before) > 1:
                    out, _, _ = _odeint(f, y, before, options)
                    good = _finite_prefix(out, half, runaway)
                    chunks.append(out[1:good])
                    reached += good - 1
                    if good < len(before):
                        message = _blow_up(out[good], float(before[good]), half, runaway)
            break
        steps += int(info["nst"][-1])
        rhs_calls += int(info["nfe"][-1])
        jacobians += int(info["nje"][-1])
        # A failure leaves the rows past it unset: keep those whose time ODEPACK reached.
        done = 1 + _leading(info["tcur"] >= ts[1:]) if failed else len(ts)
        good = _finite_prefix(out[:done], half, runaway)
        chunks.append(out[1:good])
        reached += good - 1
        if good < len(ts):
            if good < done:
                status, message = Status.DIVERGED, _blow_up(out[good], float(ts[good]), half,
                                                            runaway)
            else:
                status, message = (Status.SOLVER_STOPPED,
                                   f"LSODA stopped after t = {ts[done - 1]:.6g} s: "
                                   f"{info['message']}")
            break
        y = out[-1]
    return IntegratorRun(grid[:reached + 1], np.concatenate(chunks), status, message, steps,
                         rhs_calls, time.perf_counter() - start, jacobians)


def _odeint(f: Callable, y: np.ndarray, ts: np.ndarray, options: dict):
    """One ``odeint`` call: (states, info, failed); ODEPACK's failure warning becomes ``failed``
    (the caller reports it as a status)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ODEintWarning)
        out, info = odeint(f, y, ts, **options)
    failed = False
    for w in caught:
        if issubclass(w.category, ODEintWarning):
            failed = True
        else:  # anything else (the right-hand side's own) is passed on as it was
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return out, info, failed


def _blow_up(state: np.ndarray, t: float, half: int, runaway: float) -> str:
    """Why a sample is blown up: non-finite anywhere, or a runaway coordinate."""
    if not np.all(np.isfinite(state)):
        return f"non-finite state at t = {t:.6g} s"
    return runaway_reason(state[:half], t, limit=runaway)


def _leading(flags: np.ndarray) -> int:
    """Number of leading True values."""
    return len(flags) if flags.all() else int(np.argmin(flags))


def _finite_prefix(states: np.ndarray, half: int, runaway: float) -> int:
    """Number of leading rows that are finite with |coordinates| <= runaway."""
    return _leading(np.all(np.isfinite(states), axis=1)
                    & (np.max(np.abs(states[:, :half]), axis=1) <= runaway))


class HermiteDense:
    """State between samples: the cubic Hermite of the two samples around t and their slopes.

    Stands in for a solver's dense output where ``odeint`` gives none (the peak refinement
    of :func:`reference.solve.insert_force_peak`).  Between fine samples (5e-5 s) its error is
    far below the integration error.

    Parameters
    ----------
    times, states : numpy.ndarray
        Samples [s] and states, shape (n_t,) and (n_t, d).
    f : callable
        ``f(t, y) -> dy/dt``, for the slopes.
    """

    def __init__(self, times: np.ndarray, states: np.ndarray, f: Callable) -> None:
        self.times, self.states, self.f = times, states, f

    def __call__(self, t: float) -> np.ndarray:
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.times) - 2))
        t0, t1 = self.times[k], self.times[k + 1]
        y0, y1 = self.states[k], self.states[k + 1]
        return cubic_hermite(t, t0, t1, y0, y1, self.f(t0, y0), self.f(t1, y1))
