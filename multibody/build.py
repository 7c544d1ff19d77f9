"""Build the spacer model as an Exudyn multibody system: a tutorial in code.

The lumped model of docs/model.md is a handful of point masses in the bundle's cross-section plane,
each tied to "the rest of its cable" by a nonlinear spring, and tied to each other by spacer
members.  In Exudyn that is, in the order an Exudyn model script is written (and the order of
:func:`build` below, which comes first in this file):

1. **ground**: an ``ObjectGround``, the fixed frame the cable springs pull towards.
2. **one mass point per subconductor** (:func:`_add_mass_points`): ``NodePoint2D`` +
   ``ObjectMassPoint2D`` via ``mbs.CreateMassPoint(create2D=True)``.  Exactly two coordinates
   per mass and no constraints, so the Exudyn system has the same 2n DOF as the ODE.  Gravity
   comes with it as a ``MarkerBodyMass`` + ``LoadMassProportional``.
3. **one cable spring-damper per subconductor** (:func:`add_cable_ties`): an
   ``ObjectConnectorCartesianSpringDamper`` from the ground to the node.  A Cartesian
   connector gives each direction its own law, which is what the cable needs: the transverse
   spring (linear c_x x, or the exact P_x(x) of docs/model.md §4 by Newton steps), the
   nonlinear vertical law P_z(w) (cubic fit or exact table), and the viscous d_1 v plus
   aerodynamic d_2 v|v| damping in both directions.  A user function replaces the built-in
   linear law.
4. **one spring-damper per spacer member** (:func:`_add_spacer_members`): an
   ``ObjectConnectorSpringDamper`` between two nodes.  It acts along the line between them and
   hands the user function the elongation and its rate, which is exactly the spacer law of
   docs/model.md §5.  Its ``ForceLocal`` output is the axial member force, tension positive: the
   member forces the project reports are these connector outputs, never a recomputation.
5. **sensors** (:func:`_add_sensors`): node displacements and velocities and every member's
   ``ForceLocal``, stored in memory (no files) at every time step, each named after what it
   measures (``u1``, ``v1``, ``F1-2``; 1-based as in docs/model.md).
6. ``mbs.Assemble()``.

Coordinates.  Exudyn's 2-D items live in its x-y plane with y UP; the project's z points DOWN.
So the physical (x, z) is stored as Exudyn (x, y) = (x, -z).  :func:`to_exudyn` and
:func:`from_exudyn` are the only places that flip the sign; everything else uses them.

Reference configuration.  docs/model.md measures every coordinate from the cable's *own*
equilibrium.  So the node's reference position is that equilibrium, (X_i, Z_i + z_shift_i)
(the bare cable's sits Delta f higher, ``z_shift = -Delta f``), and its initial displacement is
the lumped system's ``q0``: the bare one starts at z = +Delta f, that is at its nominal iced
position.  The spacer connectors get their rest length explicitly (``referenceLength``): left
to Exudyn it would be measured between the *reference* positions, where the bare node is
Delta f too high.  With the explicit rest length every member starts at its rest length and
carries no force at t = 0.

Gravity is KEPT, as in the paper: each mass carries the load +m_i g (Exudyn's
``LoadMassProportional``) and the cable user function carries the matching preload m_i g,
so at the cable's own equilibrium (displacement zero) the two cancel.  The reference ODE drops
both terms; the cross-check then shows the cancellation holds to round-off.

User functions come in two modes with one source (:mod:`multibody.laws`).  Each law
(:func:`~multibody.laws.cable_tie_force`, :func:`~multibody.laws.spacer_member_force`) is
written once against a small math namespace ``ops``: with ``uf="symbolic"`` (default) it is
called once with Exudyn symbolic arguments (``esym``); the recorded expression tree is
evaluated in C++ at every call, about three times faster than a Python callback.  With
``uf="python"`` the same function runs as an ordinary Python callback, with
:data:`~multibody.laws.PLAIN_MATH` in place of ``esym``.  Symbolic recording sees no Python
control flow: a Python ``if`` on a symbolic value silently freezes one branch, so every
piecewise law goes through ``ops.IfThenElse`` (whose branches must be symbolic values, hence
``ops.Real``).

Graphics (``graphics=True``, the default) only fill in the visualization data: conductors as
circles of their iced or bare diameter, members as spring-damper lines, so that
``exudyn.interactive.SolutionViewer`` and the renderer show the bundle.  They cost no
measurable solve time: quad 30 mm, 5 s, default DOPRI5, median of 6 interleaved runs 73.2 ms
with and 73.2 ms without.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
import exudyn as exu
from exudyn.advancedUtilities import CreateSymbolicUserFunction
from exudyn.itemInterface import SensorNode, SensorObject

from reference.lumping import LumpedSystem
from reference.result import MethodError

from multibody.laws import (PLAIN_MATH, SYMBOLIC_MATH, cable_law, cable_user_function,
                            spacer_law, spacer_user_function)

UF_MODES = ("symbolic", "python")
"""User-function modes: ``symbolic`` (expression tree evaluated in C++) or ``python``."""


class BuildError(MethodError):
    """A build option is invalid (names the option, the value and the valid choices).

    A :class:`reference.result.MethodError`: a bad option of the multibody method, reported
    as bad input like any other."""


def user_function_math(uf: str):
    """The math namespace the laws' user functions are written with for user-function mode
    ``uf`` (SYMBOLIC_MATH or PLAIN_MATH), or BuildError naming :data:`UF_MODES`."""
    if uf not in UF_MODES:
        raise BuildError(f"uf = {uf!r}: must be one of {', '.join(UF_MODES)}")
    return SYMBOLIC_MATH if uf == "symbolic" else PLAIN_MATH


def build(system: LumpedSystem, *, uf: str = "symbolic", graphics: bool = True) -> Model:
    """Build and assemble the Exudyn model of a lumped system.

    Parameters
    ----------
    system : LumpedSystem
        From :func:`reference.lumping.lump`.
    uf : {"symbolic", "python"}
        User-function mode (see the module docstring).
    graphics : bool
        Give the conductors and members visualization data (circles and lines) for
        ``SolutionViewer`` and the renderer; without it nothing is drawn.

    Returns
    -------
    Model

    Raises
    ------
    BuildError
        On an unknown ``uf``.
    """
    ops = user_function_math(uf)
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    keep_alive: list = []       # symbolic user functions: their trees must outlive every solve

    # Each node's reference position is its own cable's equilibrium (Exudyn frame, y = -z):
    # the mass points sit there and the cable ties anchor there on the ground.
    equilibrium = to_exudyn(system, np.concatenate([system.nominal_x,
                                                    system.nominal_z + system.z_shift]))

    ground = mbs.CreateGround()                         # ObjectGround
    nodes, bodies = _add_mass_points(mbs, system, equilibrium, graphics)
    ties, tie_functions = add_cable_ties(mbs, system, ground, nodes, equilibrium, ops,
                                          keep_alive)
    members, member_functions = _add_spacer_members(mbs, system, nodes, ops, keep_alive,
                                                    graphics)
    disp, vel, force = _add_sensors(mbs, system, nodes, members)
    mbs.Assemble()

    ode2_index = [int(mbs.GetNodeODE2Index(node)) for node in nodes]
    return Model(system=system, uf=uf, container=container, mbs=mbs, ground=ground,
                 nodes=nodes, bodies=bodies, ode2_index=ode2_index, cable_connectors=ties,
                 spacer_connectors=members, displacement_sensors=disp, velocity_sensors=vel,
                 force_sensors=force, cable_functions=tie_functions,
                 spacer_functions=member_functions, keep_alive=keep_alive)


# --------------------------------------------------------------------------------------------
# The steps of build(), in Exudyn's order.
# --------------------------------------------------------------------------------------------

def _add_mass_points(mbs, system: LumpedSystem, equilibrium: np.ndarray, graphics: bool):
    # Reference position = the cable's own equilibrium; initial displacement = q0 (docs/model.md §7).
    start_u = to_exudyn(system, system.q0)
    start_v = to_exudyn(system, system.v0)
    diameters = _conductor_diameters(system)
    nodes, bodies = [], []
    for i in range(system.n):
        # CreateMassPoint(create2D=True) -> NodePoint2D + ObjectMassPoint2D, and because
        # gravity is given, MarkerBodyMass + LoadMassProportional (the +m g of docs/model.md §7).
        made = mbs.CreateMassPoint(
            name=f"conductor{i + 1}",
            referencePosition=[float(equilibrium[i, 0]), float(equilibrium[i, 1]), 0.0],
            initialDisplacement=[float(start_u[i, 0]), float(start_u[i, 1]), 0.0],
            initialVelocity=[float(start_v[i, 0]), float(start_v[i, 1]), 0.0],
            mass=float(system.mass[i]), gravity=[0.0, -float(system.gravity), 0.0],
            graphicsDataList=[_conductor_circle(system, i, diameters[i])] if graphics else [],
            show=graphics, create2D=True, returnDict=True)
        nodes.append(made["nodeNumber"])
        bodies.append(made["bodyNumber"])
    return nodes, bodies


def add_cable_ties(mbs, system: LumpedSystem, ground, nodes, equilibrium: np.ndarray, ops,
                    keep_alive: list):
    # Marker 0 on the ground at the node's reference position, marker 1 on the node: the
    # "displacement" Exudyn hands the user function is then the node's displacement from its
    # cable's equilibrium.  stiffness/damping are not used once the user function replaces the
    # built-in law; they hold its small-displacement linearisation (c_x, the closed-form k_z0,
    # d_1) so that the connector, printed or run without the user function, still means the
    # cable.
    ties, functions = [], []
    for i, node in enumerate(nodes):
        law = cable_law(system, i)
        # CreateCartesianSpringDamper -> MarkerBodyPosition (on the ground) + MarkerNodePosition
        # (on the node) + ObjectConnectorCartesianSpringDamper.
        tie = mbs.CreateCartesianSpringDamper(
            name=f"cable{i + 1}", itemNumbers=[ground, node],
            localPosition0=[float(equilibrium[i, 0]), float(equilibrium[i, 1]), 0.0],
            stiffness=[law.transverse_stiffness, float(system.small_load_stiffness[i]), 0.0],
            damping=[law.structural_damping, law.structural_damping, 0.0],
            show=False)
        functions.append(attach_user_function(mbs, tie, cable_user_function(ops, law), ops, keep_alive))
        ties.append(tie)
    return ties, functions


def _add_spacer_members(mbs, system: LumpedSystem, nodes, ops, keep_alive: list,
                        graphics: bool):
    # A force along the member, elongation dl = L - referenceLength.  The rest length is given
    # explicitly, because Exudyn would otherwise measure it between the reference positions
    # (the bare node's is Delta f off its nominal place).  One law for all members by default
    # (docs/model.md §5), each member's own under spacer.diagonal_constants: one user function
    # per member either way, which keeps each connector self-contained.
    line_width = 0.5 * float(system.scene["conductor.diameter"])
    members, functions = [], []
    for k, ((i, j), rest) in enumerate(zip(system.members, system.rest_length)):
        law = spacer_law(system, k)
        # CreateSpringDamper -> two MarkerNodePosition + ObjectConnectorSpringDamper.
        member = mbs.CreateSpringDamper(
            name=f"member{i + 1}-{j + 1}", itemNumbers=[nodes[int(i)], nodes[int(j)]],
            referenceLength=float(rest), stiffness=law.stiffness, damping=law.damping,
            show=graphics, drawSize=line_width, color=exu.graphics.color.darkgrey)
        functions.append(attach_user_function(mbs, member, spacer_user_function(ops, law), ops, keep_alive))
        members.append(member)
    return members, functions


def _add_sensors(mbs, system: LumpedSystem, nodes, members):
    # storeInternal=True keeps the samples in memory (no file: fileName stays '').  The
    # recording interval is a solver setting (solution.sensors.writePeriod, set to 0 = every
    # step by the solve): the default 0.01 s would miss the ~100 Hz impact peak.  Node sensors
    # measure Exudyn's frame, (x, y) = (x, -z): u3 is node 3's displacement, v3 its velocity.
    ovt = exu.OutputVariableType
    disp = [mbs.AddSensor(SensorNode(name=f"u{k + 1}", nodeNumber=node, storeInternal=True,
                                     outputVariableType=ovt.Displacement))
            for k, node in enumerate(nodes)]
    vel = [mbs.AddSensor(SensorNode(name=f"v{k + 1}", nodeNumber=node, storeInternal=True,
                                    outputVariableType=ovt.Velocity))
           for k, node in enumerate(nodes)]
    force = [mbs.AddSensor(SensorObject(name=_member_name(i, j), objectNumber=member,
                                        storeInternal=True, outputVariableType=ovt.ForceLocal))
             for (i, j), member in zip(system.members, members)]
    return disp, vel, force


def attach_user_function(mbs, item, function, ops, keep_alive: list):
    # Python mode: hand Exudyn the callback.  Symbolic mode: record the callback once into an
    # expression tree and give the connector that tree; the tree must stay referenced.
    if ops is PLAIN_MATH:
        mbs.SetObjectParameter(item, "springForceUserFunction", function)
        return function
    symbolic = CreateSymbolicUserFunction(mbs, function, "springForceUserFunction", item)
    mbs.SetObjectParameter(item, "springForceUserFunction", symbolic)
    keep_alive.append(symbolic)
    return symbolic


def _conductor_diameters(system: LumpedSystem) -> np.ndarray:
    # Iced conductors D + 2b, the bare (shedding) one D (docs/model.md §2).
    scene = system.scene
    iced = scene["conductor.diameter"] + 2.0 * scene["ice.thickness"]
    diameters = np.full(system.n, iced)
    diameters[system.shed_index] = scene["conductor.diameter"]
    return diameters


def _conductor_circle(system: LumpedSystem, i: int, diameter: float) -> dict:
    # Body-local graphics: a circle about the mass point in Exudyn's x-y plane.
    color = exu.graphics.color
    return exu.graphics.Circle(point=[0.0, 0.0, 0.0], radius=0.5 * float(diameter),
                               color=color.red if i == system.shed_index else color.steelblue)


def _member_name(i: int, j: int) -> str:
    # 0-based pair -> docs/model.md's 1-based "F1-2".
    return f"F{int(i) + 1}-{int(j) + 1}"


# --------------------------------------------------------------------------------------------
# The model handle the solvers work with.
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Model:
    """An assembled Exudyn system of one lumped scene.

    Attributes
    ----------
    system : LumpedSystem
        What it was built from.
    uf : str
        User-function mode, "symbolic" or "python".
    container : exudyn.SystemContainer
        Owns ``mbs``; keep it alive as long as ``mbs`` is used.
    mbs : exudyn.MainSystem
    ground : ObjectIndex
    nodes, bodies : list
        NodePoint2D / ObjectMassPoint2D index per subconductor.
    ode2_index : list of int
        Position of each node's first coordinate in Exudyn's ODE2 vector.
    cable_connectors, spacer_connectors : list of ObjectIndex
        Per subconductor / per member (order of ``system.members``).
    displacement_sensors, velocity_sensors, force_sensors : list of SensorIndex
        Per node (named ``u1``, ``v1``, ...: 3 components, Exudyn frame) / per member
        (``F1-2``, ...: ForceLocal, 1 component).  Lists, as ``mbs.PlotSensor`` wants them.
    cable_functions, spacer_functions : list
        The user function given to each connector: an ``exudyn.symbolic.UserFunction``
        (``.Evaluate(mbs, t, i, ...)`` calls it from Python) or the Python callback.
    keep_alive : list
        The symbolic user functions: their expression trees must outlive every solve.
    """

    system: LumpedSystem
    uf: str
    container: Any
    mbs: Any
    ground: Any
    nodes: list
    bodies: list
    ode2_index: list
    cable_connectors: list
    spacer_connectors: list
    displacement_sensors: list
    velocity_sensors: list
    force_sensors: list
    cable_functions: list
    spacer_functions: list
    keep_alive: list = field(default_factory=list, repr=False)

    @property
    def n_ode2(self) -> int:
        """Number of ODE2 coordinates of the assembled system (2n)."""
        return int(self.mbs.systemData.ODE2Size())

    @property
    def signals(self) -> dict[str, tuple[Any, int, float]]:
        """Project-named signals -> ``(sensor, component, factor)`` of ``mbs.PlotSensor``.

        ``x3``, ``z3`` [m] and ``vx3``, ``vz3`` [m/s] in the project convention (z down: the
        Exudyn y component times -1), ``F1-2`` [N], all 1-based as in docs/model.md.
        """
        out: dict[str, tuple[Any, int, float]] = {}
        for k, (disp, vel) in enumerate(zip(self.displacement_sensors, self.velocity_sensors)):
            out[f"x{k + 1}"] = (disp, 0, 1.0)
            out[f"z{k + 1}"] = (disp, 1, -1.0)
            out[f"vx{k + 1}"] = (vel, 0, 1.0)
            out[f"vz{k + 1}"] = (vel, 1, -1.0)
        for (i, j), sensor in zip(self.system.members, self.force_sensors):
            out[_member_name(i, j)] = (sensor, 0, 1.0)
        return out

    def plot_sensors(self, names: Sequence[str] | None = None, *, file_name: str = "",
                     **plot_options):
        """Plot stored sensor data after a solve with ``mbs.PlotSensor``, legends = names.

        Parameters
        ----------
        names : sequence of str, optional
            Keys of :attr:`signals` (``"z4"``, ``"F3-4"``, ...); default all member forces.
        file_name : str
            If given, the figure is also written there (PlotSensor's ``fileName``).
        **plot_options
            Passed on to ``exudyn.plot.PlotSensor`` (``title``, ``sizeInches``, ...).

        Returns
        -------
        list
            PlotSensor's ``[plt, fig, ax, line]``.

        Raises
        ------
        BuildError
            On a name that is not a signal of this model.
        """
        from exudyn.plot import PlotSensor    # imports matplotlib: only when plotting

        signals = self.signals
        if names is None:
            names = [_member_name(i, j) for i, j in self.system.members]
        names = list(names)
        unknown = [name for name in names if name not in signals]
        if unknown:
            raise BuildError(f"sensor names {unknown}: not signals of this model; valid: "
                             f"{', '.join(signals)}")
        picked = [signals[name] for name in names]
        return PlotSensor(self.mbs, sensorNumbers=[p[0] for p in picked],
                          components=[p[1] for p in picked], factors=[p[2] for p in picked],
                          labels=names, fileName=file_name, **plot_options)

    def set_initial_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """Write project coordinates/velocities into Exudyn's initial configuration.

        Call after ``Assemble`` (Assemble re-reads the nodes' initial values).  Coordinates
        of nodes a user added to the model keep their initial values.
        """
        sd = self.mbs.systemData
        initial = exu.ConfigurationType.Initial
        coords = np.array(sd.GetODE2Coordinates(configuration=initial), dtype=float)
        vel = np.array(sd.GetODE2Coordinates_t(configuration=initial), dtype=float)
        for k, (qk, vk) in enumerate(zip(to_exudyn(self.system, q), to_exudyn(self.system, v))):
            coords[self.ode2_index[k]:self.ode2_index[k] + 2] = qk
            vel[self.ode2_index[k]:self.ode2_index[k] + 2] = vk
        sd.SetODE2Coordinates(coords, configuration=exu.ConfigurationType.Initial)
        sd.SetODE2Coordinates_t(vel, configuration=exu.ConfigurationType.Initial)

    def current_coordinates(self) -> np.ndarray:
        """Current Exudyn state as project coordinates ``(2n,)`` [m]."""
        ode2 = np.asarray(self.mbs.systemData.GetODE2Coordinates())
        xy = np.array([ode2[i:i + 2] for i in self.ode2_index])
        return from_exudyn(self.system, xy)


# --------------------------------------------------------------------------------------------
# Coordinates: the one place where z (down) becomes Exudyn y (up).
# --------------------------------------------------------------------------------------------

def to_exudyn(system: LumpedSystem, q: np.ndarray) -> np.ndarray:
    """Project coordinates -> Exudyn node coordinates.

    Parameters
    ----------
    system : LumpedSystem
    q : numpy.ndarray, shape (..., 2n)
        ``(x_1..x_n, z_1..z_n)``, z down [m] (or velocities [m/s]).

    Returns
    -------
    numpy.ndarray, shape (..., n, 2)
        Per node ``(x, y) = (x, -z)``, y up.
    """
    q = np.asarray(q, dtype=float)
    n = system.n
    return np.stack([q[..., :n], -q[..., n:]], axis=-1)


def from_exudyn(system: LumpedSystem, xy: np.ndarray) -> np.ndarray:
    """Exudyn node coordinates ``(..., n, 2)`` (y up) -> project order ``(..., 2n)``, z down."""
    xy = np.asarray(xy, dtype=float)
    return np.concatenate([xy[..., 0], -xy[..., 1]], axis=-1)
