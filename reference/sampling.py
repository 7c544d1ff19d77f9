"""Where every run is sampled, written once (diffrax's ``SaveAt`` in miniature).

The force peak of the ice-shedding impact comes 15-55 ms after release (docs/model.md §8), the cable
modes are 0.1-0.4 Hz.  So histories are dense over an *impact window* and sparse after it:

* both solvers sample on :func:`sample_times` (fine spacing inside :data:`IMPACT_WINDOW_S`,
  coarse after);
* the run store compacts histories on :func:`compact_times` (every sample inside the window,
  :data:`STORED_COARSE_STEP_S` after), so two engines' stored histories share their late times;
* the agreement's common grid, the studies and the figures cut at the same window.

:data:`IMPACT_PEAK_END_S` is the shorter span that holds the force peak itself: the multibody
engine's fine first phase and the eigenvalue track's dense part end there.

The frame model (docs/model.md §15) keeps fine samples after its impact phase too, where its
stops ring: :func:`unresolved_samples` says which samples a coarse grid would lose.

This module imports nothing of the project: solvers, store, studies and plots all read it.
"""

from __future__ import annotations

import math

import numpy as np

IMPACT_WINDOW_S = 0.2
"""Length of the impact window sampled finely [s] (force peak at 15-55 ms, docs/model.md §8)."""
IMPACT_PEAK_END_S = 0.1
"""End of the span that holds the impact force peak [s] (15-55 ms plus margin)."""
FINE_SAMPLE_S = 5e-5
"""Sample spacing inside the impact window [s]."""
COARSE_SAMPLE_S = 2e-3
"""Sample spacing of a run after the impact window [s]."""
STORED_COARSE_STEP_S = 0.01
"""Sample spacing of the stored histories after the impact window [s] (6000 samples for the
default 60 s run; the cable modes are 0.1-0.4 Hz)."""


def sample_times(t_end: float, fine_until: float = IMPACT_WINDOW_S) -> np.ndarray:
    """Output grid of a run: fine until ``fine_until`` (default the impact window), coarse
    after, ending at t_end [s]."""
    fine_end = min(fine_until, t_end)
    fine = np.arange(0.0, fine_end, FINE_SAMPLE_S)
    coarse = np.arange(fine_end, t_end, COARSE_SAMPLE_S)
    return np.concatenate([fine, coarse, [t_end]])


def compact_times(t_last: float, window_s: float = IMPACT_WINDOW_S,
                  coarse_step_s: float = STORED_COARSE_STEP_S) -> np.ndarray:
    """Late grid of stored histories: ``window_s + k coarse_step_s`` below t_last, then t_last [s].

    It depends on the run's end time only, so two engines' stored histories of one scene share
    their late sample times and a comparison of them sees the engines, not the downsampling.
    Empty when the run ends inside the window.
    """
    if t_last <= window_s:
        return np.empty(0)
    count = math.ceil((t_last - window_s) / coarse_step_s)
    late = window_s + coarse_step_s * np.arange(1, count + 1)
    return np.append(late[late < t_last], t_last)


def in_impact_window(times: np.ndarray, window_s: float = IMPACT_WINDOW_S) -> np.ndarray:
    """Boolean mask of the samples inside the impact window (t <= window_s)."""
    return np.asarray(times) <= window_s


def unresolved_samples(times: np.ndarray, values: np.ndarray, cell_s: float,
                       tolerance: float, events: np.ndarray | None = None) -> np.ndarray:
    """Which samples a grid of spacing ``cell_s`` would lose: those in its unresolved cells.

    The time axis is cut into cells of ``cell_s`` from ``times[0]``.  A cell is *unresolved*
    when the straight line through the history at its two ends misses a sample inside by more
    than ``tolerance`` (any column), or when it holds an event (``events``: one flag per
    sample, e.g. an arm striking its stop).  The cells next to an unresolved one count too, so
    a window of half a cell around any time keeps its samples.  A history thinned to the cell
    ends plus every sample this returns is the history within ``tolerance`` by linear
    interpolation, wherever it rings or not.

    Parameters
    ----------
    times : numpy.ndarray, shape (n_t,)
        Increasing sample times [s].
    values : numpy.ndarray, shape (n_t,) or (n_t, k)
        The history (its unit).
    cell_s : float
        Cell length [s] (the coarse spacing the history would be thinned to).
    tolerance : float
        Largest accepted miss [the values' unit].
    events : numpy.ndarray of bool, shape (n_t,), optional
        Samples whose cell is kept whatever the miss.

    Returns
    -------
    numpy.ndarray of bool, shape (n_t,)
        True for the samples inside an unresolved cell or one next to it.
    """
    t = np.asarray(times, dtype=float)
    v = np.asarray(values, dtype=float)
    v = v[:, None] if v.ndim == 1 else v
    if len(t) < 2:
        return np.zeros(len(t), dtype=bool)
    count = max(1, math.ceil((t[-1] - t[0]) / cell_s - 1e-9))
    edges = t[0] + cell_s * np.arange(count + 1)
    cell = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, count - 1)
    at_edges = np.column_stack([np.interp(edges, t, v[:, j]) for j in range(v.shape[1])])
    frac = ((t - edges[cell]) / cell_s)[:, None]
    line = at_edges[cell] + frac * (at_edges[cell + 1] - at_edges[cell])
    miss = np.max(np.abs(v - line), axis=1)
    worst = np.zeros(count)
    np.maximum.at(worst, cell, miss)
    bad = worst > tolerance
    if events is not None:
        bad[np.unique(cell[np.asarray(events, dtype=bool)])] = True
    near = bad.copy()
    near[1:] |= bad[:-1]
    near[:-1] |= bad[1:]
    return near[cell]
