"""The force laws of the Exudyn model, written once for symbolic and Python user functions.

:mod:`multibody.build` assembles the Exudyn system; this module holds what its connectors
compute.  Each law (:func:`cable_tie_force`, :func:`spacer_member_force`) is written against a
small math namespace ``ops``: with :data:`SYMBOLIC_MATH` (Exudyn's ``exudyn.symbolic``) it is
called once with symbolic arguments and the recorded expression tree is evaluated in C++;
with :data:`PLAIN_MATH` the same function runs as an ordinary Python callback.  Symbolic
recording sees no Python control flow: a Python ``if`` on a symbolic value silently freezes
one branch, so every piecewise law goes through ``ops.IfThenElse`` (whose branches must be
symbolic values, hence ``ops.Real``) or ``ops.piecewise``.

The constants come from the lumped system (:func:`cable_law`, :func:`spacer_law`) as plain
Python floats, so that symbolic recording freezes them as constants.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable, Sequence

import exudyn as exu

from reference.lumping import CableState, ExactCableTable, LumpedSystem

esym = exu.symbolic


# --------------------------------------------------------------------------------------------
# The math namespace: esym for symbolic recording, plain stand-ins for Python callbacks.
# --------------------------------------------------------------------------------------------

def _plain_piecewise(w: float, breaks: Sequence[float], piece: Callable[[int], float]) -> float:
    # Interval j holds breaks[j-1] <= w < breaks[j]: found by bisection, only that piece is evaluated.
    return piece(bisect.bisect_right(breaks, w))


def _symbolic_piecewise(w, breaks: Sequence[float], piece: Callable[[int], Any]):
    # The same selection as a balanced tree of IfThenElse (depth log2 of the piece count).
    # Exudyn evaluates IfThenElse lazily, so one call costs ~log2(k) comparisons plus one piece.
    def tree(lo: int, hi: int):
        if lo == hi:
            return piece(lo)
        mid = (lo + hi + 1) // 2
        return esym.IfThenElse(w < breaks[mid - 1], tree(lo, mid - 1), tree(mid, hi))
    return tree(0, len(breaks))


def _plain_sign(v: float) -> float:
    return float((v > 0.0) - (v < 0.0))


PLAIN_MATH = SimpleNamespace(name="python", IfThenElse=lambda c, a, b: a if c else b, abs=abs,
                             sign=_plain_sign, Real=float, piecewise=_plain_piecewise,
                             pow=math.pow)
"""Plain-Python stand-ins for the ``esym`` functions (eager IfThenElse, builtin abs, libm pow)."""

SYMBOLIC_MATH = SimpleNamespace(name="symbolic", IfThenElse=esym.IfThenElse, abs=esym.abs,
                                sign=esym.sign, Real=esym.Real, piecewise=_symbolic_piecewise,
                                pow=esym.pow)
"""Exudyn's symbolic functions (``exudyn.symbolic``)."""


# --------------------------------------------------------------------------------------------
# The constants of each law.
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class CableLaw:
    """Constants of one cable tie (docs/model.md §3, §4, §6), plain Python floats.

    Attributes
    ----------
    transverse_stiffness : float
        c_x [N/m], the linear transverse law.
    transverse : tuple of float or None
        ``(H [N], g [N], k [N/m^2], L [m])`` of the exact transverse law (docs/model.md §4): its
        cubic in s = H + h is ``s^3 + (g - H - k u^2) s^2 - g H^2 = 0``, g = EA q^2 L^2/(24 H^2),
        k = 2 EA/L^2, and P_x = 4 u s/L (:func:`transverse_cable_load`); None for c_x u.
    poly : tuple of float or None
        (a1, a2, a3) of the cubic fit [N/m, N/m^2, N/m^3]; None when ``table`` is used.
    table : tuple or None
        ``(breaks, pieces)`` of the exact law: inner knots and per-interval
        ``(knot, c0, c1, c2, c3)``; None for the polynomial law.
    weight : float
        m_i g [N], the gravity preload.
    structural_damping : float
        d_1 [N s/m].
    aero_damping : float
        d_2 [kg/m].
    """

    transverse_stiffness: float
    transverse: tuple[float, float, float, float] | None
    poly: tuple[float, float, float] | None
    table: tuple[tuple[float, ...], tuple[tuple[float, ...], ...]] | None
    weight: float
    structural_damping: float
    aero_damping: float


