"""The span's right-hand side, Jacobian entries, Radau's banded solve and Newton iteration,
compiled by numba (docs/model.md §13, §16).

:func:`reference.span_ode.rhs`, :func:`reference.span_ode.jacobian_entries` and
:meth:`reference.span_banded.BandedFactor.solve` are array code whose cost is numpy's
per-operation overhead on small arrays (about 30 and a dozen operations of 2-3 µs each for 228
coordinates), not their arithmetic; scipy's Radau adds a dozen more per Newton iteration.
Written as loops and compiled (:func:`span_rhs`, :func:`jacobian_entries`,
:func:`banded_solve`, and :func:`_collocation` for :class:`reference.span_radau.CompiledRadau`;
:func:`_span_rhs` with unit masses gives the chains' forces of the span with frames,
:mod:`reference.span_frame_kernel`)
a right-hand side costs 7.6 µs instead of 81 µs, and a whole reference span run 0.38 of the
numpy run's CPU (quad 30 mm, N = 20, 20 s; docs/performance.md). This module imports numba and
is imported only by a span run made with it installed (the ``fast`` extra):
:func:`reference.span_solve.solve_span` uses it by default when numba can be imported and keeps
the numpy code as the other path (``kernel="numpy"``). The forces agree to 1e-13 of the
largest link tension, the Jacobian entries to 1e-12 of the largest, the solves to LAPACK's to
round-off (``tests/test_span_kernel.py``, ``tests/test_span_radau.py``); summed in another
order, Radau's step decisions change in their last bits, so whole runs differ within the
integration tolerance.

The loops follow :func:`reference.span_ode.nodal_forces` and
:func:`reference.span_ode._element_blocks` term by term: links (tension-only when the system
says so), spacer members (the §5 law scaled per member, plus its dashpot), suspension strings
(tension-only springs), gravity, the node dashpots and the drag on x and z.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from reference.span_ode import SpanEquations


@njit(cache=True, inline="always")
def _link_vectors(y, static, chain, k, free, dof):
    """Difference vector d = r_(k+1) - r_k of link k of a chain and its rate dv [m, m/s].

    Nodes 0 and N are the supports, at rest; positions are summed first, then differenced,
    as the numpy path rounds them.
    """
    s0, s1, s2 = static[chain, k, 0], static[chain, k, 1], static[chain, k, 2]
    e0, e1, e2 = static[chain, k + 1, 0], static[chain, k + 1, 1], static[chain, k + 1, 2]
    r0 = r1 = r2 = 0.0
    if k >= 1:
        i = (chain * free + k - 1) * 3
        s0 += y[i]
        s1 += y[i + 1]
        s2 += y[i + 2]
        r0 -= y[dof + i]
        r1 -= y[dof + i + 1]
        r2 -= y[dof + i + 2]
    if k < free:
        i = (chain * free + k) * 3
        e0 += y[i]
        e1 += y[i + 1]
        e2 += y[i + 2]
        r0 += y[dof + i]
        r1 += y[dof + i + 1]
        r2 += y[dof + i + 2]
    return e0 - s0, e1 - s1, e2 - s2, r0, r1, r2


@njit(cache=True, inline="always")
def _member_vectors(y, static, node, a, b, free, dof):
    """d = r_b - r_a of the member (a, b) at a station node and its rate dv [m, m/s]."""
    ia, ib = (a * free + node - 1) * 3, (b * free + node - 1) * 3
    return ((static[b, node, 0] + y[ib]) - (static[a, node, 0] + y[ia]),
            (static[b, node, 1] + y[ib + 1]) - (static[a, node, 1] + y[ia + 1]),
            (static[b, node, 2] + y[ib + 2]) - (static[a, node, 2] + y[ia + 2]),
            y[dof + ib] - y[dof + ia], y[dof + ib + 1] - y[dof + ia + 1],
            y[dof + ib + 2] - y[dof + ia + 2])


@njit(cache=True, inline="always")
def _spacer_spring(dl, critical_elongation, spacer_cubic, spacer_offset, spacer_stiffness):
    """F_s(dl) [N] and dF_s/d(dl) [N/m] of the §5 law, before a member's scale."""
    if abs(dl) < critical_elongation:
        return spacer_cubic * dl * dl * dl, 3.0 * spacer_cubic * dl * dl
    sign = 1.0 if dl > 0.0 else (-1.0 if dl < 0.0 else 0.0)
    return sign * spacer_offset + spacer_stiffness * dl, spacer_stiffness


