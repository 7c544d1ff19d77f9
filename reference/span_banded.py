"""scipy's Radau on the span ODE, its linear systems solved banded (docs/model.md §13).

Every Newton iteration of Radau IIA solves ``(mu / h) I - J`` (one real, one complex shift mu);
scipy factorises that 6n(N-1) matrix with SuperLU, rebuilt as a sparse sum per factorisation.
The span Jacobian has the shape ``J = [[0, I], [A, B]]`` (A = M^-1 dF/dq, B = M^-1 dF/dv), so
with c = mu / h the system ``[[cI, -I], [-A, cI - B]] [x; y] = [r; s]`` reduces to one half its
size (the Schur complement of the cI block):

    (c^2 I - c B - A) x = s + c r - B r,    y = c x - r,

and ``c^2 I - c B - A`` has the pattern of the force Jacobian: banded once the coordinates are
ordered node-major (node k of every chain together: links couple node k to k +- 1, spacer
members the chains at one node, strings are diagonal), with half-bandwidth 3n + 2.  LAPACK's
banded LU (``?gbtrf``, partial pivoting and solve ``?gbtrs``) then does the work in a few array
operations.  The solution is SuperLU's to round-off (``tests/test_span_speed.py``);
as with any change of summation order, a Newton or step-size decision of Radau may then flip
in its last bits, so a long run takes a few steps more or fewer and agrees with the SuperLU run
to well inside the integration tolerance, not bit for bit.

:class:`BandedRadau` is ``scipy.integrate.Radau`` with this factorisation in place of its
``lu``/``solve_lu`` (the attributes its step reads; :func:`reference.span_solve.solve_span`
uses it for ``method="Radau"`` with the analytic Jacobian).  The Jacobian it keeps is a
:class:`BandedJacobian`, never a sparse matrix.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import sparse
from scipy.integrate import Radau
from scipy.linalg import lapack

from reference.span_ode import FixedPattern, SpanEquations, jacobian, jacobian_entries


class SpanBands:
    """Node-major ordering and band positions of the Jacobian entries of one span system.

    Parameters
    ----------
    eq : SpanEquations
    entries : callable, optional
        ``y -> (dF/dq, dF/dv)`` at ``eq``'s fixed Jacobian entries; default
        :func:`reference.span_ode.jacobian_entries` (the compiled one:
        :func:`reference.span_kernel.jacobian_entries`).

    Attributes
    ----------
    order : numpy.ndarray of int, shape (3n(N-1),)
        ``x[order]`` is x node-major (coordinate index of every node-major position).
    inverse : numpy.ndarray of int
        ``x_node_major[inverse]`` is x in the span's chain-major order.
    lower, upper : int
        Sub- and super-diagonals of the node-major force Jacobian.
    """

    def __init__(self, eq: SpanEquations, entries=None) -> None:
        s = eq.system
        n, free = s.n, s.n_free
        self.eq = eq
        self.dof = s.n_dof
        self.entries = entries or (lambda y: jacobian_entries(eq, y[:self.dof], y[self.dof:]))
        node_major = np.arange(self.dof)
        node, chain, axis = node_major // (3 * n), (node_major // 3) % n, node_major % 3
        self.order = (chain * free + node) * 3 + axis
        self.inverse = np.argsort(self.order)
        # The same for a whole state (q, v): both halves node-major.
        self.state_order = np.concatenate([self.order, self.dof + self.order])
        self.state_inverse = np.argsort(self.state_order)
        rows_q, cols_q = (self.inverse[k] for k in eq.stiffness_entries)
        rows_v, cols_v = (self.inverse[k] for k in eq.damping_entries)
        offsets = np.concatenate([rows_q - cols_q, rows_v - cols_v, [0]])
        self.lower, self.upper = int(offsets.max()), int(-offsets.min())
        lower, upper = self.lower, self.upper
        self.factor_rows = 2 * lower + upper + 1
        self.stiffness_position = band_position(rows_q, cols_q, lower, upper)
        self.damping_position = band_position(rows_v, cols_v, lower, upper)
        # B again as a sparse matrix, for B x (BLAS's banded product gbmv goes multi-threaded
        # at these sizes, and its idle threads then spin on a busy machine).
        self.damping_pattern = FixedPattern(rows_v, cols_v, (self.dof, self.dof), "csr")
        self.stiffness_mass = eq.stiffness_row_mass
        self.damping_mass = eq.damping_row_mass

    def jacobian(self, y: np.ndarray) -> "BandedJacobian":
        """A and B of the Jacobian at state y, in band storage."""
        dof, size = self.dof, self.factor_rows * self.dof
        kq, kv = self.entries(y)
        stiffness = np.bincount(self.stiffness_position, weights=self.stiffness_mass * kq,
                                minlength=size)
        damping = self.damping_mass * kv
        return BandedJacobian(
            self, stiffness.reshape((self.factor_rows, dof), order="F"),
            np.bincount(self.damping_position, weights=damping,
                        minlength=size).reshape((self.factor_rows, dof), order="F"),
            self.damping_pattern.data(damping))


class BandedJacobian:
    """A = M^-1 dF/dq and B = M^-1 dF/dv of one state, node-major: both in LAPACK's gbtrf
    storage (the LU's fill-in rows zero), B also as CSR data on ``bands.damping_pattern``
    (:class:`SpanBands`)."""

    def __init__(self, bands: SpanBands, stiffness: np.ndarray, damping: np.ndarray,
                 damping_data: np.ndarray) -> None:
        self.bands = bands
        self.stiffness = stiffness
        self.damping = damping
        self.damping_data = damping_data

    @functools.cached_property
    def damping_matrix(self):
        """B as a scipy CSR matrix (the numpy solve's product; the compiled solve reads
        ``damping_data`` and the pattern, and a modal run's thousand Jacobians then build no
        matrix: 0.1 ms each)."""
        pattern = self.bands.damping_pattern
        return sparse.csr_matrix((self.damping_data, pattern.indices, pattern.indptr),
                                 shape=pattern.shape)

    def factor(self, c) -> "BandedFactor":
        """LU of c^2 I - c B - A for a real or complex shift c [1/s]."""
        bands = self.bands
        lower, upper = bands.lower, bands.upper
        real = np.isrealobj(c)
        matrix = -self.stiffness if real else self.stiffness * (-1.0 + 0.0j)
        matrix -= c * self.damping
        matrix[lower + upper] += c * c
        return BandedFactor(self, c, *band_lu(matrix, lower, upper))


class BandedFactor:
    """The factorised ``c I - J`` of one shift: :meth:`solve` as ``SuperLU.solve``
    (``gbtrs`` LAPACK's solve of the shift's type)."""

    def __init__(self, jac: BandedJacobian, c, lu, pivots, gbtrs) -> None:
        self.jac, self.c, self.lu, self.pivots, self.gbtrs = jac, c, lu, pivots, gbtrs

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x with (c I - J) x = b, b of length 6n(N-1) in the span's state order."""
        bands, c = self.jac.bands, self.c
        r, s = b[bands.state_order].reshape(2, bands.dof)  # node-major halves
        x, _ = self.gbtrs(self.lu, bands.lower, bands.upper,
                          s + c * r - self.jac.damping_matrix @ r, self.pivots)
        return np.concatenate([x, c * x - r])[bands.state_inverse]


def band_position(rows: np.ndarray, cols: np.ndarray, lower: int, upper: int) -> np.ndarray:
    """Flat index of entries (rows, cols) in LAPACK's band storage for ``?gbtrf`` (Fortran
    order, 2 kl + ku + 1 rows: entry (i, j) in row kl + ku + i - j, the first kl rows the LU's
    fill-in), kl = ``lower`` and ku = ``upper`` diagonals."""
    return lower + upper + rows - cols + cols * (2 * lower + upper + 1)


def band_lu(matrix: np.ndarray, lower: int, upper: int) -> tuple:
    """``?gbtrf`` of a real or complex matrix in :func:`band_position`'s storage (overwritten).

    Returns
    -------
    tuple
        (LU, pivots, the matching ``?gbtrs``).

    Raises
    ------
    RuntimeError
        If it is exactly singular, as scipy's splu: the one factorisation Radau's own ``lu``
        would have done.
    """
    real = np.isrealobj(matrix)
    lu, pivots, info = (lapack.dgbtrf if real else lapack.zgbtrf)(matrix, lower, upper,
                                                                  overwrite_ab=1)
    if info > 0:
        raise RuntimeError("Factor is exactly singular")
    return lu, pivots, lapack.dgbtrs if real else lapack.zgbtrs


class _ShiftIdentity:
    """Radau's ``self.I``: ``(mu / h) * I - J`` becomes the pair (J, mu / h) for its ``lu``,
    which factorises from J's own blocks (no sparse sum is formed)."""

    def __rmul__(self, c):
        return _Shift(c)


class _Shift:
    def __init__(self, c) -> None:
        self.c = c

    def __sub__(self, jac):
        return jac, self.c


def factor_from_blocks(solver: Radau, solve=None) -> None:
    """Set a Radau solver's ``I``, ``lu`` and ``solve_lu`` so that its ``(mu / h) I - J`` is
    factorised by J itself: ``J.factor(mu / h)``, solved by the factor's ``solve(b)`` (or by
    ``solve(factor, b)``), each factorisation counted in ``nlu`` as scipy's ``lu`` counts it.
    The Jacobian objects of :class:`BandedRadau` and :class:`reference.schur_radau.SchurRadau`
    both work so."""
    def lu(shifted):
        solver.nlu += 1
        jac, c = shifted
        return jac.factor(c)

    solver.I = _ShiftIdentity()
    solver.lu = lu
    solver.solve_lu = solve or (lambda factor, b: factor.solve(b))


class BandedRadau(Radau):
    """``scipy.integrate.Radau`` on a span system, its linear algebra banded (module doc).

    Parameters
    ----------
    fun, t0, y0, t_bound
        As :class:`scipy.integrate.Radau`; ``fun`` the span right-hand side of ``equations``.
    equations : SpanEquations
        The system whose analytic Jacobian Radau uses (no ``jac`` argument).
    banded_solve : callable, optional
        ``(BandedFactor, b) -> x`` in place of :meth:`BandedFactor.solve`
        (:func:`reference.span_kernel.banded_solve`, the same solve compiled).
    jacobian_entries : callable, optional
        ``y -> (dF/dq, dF/dv)`` in place of :func:`reference.span_ode.jacobian_entries`
        (:func:`reference.span_kernel.jacobian_entries`, the same entries compiled).
    **options
        rtol, atol, max_step, first_step as for Radau.
    """

    def __init__(self, fun, t0, y0, t_bound, *, equations: SpanEquations, banded_solve=None,
                 jacobian_entries=None, **options) -> None:
        # Radau's own set-up evaluates (and counts) the analytic Jacobian at y0 once.
        super().__init__(fun, t0, y0, t_bound, jac=lambda t, y: jacobian(t, y, equations),
                         **options)
        bands = SpanBands(equations, jacobian_entries)

        def jac(t, y, _=None):
            self.njev += 1
            return bands.jacobian(y)

        self.jac = jac
        self.J = bands.jacobian(self.y)
        factor_from_blocks(self, banded_solve)