@dataclass(frozen=True)
class SpacerLaw:
    """Constants of the spacer member law (docs/model.md §5), plain Python floats."""

    stiffness: float          # c_s [N/m], linear branch slope
    cubic: float              # c_s3 [N/m^3]
    offset: float             # c_s0 [N] (negative)
    critical_elongation: float  # Delta l_0 [m]
    damping: float            # d_s [N s/m]


def _table_constants(table: ExactCableTable):
    knots = [float(k) for k in table.knots]
    pieces = tuple((knots[j], *(float(c) for c in table.coefficients[j]))
                   for j in range(len(knots) - 1))
    # Inner knots only: below the first / above the last one the end cubics are extended.
    return tuple(knots[1:-1]), pieces


def _transverse_constants(state: CableState) -> tuple[float, float, float, float]:
    # (H, g, k, L) of the exact transverse cubic, from the cable's statics (docs/model.md §4).
    tension, span, ea = float(state.tension), float(state.span), float(state.axial_stiffness)
    q = float(state.weight_per_length)
    g = ea * q * q * span * span / (24.0 * tension * tension)
    return tension, g, 2.0 * ea / (span * span), span


def cable_law(system: LumpedSystem, i: int) -> CableLaw:
    """Constants of cable tie ``i`` (0-based) from the lumped system (or a frame's CableSet)."""
    # Any tabulated law (exact, ...) comes as a table; only the cubic fit has coefficients.
    exact = system.cable_tables is not None
    states = system.transverse_states
    return CableLaw(
        transverse_stiffness=float(system.transverse_stiffness[i]),
        transverse=None if states is None else _transverse_constants(states[i]),
        poly=None if exact else tuple(float(a) for a in system.cable_poly[i]),
        table=_table_constants(system.cable_tables[i]) if exact else None,
        weight=float(system.weight[i]),
        structural_damping=float(system.structural_damping[i]),
        aero_damping=float(system.aero_damping[i]),
    )


def spacer_law(system, k: int) -> SpacerLaw:
    """Constants of member ``k``'s law (docs/model.md §5), of a lumped or a span system.

    docs/model.md builds c_s, c_s3 and c_s0 with l_s for every member; under
    ``spacer.diagonal_constants = "member-length"`` they are built with the member's own rest
    length l_k instead, here from E_s A_s of the scene, so that this engine does not reuse the
    reference's scale factor on its forces.  The damping d_s has no length in it.
    """
    if system.scene["spacer.diagonal_constants"] == "member-length":
        scene, length = system.scene, float(system.rest_length[k])
        e_a = scene["spacer.youngs_modulus"] * scene["spacer.area"]
        dl0 = scene["spacer.critical_elongation"]
        return SpacerLaw(e_a / length, e_a / (3.0 * length * dl0 * dl0),
                         -2.0 * e_a * dl0 / (3.0 * length), dl0, float(system.spacer_damping))
    return SpacerLaw(float(system.spacer_stiffness), float(system.spacer_cubic),
                     float(system.spacer_offset), float(system.critical_elongation),
                     float(system.spacer_damping))


# --------------------------------------------------------------------------------------------
# The force laws, written once.
# --------------------------------------------------------------------------------------------

TRANSVERSE_NEWTON_STEPS = 5
"""Newton steps of the exact transverse law from s = H (:func:`transverse_cable_load`): on the
paper's cables 4 steps leave up to 2e-8 of s at |u| = 5 m (the bare cable), 5 reach round-off
(tests/test_transverse_law.py)."""


