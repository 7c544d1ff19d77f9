"""Build the span formulation (docs/model.md §13) as an Exudyn multibody chain: a tutorial in code.

The span formulation keeps the 200 m span: every subconductor is a chain of N straight links
between N-1 free 3-D point masses and two fixed supports, and the spacers tie the chains
together at their stations.  In Exudyn that is, in the order an Exudyn model script is
written:

1. **ground** (:func:`_add_ground`): an ``ObjectGround``; the supports are points on it.
2. **nodes and mass points, chain by chain** (:func:`_add_mass_points`): ``NodePoint`` +
   ``ObjectMassPoint`` via ``mbs.CreateMassPoint``, 3 coordinates per node and no
   constraints, so the Exudyn system has the same 3n(N-1) DOF as the reference ODE.  Each
   node carries its weight after shedding as a ``LoadForceVector`` (``mbs.CreateForce``).
3. **one spring-damper per link** (:func:`_add_links`): ``ObjectConnectorSpringDamper`` with
   Exudyn's built-in linear law f = (EA/l_0)(L - l_0) + c_ax dL/dt, no user function, for
   ``span.link_law = "linear"``; for the default ``"tension-only"`` (docs/model.md §16) one
   shared user function :func:`link_force` that gives no force while the link is shorter than
   l_0.  A link to a support joins the ground (at the support's position) to the node; its
   ``Force`` output is then the force the chain exerts on that support.
4. **one node dashpot per node** (:func:`_add_node_dampers`): an
   ``ObjectConnectorCartesianSpringDamper`` from the ground (marker at the node's reference
   position) to the node, zero stiffness, whose user function returns the viscous force
   c_1' v (x, y and z) plus the drag c_2' v|v| (x and z only).
5. **suspension strings of a line section** (:func:`_add_strings`, docs/model.md §16): a
   tension-only spring-damper from each tower point to its junction node.
6. **spacer members at each station** (:func:`_add_spacer_members`): one
   ``ObjectConnectorSpringDamper`` per member between the station's nodes, with the lumped
   model's own user function (:func:`multibody.build.spacer_member_force`, docs/model.md §5) and
   an explicit rest length.
7. **sensors** (:func:`_add_sensors`): node displacements and velocities, every member's and
   every link's ``ForceLocal`` and the support links' ``Force``, stored in memory.
8. ``mbs.Assemble()``.

Coordinates.  The project's span frame is (x, y, z): x across the bundle, y along the span,
z DOWN.  Exudyn's frame here is (X, Y, Z) = (x, -z, y): the cross-section is Exudyn's XY
plane, Y up (gravity points to -Y), the span runs along Z.  That is where Exudyn's 2-D rigid
bodies live, so the spacer-damper frame of docs/model.md §15 (:mod:`multibody.span_frame`)
joins the chains' 3-D nodes with ``ObjectJointRevolute2D``, which ties a node's X and Y and
leaves its Z (along the span) free.  :func:`to_exudyn` / :func:`from_exudyn` are the only
places where the axes turn.

Reference configuration.  Every node's reference position is its ICED static position
(``SpanSystem.static_positions``) and its initial displacement is zero, so Exudyn's
displacement of a node is exactly the project's q (the displacement from the iced statics).
Every link gets the one unstretched length l_0 and every member its rest length explicitly:
left to Exudyn they would be measured between the reference positions.  Without shedding the
chain starts in equilibrium; at t = 0 the shedding chain's nodes carry their bare weights
(the ``mass``/``weight`` of the system are the ones after shedding).

User functions.  The spacer law is the lumped model's (one source for the symbolic and the
Python mode, :data:`multibody.build.SYMBOLIC_MATH` / :data:`multibody.build.PLAIN_MATH`);
the node-damping law :func:`node_damping_force` is written the same way.  One symbolic user
function is recorded per distinct set of constants and shared by every connector that has
them (one for all members, one per chain's damping constants), which keeps the build cheap at
hundreds of connectors.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import exudyn as exu
from exudyn.advancedUtilities import CreateSymbolicUserFunction
from exudyn.itemInterface import SensorNode, SensorObject

from multibody.build import user_function_math
from multibody.laws import SYMBOLIC_MATH, SpacerLaw, spacer_law, spacer_member_force



# --------------------------------------------------------------------------------------------
# Coordinates: the one place where z (down) becomes Exudyn Z (up).
# --------------------------------------------------------------------------------------------

def to_exudyn(xyz: np.ndarray) -> np.ndarray:
    """Project span-frame vectors ``(..., 3)`` = (x, y, z), z down -> Exudyn (X, Y, Z) =
    (x, -z, y), Y up."""
    v = np.asarray(xyz, dtype=float)
    return np.stack([v[..., 0], -v[..., 2], v[..., 1]], axis=-1)


def from_exudyn(xyz: np.ndarray) -> np.ndarray:
    """Exudyn vectors ``(..., 3)`` (X, Y up, Z along the span) -> project span frame (x, y, z),
    z down."""
    v = np.asarray(xyz, dtype=float)
    return np.stack([v[..., 0], v[..., 2], -v[..., 1]], axis=-1)


# --------------------------------------------------------------------------------------------
# The node-damping law, written once for both user-function modes.
# --------------------------------------------------------------------------------------------

def node_damping_force(m, dashpot: float, drag: float, velocity):
    """Force of one node's damping connector, Exudyn frame, as Exudyn expects it [N].

    Exudyn applies the returned vector f as -f on the node (marker 1), so f is the damping
    force with its sign flipped: f = c_1' v in X, Y and Z plus c_2' v|v| in X and Y (the
    project's x and z; docs/model.md §13 "lumped-equivalent"/"modal" damping).

    Parameters
    ----------
    m : namespace
        :data:`multibody.build.PLAIN_MATH` or :data:`multibody.build.SYMBOLIC_MATH`.
    dashpot : float
        c_1' [N s/m].
    drag : float
        c_2' [kg/m].
    velocity : sequence of 3
        Node velocity [m/s] (the ground marker does not move), Exudyn frame.
    """
    vx, vy, vz = velocity[0], velocity[1], velocity[2]
    return [dashpot * vx + drag * vx * m.abs(vx),
            dashpot * vy + drag * vy * m.abs(vy),
            dashpot * vz]


def link_force(m, stiffness: float, damping: float, delta_l, delta_l_t):
    """Axial force of one tension-only link [N] (docs/model.md §16): the §13 law
    k (L - l_0) + c_ax dL/dt while the link is longer than l_0, nothing while it is not.

    Parameters
    ----------
    m : namespace
        :data:`multibody.laws.PLAIN_MATH` or :data:`multibody.laws.SYMBOLIC_MATH`.
    stiffness, damping : float
        EA/l_0 [N/m] and c_ax [N s/m].
    delta_l, delta_l_t : float or symbolic
        L - l_0 [m] and dL/dt [m/s], as Exudyn passes them.
    """
    return m.IfThenElse(delta_l > 0.0, stiffness * delta_l + damping * delta_l_t, m.Real(0.0))


def _link_user_function(m, stiffness: float, damping: float):
    # Exudyn 1.13 passes exactly these 8 positional arguments (the count is enforced).
    def spring_force(mbs, t, item_number, delta_l, delta_l_t, k, c, force):
        return link_force(m, stiffness, damping, delta_l, delta_l_t)
    return spring_force


def _spacer_user_function(m, law: SpacerLaw):
    # Exudyn 1.13 passes exactly these 8 positional arguments (the count is enforced).
    def spring_force(mbs, t, item_number, delta_l, delta_l_t, stiffness, damping, force):
        return spacer_member_force(m, law, delta_l, delta_l_t)
    return spring_force


def _node_damping_user_function(m, dashpot: float, drag: float):
    def spring_force(mbs, t, item_number, displacement, velocity, stiffness, damping, offset):
        return node_damping_force(m, dashpot, drag, velocity)
    return spring_force


class _UserFunctions:
    """Hands each connector its user function; symbolic ones are recorded once per key."""

    def __init__(self, mbs, m):
        self.mbs, self.m = mbs, m
        self.recorded: dict[Any, Any] = {}   # also keeps the expression trees alive

    def attach(self, item, key, type_name: str, make) -> Any:
        if key not in self.recorded:
            function = make(self.m)
            if self.m is SYMBOLIC_MATH:
                function = CreateSymbolicUserFunction(self.mbs, function,
                                                      "springForceUserFunction",
                                                      itemTypeName=type_name)
            self.recorded[key] = function
        self.mbs.SetObjectParameter(item, "springForceUserFunction", self.recorded[key])
        return self.recorded[key]


# --------------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SpanModel:
    """An assembled Exudyn system of one span scene.

    Attributes
    ----------
    system : SpanSystem
        What it was built from (:func:`reference.span_system.build_span`).
    uf : str
        User-function mode, "symbolic" or "python".
    container : exudyn.SystemContainer
        Owns ``mbs``; keep it alive as long as ``mbs`` is used.
    mbs : exudyn.MainSystem
    ground : ObjectIndex
    nodes, bodies : numpy.ndarray of object, shape (n, N-1)
        NodePoint / ObjectMassPoint per free node.
    ode2_index : numpy.ndarray of int, shape (n, N-1)
        Position of each node's first coordinate in Exudyn's ODE2 vector.
    links : numpy.ndarray of object, shape (n, N)
        Link connector j of chain i joins static node j to node j+1 (0 and N are supports).
    node_dampers : numpy.ndarray of object, shape (n, N-1)
    members : numpy.ndarray of object, shape (n_stations, m)
        Station-major, member order of ``system.members``.
    loads : numpy.ndarray of object, shape (n, N-1)
        The weight load of every node (changed at a release, docs/model.md §16).
    displacement_sensors, velocity_sensors : numpy.ndarray of object, shape (n, N-1)
    member_sensors : numpy.ndarray of object, shape (n_stations, m)
        ForceLocal of every member.
    link_sensors : numpy.ndarray of object, shape (n, N)
        ForceLocal of every link.
    support_sensors : numpy.ndarray of object, shape (n, 2 + S-1)
        Force (3 components, Exudyn frame) of the left and right support links, then of the
        strings of a line section (docs/model.md §16).
    user_functions : dict
        Every recorded user function, keyed by its constants (keeps symbolic ones alive).
    """

    system: Any
    uf: str
    container: Any
    mbs: Any
    ground: Any
    nodes: np.ndarray
    bodies: np.ndarray
    ode2_index: np.ndarray
    links: np.ndarray
    node_dampers: np.ndarray
    members: np.ndarray
    loads: np.ndarray
    displacement_sensors: np.ndarray
    velocity_sensors: np.ndarray
    member_sensors: np.ndarray
    link_sensors: np.ndarray
    support_sensors: np.ndarray
    user_functions: dict = field(default_factory=dict, repr=False)
    functions: Any = field(default=None, repr=False)
    values: Any = field(default=None, repr=False)
    spacer_items: Any = field(default=None, repr=False)
    """What ``build_span``'s ``spacers`` added (None for the bars)."""

    def set_node_values(self, mass: np.ndarray, weight: np.ndarray, dashpot: np.ndarray,
                        drag: np.ndarray) -> None:
        """Give every node whose values differ these mass [kg], weight [N] and damping
        constants c_1' [N s/m], c_2' [kg/m], shape (n, N-1) each (docs/model.md §16: a release).

        Call between two ``SolveDynamic`` calls only (EXUDYN.md §10: inside a step the mass
        change is ignored while ``reuseConstantMassMatrix`` is on).
        """
        mbs, old = self.mbs, self.values
        for index in zip(*np.nonzero((mass != old[0]) | (weight != old[1]))):
            mbs.SetObjectParameter(self.bodies[index], "mass", float(mass[index]))
            mbs.SetLoadParameter(self.loads[index], "loadVector",
                                 [0.0, -float(weight[index]), 0.0])
        for index in zip(*np.nonzero((dashpot != old[2]) | (drag != old[3]))):
            _attach_node_damping(self.functions, self.node_dampers[index],
                                 float(dashpot[index]), float(drag[index]))
        object.__setattr__(self, "values", (mass, weight, dashpot, drag))

    @property
    def n_ode2(self) -> int:
        """Number of ODE2 coordinates of the assembled system (3n(N-1))."""
        return int(self.mbs.systemData.ODE2Size())

    def _coordinate_slots(self) -> np.ndarray:
        # Exudyn ODE2 position of every project coordinate, in the order of q.
        return (self.ode2_index[..., None] + np.arange(3)).reshape(-1)

    def set_initial_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Write project displacements/velocities (order of q) into Exudyn's initial state.

        Call after ``Assemble`` (Assemble re-reads the nodes' initial values).
        """
        sd = self.mbs.systemData
        slots = self._coordinate_slots()
        coords, vel = np.zeros(self.n_ode2), np.zeros(self.n_ode2)
        coords[slots] = to_exudyn(np.reshape(q, (-1, 3))).reshape(-1)
        vel[slots] = to_exudyn(np.reshape(v, (-1, 3))).reshape(-1)
        sd.SetODE2Coordinates(coords, configuration=exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(vel, configuration=exu.ConfigurationType.Initial)

    def current_coordinates(self) -> np.ndarray:
        """Current Exudyn state as project displacements q, shape (3n(N-1),) [m]."""
        ode2 = np.asarray(self.mbs.systemData.GetODE2Coordinates())
        return from_exudyn(ode2[self._coordinate_slots()].reshape(-1, 3)).reshape(-1)


def _add_ground(mbs):
    # The fixed frame: the supports, and the anchor points of the node dampers.
    return mbs.CreateGround()


def _add_mass_points(mbs, system):
    # NodePoint + ObjectMassPoint: 3 coordinates per node.  Reference position = the iced
    # static position, initial displacement 0: Exudyn's node displacement IS the project's q.
    # The weight after shedding is a force on the body (LoadForceVector), -Y = down.
    n, free = system.n, system.segments - 1
    reference = to_exudyn(system.static_positions[:, 1:-1, :])
    nodes = np.empty((n, free), dtype=object)
    bodies = np.empty((n, free), dtype=object)
    loads = np.empty((n, free), dtype=object)
    for i in range(n):
        for k in range(free):
            made = mbs.CreateMassPoint(referencePosition=[float(c) for c in reference[i, k]],
                                       mass=float(system.mass[i, k]), returnDict=True,
                                       show=False)
            nodes[i, k], bodies[i, k] = made["nodeNumber"], made["bodyNumber"]
            loads[i, k] = mbs.CreateForce(itemNumber=bodies[i, k],
                                          loadVector=[0.0, -float(system.weight[i, k]), 0.0],
                                          show=False)
    return nodes, bodies, loads


def _add_links(mbs, system, ground, nodes, functions: _UserFunctions):
    # The built-in law of ObjectConnectorSpringDamper is exactly docs/model.md §13's link:
    # f = k (L - l_0) + c_ax dL/dt along the link, tension positive (ForceLocal).
    # Support links: marker 0 on the ground at the support, marker 1 on the node, so that
    # the connector's Force output f (p_node - p_support)/L is the pull on the support.
    n, segments = system.n, system.segments
    supports = to_exudyn(system.static_positions[:, [0, -1], :])
    links = np.empty((n, segments), dtype=object)
    common = dict(referenceLength=float(system.link_length),
                  stiffness=float(system.link_stiffness),
                  damping=float(system.link_damping), show=False)
    for i in range(n):
        for j in range(segments):
            if j == 0 or j == segments - 1:
                side = 0 if j == 0 else 1
                node = nodes[i, 0] if j == 0 else nodes[i, -1]
                links[i, j] = mbs.CreateSpringDamper(
                    itemNumbers=[ground, node],
                    localPosition0=[float(c) for c in supports[i, side]], **common)
            else:
                links[i, j] = mbs.CreateSpringDamper(itemNumbers=[nodes[i, j - 1], nodes[i, j]],
                                                     **common)
            if system.tension_only:
                k, c = common["stiffness"], common["damping"]
                functions.attach(links[i, j], ("link", k, c), "ObjectConnectorSpringDamper",
                                 lambda m, k=k, c=c: _link_user_function(m, k, c))
    return links


def _add_strings(mbs, system, ground, nodes, functions: _UserFunctions):
    # docs/model.md §16: a junction of a line section hangs from its tower point on a
    # tension-only string (the link's user function with no dashpot).  Marker 0 on the ground
    # at the tower point, marker 1 on the junction: its Force output is the pull on the tower.
    anchors = to_exudyn(system.string_anchor)
    strings = np.empty((system.n, len(system.string_nodes)), dtype=object)
    k = float(system.string_stiffness)
    for (i, j), _ in np.ndenumerate(strings):
        strings[i, j] = mbs.CreateSpringDamper(
            itemNumbers=[ground, nodes[i, system.string_nodes[j] - 1]],
            localPosition0=[float(c) for c in anchors[i, j]],
            referenceLength=float(system.string_length), stiffness=k, damping=0.0, show=False)
        functions.attach(strings[i, j], ("link", k, 0.0), "ObjectConnectorSpringDamper",
                         lambda m: _link_user_function(m, k, 0.0))
    return strings


def _add_node_dampers(mbs, system, ground, nodes, functions: _UserFunctions):
    # Zero stiffness; marker 0 on the ground at the node's reference position.  The built-in
    # damping vector holds c_1' (what Exudyn would use without a user function); the user
    # function replaces that law by c_1' v + drag.
    reference = to_exudyn(system.static_positions[:, 1:-1, :])
    dampers = np.empty(nodes.shape, dtype=object)
    for (i, k), node in np.ndenumerate(nodes):
        c1, c2 = float(system.dashpot[i, k]), float(system.drag[i, k])
        dampers[i, k] = mbs.CreateCartesianSpringDamper(
            itemNumbers=[ground, node], localPosition0=[float(c) for c in reference[i, k]],
            stiffness=[0.0, 0.0, 0.0], damping=[c1, c1, c1], show=False)
        _attach_node_damping(functions, dampers[i, k], c1, c2)
    return dampers


def _attach_node_damping(functions: _UserFunctions, damper, c1: float, c2: float) -> None:
    # One recorded user function per (c_1', c_2'); a release swaps a node's damper onto the
    # bare constants' function between two SolveDynamic calls (no Assemble needed).
    functions.attach(damper, ("node damping", c1, c2), "ObjectConnectorCartesianSpringDamper",
                     lambda m: _node_damping_user_function(m, c1, c2))


def _add_spacer_members(mbs, system, nodes, functions: _UserFunctions):
    # One spring-damper per member and station, between the nodes the spacer clamps
    # (station s is static node index s, free node s-1).  Rest length explicit: docs/model.md §5's
    # nominal distance, not the distance of the reference positions.
    laws = [spacer_law(system, b) for b in range(len(system.members))]
    members = np.empty((len(system.stations), len(system.members)), dtype=object)
    for a, station in enumerate(system.stations):
        for b, ((i, j), rest) in enumerate(zip(system.members, system.rest_length)):
            law = laws[b]
            members[a, b] = mbs.CreateSpringDamper(
                itemNumbers=[nodes[int(i), station - 1], nodes[int(j), station - 1]],
                referenceLength=float(rest), stiffness=law.stiffness, damping=law.damping,
                show=False)
            functions.attach(members[a, b], ("spacer", law), "ObjectConnectorSpringDamper",
                             lambda m: _spacer_user_function(m, law))
    return members


def _add_sensors(mbs, nodes, members, links, strings):
    # storeInternal=True keeps the samples in memory (no file).  The recording interval is a
    # solver setting (solution.sensors.writePeriod = 0, every step, set by the solve).
    ovt = exu.OutputVariableType

    def each(items, make):
        out = np.empty(items.shape, dtype=object)
        for index, item in np.ndenumerate(items):
            out[index] = mbs.AddSensor(make(item))
        return out

    disp = each(nodes, lambda nd: SensorNode(nodeNumber=nd, storeInternal=True,
                                             outputVariableType=ovt.Displacement))
    vel = each(nodes, lambda nd: SensorNode(nodeNumber=nd, storeInternal=True,
                                            outputVariableType=ovt.Velocity))
    member = each(members, lambda o: SensorObject(objectNumber=o, storeInternal=True,
                                                  outputVariableType=ovt.ForceLocal))
    link = each(links, lambda o: SensorObject(objectNumber=o, storeInternal=True,
                                              outputVariableType=ovt.ForceLocal))
    support = each(np.concatenate([links[:, [0, -1]], strings], axis=1),
                   lambda o: SensorObject(objectNumber=o, storeInternal=True,
                                          outputVariableType=ovt.Force))
    return disp, vel, member, link, support


def build_span(system, *, uf: str = "symbolic", spacers=None) -> SpanModel:
    """Build and assemble the Exudyn chain model of a span system.

    Parameters
    ----------
    system : SpanSystem
        From :func:`reference.span_system.build_span`.
    uf : {"symbolic", "python"}
        User-function mode of the spacer and node-damping laws.
    spacers : callable, optional
        ``spacers(mbs, nodes, ops) -> items``: adds spacers other than the bars (the frame of
        docs/model.md §15, :mod:`multibody.span_frame`) to the chains' ``nodes`` (n, N-1)
        before ``Assemble``; ``ops`` is the user-function namespace.  Its return value is the
        model's ``spacer_items``.

    Returns
    -------
    SpanModel

    Raises
    ------
    BuildError
        On an unknown ``uf``.
    """
    ops = user_function_math(uf)
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    functions = _UserFunctions(mbs, ops)

    ground = _add_ground(mbs)
    nodes, bodies, loads = _add_mass_points(mbs, system)
    links = _add_links(mbs, system, ground, nodes, functions)
    dampers = _add_node_dampers(mbs, system, ground, nodes, functions)
    members = _add_spacer_members(mbs, system, nodes, functions)
    strings = _add_strings(mbs, system, ground, nodes, functions)
    spacer_items = None if spacers is None else spacers(mbs, nodes, ops)
    disp, vel, member_s, link_s, support_s = _add_sensors(mbs, nodes, members, links, strings)
    mbs.Assemble()

    ode2_index = np.vectorize(lambda nd: int(mbs.GetNodeODE2Index(nd)), otypes=[int])(nodes)
    return SpanModel(system=system, uf=uf, container=container, mbs=mbs, ground=ground,
                     nodes=nodes, bodies=bodies, ode2_index=ode2_index, links=links,
                     node_dampers=dampers, members=members, loads=loads,
                     displacement_sensors=disp, velocity_sensors=vel, member_sensors=member_s,
                     link_sensors=link_s, support_sensors=support_s,
                     user_functions=functions.recorded, functions=functions,
                     values=(system.mass, system.weight, system.dashpot, system.drag),
                     spacer_items=spacer_items)
