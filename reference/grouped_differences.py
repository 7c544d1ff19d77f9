"""scipy's sparse finite-difference Jacobian on index arrays fixed once per phase.

Given only ``jac_sparsity``, scipy's Radau and BDF difference the right-hand side in groups of
structurally independent columns (``num_jac`` in ``scipy.integrate._ivp.common``) and then
assemble the result with sparse-matrix operations at every Jacobian: a COO-to-CSC conversion, a
column argmax that loops over the columns in Python, fancy indexing of the CSC matrix and a
column assignment.  On the span with frames (quad, N = 20: 454 columns in 70 groups) that
bookkeeping cost as much CPU as the 74 right-hand sides it wraps.

:class:`GroupedDifferences` is the same algorithm on arrays computed once from the pattern: the
same columns grouped by scipy's own ``group_columns``, the same step ``h`` per column and the
same adaptation of its factor between calls, the same right-hand sides on the same perturbed
states in the same order, the same divisions.  So its Jacobian is scipy's bit for bit, and a
run that passes it as ``jac`` takes the steps of the run that passes ``jac_sparsity``
(``tests/test_grouped_differences.py`` holds both, on the span with frames and on the span's
``jacobian="fd"``).  Only the right-hand side is called: what it costs is unchanged.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
# scipy's own constants and grouping, so that the steps and groups are the ones its num_jac
# takes (the tests compare the two Jacobians, so a change in scipy shows as a failure).
from scipy.integrate._ivp.common import (EPS, NUM_JAC_DIFF_BIG, NUM_JAC_DIFF_REJECT,
                                         NUM_JAC_DIFF_SMALL, NUM_JAC_FACTOR_DECREASE,
                                         NUM_JAC_FACTOR_INCREASE, NUM_JAC_MIN_FACTOR)
from scipy.optimize._numdiff import group_columns


class GroupedDifferences:
    """``jac(t, y)`` for scipy's implicit solvers: finite differences on a sparsity pattern.

    One instance per solver (it carries the step factors from one call to the next, as the
    solver carries ``jac_factor``).

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> dy/dt`` on one state (n,): the solver's right-hand side.
    sparsity : array_like or sparse matrix, shape (n, n)
        Structural nonzeros of d(dy/dt)/dy (what the solver's ``jac_sparsity`` would be).
    threshold : float
        The solver's ``atol``: no column's step is scaled by less than it (in y's units).
    """

    def __init__(self, fun, sparsity, threshold: float) -> None:
        structure = sparse.csc_matrix(sparsity, copy=True)   # as the solvers' _validate_jac
        self.fun, self.threshold = fun, threshold
        self.n = structure.shape[0]
        self.groups = group_columns(structure)
        self.n_groups = int(self.groups.max()) + 1 if self.n else 0
        # The entries num_jac differences (scipy.sparse.find: duplicates summed, zeros left
        # out), each column's rows sorted as its CSC result has them.
        structure.sum_duplicates()
        structure.eliminate_zeros()
        self.indptr, self.rows = structure.indptr, structure.indices
        self.column = np.repeat(np.arange(self.n), np.diff(self.indptr))   # of every entry
        self.entry_group = self.groups[self.column]
        self.factor = None

    def __call__(self, t: float, y: np.ndarray) -> sparse.csc_matrix:
        """The Jacobian at (t, y), with the factors updated for the next call."""
        y = np.asarray(y)
        f = np.asarray(self.fun(t, y), dtype=float)
        factor = (np.full(self.n, EPS ** 0.5) if self.factor is None else self.factor.copy())
        # num_jac: step along the sign of f, scaled by max(atol, |y|); never a zero step.
        f_sign = 2 * (np.real(f) >= 0).astype(float) - 1
        y_scale = f_sign * np.maximum(self.threshold, np.abs(y))
        h = (y + factor * y_scale) - y
        for i in np.nonzero(h == 0)[0]:
            while h[i] == 0:
                factor[i] *= 10
                h[i] = (y[i] + factor[i] * y_scale[i]) - y[i]
        f_new = self._perturbed(t, y, h, self.groups, self.n_groups)
        data = f_new[self.rows, self.entry_group] - f[self.rows]
        max_ind, max_diff = self._column_peaks(data, np.arange(self.n), None)
        scale = np.maximum(np.abs(f[max_ind]), np.abs(f_new[max_ind, self.groups]))
        # Columns whose difference is lost in f's round-off: tried once with a 10x larger step,
        # kept where that is better (num_jac's second pass).
        too_small = np.nonzero(max_diff < NUM_JAC_DIFF_REJECT * scale)[0]
        if too_small.size:
            new_factor = NUM_JAC_FACTOR_INCREASE * factor[too_small]
            h_new = (y[too_small] + new_factor * y_scale[too_small]) - y[too_small]
            h_all = np.zeros(self.n)
            h_all[too_small] = h_new
            used = np.unique(self.groups[too_small])
            group_map = np.empty(self.n_groups, dtype=int)
            group_map[used] = np.arange(len(used))
            retry = np.isin(self.column, too_small)
            f_retry = self._perturbed(t, y, h_all, np.where(np.isin(self.groups, used),
                                                             group_map[self.groups], -1),
                                      len(used))
            retry_group = group_map[self.entry_group[retry]]
            data_new = np.empty_like(data)
            data_new[retry] = f_retry[self.rows[retry], retry_group] - f[self.rows[retry]]
            ind_new, diff_new = self._column_peaks(data_new, too_small, retry)
            scale_new = np.maximum(np.abs(f[ind_new]),
                                   np.abs(f_retry[ind_new, group_map[self.groups[too_small]]]))
            update = max_diff[too_small] * scale_new < diff_new * scale[too_small]
            if np.any(update):
                columns = too_small[update]
                factor[columns] = new_factor[update]
                h[columns] = h_new[update]
                taken = np.isin(self.column, columns)
                data[taken] = data_new[taken]
                scale[columns] = scale_new[update]
                max_diff[columns] = diff_new[update]
        data /= h[self.column]
        factor[max_diff < NUM_JAC_DIFF_SMALL * scale] *= NUM_JAC_FACTOR_INCREASE
        factor[max_diff > NUM_JAC_DIFF_BIG * scale] *= NUM_JAC_FACTOR_DECREASE
        self.factor = np.maximum(factor, NUM_JAC_MIN_FACTOR)
        return sparse.csc_matrix((data, self.rows, self.indptr), shape=(self.n, self.n))

    def _perturbed(self, t: float, y: np.ndarray, h: np.ndarray, groups: np.ndarray,
                   n_groups: int) -> np.ndarray:
        """f at y + h on every group's columns (n, n_groups): one right-hand side per group,
        built and visited as scipy's ``fun_vectorized`` does (columns of y[:, None] + h_vecs)."""
        h_vecs = np.empty((n_groups, self.n))
        for group in range(n_groups):
            h_vecs[group] = h * np.equal(group, groups)
        states = y[:, None] + h_vecs.T
        f_new = np.empty_like(states)
        for i, state in enumerate(states.T):
            f_new[:, i] = self.fun(t, state)
        return f_new

    def _column_peaks(self, data: np.ndarray, columns: np.ndarray, entries
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Row of the largest |entry| of each of ``columns`` (ascending) and that |entry|:
        num_jac's ``abs(diff).argmax(axis=0)`` and ``abs(diff[max_ind, r])``.  ``entries``
        marks those columns' entries (``None``: every column, num_jac's first pass).

        The first such row, as a CSC argmax over sorted rows gives it; a column without a
        positive entry (empty, all zero or NaN: rare) takes scipy's own rule for it
        (:func:`_unfilled_peak`).
        """
        counts = np.diff(self.indptr)[columns]
        if entries is None:
            magnitude, rows = np.abs(data), self.rows
        else:                                            # those columns' entries, in order
            magnitude, rows = np.abs(data[entries]), self.rows[entries]
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        peak_rows = np.zeros(len(columns), dtype=int)
        peaks = np.zeros(len(columns))
        filled = counts > 0
        if np.any(filled):
            # Between the starts of consecutive filled columns lie exactly the entries of the
            # first (empty columns have none), so reduceat over filled starts is per column.
            column_max = np.maximum.reduceat(magnitude, starts[filled])
            hit = magnitude == np.repeat(column_max, counts[filled])
            first = np.minimum.reduceat(np.where(hit, np.arange(len(magnitude)), len(magnitude)),
                                        starts[filled])
            positive = column_max > 0
            where = np.flatnonzero(filled)[positive]
            peak_rows[where] = rows[first[positive]]
            peaks[where] = column_max[positive]
            filled[where] = False                        # done; what stays is the rare rest
        for c in np.flatnonzero(~(counts > 0) | filled):
            lo = starts[c]
            peak_rows[c], peaks[c] = _unfilled_peak(magnitude[lo:lo + counts[c]],
                                                    rows[lo:lo + counts[c]], self.n)
        return peak_rows, peaks


def _unfilled_peak(magnitude: np.ndarray, rows: np.ndarray, n: int) -> tuple[int, float]:
    """(row, |entry| there) that scipy's CSC argmax (``_data._argminmax_axis``) and indexing
    give for a column of n rows whose explicit |entries| ``magnitude`` at ``rows`` are none
    positive: row 0 for an empty column; else the first missing row, or for an all-zero
    column the smaller of that and the argmax's position (scipy compares the two as they
    are); a full column its argmax.  The entry is 0 where the row is not explicit."""
    if len(rows) == 0:
        return 0, 0.0
    extreme = int(np.argmax(magnitude))
    value = magnitude[extreme]
    if len(rows) == n:
        row = int(rows[extreme])
    else:
        missing = next((k for k, r in enumerate(rows) if k != r), len(rows))
        row = min(extreme, missing) if value == 0 else missing
    at = np.flatnonzero(rows == row)
    return row, float(magnitude[at[0]]) if at.size else 0.0