def transverse_cable_load(ops, law: CableLaw, u):
    """P_x(u) [N] at transverse displacement u [m] (docs/model.md §4): linear, or exact.

    The exact law by a fixed number of Newton steps, not a root formula, so that it is an
    independent route from the reference engine's companion-matrix root
    (:func:`reference.cable.transverse_load_and_slope`) and records as plain arithmetic in both
    ``ops`` modes.  The steps solve the cubic divided by s^2,
    ``G(s) = s + c2 - c0/s^2 = 0`` (c2 = g - H - k u^2, c0 = g H^2; the same positive root):

    * G is increasing and concave for s > 0, so from s = H, below the root (h >= 0), Newton
      climbs to it monotonically, without the overshoot the cubic itself shows at large u;
    * the step ``s <- (3 c0 s^-2 - c2)/(1 + 2 c0 s^-3)`` uses s only twice (through ``pow``),
      which keeps the symbolic expression tree to 2^steps copies of s (the cubic's own Newton
      step uses it four to five times, 4^5 ~ 1000 copies).

    At u = 0 every step returns s = H up to round-off and P = 0 exactly; P is odd in u.
    """
    if law.transverse is None:           # a Python-level choice made at build time, not on u
        return law.transverse_stiffness * u
    tension, g, k, span = law.transverse
    c2 = g - tension - k * u * u
    c0 = g * tension * tension
    s = tension
    for _ in range(TRANSVERSE_NEWTON_STEPS):
        s = (3.0 * c0 * ops.pow(s, -2.0) - c2) / (1.0 + 2.0 * c0 * ops.pow(s, -3.0))
    return 4.0 * u * s / span


def vertical_cable_load(ops, law: CableLaw, w):
    """P_z(w) [N], down positive, at mid-span displacement w [m], down positive (docs/model.md §3).

    Horner form, so both modes perform the same floating-point operations in the same order.
    """
    if law.poly is not None:           # a Python-level choice made at build time, not on w
        a1, a2, a3 = law.poly
        return w * (a1 + w * (a2 + w * a3))
    breaks, pieces = law.table

    def piece(j):
        knot, c0, c1, c2, c3 = pieces[j]
        u = w - knot
        return c0 + u * (c1 + u * (c2 + u * c3))
    return ops.piecewise(w, breaks, piece)


def cable_tie_force(ops, law: CableLaw, displacement, velocity):
    """Force of the Cartesian cable connector, Exudyn frame, as Exudyn expects it.

    Exudyn applies the returned vector f as **-f on the node** (marker 1), so f is the
    restoring force with the sign flipped.  In the Exudyn frame (y up):

    * x: f_x = P_x(u_x) + d_1 v_x + d_2 v_x|v_x|, P_x = c_x u_x or the exact law
      (:func:`transverse_cable_load`);
    * y: the physical vertical displacement is w = -u_y (down positive), the cable pushes up
      with P_z(w) + m g (docs/model.md §3: F_cz = -P_z(z) - m g, z down), i.e. the node gets
      +(P_z(w) + m g) in y, so f_y = -(P_z(w) + m g) + d_1 v_y + d_2 v_y|v_y|.  The m g
      preload balances the mass-proportional gravity load at the cable's own equilibrium.

    Parameters
    ----------
    ops : types.SimpleNamespace
        The math operations: :data:`PLAIN_MATH` or :data:`SYMBOLIC_MATH`.
    law : CableLaw
    displacement, velocity : sequence of 3
        Node displacement [m] and velocity [m/s] relative to the ground marker (Exudyn frame).

    Returns
    -------
    list of 3
        f [N], Exudyn frame (acts as -f on the node).
    """
    ux, uy = displacement[0], displacement[1]
    vx, vy = velocity[0], velocity[1]
    d1, d2 = law.structural_damping, law.aero_damping
    fx = transverse_cable_load(ops, law, ux) + d1 * vx + d2 * vx * ops.abs(vx)
    fy = -(vertical_cable_load(ops, law, -uy) + law.weight) + d1 * vy + d2 * vy * ops.abs(vy)
    return [fx, fy, ops.Real(0.0)]


