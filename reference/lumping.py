"""Lumping a scene into the small system both formulations consume (docs/model.md §1-7).

:class:`LumpedSystem` holds numbers only (masses, spring and damping constants,
member list, initial state); it holds no equations of motion.  Each
formulation assembles its own forces from it, so that agreement between them
proves something.

Conventions, written once here:

* subconductors are 0-based in arrays (docs/model.md counts from 1);
* the generalised coordinates are ordered ``q = (x_1..x_n, z_1..z_n)`` as in the
  paper's eq. (14): all transverse, then all vertical;
* z is positive DOWNWARD; x_i, z_i are measured from each cable's own static
  equilibrium, so the physical position of mass i is
  ``(X_i + x_i, Z_i + z_shift_i + z_i)`` with ``z_shift = -Delta f`` for the bare
  cable (its equilibrium is Delta f higher) and 0 for the iced ones.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from reference import cable, catenary
from reference.scene import Scene, SceneError, bare_tension


@dataclass(frozen=True)
class CableState:
    """Statics of one cable type (bare or iced) of the scene.

    Attributes
    ----------
    mass_per_length : float
        mu~ [kg/m], conductor plus ice.
    weight_per_length : float
        q = mu~ g [N/m] (per unstretched length for the catenary).
    tension : float
        Horizontal tension H [N].
    sag : float
        Mid-span sag f [m].
    ice_area : float
        A_ice [m^2].
    span : float
        L [m].
    axial_stiffness : float
        EA [N].
    unstretched_length : float or None
        L_0 [m] of the elastic catenary (docs/model.md §14); None for the parabolic statics of §2.
    """

    mass_per_length: float
    weight_per_length: float
    tension: float
    sag: float
    ice_area: float
    span: float
    axial_stiffness: float
    unstretched_length: float | None = None

    def point_load(self, w):
        """Exact mid-span point-load law of these statics, P_z(w) and dP/dw [N, N/m].

        Parabola (docs/model.md §3) or elastic catenary (docs/model.md §14), both with analytic slopes.
        """
        if self.unstretched_length is None:
            return cable.point_load_and_slope(w, self.weight_per_length, self.span,
                                              self.tension, self.axial_stiffness)
        return catenary.point_load_from_displacement(w, self.weight_per_length, self.span,
                                                     self.unstretched_length,
                                                     self.axial_stiffness)


@dataclass(frozen=True)
class ExactCableTable:
    """Piecewise-cubic table of an exact law P_z(w) of one cable (``cable_law`` "exact", "catenary").

    Cubic Hermite interpolation of exact values and analytic slopes on ``knots``; outside
    the table the end cubic is extended.

    Attributes
    ----------
    knots : numpy.ndarray, shape (k,)
        Displacements w [m], increasing.
    coefficients : numpy.ndarray, shape (k-1, 4)
        Per interval, ``P = c0 + c1 u + c2 u^2 + c3 u^3`` with ``u = w - knots[j]`` [N, N/m, ...].
    """

    knots: np.ndarray
    coefficients: np.ndarray


@dataclass(frozen=True)
class LumpedSystem:
    """The 2n-DOF lumped model of one scene, shared by both formulations.

    All arrays are per subconductor (shape (n,)) unless stated.

    Attributes
    ----------
    scene : Scene
        The inputs it was built from.
    n : int
        Number of subconductors.
    nominal_x, nominal_z : numpy.ndarray
        Nominal positions X_i, Z_i of the all-iced bundle [m] (z down).
    z_shift : numpy.ndarray
        Offset of each cable's own equilibrium from Z_i [m] (-Delta f for the bare one).
    shed_index : int
        0-based index of the bare (shedding) cable.
    mass : numpy.ndarray
        m_i [kg] including the spacer share.
    weight : numpy.ndarray
        m_i g [N], the preload a formulation that keeps gravity puts in the cable spring.
    gravity : float
        g [m/s^2].
    transverse_stiffness : numpy.ndarray
        c_x = 4H/L [N/m]: the linear transverse law, and the small-load slope of the exact one
        (the summaries' damping ratios and frequencies use it for either law).
    transverse_law : str
        ``model.transverse_law``: "linear" (F_cx = -c_x x) or "exact" (F_cx = -P_x(x), §4).
    transverse_states : tuple of CableState or None
        Per subconductor, the statics whose exact P_x(x) acts on it
        (:func:`reference.cable.transverse_load_and_slope`); None for the linear law.  Engines
        branch on this, like on ``cable_tables``.
    cable_poly : numpy.ndarray, shape (n, 3)
        (a1, a2, a3) of P_z(w) = a1 w + a2 w^2 + a3 w^3 [N/m, N/m^2, N/m^3], the least-squares
        cubic of the exact law of the statics in use (parabola, or catenary).
    cable_law : str
        "polynomial", "exact" or "catenary".
    cable_tables : tuple of ExactCableTable or None
        Per subconductor, the tabulated law (None for the cubic fit, the only law given by
        coefficients). Engines branch on this, not on the law's name, so a new tabulated law
        needs no engine change.
    structural_damping : numpy.ndarray
        d_1 [N s/m] (docs/model.md §6, or §14's modal reading per ``model.cable_damping``).
    aero_damping : numpy.ndarray
        d_2 [kg/m] (force -d_2 v|v|).
    members : numpy.ndarray, shape (m, 2), int
        0-based subconductor pairs (i, j) with i < j.
    rest_length : numpy.ndarray, shape (m,)
        l_ij [m].
    member_scale : numpy.ndarray, shape (m,)
        Factor on every member's spring force and tangent [-]: 1 where the constants below
        apply as they are (docs/model.md §5), l_s / l_ij under ``spacer.diagonal_constants =
        "member-length"`` (all three constants are proportional to 1/length, so building them
        with l_ij is this factor on them).
    spacer_stiffness : float
        c_s = E_s A_s / l_s [N/m], slope of the linear branch.
    spacer_cubic : float
        c_s3 [N/m^3].
    spacer_offset : float
        c_s0 [N] (negative).
    critical_elongation : float
        Delta l_0 [m].
    spacer_damping : float
        d_s [N s/m].
    q0, v0 : numpy.ndarray, shape (2n,)
        Initial coordinates [m] and velocities [m/s], order (x..., z...).
    iced, bare : CableState
        Statics of the two cable types.
    sag_difference : float
        Delta f = f_iced - f_bare [m].
    fit_half_range : float
        R used in the cubic fit [m].
    small_load_stiffness : numpy.ndarray
        k_z0 per subconductor [N/m], the small-load slope of the statics in use: the closed
        form of docs/model.md §3 (parabola) or the catenary's analytic slope at w = 0.
    """

    scene: Scene
    n: int
    nominal_x: np.ndarray
    nominal_z: np.ndarray
    z_shift: np.ndarray
    shed_index: int
    mass: np.ndarray
    weight: np.ndarray
    gravity: float
    transverse_stiffness: np.ndarray
    transverse_law: str
    transverse_states: tuple | None
    cable_poly: np.ndarray
    cable_law: str
    cable_tables: tuple | None
    structural_damping: np.ndarray
    aero_damping: np.ndarray
    members: np.ndarray
    rest_length: np.ndarray
    member_scale: np.ndarray
    spacer_stiffness: float
    spacer_cubic: float
    spacer_offset: float
    critical_elongation: float
    spacer_damping: float
    q0: np.ndarray
    v0: np.ndarray
    iced: CableState
    bare: CableState
    sag_difference: float
    fit_half_range: float
    small_load_stiffness: np.ndarray

    @property
    def n_dof(self) -> int:
        """2n."""
        return 2 * self.n

    def positions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical positions (x, z) [m] of every mass for coordinates q, shape (..., 2n)."""
        q = np.asarray(q)
        return (self.nominal_x + q[..., : self.n],
                self.nominal_z + self.z_shift + q[..., self.n:])


def transverse_constants(system) -> tuple[np.ndarray, float, np.ndarray, np.ndarray] | None:
    """(q [N/m], L [m], H [N], EA [N]) of every exact transverse law, or None for the linear one.

    ``system`` is a :class:`LumpedSystem` or a frame's :class:`reference.frame_system.CableSet`
    (both carry ``transverse_states``); the arguments after u of
    :func:`reference.cable.transverse_load_and_slope`.
    """
    states = system.transverse_states
    if states is None:
        return None
    return (np.array([c.weight_per_length for c in states]), float(states[0].span),
            np.array([c.tension for c in states]), np.array([c.axial_stiffness for c in states]))


def nominal_geometry(bundle: str, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Nominal (X, Z) of the subconductors, z down (docs/model.md §1 table) [m]."""
    s = spacing
    table = {
        "single": [(0.0, 0.0)],  # docs/model.md §16: one conductor, no spacer
        "twin": [(0.0, 0.0), (s, 0.0)],
        "triple": [(0.0, 0.0), (-s / 2, math.sqrt(3) * s / 2), (s / 2, math.sqrt(3) * s / 2)],
        "quad": [(0.0, 0.0), (0.0, s), (s, 0.0), (s, s)],
    }[bundle]
    xz = np.array(table)
    return xz[:, 0].copy(), xz[:, 1].copy()


def _cable_states(scene: Scene, thickness: float) -> tuple[CableState, CableState]:
    """(iced, bare) statics: the parabola of docs/model.md §2, or the elastic catenary of §14.

    The catenary keeps ``span.bare_sag`` as the BARE cable's sag (docs/model.md §9), which fixes its
    unstretched length L_0; the iced cable keeps that L_0 (ice adds load only, as in §2) and
    carries its weight per unstretched length.
    """
    d = scene["conductor.diameter"]
    mu = scene["conductor.mass_per_length"]
    g = scene["environment.gravity"]
    span = scene["span.length"]
    ea = scene["conductor.youngs_modulus"] * scene["conductor.area"]
    q0 = mu * g
    ice_area = math.pi * ((d + 2 * thickness) ** 2 - d**2) / 4.0
    mu1 = mu + scene["ice.density"] * ice_area
    q1 = mu1 * g
    h0 = bare_tension(scene)
    if scene["model.cable_law"] == "catenary":
        # A bare state given as a tension enters as the parabola's sag for that tension, so the
        # catenary keeps one definition of its unstretched length (from a bare sag).
        sag0 = scene["span.bare_sag"] or cable.sag(q0, span, h0)
        length = catenary.unstretched_length(q0, span, sag0, ea)

        def state(m, q, area):
            return CableState(m, q, catenary.horizontal_tension(q, span, length, ea),
                              catenary.mid_span_sag(q, span, length, ea), area, span, ea, length)
        return state(mu1, q1, ice_area), state(mu, q0, 0.0)
    # 'composite': the ice, stress-free as it forms on the bare cable, stretches with it from
    # then on, so every later tension change (the state change itself, a point load) meets
    # EA + E_ice A_ice; the bare cable is the conductor alone.
    ea_iced = ea + scene["ice.youngs_modulus"] * ice_area \
        if scene["model.ice_stiffness"] == "composite" else ea
    tension = h0 if thickness == 0.0 else cable.iced_tension(h0, q0, q1, span, ea_iced)
    return (CableState(mu1, q1, tension, cable.sag(q1, span, tension), ice_area, span, ea_iced),
            CableState(mu, q0, h0, cable.sag(q0, span, h0), 0.0, span, ea))


TABLE_KNOTS = 401
"""Knots of the tabulated exact laws on [-2R, 2R] (shown to match the root solve to 1e-6)."""


def _exact_table(state: CableState, half_range: float) -> ExactCableTable:
    """Cubic Hermite table of the state's exact P_z(w) on [-2R, 2R], with analytic slopes."""
    # Imported here: scipy.interpolate costs a fraction of a second to import and only the
    # exact cable law needs it.
    from scipy.interpolate import CubicHermiteSpline

    knots = np.linspace(-2.0 * half_range, 2.0 * half_range, TABLE_KNOTS)
    load, slope = state.point_load(knots)
    spline = CubicHermiteSpline(knots, load, slope)
    # PPoly stores the highest power first, c[k, j] of (w - knots[j])^(3-k).
    return ExactCableTable(knots, np.ascontiguousarray(spline.c[::-1].T))


def cable_damping(scene: Scene, state: CableState, diameter: float) -> tuple[float, float]:
    """(d_1 [N s/m], d_2 [kg/m]) of one cable state for the reading ``model.cable_damping``.

    ``paper`` (docs/model.md §6): d_1 = 2 xi_c sqrt(EA mu + E_ice rho_ice A_ice^2),
    d_2 = 1/2 C_D rho_air D' L.  ``modal`` (docs/model.md §14): the first span mode's dashpots on
    its modal coordinate (mid-span amplitude), d_1 = xi_c pi sqrt(H mu~) = 2 xi_c omega_1
    (mu~ L/2) and d_2 = (4/(3 pi)) 1/2 C_D rho_air D' L (integral of sin^3 over the span,
    4L/(3 pi)); D' = D + 2b is the iced diameter.
    """
    xi_c = scene["conductor.damping_ratio"]
    drag = 0.5 * scene["conductor.drag_coefficient"] * scene["environment.air_density"] \
        * diameter * scene["span.length"]
    if scene["model.cable_damping"] == "modal":
        return xi_c * math.pi * math.sqrt(state.tension * state.mass_per_length), \
            4.0 / (3.0 * math.pi) * drag
    ea = scene["conductor.youngs_modulus"] * scene["conductor.area"]
    mu = scene["conductor.mass_per_length"]
    stiffness = ea * mu + scene["ice.youngs_modulus"] * scene["ice.density"] * state.ice_area**2
    return 2 * xi_c * math.sqrt(stiffness), drag


def lump(scene: Scene) -> LumpedSystem:
    """Build the lumped system of a scene (docs/model.md §2-7).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    LumpedSystem

    Raises
    ------
    SceneError
        If the scene's values, each valid alone, give no usable system: the statics overflow or
        divide by zero (e.g. a gravity of 1e-300), a constant comes out non-finite, or the
        release displacement Delta f is not small against the span (docs/model.md's shallow-cable
        statics then do not hold).
    """
    try:
        with np.errstate(all="raise"):
            system = _lump(scene)
    except (ArithmeticError, FloatingPointError, np.linalg.LinAlgError) as exc:
        raise SceneError(f"scene cannot be lumped: {type(exc).__name__} ({exc}) in the cable "
                         f"statics or spacer constants; check extreme values among {_changed(scene)}") from None
    for name in ("mass", "transverse_stiffness", "cable_poly", "structural_damping",
                 "aero_damping", "small_load_stiffness"):
        if not np.all(np.isfinite(getattr(system, name))):
            raise SceneError(f"scene gives a non-finite {name}; check extreme values among "
                             f"{_changed(scene)}")
    span = scene["span.length"]
    if not system.sag_difference < 0.25 * span:
        raise SceneError(
            f"scene gives a sag difference of {system.sag_difference:.4g} m, not below "
            f"span.length/4 = {0.25 * span:g} m: the shallow-cable statics of docs/model.md do not "
            f"hold; check extreme values among {_changed(scene)}")
    r = scene["model.fit_half_range"]
    if not isinstance(r, str) and r < system.sag_difference:
        raise SceneError(
            f"model.fit_half_range = {r!r}: must be >= the release displacement Delta f = "
            f"{system.sag_difference:.4g} m, or the cubic fit never sees the start state")
    return system


def _changed(scene: Scene) -> str:
    keys = scene.changed_keys()
    return ", ".join(f"{k} = {v!r}" for k, v in keys.items()) or "the preset's values"


def _lump(scene: Scene) -> LumpedSystem:
    n = scene.n
    g = scene["environment.gravity"]
    span = scene["span.length"]
    d = scene["conductor.diameter"]
    b = scene["ice.thickness"]
    shed = scene["ice.shedding_subconductor"] - 1

    iced, bare = _cable_states(scene, b)
    delta_f = iced.sag - bare.sag
    r = scene["model.fit_half_range"]
    # 'delta-f' fits the cubic on exactly the range the shedding cable moves (docs/model.md §14).
    half_range = {"auto": max(1.0, 2.0 * delta_f), "delta-f": delta_f}.get(r, r)

    is_bare = np.arange(n) == shed
    state = [bare if k else iced for k in is_bare]

    # Spacer: every pair joined, rest length = nominal distance.
    ls = scene["spacer.length"]
    nominal_x, nominal_z = nominal_geometry(scene.bundle, ls)
    members = np.array(list(itertools.combinations(range(n), 2)), dtype=int).reshape(-1, 2)
    rest = np.hypot(nominal_x[members[:, 1]] - nominal_x[members[:, 0]],
                    nominal_z[members[:, 1]] - nominal_z[members[:, 0]])
    a_s, e_s, rho_s = scene["spacer.area"], scene["spacer.youngs_modulus"], scene["spacer.density"]
    dl0 = scene["spacer.critical_elongation"]
    spacer_mass = rho_s * a_s * rest.sum()
    modulus = e_s / 3.0 if scene["model.spacer_damping_modulus"] == "secant" else e_s

    frac = scene["model.modal_mass_fraction"]
    mass = np.array([frac * s.mass_per_length * span for s in state]) + spacer_mass / n

    dia = np.where(is_bare, d, d + 2 * b)
    d1, d2 = np.array([cable_damping(scene, s, di) for s, di in zip(state, dia)]).T

    law = scene["model.cable_law"]
    w_fit = cable.fit_points(half_range)
    fits = {id(s): cable.least_squares_cubic(w_fit, s.point_load(w_fit)[0]) for s in (iced, bare)}
    if law == "catenary":  # its analytic slope at w = 0
        k_z0 = {id(s): s.point_load(0.0)[1] for s in (iced, bare)}
    else:  # the parabola's closed form (docs/model.md §3)
        k_z0 = {id(s): cable.small_load_stiffness(s.weight_per_length, span, s.tension,
                                                  s.axial_stiffness) for s in (iced, bare)}
    tables = None
    if law in ("exact", "catenary"):
        made = {id(s): _exact_table(s, half_range) for s in (iced, bare)}
        tables = tuple(made[id(s)] for s in state)

    z_shift = np.where(is_bare, -delta_f, 0.0)
    q0 = np.zeros(2 * n)
    q0[n + shed] = delta_f  # the bare cable starts Delta f below its own equilibrium

    return LumpedSystem(
        scene=scene, n=n, nominal_x=nominal_x, nominal_z=nominal_z, z_shift=z_shift,
        shed_index=int(shed), mass=mass, weight=mass * g, gravity=g,
        transverse_stiffness=np.array([cable.transverse_stiffness(span, s.tension) for s in state]),
        transverse_law=scene["model.transverse_law"],
        transverse_states=tuple(state) if scene["model.transverse_law"] == "exact" else None,
        cable_poly=np.array([fits[id(s)] for s in state]), cable_law=law, cable_tables=tables,
        structural_damping=d1, aero_damping=d2, members=members, rest_length=rest,
        member_scale=ls / rest if scene["spacer.diagonal_constants"] == "member-length"
        else np.ones(len(rest)),
        spacer_stiffness=e_s * a_s / ls, spacer_cubic=e_s * a_s / (3 * ls * dl0**2),
        spacer_offset=-2 * e_s * a_s * dl0 / (3 * ls), critical_elongation=dl0,
        spacer_damping=2 * scene["spacer.damping_ratio"] * a_s * math.sqrt(modulus * rho_s),
        q0=q0, v0=np.zeros(2 * n), iced=iced, bare=bare, sag_difference=delta_f,
        fit_half_range=half_range,
        small_load_stiffness=np.array([k_z0[id(s)] for s in state]),
    )
