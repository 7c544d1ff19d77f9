"""The span formulation's shared input: chains, masses, damping constants, stations (docs/model.md §13).

:class:`SpanSystem` holds numbers only, like :class:`reference.lumping.LumpedSystem`: the
iced statics of every chain, node masses and weights, damping constants, the spacer stations
and the docs/model.md §5 member constants.  It holds no assembled force; each span engine builds
its own forces from it (the contract: ``/work/SPAN_CONTRACT.md``).

Conventions, written once here:

* the span lies along y in [0, L]; x to the right, z DOWN (docs/model.md §1);
* chain i has nodes 0..N, node 0 and node N are its supports at (X_i, 0, Z_i) and (X_i, L, Z_i);
  the N-1 free nodes 1..N-1 are the masses;
* coordinates of both span engines: q = displacement of every free node from its iced static
  position, chain by chain, node by node, (x, y, z) per node: ``q.reshape(n, N-1, 3)``;
* a station is a node index 1..N-1 where a spacer clamps node ``station`` of every chain;
* a line section (docs/model.md §16, :mod:`reference.section`) is one chain through all S spans:
  N above is then S times ``span.segments``, nodes 0 and N are the dead ends, and the junction
  nodes between two spans hang on strings (``string_nodes``, ``string_anchor``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from reference.lumping import LumpedSystem, cable_damping, lump
from reference.scene import Scene, SceneError
from reference import section
from reference.span_statics import ChainStaticsError, hang, link_length_for_tension


@dataclass(frozen=True)
class SpanSystem:
    """The 3n(N-1)-DOF span model of one scene, shared by both span engines.

    Arrays marked (n, N-1) hold one value per free node of every chain.

    Attributes
    ----------
    scene : Scene
    n : int
        Subconductors.
    segments : int
        N links per chain (even); N-1 free nodes per chain.
    span : float
        L [m].
    link_length : float
        Unstretched l_0, the same for every link of every chain [m].
    link_stiffness : float
        EA / l_0 [N/m].
    link_damping : float
        c_ax = 2 zeta_ax sqrt((EA/l_0) mu l_0) [N s/m] (bare mu), on the link's elongation rate.
    nominal_x, nominal_z : numpy.ndarray, shape (n,)
        X_i, Z_i of docs/model.md §1 [m], z down.
    static_positions : numpy.ndarray, shape (n, N+1, 3)
        Iced static (x, y, z) of every node, supports included, z down [m].
    mass_iced : numpy.ndarray, shape (n, N-1)
        Node masses before shedding, spacer share included [kg].
    mass : numpy.ndarray, shape (n, N-1)
        Node masses after shedding (the shedding chain bare) [kg].
    weight : numpy.ndarray, shape (n, N-1)
        Node weights after shedding, mass * g [N], acting in +z.
    dashpot : numpy.ndarray, shape (n, N-1)
        Viscous c_1' per node after shedding [N s/m], on x, y and z.
    drag : numpy.ndarray, shape (n, N-1)
        c_2' per node after shedding [kg/m]: force -c_2' v|v| per component, x and z only.
    stations : tuple of int
        Node indices (1..N-1) that carry a spacer, increasing.
    reporting_station : int
        Index INTO ``stations`` of the spacer nearest mid-span (the first of a tie).
    members : numpy.ndarray, shape (m, 2), int
        0-based subconductor pairs, as :class:`LumpedSystem`.
    rest_length : numpy.ndarray, shape (m,)
        Member rest lengths [m].
    member_scale : numpy.ndarray, shape (m,)
        Factor on each member's spring force and tangent [-], as :class:`LumpedSystem`'s.
    spacer_stiffness, spacer_cubic, spacer_offset, critical_elongation, spacer_damping : float
        c_s [N/m], c_s3 [N/m^3], c_s0 [N], Delta l_0 [m], d_s [N s/m] of docs/model.md §5.
    shed_index : int
        0-based shedding subconductor.
    gravity : float
        g [m/s^2].
    iced_tension : float
        Horizontal tension of the iced chain at rest (all nodal weights, spacers included) [N].
    bare_sag, iced_sag : float
        Mid-span sag of the bare chain under its own weight (tension H_0, no spacer) and of the
        iced chain at rest (``static_positions``, spacers included) [m].
    """

    scene: Scene
    n: int
    segments: int
    span: float
    link_length: float
    link_stiffness: float
    link_damping: float
    nominal_x: np.ndarray
    nominal_z: np.ndarray
    static_positions: np.ndarray
    mass_iced: np.ndarray
    mass: np.ndarray
    weight: np.ndarray
    dashpot: np.ndarray
    drag: np.ndarray
    stations: tuple[int, ...]
    reporting_station: int
    members: np.ndarray
    rest_length: np.ndarray
    member_scale: np.ndarray
    spacer_stiffness: float
    spacer_cubic: float
    spacer_offset: float
    critical_elongation: float
    spacer_damping: float
    shed_index: int
    gravity: float
    iced_tension: float
    bare_sag: float
    iced_sag: float
    tension_only: bool
    release_time: np.ndarray
    dashpot_iced: np.ndarray
    drag_iced: np.ndarray
    dashpot_partial: np.ndarray
    spans: int
    span_segments: int
    shed_span: int
    string_nodes: tuple[int, ...]
    string_anchor: np.ndarray
    string_length: float
    string_stiffness: float

    @property
    def sag_difference(self) -> float:
        """Delta f of the chain, iced_sag - bare_sag [m]."""
        return self.iced_sag - self.bare_sag

    @property
    def station_force_names(self) -> tuple[str, ...]:
        """What each station's force columns are: its members, "i-j" (1-based)."""
        return tuple(f"{i + 1}-{j + 1}" for i, j in self.members)

    @property
    def n_free(self) -> int:
        """Free nodes per chain, N-1."""
        return self.segments - 1

    @property
    def n_dof(self) -> int:
        """3 n (N-1)."""
        return 3 * self.n * self.n_free

    @property
    def free_static_positions(self) -> np.ndarray:
        """Iced static positions of the free nodes, shape (n, N-1, 3) [m]."""
        return self.static_positions[:, 1:-1, :]

    def release_instants(self, t_end: float) -> tuple[float, ...]:
        """The distinct release times t_j in (0, t_end), increasing [s]: where an integrator
        must stop and restart (docs/model.md §16; none for an instant shed)."""
        times = np.unique(self.release_time[np.isfinite(self.release_time)])
        return tuple(float(t) for t in times if 0.0 < t < t_end)

    def node_values_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Mass [kg], weight [N], c_1' [N s/m] and c_2' [kg/m] of every node, shape (n, N-1)
        each, from time t on (a node released at exactly t is already bare).

        At t = 0 of an instant shed (and for t past the last release) these are the arrays
        ``mass``, ``weight``, ``dashpot``, ``drag`` themselves, not copies.
        """
        # inf: a chain that keeps its ice, whose values never change.
        released = self.release_time <= t
        settled = released | ~np.isfinite(self.release_time)
        if np.all(settled):
            return self.mass, self.weight, self.dashpot, self.drag
        whole_chain = np.all(settled, axis=1, keepdims=True)
        mass = np.where(released, self.mass, self.mass_iced)
        dashpot = np.where(released, np.where(whole_chain, self.dashpot, self.dashpot_partial),
                           self.dashpot_iced)
        return mass, mass * self.gravity, dashpot, np.where(released, self.drag, self.drag_iced)

    def at(self, t: float) -> "SpanSystem":
        """This system with the node values of time t (:meth:`node_values_at`): the system an
        integrator runs between two release times."""
        mass, weight, dashpot, drag = self.node_values_at(t)
        if mass is self.mass:
            return self
        return replace(self, mass=mass, weight=weight, dashpot=dashpot, drag=drag)

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Positions of the free nodes for coordinates q (..., 3n(N-1)) -> (..., n, N-1, 3) [m]."""
        q = np.asarray(q)
        return self.free_static_positions + q.reshape(q.shape[:-1] + (self.n, self.n_free, 3))


