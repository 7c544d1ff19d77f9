"""A virtual stiffness-damping test of one spacer hinge, in the manner of IEC 61854.

IEC 61854 characterises a spacer-damper's hinge by driving its arm through a small sinusoidal
rotation with the frame held and reading the torque's amplitude and phase: the in-phase part
gives the stiffness, the quadrature part the damping (the loss factor tan alpha).  Here the same
test runs on the Exudyn model of docs/model.md §15 (:mod:`multibody.frame_build`), built as a
test rig in Exudyn's order:

1. ground, and the frame as an ``ObjectRigidBody2D`` held to it by an ``ObjectJointRevolute2D``
   at its centre and an ``ObjectConnectorCoordinate`` (a coordinate constraint) on its rotation;
2. one arm, an ``ObjectRigidBody2D``, on its hinge (an ``ObjectJointRevolute2D``) with the
   hinge law (the same ``CoordinateSpringDamper`` and user function as the frame model);
3. the drive: an ``ObjectConnectorCoordinate`` from the ground to the arm's rotation whose
   offset user function prescribes psi(t) = Psi sin(omega t);
4. a sensor on the drive's ``Force``: the torque the test machine applies.

With the arm's inertia about its hinge J_h = m_a a^2 / 3 and psi below the stop, the drive
torque is T = J_h psi'' + K_theta psi + c_theta psi' = (K_theta - J_h omega^2) Psi sin(omega t)
+ c_theta omega Psi cos(omega t), so K_theta = (in-phase amplitude)/Psi + J_h omega^2 and
tan alpha = c_theta omega / K_theta = (quadrature amplitude)/(K_theta Psi).  The recovered
values are the constraint's Lagrange multiplier read back, not the law evaluated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import exudyn as exu
from exudyn.itemInterface import (MarkerBodyPosition, MarkerNodeCoordinate, NodePointGround,
                                  NodeRigidBody2D, ObjectConnectorCoordinate,
                                  ObjectConnectorCoordinateSpringDamper, ObjectJointRevolute2D,
                                  ObjectRigidBody2D, SensorObject)

from reference.frame_system import FrameSystem

from multibody.build import attach_user_function
from multibody.frame_build import to_exudyn_xy
from multibody.laws import PLAIN_MATH, SYMBOLIC_MATH, hinge_law, hinge_user_function
from multibody.settings import quiet, silent_settings


SPECTRAL_RADIUS = 0.9
"""GeneralizedAlpha's spectral radius in the test (Exudyn's default; see the solve below)."""


@dataclass(frozen=True)
class HingeTestResult:
    """What the virtual test reads off the drive torque.

    Attributes
    ----------
    stiffness : float
        K_theta recovered [N m/rad] (the arm's inertia taken out).
    loss_factor : float
        tan alpha = c_theta omega / K_theta [-].
    in_phase, quadrature : float
        Amplitudes of the torque with sin(omega t) and cos(omega t) [N m].
    arm_inertia : float
        J_h about the hinge [kg m^2].
    times, torque : numpy.ndarray
        The drive torque's history [s, N m].
    """

    stiffness: float
    loss_factor: float
    in_phase: float
    quadrature: float
    arm_inertia: float
    times: np.ndarray
    torque: np.ndarray


def stiffness_damping_test(system: FrameSystem, *, amplitude: float | None = None,
                           frequency_hz: float = 1.0, periods: int = 4,
                           steps_per_period: int = 400, arm: int = 0,
                           uf: str = "symbolic") -> HingeTestResult:
    """Drive one arm of the frame through psi = Psi sin(omega t), frame held, and read K, tan alpha.

    Parameters
    ----------
    system : FrameSystem
    amplitude : float, optional
        Psi [rad]; default half the block angle (the test stays on the elastomer).
    frequency_hz : float
        omega / 2 pi [Hz].
    periods : int
        Periods driven; the first is left out of the fit.
    steps_per_period : int
        GeneralizedAlpha steps per period.
    arm : int
        Which arm (0-based).
    uf : {"symbolic", "python"}

    Returns
    -------
    HingeTestResult
    """
    psi_amp = 0.5 * system.block_angle if amplitude is None else float(amplitude)
    omega = 2.0 * math.pi * frequency_hz
    ops = SYMBOLIC_MATH if uf == "symbolic" else PLAIN_MATH
    container = exu.SystemContainer()
    mbs = container.AddSystem()
    keep_alive: list = []

    ground = mbs.CreateGround()
    fixed = mbs.AddNode(NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    fixed_coordinate = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=fixed, coordinate=0))
    # 1. The frame, held in place and in rotation.
    frame_node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=to_exudyn_xy(system.centre)))
    frame = mbs.AddObject(ObjectRigidBody2D(nodeNumber=frame_node, mass=system.frame_mass,
                                            inertia=system.frame_inertia))
    at_centre = mbs.AddMarker(MarkerBodyPosition(bodyNumber=ground,
                                                 localPosition=to_exudyn_xy(system.centre)))
    frame_centre = mbs.AddMarker(MarkerBodyPosition(bodyNumber=frame, localPosition=[0.0] * 3))
    mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[at_centre, frame_centre]))
    frame_rotation = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=frame_node, coordinate=2))
    mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[fixed_coordinate, frame_rotation]))
    # 2. One arm on its hinge, with the hinge law.
    a = system.arm_length
    half = 0.5 * a * system.arm_direction[arm]
    midpoint = system.centre + system.hinge_offset[arm] + half
    arm_node = mbs.AddNode(NodeRigidBody2D(referenceCoordinates=to_exudyn_xy(midpoint)))
    arm_body = mbs.AddObject(ObjectRigidBody2D(nodeNumber=arm_node, mass=system.arm_mass,
                                               inertia=system.arm_inertia))
    on_frame = mbs.AddMarker(MarkerBodyPosition(bodyNumber=frame,
                                                localPosition=to_exudyn_xy(system.hinge_offset[arm])))
    hinge_end = mbs.AddMarker(MarkerBodyPosition(bodyNumber=arm_body, localPosition=to_exudyn_xy(-half)))
    mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[on_frame, hinge_end]))
    arm_rotation = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=arm_node, coordinate=2))
    law = hinge_law(system)
    spring = mbs.AddObject(ObjectConnectorCoordinateSpringDamper(
        markerNumbers=[frame_rotation, arm_rotation], stiffness=law.stiffness,
        damping=law.damping))
    attach_user_function(mbs, spring, hinge_user_function(ops, law), ops, keep_alive)

    # 3. The drive: arm rotation = Psi sin(omega t) (a Python offset function: one call a step).
    def prescribed(mbs, t, item, offset):
        return psi_amp * math.sin(omega * t)

    drive = mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[fixed_coordinate, arm_rotation],
                                                    offsetUserFunction=prescribed))
    # 4. The drive torque.
    sensor = mbs.AddSensor(SensorObject(objectNumber=drive, storeInternal=True,
                                        outputVariableType=exu.OutputVariableType.Force))
    mbs.Assemble()

    ss = silent_settings(sensors=True)
    ti = ss.timeIntegration
    ti.solverType = exu.DynamicSolverType.GeneralizedAlpha
    # Exudyn's default spectral radius 0.9 on purpose.  Without numerical damping (1.0, the
    # trapezoidal rule) an index-3 constraint's velocities oscillate from step to step, and the
    # damper reads them: at 1 Hz tan alpha came out 0.175 (400 steps a period) and -1.08 (4000)
    # instead of 0.314; with 0.9 or 0.6, 0.3142 at both, the stiffness exact.
    ti.generalizedAlpha.spectralRadius = SPECTRAL_RADIUS
    ti.endTime = periods / frequency_hz
    ti.numberOfSteps = periods * steps_per_period
    with quiet():
        mbs.SolveDynamic(ss)
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    times, torque = data[:, 0], data[:, 1]
    # Least squares on whole periods after the first: T = A sin + B cos + C.
    use = times >= 1.0 / frequency_hz
    basis = np.column_stack([np.sin(omega * times[use]), np.cos(omega * times[use]),
                             np.ones(use.sum())])
    (in_phase, quadrature, _), *_ = np.linalg.lstsq(basis, torque[use], rcond=None)
    # Exudyn's constraint force is the reaction on the driven coordinate: minus the torque the
    # machine applies; the sign is taken so that a stiffness comes out positive.
    sign = -1.0 if in_phase < 0 else 1.0
    in_phase, quadrature = sign * in_phase, sign * quadrature
    j_hinge = system.arm_inertia + system.arm_mass * (a / 2) ** 2
    stiffness = in_phase / psi_amp + j_hinge * omega**2
    return HingeTestResult(stiffness=float(stiffness),
                           loss_factor=float(quadrature / (stiffness * psi_amp)),
                           in_phase=float(in_phase), quadrature=float(quadrature),
                           arm_inertia=float(j_hinge), times=times, torque=sign * torque)