def spacer_member_force(ops, law: SpacerLaw, elongation, elongation_rate):
    """Axial member force F_s + F_ds [N], tension positive (docs/model.md §5).

    F_s = c_s3 dl^3 for |dl| < dl_0, else sign(dl) c_s0 + c_s dl (odd, C^1); F_ds = d_s dl_t.
    ``elongation`` dl [m] and ``elongation_rate`` dl_t [m/s]; ``ops`` as in
    :func:`cable_tie_force`.
    """
    dl = elongation
    elastic = ops.IfThenElse(ops.abs(dl) < law.critical_elongation,
                             law.cubic * dl * dl * dl,
                             ops.sign(dl) * law.offset + law.stiffness * dl)
    return elastic + law.damping * elongation_rate


# --------------------------------------------------------------------------------------------
# Exudyn user functions: the laws bound to their constants, with Exudyn's argument lists.
# --------------------------------------------------------------------------------------------

def cable_user_function(ops, law: CableLaw):
    """``springForceUserFunction`` of an ObjectConnectorCartesianSpringDamper for ``law``."""
    # Exudyn 1.13 passes exactly these 8 positional arguments (the count is enforced).
    # The connector's own stiffness/damping/offset are not used: the law replaces them.
    def spring_force(mbs, t, item_number, displacement, velocity, stiffness, damping, offset):
        return cable_tie_force(ops, law, displacement, velocity)
    return spring_force


def spacer_user_function(ops, law: SpacerLaw):
    """``springForceUserFunction`` of an ObjectConnectorSpringDamper for ``law``."""
    def spring_force(mbs, t, item_number, delta_l, delta_l_t, stiffness, damping, force):
        return spacer_member_force(ops, law, delta_l, delta_l_t)
    return spring_force


# --------------------------------------------------------------------------------------------
# The spacer-damper frame's hinge (docs/model.md §15).
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class HingeLaw:
    """Constants of the elastomer hinge with its stop (docs/model.md §15), plain Python floats."""

    stiffness: float          # K_theta [N m/rad]
    block_angle: float        # psi_b [rad]
    stop_stiffness: float     # K_stop [N m/rad]
    damping: float            # c_theta [N m s/rad]


def hinge_law(system) -> HingeLaw:
    """Constants of the hinge law of a :class:`reference.frame_system.FrameSystem`."""
    return HingeLaw(float(system.hinge_stiffness), float(system.block_angle),
                    float(system.stop_stiffness), float(system.hinge_damping))


def hinge_resisting_torque(ops, law: HingeLaw, psi, rate):
    """The hinge's resisting torque f = -M [N m] at rotation psi [rad] and rate [rad/s].

    docs/model.md §15: the torque on the arm is M = -K_theta psi - K_stop sign(psi)
    max(|psi| - psi_b, 0) - c_theta psi'.  A coordinate spring-damper returns f = -M, as its
    built-in law returns k u + d v, and Exudyn applies it against the relative rotation.
    """
    past = ops.IfThenElse(ops.abs(psi) > law.block_angle, ops.abs(psi) - law.block_angle,
                          ops.Real(0.0))
    return law.stiffness * psi + law.stop_stiffness * ops.sign(psi) * past + law.damping * rate


def hinge_user_function(ops, law: HingeLaw):
    """``springForceUserFunction`` of an ObjectConnectorCoordinateSpringDamper on the relative
    rotation psi = beta_arm - phi_frame (marker 0 the frame's rotation, marker 1 the arm's)."""
    def spring_force(mbs, t, item_number, displacement, velocity, stiffness, damping, offset):
        return hinge_resisting_torque(ops, law, displacement, velocity)
    return spring_force