def build_span(scene: Scene) -> SpanSystem:
    """Build the span system of a scene (docs/model.md §13).

    Parameters
    ----------
    scene : Scene

    Returns
    -------
    SpanSystem

    Raises
    ------
    SceneError
        One line naming the scene's changed keys if the lumped constants (§2-6) or the
        chain statics cannot be computed.
    """
    lumped = lump(scene)  # validates the shared §2-6 constants, raises SceneError itself
    try:
        with np.errstate(all="raise"):
            return _build(scene, lumped)
    except (ChainStaticsError, ArithmeticError, FloatingPointError) as exc:
        changed = ", ".join(f"{k} = {v!r}" for k, v in scene.changed_keys().items())
        reason = " ".join(str(exc).split())  # scipy's messages hold line breaks: keep one line
        raise SceneError(f"span statics failed: {reason}; check extreme values among "
                         f"{changed or 'the preset values'}") from None


def _build(scene: Scene, lumped: LumpedSystem) -> SpanSystem:
    n, g = scene.n, scene["environment.gravity"]
    per_span, span = scene["span.segments"], scene["span.length"]
    spans = scene["section.spans"]
    segments = spans * per_span  # links per chain through the whole section (docs/model.md §16)
    ea = scene["conductor.youngs_modulus"] * scene["conductor.area"]
    mu = scene["conductor.mass_per_length"]
    shed = lumped.shed_index
    # The single conductor (docs/model.md §16) has no spacer: mid-span is its reporting station.
    span_stations = ((per_span // 2,) if n == 1 else
                     tuple(int(round(s * per_span)) for s in scene["spacer.positions"]))
    where = section.layout(spans, per_span, scene["shedding.span"] - 1, span_stations)
    stations = where.stations

    # The bare chain under its own weight fixes l_0: horizontal tension H_0 of §2.
    h0 = lumped.bare.tension
    l0 = link_length_for_tension(mu * g, ea, span, per_span, h0)
    bare_shape = hang(np.full(per_span - 1, mu * g * l0), l0, ea, span, h0)

    # Every node carries mu~ l_0, a clamped node also m_spacer/n (with its weight), a junction
    # the string's mass.
    spacer_share = scene["spacer.density"] * scene["spacer.area"] * lumped.rest_length.sum() / n
    station_mask = np.zeros(segments - 1, dtype=bool)
    station_mask[np.array(stations) - 1] = True
    spacer_mass = np.where(station_mask, spacer_share, 0.0)
    mu_iced = lumped.iced.mass_per_length
    iced_node_mass = mu_iced * l0 + spacer_mass
    string_length = scene["section.insulator_length"]
    string_stiffness = scene["section.insulator_stiffness"]
    if spans > 1:
        iced_node_mass[np.array(where.junctions) - 1] += scene["section.insulator_mass"]
    iced_shape = hang(iced_node_mass[:per_span - 1] * g, l0, ea, span, lumped.iced.tension)

    is_bare = np.arange(n) == shed
    mass_iced = np.tile(iced_node_mass, (n, 1))
    mass = np.where(is_bare[:, None], mu * l0 + spacer_mass, mass_iced)
    if spans > 1:  # only the shedding span sheds; its end junctions lose their half of it
        half_ice = 0.5 * (mu_iced - mu) * l0
        mass[shed] = np.where(where.shed_nodes, mass[shed],
                              mass_iced[shed] - np.where(where.half_shed_nodes, half_ice, 0.0))

    static_positions = np.empty((n, segments + 1, 3))
    static_positions[:, :, 0] = lumped.nominal_x[:, None]
    if spans == 1:
        static_positions[:, :, 1] = iced_shape.y
        static_positions[:, :, 2] = lumped.nominal_z[:, None] + iced_shape.z
    else:
        y, z = section.guess_shape(iced_node_mass * g, l0, ea, span, lumped.iced.tension, where,
                                   string_length, string_stiffness)
        static_positions[:, :, 1] = y
        static_positions[:, :, 2] = lumped.nominal_z[:, None] + z
    anchors = np.zeros((n, spans - 1, 3))
    anchors[:, :, 0] = lumped.nominal_x[:, None]
    anchors[:, :, 1] = span * np.arange(1, spans)
    anchors[:, :, 2] = lumped.nominal_z[:, None]

    # Damping constants per chain after shedding (the shedding chain bare: d_1, d_2, mu, H_0),
    # before it (every chain iced), and of a shed node while its chain still holds ice.
    d_iced = cable_damping(scene, lumped.iced, scene["conductor.diameter"]
                           + 2.0 * scene["ice.thickness"])
    mu_after = np.where(is_bare, lumped.bare.mass_per_length, lumped.iced.mass_per_length)
    h_iced = np.full(n, iced_shape.horizontal_tension)
    dashpot, drag = _node_damping(scene, segments - 1, l0, lumped.structural_damping, lumped.aero_damping,
                                  mu_after, np.where(is_bare, lumped.bare.tension, h_iced))
    dashpot_iced, drag_iced = _node_damping(scene, segments - 1, l0, np.full(n, d_iced[0]),
                                            np.full(n, d_iced[1]),
                                            np.full(n, lumped.iced.mass_per_length), h_iced)
    dashpot_partial, _ = _node_damping(scene, segments - 1, l0, lumped.structural_damping,
                                       lumped.aero_damping, mu_after, h_iced)
    release_time = np.full((n, segments - 1), np.inf)
    shed_y = static_positions[shed, 1:-1, 1] - where.shed_span * span
    release_time[shed] = _release_times(scene, shed_y)
    if spans > 1:
        # [choice] A junction keeps its iced damping constants (half of its ice stays).
        for after, iced in ((dashpot, dashpot_iced), (drag, drag_iced),
                            (dashpot_partial, dashpot_iced)):
            after[shed] = np.where(where.shed_nodes, after[shed], iced[shed])
        release_time[shed] = np.where(where.shed_nodes | where.half_shed_nodes,
                                      release_time[shed], np.inf)
    link_stiffness = ea / l0
    zeta_ax = scene["span.axial_damping_ratio"]
    system = SpanSystem(
        scene=scene, n=n, segments=segments, span=span, link_length=l0,
        link_stiffness=link_stiffness,
        link_damping=2.0 * zeta_ax * math.sqrt(link_stiffness * mu * l0),
        nominal_x=lumped.nominal_x, nominal_z=lumped.nominal_z, static_positions=static_positions,
        mass_iced=mass_iced, mass=mass, weight=mass * g, dashpot=dashpot, drag=drag,
        stations=stations,
        reporting_station=_nearest_mid_span(stations, per_span, where.shed_span),
        members=lumped.members, rest_length=lumped.rest_length, member_scale=lumped.member_scale,
        spacer_stiffness=lumped.spacer_stiffness, spacer_cubic=lumped.spacer_cubic,
        spacer_offset=lumped.spacer_offset, critical_elongation=lumped.critical_elongation,
        spacer_damping=lumped.spacer_damping, shed_index=shed, gravity=g,
        iced_tension=iced_shape.horizontal_tension, bare_sag=bare_shape.mid_span_sag,
        iced_sag=iced_shape.mid_span_sag,
        tension_only=scene["span.link_law"] == "tension-only", release_time=release_time,
        dashpot_iced=dashpot_iced, drag_iced=drag_iced, dashpot_partial=dashpot_partial,
        spans=spans, span_segments=per_span, shed_span=where.shed_span,
        string_nodes=where.junctions, string_anchor=anchors, string_length=string_length,
        string_stiffness=string_stiffness,
    )
    return system if spans == 1 else _section_statics(system)


def _section_statics(system: SpanSystem) -> SpanSystem:
    """The section at rest, all iced (docs/model.md §16): a sparse Newton solve of the whole
    section from :func:`reference.section.guess_shape`, then the shedding span's tension and sag."""
    # span_solve builds on this module: imported here, where the section needs its Newton.
    from reference.span_solve import static_span
    iced = replace(system, mass=system.mass_iced, weight=system.mass_iced * system.gravity,
                   tension_only=False)
    q, _ = static_span(iced, np.zeros(system.n_dof))
    positions = system.static_positions.copy()
    positions[:, 1:-1] += q.reshape(system.n, system.n_free, 3)
    chain = positions[system.shed_index]
    first, per_span = system.shed_span * system.span_segments, system.span_segments
    middle = chain[first + per_span // 2]
    ends = chain[[first, first + per_span]]
    link = np.diff(chain[first + per_span // 2 - 1:first + per_span // 2 + 1], axis=0)[0]
    length = float(np.linalg.norm(link))
    tension = system.link_stiffness * (length - system.link_length) * link[1] / length
    return replace(system, static_positions=positions, iced_tension=float(tension),
                   iced_sag=float(middle[2] - 0.5 * (ends[0, 2] + ends[1, 2])))


def _nearest_mid_span(stations: tuple[int, ...], segments: int, shed_span: int = 0) -> int:
    """Index into ``stations`` of the one nearest the middle of the shedding span (node
    (shed_span + 1/2) N; the first of a tie)."""
    distance = [abs(2 * s - (2 * shed_span + 1) * segments) for s in stations]
    return distance.index(min(distance))


def _release_times(scene: Scene, y: np.ndarray) -> np.ndarray:
    """t_j = |y_j - y_s| / v_s of docs/model.md §16 for nodes at static y [m]; 0 if instant."""
    if scene["shedding.mode"] == "instant":
        return np.zeros_like(y)
    start = scene["shedding.start"] * scene["span.length"]
    # Rounded to 1 ns: nodes mirrored about y_s then share one release (one restart).
    return np.round(np.abs(y - start) / scene["shedding.speed"], 9)


def _node_damping(scene: Scene, free: int, l0: float, d1: np.ndarray, d2: np.ndarray,
                  mu_tilde: np.ndarray, tension: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """c_1' [N s/m] and c_2' [kg/m] per node, both readings of docs/model.md §13.

    Parameters
    ----------
    free : int
        Free nodes per chain.
    d1, d2 : numpy.ndarray, shape (n,)
        d_1 [N s/m] and d_2 [kg/m] of docs/model.md §6 per chain (lumped-equivalent reading).
    mu_tilde, tension : numpy.ndarray, shape (n,)
        mu~ [kg/m] and H [N] per chain (modal reading).
    """
    span = scene["span.length"]
    if scene["model.span_damping"] == "lumped-equivalent":
        # d_1, d_2 of §6 spread so that the first mode decays as the lumped mass does.
        c1 = 2.0 * d1 * l0 / span
        c2 = 0.75 * math.pi * d2 * l0 / span
    else:
        omega_1 = math.pi / span * np.sqrt(tension / mu_tilde)
        c1 = 2.0 * scene["conductor.damping_ratio"] * omega_1 * mu_tilde * l0
        # The real drag of l_0 of conductor: d_2 of §6 is 1/2 C_D rho (D + 2b) L.
        c2 = d2 * l0 / span
    return np.tile(c1[:, None], (1, free)), np.tile(c2[:, None], (1, free))