@njit(cache=True, inline="always")
def _string_vector(y, static, string_anchor, chain, j, node, free):
    """d = junction - tower point of string j of a chain [m] (strings have no dashpot)."""
    i = (chain * free + node - 1) * 3
    return (static[chain, node, 0] + y[i] - string_anchor[chain, j, 0],
            static[chain, node, 1] + y[i + 1] - string_anchor[chain, j, 1],
            static[chain, node, 2] + y[i + 2] - string_anchor[chain, j, 2])


@njit(cache=True)
def _span_rhs(y, static, stations, members, rest_length, member_scale, link_stiffness,
              link_length, link_damping, tension_only, spacer_damping, critical_elongation,
              spacer_cubic, spacer_offset, spacer_stiffness, string_nodes, string_anchor,
              string_length, string_stiffness, gravity_force, viscous, aero, inv_mass):
    """dy/dt for one state; the arguments as :func:`span_rhs` unpacks them [SI units]."""
    n, nodes, _ = static.shape
    free = nodes - 2
    dof = n * free * 3
    out = np.empty(2 * dof)
    forces = out[dof:]
    forces[:] = 0.0
    # Links: T / length times the difference vector pulls its start node k by +T e and its
    # end node k + 1 by -T e (the supports take no force here).
    for c in range(n):
        for k in range(nodes - 1):
            d0, d1, d2, r0, r1, r2 = _link_vectors(y, static, c, k, free, dof)
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if tension_only and length <= link_length:
                continue
            ratio = (link_stiffness * (length - link_length)
                     + link_damping * ((d0 * r0 + d1 * r1 + d2 * r2) / length)) / length
            if k >= 1:
                start = (c * free + k - 1) * 3
                forces[start] += ratio * d0
                forces[start + 1] += ratio * d1
                forces[start + 2] += ratio * d2
            if k < free:
                end = (c * free + k) * 3
                forces[end] -= ratio * d0
                forces[end + 1] -= ratio * d1
                forces[end + 2] -= ratio * d2
    # Spacer members between the station nodes of two chains: member (a, b) pulls a by +F e
    # and b by -F e, F = F_s(dl) + c_s d(length)/dt.
    for s in range(stations.shape[0]):
        node = stations[s]
        for m in range(members.shape[0]):
            a, b = members[m, 0], members[m, 1]
            d0, d1, d2, r0, r1, r2 = _member_vectors(y, static, node, a, b, free, dof)
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            spring, _ = _spacer_spring(length - rest_length[m], critical_elongation,
                                       spacer_cubic, spacer_offset, spacer_stiffness)
            pull = (member_scale[m] * spring
                    + spacer_damping * ((d0 * r0 + d1 * r1 + d2 * r2) / length)) / length
            ia, ib = (a * free + node - 1) * 3, (b * free + node - 1) * 3
            forces[ia] += pull * d0
            forces[ia + 1] += pull * d1
            forces[ia + 2] += pull * d2
            forces[ib] -= pull * d0
            forces[ib + 1] -= pull * d1
            forces[ib + 2] -= pull * d2
    # Strings of a section: a tension-only spring pulls its junction towards the tower point.
    for c in range(n):
        for j in range(string_nodes.shape[0]):
            node = string_nodes[j]
            d0, d1, d2 = _string_vector(y, static, string_anchor, c, j, node, free)
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if length <= string_length:
                continue
            ratio = string_stiffness * (length - string_length) / length
            i = (c * free + node - 1) * 3
            forces[i] -= ratio * d0
            forces[i + 1] -= ratio * d1
            forces[i + 2] -= ratio * d2
    for i in range(dof):
        v = y[dof + i]
        out[i] = v
        forces[i] = ((forces[i] + gravity_force[i] - (viscous[i] + aero[i] * abs(v)) * v)
                     * inv_mass[i])
    return out


