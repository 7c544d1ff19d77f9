"""Statics of one chain of the span formulation: the exact discrete elastic catenary (docs/model.md §13).

A chain of N straight elastic links (unstretched length l_0, axial stiffness EA, stretched
length l_0 (1 + T/EA)) hangs between two supports at the same height, y = 0 and y = L, under
vertical nodal weights W_1..W_{N-1}.  In the vertical plane (y along the span, z DOWN) the
horizontal component H of every link tension is the same (no horizontal loads), and the
vertical component of link k (from node k-1 to node k) is

    V_k = V - (W_1 + ... + W_{k-1}),

with V the vertical component of the first link (the left support's reaction).  Marching
from the left support with (H, V) gives every node; the two unknowns are fixed by putting the
last node on the right support, a 2-D root solve.  No parabola enters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

CLOSURE_TOLERANCE = 1e-10
"""Largest miss of the right support, relative to the span, accepted from a root solve [-]."""


class ChainStaticsError(RuntimeError):
    """The root solve found no chain that closes on the right support."""


@dataclass(frozen=True)
class ChainShape:
    """One chain at rest.

    Attributes
    ----------
    y, z : numpy.ndarray, shape (N+1,)
        Node positions along the span and down from the supports [m], supports included.
    tension : numpy.ndarray, shape (N,)
        Link tensions T_k [N].
    horizontal_tension : float
        H [N].
    left_vertical : float
        V, vertical component of the first link's tension (down positive) [N].
    """

    y: np.ndarray
    z: np.ndarray
    tension: np.ndarray
    horizontal_tension: float
    left_vertical: float

    @property
    def mid_span_sag(self) -> float:
        """z of the middle node (N even) [m]."""
        return float(self.z[(len(self.z) - 1) // 2])


def march(weights: np.ndarray, link_length: float, ea: float, h: float, v: float) -> ChainShape:
    """Node positions from the left support for given support reaction (H, V).

    Parameters
    ----------
    weights : numpy.ndarray, shape (N-1,)
        Nodal weights W_k [N], down positive.
    link_length : float
        Unstretched l_0 [m].
    ea : float
        Axial stiffness EA [N].
    h, v : float
        Horizontal tension and vertical component of the first link [N].
    """
    vertical = v - np.concatenate([[0.0], np.cumsum(weights)])
    tension = np.hypot(h, vertical)
    stretched = link_length * (1.0 + tension / ea)
    y = np.concatenate([[0.0], np.cumsum(stretched * h / tension)])
    z = np.concatenate([[0.0], np.cumsum(stretched * vertical / tension)])
    return ChainShape(y, z, tension, float(h), float(v))


def _closure_jacobian(weights, link_length, ea, h, v) -> np.ndarray:
    """d(y_N, z_N)/d(H, V) of :func:`march` (closed form per link, summed)."""
    vertical = v - np.concatenate([[0.0], np.cumsum(weights)])
    t3 = np.hypot(h, vertical) ** 3
    dy_dh = link_length * (vertical**2 / t3 + 1.0 / ea)
    dyz_cross = -link_length * h * vertical / t3
    dz_dv = link_length * (h**2 / t3 + 1.0 / ea)
    return np.array([[dy_dh.sum(), dyz_cross.sum()], [dyz_cross.sum(), dz_dv.sum()]])


def hang(weights: np.ndarray, link_length: float, ea: float, span: float,
         guess_tension: float, drop: float = 0.0) -> ChainShape:
    """The chain at rest between supports (0, 0) and (L, drop): solve (H, V) so it closes.

    Parameters
    ----------
    weights : numpy.ndarray, shape (N-1,)
        Nodal weights [N].
    link_length, ea, span : float
        l_0 [m], EA [N], L [m].
    guess_tension : float
        Start value of H [N] (e.g. the parabola's).
    drop : float
        How much lower the right support is than the left one [m] (z down; a span of a line
        section between a dead end and a suspension string, docs/model.md §16).

    Raises
    ------
    ChainStaticsError
        If no closing chain is found.
    """
    weights = np.asarray(weights, dtype=float)
    scale = guess_tension

    def closure(p):
        shape = march(weights, link_length, ea, p[0] * scale, p[1] * scale)
        return np.array([shape.y[-1] - span, shape.z[-1] - drop]) / span

    def closure_jacobian(p):
        return _closure_jacobian(weights, link_length, ea, p[0] * scale, p[1] * scale) * scale / span

    sol = root(closure, [1.0, 0.5 * weights.sum() / scale], jac=closure_jacobian, method="hybr",
               options={"xtol": 1e-14})
    miss = np.max(np.abs(closure(sol.x))) if np.all(np.isfinite(sol.x)) else np.nan
    if not (miss <= CLOSURE_TOLERANCE and sol.x[0] > 0):
        raise ChainStaticsError(f"chain does not close on the right support: miss {miss:.3g} L, "
                                f"H = {sol.x[0] * scale:.4g} N ({sol.message})")
    return march(weights, link_length, ea, sol.x[0] * scale, sol.x[1] * scale)


def link_length_for_tension(weight_per_length: float, ea: float, span: float, segments: int,
                            tension: float) -> float:
    """Unstretched l_0 for which the chain under nodal weights (weight per length) l_0 on its
    N-1 free nodes hangs with horizontal tension H (docs/model.md §13: the bare chain and H_0).

    Parameters
    ----------
    weight_per_length : float
        mu g [N/m] per unstretched length.
    ea, span : float
        EA [N], L [m].
    segments : int
        N.
    tension : float
        Required H [N].

    Returns
    -------
    float
        l_0 [m].

    Raises
    ------
    ChainStaticsError
        If no such length is found.
    """
    free = segments - 1
    # Parabola's arc length as the start: L (1 + (8/3)(f/L)^2) / N.
    sag = weight_per_length * span**2 / (8.0 * tension)
    start = span * (1.0 + 8.0 / 3.0 * (sag / span) ** 2) / segments

    def closure(p):
        l0 = p[0] * start
        shape = march(np.full(free, weight_per_length * l0), l0, ea, tension, p[1] * tension)
        return np.array([shape.y[-1] - span, shape.z[-1]]) / span

    v_start = 0.5 * weight_per_length * start * free / tension
    sol = root(closure, [1.0, v_start], method="hybr", options={"xtol": 1e-14})
    miss = np.max(np.abs(closure(sol.x))) if np.all(np.isfinite(sol.x)) else np.nan
    if not (miss <= CLOSURE_TOLERANCE and sol.x[0] > 0):
        raise ChainStaticsError(f"no link length gives H = {tension:.6g} N: miss {miss:.3g} L "
                                f"({sol.message})")
    return float(sol.x[0] * start)
