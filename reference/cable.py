"""Statics of a shallow (parabolic) suspended cable: docs/model.md §2-4.

All functions are plain closed forms or small cubic root solves, vectorised
over arrays where the lumping needs many points.  Sign convention: vertical
loads and displacements are positive DOWNWARD (z down, docs/model.md §1).

Symbols: span L [m], horizontal tension H [N], distributed weight q [N/m],
axial stiffness EA [N], point load P [N] at mid-span, tension increment h [N],
mid-span displacement w [m].
"""

from __future__ import annotations

import math

import numpy as np

FIT_POINTS = 81
"""Equally spaced samples of the exact law used in the least-squares cubic (docs/model.md §3)."""


def _largest_real_root(coefficients) -> float:
    """Largest real root of a polynomial (numpy.roots order); imaginary parts below 1e-9 of
    the largest root's magnitude count as round-off."""
    roots = np.roots(coefficients)
    return float(roots[np.abs(roots.imag) <= 1e-9 * np.abs(roots).max()].real.max())


def _largest_real_roots(c3: float, c2, c1, c0) -> np.ndarray:
    """:func:`_largest_real_root` of many cubics ``c3 s^3 + c2 s^2 + c1 s + c0`` at once.

    One batched eigenvalue call on the stacked companion matrices that ``numpy.roots`` builds
    one at a time (the same LAPACK routine per matrix, so the same roots); a cubic with
    ``c0 = 0``, whose zero root ``numpy.roots`` splits off, goes through it.
    """
    c2, c1, c0 = (np.asarray(c, dtype=float) for c in (c2, c1, c0))
    if np.any(c0 == 0.0):
        return np.array([_largest_real_root([c3, a, b, c]) for a, b, c in zip(c2, c1, c0)])
    companion = np.zeros(c2.shape + (3, 3))
    companion[..., 0, 0], companion[..., 0, 1], companion[..., 0, 2] = -c2 / c3, -c1 / c3, -c0 / c3
    companion[..., 1, 0] = companion[..., 2, 1] = 1.0
    roots = np.linalg.eigvals(companion)
    real = np.abs(roots.imag) <= 1e-9 * np.abs(roots).max(axis=-1, keepdims=True)
    if not np.all(real.any(axis=-1)):
        raise ValueError("a cubic without a real root")
    return np.where(real, roots.real, -np.inf).max(axis=-1)


def bare_tension(q0: float, span: float, sag: float) -> float:
    """Horizontal tension from the sag, H_0 = q_0 L^2 / (8 f_0) [N]."""
    return q0 * span**2 / (8.0 * sag)


def sag(q: float, span: float, tension: float) -> float:
    """Mid-span sag f = q L^2 / (8 H) [m]."""
    return q * span**2 / (8.0 * tension)


def iced_tension(h0: float, q0: float, q1: float, span: float, ea: float) -> float:
    """Tension after the load changes from q0 to q1 (state-change cubic, docs/model.md §2).

    Solves ``(H1 - H0) L/EA = (L^3/24)(q1^2/H1^2 - q0^2/H0^2)`` for H1 > 0; multiplied
    by H1^2 it is the cubic ``H1^3 + b H1^2 - c = 0`` with c > 0, which has exactly
    one positive root.

    Returns
    -------
    float
        H_1 [N].
    """
    b = ea * span**2 * q0**2 / (24.0 * h0**2) - h0
    c = ea * span**2 * q1**2 / 24.0
    return _largest_real_root([1.0, b, 0.0, -c])


def _tension_increment_cubic(p, q, span, tension, ea):
    """Coefficients in s = H + h of the point-load compatibility cubic (docs/model.md §3).

    ``h L/EA = (q^2 L^3/12 + q P L^2/4 + P^2 L/4) / (2 s^2) - q^2 L^3/(24 H^2)``
    times ``2 s^2 EA/L``: ``2 s^3 - 2H s^2 + (EA q^2 L^2/(12 H^2)) s^2 - EA K = 0``.
    """
    k = (q**2 * span**3 / 12.0 + q * p * span**2 / 4.0 + p**2 * span / 4.0) / span
    return 2.0, -2.0 * tension + ea * q**2 * span**2 / (12.0 * tension**2), 0.0, -ea * k


