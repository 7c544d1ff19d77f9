"""The spacer-damper frame of docs/model.md §15: the numbers both engines share.

The paper reduces its spacers (a rigid central frame with one arm per subconductor on an
elastomer hinge that "rotates a few degrees with increasing resistance until blocked") to axial
bars (§5).  :class:`FrameSystem` holds the spacer as it is built instead: a rigid frame, n rigid
arms, one hinge per arm (frame-arm) and one pin per arm (arm-subconductor), with the cables of
§3, §4 and §6 on the subconductor masses exactly as in the bars model.  Like
:class:`reference.lumping.LumpedSystem` it holds numbers only, no equations of motion: the
reference engine writes them in minimal coordinates (:mod:`reference.frame_ode`), the
multibody engine as rigid bodies and joints (:mod:`multibody.frame_build`).

Conventions, written once here (axes and numbering of docs/model.md §1):

* x to the right, z DOWN; rotations (the frame's phi, the arms' beta, the hinges' psi) are
  counter-clockwise seen with z UP, like theta of §8.  In (x, z-down) components the rotation
  matrix of an angle a is ``R(a) = [[cos a, sin a], [-sin a, cos a]]`` (:func:`rotation`).
* Subconductor displacements are reported as in the lumped model: ``q = (x_1..x_n, z_1..z_n)``
  from each cable's own equilibrium without spacer (the shed cable's after the release, Delta f
  higher), so :meth:`FrameSystem.positions` and every §8 metric read a frame run as they read a
  bars run.
* Two cable sets: :attr:`FrameSystem.iced_cables` (all iced: the static state before the
  release) and :attr:`FrameSystem.cables` (after it: the shedding one bare).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from reference.lumping import LumpedSystem, lump
from reference.scene import Scene, SceneError


IMPACT_PHASE_S = 2.5
"""The first swing after the release, resolved finely whatever happens in it [s]: the arms'
first strikes on their stops and their rings (a lightly damped ~1 kHz mode) come in it.  The
reference samples it as finely as the bars' impact window, the multibody engine steps it with
its fine step, and the store keeps it whole.  The arms can strike again later (triple and quad
at 60 mm: bouncing on their stops until 4.9 and 6.1 s); both engines and the store resolve
those by the rule of :mod:`reference.frame_rings`."""


def rotation(angle):
    """R(angle) in (x, z-down) components, counter-clockwise seen with z up; broadcasts.

    Returns
    -------
    numpy.ndarray, shape (..., 2, 2)
    """
    c, s = np.cos(angle), np.sin(angle)
    out = np.empty(np.shape(c) + (2, 2))   # filled in place: np.stack costs 4x more here
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, s, -s, c
    return out


@dataclass(frozen=True)
class CableSet:
    """The cable ties of the n subconductor masses in one state of the scene (§3, §4, §6).

    Attributes
    ----------
    mass : numpy.ndarray, shape (n,)
        Subconductor masses m_i = 1/2 mu~_i L [kg], without a spacer share (§15).
    weight : numpy.ndarray, shape (n,)
        m_i g [N], the preload of a formulation that keeps gravity (as the bars model's).
    transverse_stiffness : numpy.ndarray, shape (n,)
        c_x [N/m].
    transverse_states : tuple of CableState or None
        The statics of each exact transverse law P_x (docs/model.md §4), or None for c_x x.
    cable_poly : numpy.ndarray, shape (n, 3)
        (a1, a2, a3) of P_z(w) [N/m, N/m^2, N/m^3].
    cable_tables : tuple or None
        Tabulated exact laws (:class:`reference.lumping.ExactCableTable`), or None for the fit.
    structural_damping, aero_damping : numpy.ndarray, shape (n,)
        d_1 [N s/m] and d_2 [kg/m].
    z_shift : numpy.ndarray, shape (n,)
        Offset of each cable's own equilibrium from Z_i [m] (-Delta f for a bare cable).
    small_load_stiffness : numpy.ndarray, shape (n,)
        k_z0 [N/m].
    """

    mass: np.ndarray
    weight: np.ndarray
    transverse_stiffness: np.ndarray
    transverse_states: tuple | None
    cable_poly: np.ndarray
    cable_tables: tuple | None
    structural_damping: np.ndarray
    aero_damping: np.ndarray
    z_shift: np.ndarray
    small_load_stiffness: np.ndarray


@dataclass(frozen=True)
class FrameSystem:
    """The lumped bundle with the spacer as a frame with hinged arms (docs/model.md §15).

    Attributes
    ----------
    scene : Scene
    lumped : LumpedSystem
        The bars model of the same scene: cable statics, Delta f, the bars' spacer mass.
    n : int
    nominal_x, nominal_z : numpy.ndarray, shape (n,)
        X_i, Z_i [m] (z down): the clamp ends at rest.
    centre : numpy.ndarray, shape (2,)
        C, the centroid of the X_i [m]: the frame's reference point and centre of mass.
    arm_direction : numpy.ndarray, shape (n, 2)
        e_i0, unit vector of arm i at rest, hinge to clamp.
    hinge_offset : numpy.ndarray, shape (n, 2)
        h_i0 = H_i0 - C, the hinge on the frame at rest [m].
    shed_index : int
    gravity : float
    frame_mass, frame_inertia : float
        m_f [kg] and J_f [kg m^2] about C.
    arm_length, arm_mass, arm_inertia : float
        a [m], m_a [kg] at the arm's midpoint, m_a a^2 / 12 [kg m^2] about it.
    hinge_stiffness, block_angle, stop_stiffness, hinge_damping : float
        K_theta [N m/rad], psi_b [rad], K_stop [N m/rad], c_theta [N m s/rad].
    spacer_mass : float
        m_spacer of §2 [kg] (frame + arms carry it all by default).
    iced_cables, cables : CableSet
        Before and after the release.
    sag_difference : float
        Delta f [m].
    """

    scene: Scene
    lumped: LumpedSystem
    n: int
    nominal_x: np.ndarray
    nominal_z: np.ndarray
    centre: np.ndarray
    arm_direction: np.ndarray
    hinge_offset: np.ndarray
    shed_index: int
    gravity: float
    frame_mass: float
    frame_inertia: float
    arm_length: float
    arm_mass: float
    arm_inertia: float
    hinge_stiffness: float
    block_angle: float
    stop_stiffness: float
    hinge_damping: float
    spacer_mass: float
    iced_cables: CableSet
    cables: CableSet
    sag_difference: float

    @property
    def n_dof(self) -> int:
        """2n: the reported subconductor displacements (x..., z...)."""
        return 2 * self.n

    @property
    def n_minimal(self) -> int:
        """n + 3: the reference engine's minimal coordinates (x_C, z_C, phi, beta_1..beta_n)."""
        return self.n + 3

    @property
    def z_shift(self) -> np.ndarray:
        """Each cable's own equilibrium after the release, from Z_i [m] (as the lumped model)."""
        return self.cables.z_shift

    @property
    def members(self) -> np.ndarray:
        """The bars model's member pairs (for labels that name subconductor pairs)."""
        return self.lumped.members

    def positions(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Physical (x, z) [m] of every subconductor for reported coordinates q (..., 2n)."""
        q = np.asarray(q)
        return (self.nominal_x + q[..., : self.n],
                self.nominal_z + self.z_shift + q[..., self.n:])

    @property
    def rest_frequencies_hz(self) -> dict[str, float]:
        """Natural frequencies at rest that docs/model.md §15 names [Hz].

        ``arm_soft``: sqrt(K_theta / (m_i a^2)) / 2 pi, an arm swinging its subconductor on the
        elastomer alone; ``arm_blocked``: the same with K_theta + K_stop (the stop's ~1 kHz
        impact mode); iced subconductor mass m_i.
        """
        m = float(self.iced_cables.mass[0])
        inertia = m * self.arm_length**2
        return {"arm_soft": math.sqrt(self.hinge_stiffness / inertia) / (2 * math.pi),
                "arm_blocked": math.sqrt((self.hinge_stiffness + self.stop_stiffness)
                                         / inertia) / (2 * math.pi)}


def _cable_set(lumped: LumpedSystem, cable_mass: np.ndarray, take: np.ndarray) -> CableSet:
    # Row i of the set is row take[i] of the lumped system: all iced cables share one state, so
    # the all-iced set takes an iced row for the shedding subconductor.
    return CableSet(
        mass=cable_mass[take], weight=cable_mass[take] * lumped.gravity,
        transverse_stiffness=lumped.transverse_stiffness[take],
        transverse_states=None if lumped.transverse_states is None else tuple(
            lumped.transverse_states[k] for k in take),
        cable_poly=lumped.cable_poly[take],
        cable_tables=None if lumped.cable_tables is None else tuple(
            lumped.cable_tables[k] for k in take),
        structural_damping=lumped.structural_damping[take],
        aero_damping=lumped.aero_damping[take], z_shift=lumped.z_shift[take],
        small_load_stiffness=lumped.small_load_stiffness[take])


def build_frame(scene: Scene) -> FrameSystem:
    """The frame system of a scene with ``spacer.model = "frame"`` (docs/model.md §15).

    Raises
    ------
    SceneError
        If the arms do not fit inside the bundle (the hinge must lie between the centre and the
        clamp), or the scene cannot be lumped.
    """
    if scene.n < 2:
        raise SceneError(f"spacer.model = 'frame': needs a bundle of two or more subconductors "
                         f"(bundle = {scene.bundle!r} has no spacer)")
    lumped = lump(scene)
    n = lumped.n
    a = scene["spacer.arm_length"]
    centre = np.array([lumped.nominal_x.mean(), lumped.nominal_z.mean()])
    clamp = np.stack([lumped.nominal_x, lumped.nominal_z], axis=1)
    radial = clamp - centre
    radius = np.linalg.norm(radial, axis=1)
    if not np.all(a < radius):
        raise SceneError(f"spacer.arm_length = {a:g} m: must be < the distance from the bundle's "
                         f"centre to a subconductor, {radius.min():.4g} m (the hinge lies on the "
                         "frame, inside the bundle)")
    incline = math.radians(scene["spacer.arm_inclination_deg"])
    direction = (rotation(incline) @ (radial / radius[:, None]).T).T
    hinge = clamp - a * direction - centre        # the arm turns about its clamp end
    r_h = float(np.mean(np.linalg.norm(hinge, axis=1)))

    bars_mass = float(scene["spacer.density"] * scene["spacer.area"] * lumped.rest_length.sum())
    derived = {
        "spacer.frame_mass": 0.5 * bars_mass,
        "spacer.arm_mass": 0.5 * bars_mass / n,
        "spacer.block_angle_deg": math.degrees(scene["spacer.critical_elongation"] / a),
        "spacer.stop_stiffness": lumped.spacer_stiffness * a * a,
    }
    value = {k: derived[k] if scene[k] is None else scene[k] for k in derived}
    frame_mass = value["spacer.frame_mass"]
    inertia = scene["spacer.frame_inertia"]
    inertia = frame_mass * r_h * r_h if inertia is None else inertia

    # Subconductor masses without the spacer share the bars model adds (§15: like for like).
    cable_mass = lumped.mass - bars_mass / n
    shed = lumped.shed_index
    iced_row = next(k for k in range(n) if k != shed)
    all_iced = np.array([iced_row if k == shed else k for k in range(n)])
    arm_mass = value["spacer.arm_mass"]
    return FrameSystem(
        scene=scene, lumped=lumped, n=n, nominal_x=lumped.nominal_x,
        nominal_z=lumped.nominal_z, centre=centre, arm_direction=direction,
        hinge_offset=hinge, shed_index=shed, gravity=lumped.gravity,
        frame_mass=float(frame_mass), frame_inertia=float(inertia), arm_length=float(a),
        arm_mass=float(arm_mass), arm_inertia=float(arm_mass * a * a / 12.0),
        hinge_stiffness=float(scene["spacer.hinge_stiffness"]),
        block_angle=math.radians(value["spacer.block_angle_deg"]),
        stop_stiffness=float(value["spacer.stop_stiffness"]),
        hinge_damping=float(scene["spacer.hinge_damping"]), spacer_mass=bars_mass,
        iced_cables=_cable_set(lumped, cable_mass, all_iced),
        cables=_cable_set(lumped, cable_mass, np.arange(n)),
        sag_difference=lumped.sag_difference)
