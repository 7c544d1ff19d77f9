"""The spacer-damper frame (docs/model.md §15) as Exudyn rigid bodies and joints: a tutorial in code.

Where the bars model (:mod:`multibody.build`) is mass points and springs, the frame is what
multibody engines are for: rigid bodies held together by joints, an index-3 DAE whose
constraint forces are unknowns of the solve.  In the order an Exudyn model script is written
(and the order of :func:`build_frame` below):

1. **ground**: an ``ObjectGround``.
2. **the frame**: a ``NodeRigidBody2D`` (x, y, rotation) with an ``ObjectRigidBody2D``, its
   reference point at its centre of mass C, mass m_f and polar inertia J_f, its weight a
   ``LoadMassProportional``.
3. **one arm per subconductor**: the same 2-D rigid body at the arm's midpoint, mass m_a,
   inertia m_a a^2 / 12, weight.
4. **one mass point per subconductor** with its cable tie, exactly as in the bars model
   (:func:`multibody.build.add_cable_ties`; mass m_i = 1/2 mu~ L without a spacer share).
5. **joints**: an ``ObjectJointRevolute2D`` per hinge (frame marker at H_i, arm marker at the
   arm's hinge end) and per clamp (arm marker at the clamp end, the mass point's node marker).
   A joint removes two coordinates and adds two Lagrange multipliers: its ``Force`` output is
   the constraint force, which is what the project reports as the clamp force, never a
   recomputation from Newton's law (the reference engine's route).
6. **the hinge law**: an ``ObjectConnectorCoordinateSpringDamper`` between the frame's and the
   arm's rotation coordinates (``MarkerNodeCoordinate``, coordinate 2), so its displacement is
   psi = beta - phi, with a user function for the elastomer and its stop
   (:func:`multibody.laws.hinge_resisting_torque`).  Exudyn's own
   ``CoordinateSpringDamperExt`` has limit stops, but they switch on a state the solver keeps
   between steps, not on psi itself: its force at psi = 1.1 psi_b read from a given state
   is K_theta psi with no stop (a test shows it), so it is not the §15 law.
7. **sensors**: the subconductors' displacements and velocities, every clamp joint's force,
   every hinge's torque, the frame's and the arms' rotations, at every step.

Only Exudyn's implicit integrators solve the constraints: its explicit ones (RK44, DOPRI5,
...) stop with "explicit integrator detected object ... which contains constraints that cannot
be solved" (:data:`multibody.methods.JOINT_METHODS`).

Coordinates.  Exudyn's y points up; the project's z down: (x, z) is stored as (x, -z).
Rotations need no flip: both count counter-clockwise seen with z up.  Each body's reference
configuration is the spacer at rest (frame and arms unrotated, clamps at X_i); the mass points'
reference positions are their cables' own equilibria (the bare one Delta f higher), as in the
bars model.  The static state before the release and the release itself are set as initial
coordinates (:mod:`multibody.frame_solve`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import exudyn as exu
from exudyn.itemInterface import (LoadMassProportional, MarkerBodyMass, MarkerBodyPosition,
                                  MarkerNodeCoordinate, MarkerNodePosition, NodeRigidBody2D,
                                  ObjectConnectorCoordinateSpringDamper, ObjectJointRevolute2D,
                                  ObjectRigidBody2D, SensorNode, SensorObject,
                                  VObjectConnectorCoordinateSpringDamper,
                                  VObjectJointRevolute2D, VObjectRigidBody2D)

from reference.frame_system import CableSet, FrameSystem

from multibody.build import add_cable_ties, attach_user_function, user_function_math
from multibody.laws import hinge_law, hinge_user_function


def to_exudyn_xy(xz) -> list[float]:
    """A project point (x, z down) [m] as an Exudyn 3-vector (x, y up, 0) [m]."""
    return [float(xz[0]), -float(xz[1]), 0.0]


@dataclass(frozen=True)
class FrameModel:
    """An assembled Exudyn model of a frame system in one cable state.

    Attributes
    ----------
    system : FrameSystem
    cables : CableSet
        The cable ties it was built with (all iced for the statics, or after the release).
    uf : str
    container, mbs
        The Exudyn system (keep the container alive as long as mbs is used).
    frame_node, arm_nodes, conductor_nodes
        Node indices: the frame's and each arm's NodeRigidBody2D, each subconductor's NodePoint2D.
    hinge_joints, clamp_joints, hinge_springs
        Per arm: ObjectJointRevolute2D frame-arm and arm-subconductor, and the
        CoordinateSpringDamper of the hinge law.
    sensors : dict of str to list
        ``"u"``, ``"v"`` (subconductor displacement and velocity), ``"clamp"`` (joint force,
        3 components), ``"hinge"`` (the hinge law's resisting torque f = -M), ``"arm"`` (the
        arms' rotations beta), and ``"frame"`` (one sensor: phi).
    keep_alive : list
        Symbolic user functions (their expression trees must outlive every solve).
    """

    system: FrameSystem
    cables: CableSet
    uf: str
    container: Any
    mbs: Any
    frame_node: Any
    arm_nodes: list
    conductor_nodes: list
    hinge_joints: list
    clamp_joints: list
    hinge_springs: list
    sensors: dict
    keep_alive: list = field(default_factory=list, repr=False)

    @property
    def n_ode2(self) -> int:
        """Number of ODE2 coordinates (3 + 3n rigid-body and 2n mass-point coordinates)."""
        return int(self.mbs.systemData.ODE2Size())


def build_frame(system: FrameSystem, cables: CableSet | None = None, *,
                uf: str = "symbolic", graphics: bool = True) -> FrameModel:
    """Build and assemble the Exudyn model of a frame system.

    Parameters
    ----------
    system : FrameSystem
    cables : CableSet, optional
        The cable ties to build with (default ``system.cables``, after the release).
    uf : {"symbolic", "python"}
    graphics : bool
        Draw the frame (a polygon through the hinges), the arms (bars) and the conductors.

    Raises
    ------
    BuildError
        On an unknown ``uf``.
    """
    ops = user_function_math(uf)
    cables = system.cables if cables is None else cables
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    keep_alive: list = []
    g = [0.0, -float(system.gravity), 0.0]

    ground = mbs.CreateGround()                                              # 1.
    spacer = add_frame(mbs, system, graphics=graphics)                       # 2., 3.
    equilibrium = np.stack([system.nominal_x, -(system.nominal_z + cables.z_shift)], axis=1)
    nodes = []
    for i in range(system.n):                                                # 4.
        made = mbs.CreateMassPoint(
            name=f"conductor{i + 1}",
            referencePosition=[float(equilibrium[i, 0]), float(equilibrium[i, 1]), 0.0],
            mass=float(cables.mass[i]), gravity=g, create2D=True, returnDict=True,
            graphicsDataList=[_conductor_circle(system, i)] if graphics else [], show=graphics)
        nodes.append(made["nodeNumber"])
    add_cable_ties(mbs, cables, ground, nodes, equilibrium, ops, keep_alive)
    spacer = pin_frame(mbs, system, spacer, nodes, ops, keep_alive)          # 5., 6.
    sensors = _add_sensors(mbs, spacer, nodes)                               # 7.
    mbs.Assemble()
    return FrameModel(system=system, cables=cables, uf=uf, container=container, mbs=mbs,
                      frame_node=spacer.frame_node, arm_nodes=spacer.arm_nodes,
                      conductor_nodes=nodes, hinge_joints=spacer.hinge_joints,
                      clamp_joints=spacer.clamp_joints, hinge_springs=spacer.hinge_springs,
                      sensors=sensors, keep_alive=keep_alive)


@dataclass(frozen=True)
class FrameItems:
    """The Exudyn items of one spacer frame (:func:`add_frame`, :func:`pin_frame`).

    Attributes
    ----------
    frame_node, frame_body, arm_nodes, arm_bodies
        NodeRigidBody2D and ObjectRigidBody2D of the frame and of each arm.
    hinge_joints, clamp_joints, hinge_springs
        Per arm: ObjectJointRevolute2D frame-arm and arm-conductor, and the
        CoordinateSpringDamper of the hinge law (empty until :func:`pin_frame`).
    """

    frame_node: Any
    frame_body: Any
    arm_nodes: list
    arm_bodies: list
    hinge_joints: list = field(default_factory=list)
    clamp_joints: list = field(default_factory=list)
    hinge_springs: list = field(default_factory=list)


def add_frame(mbs, system: FrameSystem, *, shift=(0.0, 0.0), graphics: bool = True) -> FrameItems:
    """Add the rigid bodies of one spacer frame (steps 2 and 3 of the module docstring).

    Parameters
    ----------
    system : FrameSystem
        Its geometry and masses.
    shift : pair of float
        (x, z) [m] by which this frame's rest position lies from ``system.centre`` (a span
        station's centre against the lumped one).
    graphics : bool
    """
    g = [0.0, -float(system.gravity), 0.0]
    offset = np.asarray(shift, dtype=float)
    frame_node, frame_body = _rigid_body(mbs, system.centre + offset, system.frame_mass,
                                         system.frame_inertia, g,
                                         _frame_graphics(system) if graphics else [])
    a = system.arm_length
    arm_nodes, arm_bodies = [], []
    for i in range(system.n):
        midpoint = (system.centre + offset + system.hinge_offset[i]
                    + 0.5 * a * system.arm_direction[i])
        node, body = _rigid_body(mbs, midpoint, system.arm_mass, system.arm_inertia, g,
                                 _arm_graphics(system, i) if graphics else [])
        arm_nodes.append(node)
        arm_bodies.append(body)
    return FrameItems(frame_node, frame_body, arm_nodes, arm_bodies)


def pin_frame(mbs, system: FrameSystem, spacer: FrameItems, conductor_nodes, ops,
              keep_alive: list) -> FrameItems:
    """Join a frame's bodies and pin the conductors to its arms (steps 5 and 6).

    Parameters
    ----------
    conductor_nodes : sequence
        The node pinned to each arm's clamp end: a 2-D mass point in the lumped model, a
        chain's 3-D node in the span formulation (``ObjectJointRevolute2D`` ties its X and Y
        and leaves its Z, along the span, free).
    ops, keep_alive
        The user-function namespace (:func:`multibody.build.user_function_math`) and the list
        that keeps symbolic user functions alive.

    Returns
    -------
    FrameItems
        ``spacer`` with its joints and hinge laws.
    """
    a = system.arm_length
    hinge_joints, clamp_joints, springs = [], [], []
    law = hinge_law(system)
    frame_rotation = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=spacer.frame_node,
                                                        coordinate=2))
    for i, (node, body) in enumerate(zip(spacer.arm_nodes, spacer.arm_bodies)):
        half = 0.5 * a * system.arm_direction[i]
        on_frame = mbs.AddMarker(MarkerBodyPosition(
            bodyNumber=spacer.frame_body, localPosition=to_exudyn_xy(system.hinge_offset[i])))
        hinge_end = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=to_exudyn_xy(-half)))
        clamp_end = mbs.AddMarker(MarkerBodyPosition(bodyNumber=body, localPosition=to_exudyn_xy(half)))
        conductor = mbs.AddMarker(MarkerNodePosition(nodeNumber=conductor_nodes[i]))
        hinge_joints.append(mbs.AddObject(ObjectJointRevolute2D(
            name=f"hinge{i + 1}", markerNumbers=[on_frame, hinge_end], visualization=VObjectJointRevolute2D(show=False))))
        clamp_joints.append(mbs.AddObject(ObjectJointRevolute2D(
            name=f"clamp{i + 1}", markerNumbers=[clamp_end, conductor], visualization=VObjectJointRevolute2D(show=False))))
        arm_rotation = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=node, coordinate=2))
        spring = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
            name=f"hinge_law{i + 1}", markerNumbers=[frame_rotation, arm_rotation],
            stiffness=law.stiffness, damping=law.damping,
            visualization=VObjectConnectorCoordinateSpringDamper(show=False)))
        attach_user_function(mbs, spring, hinge_user_function(ops, law), ops, keep_alive)
        springs.append(spring)
    return replace(spacer, hinge_joints=hinge_joints, clamp_joints=clamp_joints,
                   hinge_springs=springs)


def _rigid_body(mbs, position, mass: float, inertia: float, gravity, graphics):
    # NodeRigidBody2D + ObjectRigidBody2D (reference point = centre of mass) + its weight.
    node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=to_exudyn_xy(position)))
    body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=node, mass=float(mass),
                                           inertia=float(inertia),
                                           visualization=VObjectRigidBody2D(show=bool(graphics),
                                                                         graphicsData=graphics)))
    marker = mbs.AddMarker(MarkerBodyMass(bodyNumber=body))
    mbs.AddLoad(LoadMassProportional(markerNumber=marker, loadVector=gravity))
    return node, body


def _add_sensors(mbs, spacer: FrameItems, nodes) -> dict:
    ovt = exu.OutputVariableType

    def node_sensor(node, kind):
        return mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True,
                                        outputVariableType=kind))
    return {"u": [node_sensor(nd, ovt.Displacement) for nd in nodes],
            "v": [node_sensor(nd, ovt.Velocity) for nd in nodes],
            **frame_sensors(mbs, spacer)}


def frame_sensors(mbs, spacer: FrameItems) -> dict:
    """Sensors of one frame, stored in memory at every step: ``"clamp"`` (each clamp joint's
    Force, 3 components), ``"hinge"`` (each hinge law's resisting torque f = -M), ``"arm"``
    (each arm's rotation beta) and ``"frame"`` (one sensor: phi)."""
    ovt = exu.OutputVariableType

    def node_sensor(node, kind):
        return mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True,
                                        outputVariableType=kind))

    def object_sensor(item, kind):
        return mbs.AddSensor(SensorObject(objectNumber=item, storeInternal=True,
                                          outputVariableType=kind))
    return {"clamp": [object_sensor(j, ovt.Force) for j in spacer.clamp_joints],
            "hinge": [object_sensor(s, ovt.Force) for s in spacer.hinge_springs],
            "arm": [node_sensor(nd, ovt.Rotation) for nd in spacer.arm_nodes],
            "frame": [node_sensor(spacer.frame_node, ovt.Rotation)]}


# Graphics, body-local (Exudyn frame): the frame as a closed polygon through its hinges, each arm
# as a thick line, the conductors as circles (the bare one red, as in the bars model).

def _frame_graphics(system: FrameSystem) -> list:
    corners = [to_exudyn_xy(h) for h in system.hinge_offset]
    if len(corners) == 2:                     # a twin's frame is the bar between its hinges
        corners = corners + corners[::-1]
    color = exu.graphics.color
    return [exu.graphics.Lines(corners + corners[:1], color=color.grey)]


def _arm_graphics(system: FrameSystem, i: int) -> list:
    half = 0.5 * system.arm_length * system.arm_direction[i]
    return [exu.graphics.Lines([to_exudyn_xy(-half), to_exudyn_xy(half)], color=exu.graphics.color.darkgrey)]


def _conductor_circle(system: FrameSystem, i: int) -> dict:
    scene = system.scene
    bare = i == system.shed_index
    diameter = scene["conductor.diameter"] + (0.0 if bare else 2.0 * scene["ice.thickness"])
    color = exu.graphics.color
    return exu.graphics.Circle(point=[0.0, 0.0, 0.0], radius=0.5 * float(diameter),
                               color=color.red if bare else color.steelblue)