def tension_increment(p: float, q: float, span: float, tension: float, ea: float) -> float:
    """Tension increment h from a mid-span point load P (largest real root, h > -H) [N]."""
    return _largest_real_root(_tension_increment_cubic(p, q, span, tension, ea)) - tension


def point_load_displacement(p: float, q: float, span: float, tension: float, ea: float) -> float:
    """Mid-span displacement under a point load, w = L(2PH - qLh)/(8H(H+h)) [m]."""
    h = tension_increment(p, q, span, tension, ea)
    return span * (2.0 * p * tension - q * span * h) / (8.0 * tension * (tension + h))


def point_load_from_displacement(w, q: float, span: float, tension: float, ea: float):
    """Exact inverse P_z(w) of :func:`point_load_displacement` [N].

    Eliminating P with ``P = 4 w s/L + q L (s - H)/(2H)`` (the displacement
    relation solved for P, s = H + h) turns the compatibility equation into a
    cubic in s, solved per point; the root continuous with s = H at w = 0 is
    the largest real one.

    Parameters
    ----------
    w : float or array
        Mid-span displacement, down positive [m].

    Returns
    -------
    numpy.ndarray or float
        P [N], down positive, same shape as ``w``.
    """
    return point_load_and_slope(w, q, span, tension, ea)[0]


def point_load_and_slope(w, q: float, span: float, tension: float, ea: float):
    """Exact P_z(w) and its slope dP/dw [N, N/m] (see :func:`point_load_from_displacement`).

    The slope is analytic, by implicit differentiation: with s = H + h, the displacement
    ``w = L(2PH - qL(s - H))/(8Hs)`` gives ``dw/dP = L/(4s) - L(2P + qL)/(8s^2) ds/dP``, and
    the compatibility cubic ``F(s, P) = 2s^3 + (g - 2H)s^2 - EA(q^2L^2/12 + qPL/4 + P^2/4) = 0``
    (g = EA q^2 L^2/(12 H^2)) gives ``ds/dP = -F_P/F_s`` with ``F_s = 6s^2 + 2(g - 2H)s`` and
    ``F_P = -EA(qL/4 + P/2)``; then dP/dw = 1/(dw/dP).

    Returns
    -------
    load, slope : numpy.ndarray or float
        P [N] and dP/dw [N/m], same shape as ``w``.
    """
    w_arr = np.atleast_1d(np.asarray(w, dtype=float))
    L, H = span, tension
    g = ea * q**2 * L**2 / (12.0 * H**2)
    e = ea / L
    # P(s) = alpha s + beta, with alpha = 4w/L + qL/(2H), beta = -qL/2.
    alpha = 4.0 * w_arr / L + q * L / (2.0 * H)
    beta = -q * L / 2.0
    # 2 s^3 - 2H s^2 + g s^2 - EA/L (q^2L^3/12 + q L^2 P/4 + L P^2/4) = 0, one cubic per point
    c3 = 2.0
    c2 = -2.0 * H + g - e * (L / 4.0) * alpha**2
    c1 = -e * (q * L**2 / 4.0 * alpha + L / 2.0 * alpha * beta)
    c0 = -e * (q**2 * L**3 / 12.0 + q * L**2 / 4.0 * beta + L / 4.0 * beta**2)
    s_arr = _largest_real_roots(c3, c2, c1, np.full_like(alpha, c0))
    load = alpha * s_arr + beta
    ds_dp = ea * (q * L / 4.0 + load / 2.0) / (6.0 * s_arr**2 + 2.0 * (g - 2.0 * H) * s_arr)
    dw_dp = L / (4.0 * s_arr) - L * (2.0 * load + q * L) / (8.0 * s_arr**2) * ds_dp
    slope = 1.0 / dw_dp
    if np.ndim(w):
        return load, slope
    return float(load[0]), float(slope[0])