@njit(cache=True)
def _element_block(k, c, row, stiffness, damping, force, d0, d1, d2, length, r0, r1, r2):
    """Row ``row`` of the element blocks K and C (:func:`reference.span_ode._element_blocks`):
    K = F' e e^T + c e ((I - e e^T) dv)^T / length + F (I - e e^T) / length, C = c e e^T, for
    the difference vector d = length e and relative velocity r = dv."""
    e = (d0 / length, d1 / length, d2 / length)
    dv = (r0, r1, r2)
    along = e[0] * r0 + e[1] * r1 + e[2] * r2
    for i in range(3):
        for j in range(3):
            eet = e[i] * e[j]
            across = dv[j] - e[j] * along
            proj = (1.0 if i == j else 0.0) - eet
            k[row, 3 * i + j] = (stiffness * eet + damping / length * e[i] * across
                                 + force / length * proj)
            c[row, 3 * i + j] = damping * eet


@njit(cache=True)
def _jacobian_entries(y, gather_q, sign_q, gather_v, sign_v, static, stations, members,
                      rest_length, member_scale, link_stiffness, link_length, link_damping,
                      tension_only, spacer_damping, critical_elongation, spacer_cubic,
                      spacer_offset, spacer_stiffness, string_nodes, string_anchor,
                      string_length, string_stiffness, gravity_force, viscous, aero, inv_mass):
    """:func:`reference.span_ode.jacobian_entries` as loops: every element's 3x3 blocks in the
    patterns' order (links chain-major, members station-major, strings chain-major), then the
    signed entries the gathers pick, and the cable damping's diagonal [N/m], [N s/m]."""
    n, nodes, _ = static.shape
    free = nodes - 2
    dof = n * free * 3
    elements = (n * (nodes - 1) + stations.shape[0] * members.shape[0]
                + n * string_nodes.shape[0])  # links, members, strings
    k = np.zeros((elements, 9))
    c = np.zeros((elements, 9))
    row = 0
    for ch in range(n):
        for j in range(nodes - 1):
            d0, d1, d2, r0, r1, r2 = _link_vectors(y, static, ch, j, free, dof)
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if not tension_only or length > link_length:  # a slack link: no spring, no dashpot
                rate = (d0 * r0 + d1 * r1 + d2 * r2) / length
                tension = link_stiffness * (length - link_length) + link_damping * rate
                _element_block(k, c, row, link_stiffness, link_damping, tension, d0, d1, d2,
                               length, r0, r1, r2)
            row += 1
    for st in range(stations.shape[0]):
        node = stations[st]
        for m in range(members.shape[0]):
            d0, d1, d2, r0, r1, r2 = _member_vectors(y, static, node, members[m, 0],
                                                     members[m, 1], free, dof)
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            spring, tangent = _spacer_spring(length - rest_length[m], critical_elongation,
                                             spacer_cubic, spacer_offset, spacer_stiffness)
            force = (member_scale[m] * spring
                     + spacer_damping * ((d0 * r0 + d1 * r1 + d2 * r2) / length))
            _element_block(k, c, row, member_scale[m] * tangent, spacer_damping, force,
                           d0, d1, d2, length, r0, r1, r2)
            row += 1
    for ch in range(n):
        for j in range(string_nodes.shape[0]):
            d0, d1, d2 = _string_vector(y, static, string_anchor, ch, j, string_nodes[j], free)
            length = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            if length > string_length:  # tension-only, no dashpot
                _element_block(k, c, row, string_stiffness, 0.0,
                               string_stiffness * (length - string_length), d0, d1, d2, length,
                               0.0, 0.0, 0.0)
            row += 1
    flat_k, flat_c = k.reshape(-1), c.reshape(-1)
    kq = np.empty(gather_q.shape[0])
    for i in range(gather_q.shape[0]):
        kq[i] = sign_q[i] * flat_k[gather_q[i]]
    kv = np.empty(gather_v.shape[0] + dof)
    for i in range(gather_v.shape[0]):
        kv[i] = sign_v[i] * flat_c[gather_v[i]]
    for i in range(dof):  # the node dashpot c_1' and the drag's slope 2 c_2' |v|
        kv[gather_v.shape[0] + i] = -(viscous[i] + 2.0 * aero[i] * abs(y[dof + i]))
    return kq, kv


