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
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable, Sequence

import exudyn as exu

from reference.lumping import ExactCableTable, LumpedSystem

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
                             sign=_plain_sign, Real=float, piecewise=_plain_piecewise)
"""Plain-Python stand-ins for the ``esym`` functions (eager IfThenElse, builtin abs)."""

SYMBOLIC_MATH = SimpleNamespace(name="symbolic", IfThenElse=esym.IfThenElse, abs=esym.abs,
                                sign=esym.sign, Real=esym.Real, piecewise=_symbolic_piecewise)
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
        c_x [N/m].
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


def cable_law(system: LumpedSystem, i: int) -> CableLaw:
    """Constants of cable tie ``i`` (0-based) taken from the lumped system."""
    # Any tabulated law (exact, ...) comes as a table; only the cubic fit has coefficients.
    exact = system.cable_tables is not None
    return CableLaw(
        transverse_stiffness=float(system.transverse_stiffness[i]),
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

    * x: f_x = c_x u_x + d_1 v_x + d_2 v_x|v_x|;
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
    fx = law.transverse_stiffness * ux + d1 * vx + d2 * vx * ops.abs(vx)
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