def small_load_stiffness(q: float, span: float, tension: float, ea: float) -> float:
    """Closed-form k_z0 = (4H/L)(1 + lambda^2/12)/(1 + lambda^2/48) [N/m] (docs/model.md §3).

    lambda^2 = (qL/H)^2 EA/H is Irvine's cable parameter.
    """
    lam2 = (q * span / tension) ** 2 * ea / tension
    return 4.0 * tension / span * (1.0 + lam2 / 12.0) / (1.0 + lam2 / 48.0)


def transverse_stiffness(span: float, tension: float) -> float:
    """Linearised transverse spring c_x = 4H/L [N/m] (docs/model.md §4 [choice])."""
    return 4.0 * tension / span


def _transverse_root(u, q, span: float, tension, ea):
    """s = H + h of the transverse cubic at u, with its g [N] and K [N] (docs/model.md §4).

    ``s^3 + (g - H - K) s^2 - g H^2 = 0``, g = EA q^2 L^2/(24 H^2), K = 2 EA u^2/L^2: the
    largest real root, one batched companion-matrix solve for every point.
    """
    u = np.asarray(u, dtype=float)
    g = ea * q**2 * span**2 / (24.0 * tension**2)
    k = 2.0 * ea * u**2 / span**2
    c2 = np.broadcast_to(g - tension - k, np.broadcast(u, g).shape)
    c0 = np.broadcast_to(-g * tension**2, c2.shape)
    s = _largest_real_roots(1.0, c2.ravel(), np.zeros(c2.size), c0.ravel()).reshape(c2.shape)
    return s, g, k


def transverse_load_and_slope(u, q, span: float, tension, ea):
    """Exact transverse point-load law P_x(u) and its slope dP_x/du [N, N/m] (docs/model.md §4).

    The law that §4's linearisation c_x = 4H/L approximates: a mid-span transverse load P on
    the parabolic cable (q, H) moves it by ``u = P L/(4 s)``, s = H + h, with h from the §3
    compatibility cubic without the qP term.  With P = 4 u s/L substituted, that cubic times
    s^2 EA/L is

        F(s, u) = s^3 + (g - H - K) s^2 - g H^2 = 0,   g = EA q^2 L^2/(24 H^2),  K = 2 EA u^2/L^2,

    whose largest real root is s = H at u = 0 and grows with u^2 (h >= 0: the law stiffens; it
    is odd in u).  The slope is analytic: ``dP/du = (4/L)(s + u ds/du)`` with
    ``ds/du = -F_u/F_s = (4 EA u s^2/L^2)/(3 s^2 + 2(g - H - K) s)``; at u = 0 it is 4H/L = c_x.

    Parameters
    ----------
    u : float or numpy.ndarray
        Transverse mid-span displacement [m], shape (...,), or (..., n) with per-cable constants.
    q : float or numpy.ndarray
        Weight per length [N/m], scalar or shape (n,), broadcast against ``u``.
    span : float
        L [m].
    tension, ea : float or numpy.ndarray
        H [N] and EA [N], like ``q``.

    Returns
    -------
    load, slope : numpy.ndarray or float
        P_x [N] and dP_x/du [N/m], the broadcast shape of the inputs (floats for scalars).
    """
    s, g, k = _transverse_root(u, q, span, tension, ea)
    u = np.asarray(u, dtype=float)
    ds_du = 4.0 * ea * u * s**2 / span**2 / (3.0 * s**2 + 2.0 * (g - tension - k) * s)
    load = 4.0 * u * s / span
    slope = 4.0 / span * (s + u * ds_du)
    if np.ndim(load):
        return load, slope
    return float(load), float(slope)