def rhs_arguments(eq: SpanEquations) -> tuple:
    """The arguments of :func:`_span_rhs` after the state, for one phase's system (SI units)."""
    s = eq.system
    anchor = (np.broadcast_to(s.string_anchor, (s.n, len(eq.string_rows), 3)).astype(float)
              if len(eq.string_rows) else np.zeros((s.n, 0, 3)))
    members = np.ascontiguousarray(np.asarray(s.members, dtype=np.int64).reshape(-1, 2))
    return (np.ascontiguousarray(s.static_positions, dtype=float),
            np.ascontiguousarray(eq.stations, dtype=np.int64), members,
            np.ascontiguousarray(s.rest_length, dtype=float).reshape(-1),
            np.ascontiguousarray(s.member_scale, dtype=float).reshape(-1),
            float(s.link_stiffness), float(s.link_length), float(s.link_damping),
            bool(s.tension_only), float(s.spacer_damping), float(s.critical_elongation),
            float(s.spacer_cubic), float(s.spacer_offset), float(s.spacer_stiffness),
            np.ascontiguousarray(eq.string_rows, dtype=np.int64), np.ascontiguousarray(anchor),
            float(s.string_length), float(s.string_stiffness),
            *(np.ascontiguousarray(a, dtype=float)
              for a in (eq.gravity_force, eq.viscous, eq.aero, eq.inv_mass)))


def span_rhs(eq: SpanEquations):
    """``f(t, y)`` of the span ODE for scipy's integrators, on :func:`_span_rhs`.

    Parameters
    ----------
    eq : SpanEquations
        The system at one phase (its node values).

    Returns
    -------
    callable
        ``f(t [s], y) -> dy/dt``, a new array every call (scipy keeps some of them).
    """
    arguments = rhs_arguments(eq)

    def f(t: float, y: np.ndarray) -> np.ndarray:
        # A phase's first state is a row of the previous phase's history, not contiguous:
        # one layout, so numba compiles the kernel once, not once per layout.
        return _span_rhs(np.ascontiguousarray(y), *arguments)

    return f


def jacobian_entries(eq: SpanEquations):
    """``y -> (dF/dq, dF/dv)`` at the Jacobian's fixed entries, as
    :func:`reference.span_ode.jacobian_entries` gives them for ``(q, v)`` of y, on
    :func:`_jacobian_entries` [N/m], [N s/m]."""
    arguments = rhs_arguments(eq)
    (gather_q, sign_q), (gather_v, sign_v) = eq.stiffness_gather, eq.damping_gather
    gathers = (np.ascontiguousarray(gather_q, dtype=np.int64),
               np.ascontiguousarray(sign_q, dtype=float),
               np.ascontiguousarray(gather_v, dtype=np.int64),
               np.ascontiguousarray(sign_v, dtype=float))

    def entries(y: np.ndarray):
        return _jacobian_entries(np.ascontiguousarray(y), *gathers, *arguments)  # as in f

    return entries


@njit(cache=True)
def _band_lu_solve(lu, lower, upper, pivots, b):
    """LAPACK's ``?gbtrs`` (no transpose, one right-hand side) on ``?gbtrf``'s factors, in place.

    ``lu`` in gbtrf's band storage (the LU's fill-in in its first ``lower`` rows, the diagonal
    in row ``lower + upper``), ``pivots`` 0-based as scipy returns them: the row interchanges
    and multipliers of L column by column, then U's banded back substitution (``?tbsv``).
    """
    n = b.shape[0]
    diagonal = lower + upper
    for j in range(n - 1):
        p = pivots[j]
        if p != j:
            b[p], b[j] = b[j], b[p]
        bj = b[j]
        for i in range(1, min(lower, n - 1 - j) + 1):
            b[j + i] -= lu[diagonal + i, j] * bj
    for j in range(n - 1, -1, -1):
        if b[j] != 0:
            b[j] = b[j] / lu[diagonal, j]
            t = b[j]
            for i in range(max(0, j - diagonal), j):
                b[i] -= t * lu[diagonal + i - j, j]
    return b


@njit(cache=True)
def _schur_solve(b, c, zero, state_order, state_inverse, indptr, indices, damping, lu, lower,
                 upper, pivots):
    """x with (c I - J) x = b by the Schur complement of :mod:`reference.span_banded`."""
    dof = state_order.shape[0] // 2
    r = np.empty(dof, dtype=lu.dtype)
    half = np.empty(dof, dtype=lu.dtype)
    for i in range(dof):
        r[i] = b[state_order[i]]
    for i in range(dof):     # s + c r - B r, B in CSR, summed in its index order as scipy does
        product = zero
        for k in range(indptr[i], indptr[i + 1]):
            product += damping[k] * r[indices[k]]
        half[i] = b[state_order[dof + i]] + c * r[i] - product
    _band_lu_solve(lu, lower, upper, pivots, half)
    out = np.empty(2 * dof, dtype=lu.dtype)
    for k in range(2 * dof):
        j = state_inverse[k]
        out[k] = half[j] if j < dof else c * half[j - dof] - r[j - dof]
    return out


