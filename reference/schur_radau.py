"""scipy's Radau on a second-order system, its linear systems halved by a Schur complement.

Every Newton iteration of Radau IIA solves ``(mu / h) I - J`` for one real and one complex
shift mu.  For y = (Q, U) with y' = (U, a(Q, U)) the Jacobian is ``J = [[0, I], [A, B]]``
(A = da/dQ, B = da/dU), and with c = mu / h the system ``[[cI, -I], [-A, cI - B]] [x; y] =
[r; s]`` reduces to the Schur complement of the cI block, half the size:

    (c^2 I - c B - A) x = s + c r - B r,    y = c x - r,

as :mod:`reference.span_banded` does for the span.  :class:`SchurRadau` takes any Jacobian
callable that returns this CSC structure unchanged from call to call (for the span with
frames, the finite differences of :class:`reference.grouped_differences.GroupedDifferences`).
In the chains' order the reduced matrix is not banded (a frame's coordinates come last and
couple to every chain at their station), so its coordinates are renumbered once by reverse
Cuthill-McKee; ``c^2 I - c B - A`` is then assembled in LAPACK's band storage on index arrays
fixed from the first Jacobian and factorised by ``?gbtrf`` (partial pivoting), solved by
``?gbtrs``.  The identity block is taken as exact: finite differences of y' = U in U give 1 to
round-off, not always to the bit.

What it saves (quad span with frames, N = 20: 454 coordinates, a band of 30 on each side of
227): SuperLU's factorisation of the full matrix and the two sparse sums that form it at every
factorisation, most of what was left of a run once its right-hand side was compiled.  The
solution is the full system's to round-off (``tests/test_schur_radau.py``); as with any change
of summation order, a Newton or step-size decision may then flip in its last bits, so a run
agrees with scipy's Radau to well inside the integration tolerance, not bit for bit.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse
from scipy.integrate import Radau
from scipy.sparse.csgraph import reverse_cuthill_mckee

from reference.span_banded import band_lu, band_position, factor_from_blocks


class SecondOrderBlocks:
    """Where A and B of ``J = [[0, I], [A, B]]`` lie in one fixed CSC structure of J, and where
    they go in LAPACK's band storage of the Schur complement, its coordinates renumbered by
    reverse Cuthill-McKee so that its band is narrow (quad span with frames, N = 20: 227
    coordinates, 30 sub- and super-diagonals against 202 in the chains' order, frames last).

    Parameters
    ----------
    jac : scipy.sparse.csc_matrix, shape (2k, 2k)
        A Jacobian of the structure every later one has.

    Raises
    ------
    ValueError
        If the upper half of the structure is not [0, I].
    """

    def __init__(self, jac: sparse.csc_matrix) -> None:
        n = jac.shape[0]
        self.k = k = n // 2
        self.indptr, self.indices = jac.indptr.copy(), jac.indices.copy()
        columns = np.repeat(np.arange(n), np.diff(jac.indptr))
        rows = jac.indices
        upper = rows < k
        if n % 2 or not np.array_equal(np.sort(rows[upper] * n + columns[upper]),
                                       np.arange(k) * n + k + np.arange(k)):
            raise ValueError("the Jacobian's structure is not [[0, I], [A, B]]")
        a, b = ~upper & (columns < k), ~upper & (columns >= k)
        self.a_at, self.b_at = np.flatnonzero(a), np.flatnonzero(b)
        a_rows, a_cols = rows[a] - k, columns[a]
        b_rows, b_cols = rows[b] - k, columns[b] - k
        self.b_entries = (b_rows, b_cols)                 # B on its own, for B r
        pattern = sparse.csr_matrix((np.ones(len(a_rows) + len(b_rows) + k),
                                     (np.concatenate([a_rows, b_rows, np.arange(k)]),
                                      np.concatenate([a_cols, b_cols, np.arange(k)]))),
                                    shape=(k, k))
        self.order = reverse_cuthill_mckee(pattern, symmetric_mode=False)
        self.inverse = np.argsort(self.order)            # new index of every coordinate
        new_rows, new_cols = (self.inverse[a_rows], self.inverse[a_cols])
        b_new_rows, b_new_cols = (self.inverse[b_rows], self.inverse[b_cols])
        offsets = np.concatenate([new_rows - new_cols, b_new_rows - b_new_cols, [0]])
        self.lower, self.upper = int(offsets.max()), int(-offsets.min())
        self.band_rows = 2 * self.lower + self.upper + 1
        diagonal = np.arange(k)
        self.a_position = band_position(new_rows, new_cols, self.lower, self.upper)
        self.b_position = band_position(b_new_rows, b_new_cols, self.lower, self.upper)
        self.diagonal_position = band_position(diagonal, diagonal, self.lower, self.upper)

    def split(self, jac: sparse.csc_matrix) -> "SecondOrderJacobian":
        """A and B of a Jacobian of this structure."""
        if not (np.array_equal(jac.indptr, self.indptr)
                and np.array_equal(jac.indices, self.indices)):
            raise ValueError("the Jacobian's structure changed between calls")
        return SecondOrderJacobian(self, jac.data[self.a_at], jac.data[self.b_at])


class SecondOrderJacobian:
    """A and B of one Jacobian (data on :class:`SecondOrderBlocks`' positions)."""

    def __init__(self, blocks: SecondOrderBlocks, a: np.ndarray, b: np.ndarray) -> None:
        self.blocks = blocks
        k = blocks.k
        size = blocks.band_rows * k
        # Both in band storage once per Jacobian (Radau factorises each for two shifts, and
        # again whenever its step changes).
        self.a_band = np.bincount(blocks.a_position, weights=a, minlength=size)
        self.b_band = np.bincount(blocks.b_position, weights=b, minlength=size)
        self.b_matrix = sparse.csr_matrix((b, blocks.b_entries), shape=(k, k))

    def factor(self, c) -> "SchurFactor":
        """Banded LU of c^2 I - c B - A for a real or complex shift c [1/s]."""
        blocks = self.blocks
        band = -self.a_band - c * self.b_band
        band[blocks.diagonal_position] += c * c
        matrix = band.reshape((blocks.band_rows, blocks.k), order="F")
        return SchurFactor(self, c, *band_lu(matrix, blocks.lower, blocks.upper))


class SchurFactor:
    """The factorised ``c I - J`` of one shift: :meth:`solve` as ``SuperLU.solve``."""

    def __init__(self, jac: SecondOrderJacobian, c, lu, pivots, gbtrs) -> None:
        self.jac, self.c, self.lu, self.pivots, self.gbtrs = jac, c, lu, pivots, gbtrs

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """x with (c I - J) x = rhs, rhs of length 2k."""
        blocks, c = self.jac.blocks, self.c
        k = blocks.k
        r, s = rhs[:k], rhs[k:]
        reduced = (s + c * r - self.jac.b_matrix @ r)[blocks.order]
        x, _ = self.gbtrs(self.lu, blocks.lower, blocks.upper, reduced, self.pivots)
        x = x[blocks.inverse]
        return np.concatenate([x, c * x - r])


class SchurRadau(Radau):
    """``scipy.integrate.Radau`` with its linear systems solved by :class:`SchurFactor`.

    Parameters
    ----------
    fun, t0, y0, t_bound
        As :class:`scipy.integrate.Radau`, y = (Q, U) with y' = (U, a(Q, U)).
    jac : callable
        ``jac(t, y) -> scipy.sparse.csc_matrix`` of one fixed structure [[0, I], [A, B]].
    **options
        rtol, atol, max_step, first_step as for Radau.
    """

    def __init__(self, fun, t0, y0, t_bound, *, jac, **options) -> None:
        super().__init__(fun, t0, y0, t_bound, jac=jac, **options)   # J at y0, counted
        blocks = SecondOrderBlocks(sparse.csc_matrix(self.J))
        counted = self.jac

        def second_order_jac(t, y, _=None):
            return blocks.split(counted(t, y))

        self.jac = second_order_jac
        self.J = blocks.split(self.J)
        factor_from_blocks(self)