def _largest_cubic_root_float(c2: float, c0: float) -> float:
    """The one positive root of ``s^3 + c2 s^2 - c0 = 0`` (c0 > 0), on plain floats.

    Closed form for the right-hand sides' single states, where the batched companion-matrix
    solve of :func:`_transverse_root` costs ~100 numpy-call microseconds: s = t - c2/3 with t the
    largest root of the depressed cubic ``t^3 + p t + r`` (p = -c2^2/3 <= 0), by Cardano's
    formula when it has one real root (written without the cancellation of its two cube roots)
    and by the trigonometric one when it has three.  It matches the companion-matrix root to
    3e-15 relative on the paper's cables (tests/test_transverse_law.py).
    """
    p = -c2 * c2 / 3.0
    r = 2.0 * c2**3 / 27.0 - c0
    d = 0.25 * r * r + p**3 / 27.0
    if d >= 0.0:
        a = -math.copysign(math.cbrt(0.5 * abs(r) + math.sqrt(d)), r)
        t = a - p / (3.0 * a)
    else:  # three real roots (p < 0); the argument of acos is within [-1, 1] up to round-off
        m = 2.0 * math.sqrt(-p / 3.0)
        t = m * math.cos(math.acos(max(-1.0, min(1.0, 3.0 * r / (p * m)))) / 3.0)
    return t - c2 / 3.0


def transverse_load_and_slope_float(u: float, q: float, span: float, tension: float,
                                    ea: float) -> tuple[float, float]:
    """:func:`transverse_load_and_slope` for one cable on plain floats [N, N/m].

    The same terms in the same order, with the root from :func:`_largest_cubic_root_float`:
    the right-hand sides' path (:mod:`reference.scalar_rhs`, :mod:`reference.frame_scalar`).
    """
    g = ea * q**2 * span**2 / (24.0 * tension**2)
    k = 2.0 * ea * u**2 / span**2
    s = _largest_cubic_root_float(g - tension - k, g * tension**2)
    ds_du = 4.0 * ea * u * s**2 / span**2 / (3.0 * s**2 + 2.0 * (g - tension - k) * s)
    return 4.0 * u * s / span, 4.0 / span * (s + u * ds_du)


def transverse_energy(u, q, span: float, tension, ea):
    """Potential of the exact transverse law, V(u) = integral of P_x from 0 to u [J] (§4).

    Closed form: on the root s(u) of :func:`transverse_load_and_slope`'s cubic,
    ``u^2 = (L^2/(2 EA))(s - H + g - g H^2/s^2)``, so
    ``V = int (4 s u/L) du = int (2s/L) d(u^2) = (L/EA)[(s^2 - H^2)/2 + 2 g H^2 (1/H - 1/s)]``
    ``= (L/EA) h ((s + H)/2 + 2 g H/s)``.  The increment h comes from the same relation,
    ``h = K/(1 + g(s + H)/s^2)``, not as the difference s - H, which loses its digits at small
    u.  Broadcasts like :func:`transverse_load_and_slope`.
    """
    s, g, k = _transverse_root(u, q, span, tension, ea)
    h = k / (1.0 + g * (s + tension) / s**2)
    return span / ea * h * ((s + tension) / 2.0 + 2.0 * g * tension / s)


def fit_points(half_range: float) -> np.ndarray:
    """The FIT_POINTS equally spaced displacements on [-R, R] of the cubic fit [m]."""
    return np.linspace(-half_range, half_range, FIT_POINTS)


def least_squares_cubic(w: np.ndarray, load: np.ndarray) -> np.ndarray:
    """Least-squares P_z(w) ~ a1 w + a2 w^2 + a3 w^3 through samples of an exact law (docs/model.md §3).

    Parameters
    ----------
    w, load : numpy.ndarray
        Displacements [m] (normally :func:`fit_points`) and the exact P_z there [N].

    Returns
    -------
    numpy.ndarray, shape (3,)
        (a1 [N/m], a2 [N/m^2], a3 [N/m^3]).
    """
    basis = np.column_stack([w, w**2, w**3])
    coeffs, *_ = np.linalg.lstsq(basis, load, rcond=None)
    return coeffs