def solve_arguments(factor) -> tuple:
    """The arguments of :func:`_schur_solve` after the right-hand side, for one factorisation."""
    bands = factor.jac.bands
    pattern = bands.damping_pattern
    return (factor.c, 0.0 * factor.c, bands.state_order, bands.state_inverse, pattern.indptr,
            pattern.indices, factor.jac.damping_data, factor.lu, bands.lower, bands.upper,
            factor.pivots)


def banded_solve(factor, b: np.ndarray) -> np.ndarray:
    """:meth:`reference.span_banded.BandedFactor.solve` compiled: the same solve of Radau's
    ``c I - J`` (to round-off: LAPACK's BLAS may fuse multiply-adds that these loops do not)."""
    return _schur_solve(b, *solve_arguments(factor))


@njit(cache=True)
def _collocation(y, h, Z0, scale, tol, T, TI, TI_REAL, TI_COMPLEX, mu_real, mu_complex,
                 max_iterations, rhs_args, real_args, complex_args):
    """scipy's ``solve_collocation_system`` (Radau IIA's simplified Newton iteration) on the
    compiled right-hand side and solves, operation for operation
    (:class:`reference.span_radau.CompiledRadau`'s Newton iteration).

    Returns (converged, iterations, Z, rate or NaN for none, right-hand sides evaluated).
    """
    n = y.shape[0]
    m_real = mu_real / h
    m_complex = mu_complex / h
    # Element by element, not as array expressions: the same operations in the same order
    # (the same bits), and numba need not compile the broadcasting's shape checks and their
    # error messages, most of this function's compile time.
    W = np.zeros((3, n))
    for k in range(3):
        for i in range(3):
            for j in range(n):
                W[k, j] += TI[k, i] * Z0[i, j]
    Z = Z0.copy()
    F = np.empty((3, n))
    dW = np.empty((3, n))
    stage = np.empty(n)
    dW_norm_old = -1.0  # none yet
    rate = np.nan       # none yet
    converged = False
    evaluations = 0
    iterations = 0
    for k in range(max_iterations):
        iterations = k + 1
        finite = True
        for i in range(3):  # the span's forces do not depend on t: its stage times unused
            for j in range(n):
                stage[j] = y[j] + Z[i, j]
            f = _span_rhs(stage, *rhs_args)
            for j in range(n):
                F[i, j] = f[j]
                finite = finite and math.isfinite(f[j])
        evaluations += 3
        if not finite:
            break
        f_real = np.empty(n)
        f_complex = np.empty(n, dtype=np.complex128)
        for j in range(n):
            f_real[j] = (F[0, j] * TI_REAL[0] + F[1, j] * TI_REAL[1] + F[2, j] * TI_REAL[2]
                         - m_real * W[0, j])
            f_complex[j] = (F[0, j] * TI_COMPLEX[0] + F[1, j] * TI_COMPLEX[1]
                            + F[2, j] * TI_COMPLEX[2] - m_complex * (W[1, j] + 1j * W[2, j]))
        dW_real = _schur_solve(f_real, *real_args)
        dW_complex = _schur_solve(f_complex, *complex_args)
        total = 0.0
        for j in range(n):
            dW[0, j] = dW_real[j]
            dW[1, j] = dW_complex[j].real
            dW[2, j] = dW_complex[j].imag
            for i in range(3):
                total += (dW[i, j] / scale[j]) ** 2
        dW_norm = math.sqrt(total) / math.sqrt(3 * n)  # scipy's RMS norm
        if dW_norm_old >= 0.0:
            rate = dW_norm / dW_norm_old
        if not np.isnan(rate) and (
                rate >= 1 or rate ** (max_iterations - k) / (1 - rate) * dW_norm > tol):
            break
        for i in range(3):
            for j in range(n):
                W[i, j] += dW[i, j]
        for i in range(3):
            for j in range(n):
                Z[i, j] = T[i, 0] * W[0, j] + T[i, 1] * W[1, j] + T[i, 2] * W[2, j]
        if dW_norm == 0 or not np.isnan(rate) and rate / (1 - rate) * dW_norm < tol:
            converged = True
            break
        dW_norm_old = dW_norm
    return converged, iterations, Z, rate, evaluations
