"""The spacer-damper frame in minimal coordinates (docs/model.md §15), from independent routes.

Closed forms (one arm's small-oscillation frequency with the frame held, the stiffness past
the stop, the static sag under the spacer's weight), a conservation law (energy with every
damper off, through the stop impacts), the array form against the plain-float one, and the
clamp force against a free-body balance of the whole spacer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from reference.frame_ode import (accelerations, clamp_forces, generalized_forces, hinge_torque,
                                 mass_matrix, mechanical_energy, reported_coordinates, rhs)
from reference.frame_scalar import FrameRhs
from reference.frame_solve import iced_equilibrium, solve_frame, static_frame
from reference.frame_system import build_frame
from reference.scene import SceneError, preset


def frame(bundle="quad", **keys):
    return build_frame(preset(bundle).with_({"spacer.model": "frame", **keys}))


def test_derived_defaults_follow_model_md():
    f = frame()
    bars_mass = 4 * 5.761                     # MODEL.md §10: quad spacer mass per subconductor
    assert f.frame_mass == pytest.approx(bars_mass / 2, rel=1e-3)
    assert f.arm_mass == pytest.approx(bars_mass / 8, rel=1e-3)
    r_h = math.sqrt(2) * 0.25 - 0.12          # corner distance of the 0.5 m square less a
    assert np.linalg.norm(f.hinge_offset, axis=1) == pytest.approx(np.full(4, r_h))
    assert f.frame_inertia == pytest.approx(f.frame_mass * r_h**2)
    assert math.degrees(f.block_angle) == pytest.approx(4.7746, abs=1e-4)    # 0.01 m / 0.12 m
    assert f.stop_stiffness == pytest.approx(5.04e6)                         # c_s a^2
    # Subconductors carry no spacer share: 1/2 mu~ L (bare: 1/2 2.37 200 = 237 kg).
    assert f.cables.mass[3] == pytest.approx(237.0)


def test_an_arm_that_does_not_fit_is_a_scene_error():
    with pytest.raises(SceneError, match="spacer.arm_length = 0.4 m: must be < the distance"):
        frame(**{"spacer.arm_length": 0.4})


def test_a_single_conductor_has_no_frame(capsys):
    from conftest import run_cli
    code, _, err = run_cli(capsys, "simulate", "--bundle", "single", "--set", "spacer.model=frame")
    assert code == 2 and "Traceback" not in err
    assert "spacer.model = 'frame': needs a bundle of two or more subconductors" in err


def test_the_iced_statics_sag_by_the_spacer_weight():
    # MODEL.md §15: quad 30 mm, the cables sag 17.95 mm under the frame and arms; the bare one
    # starts at Delta f + that, 0.880 m.  Independently: each cable carries a quarter of the
    # spacer weight on its cubic law, a1 w + a2 w^2 + a3 w^3 = m_spacer g / 4.
    f = frame()
    q = iced_equilibrium(f)
    iced, _ = reported_coordinates(f, q, np.zeros_like(q), f.iced_cables)
    a1, a2, a3 = f.iced_cables.cable_poly[0]
    load = f.spacer_mass * f.gravity / 4
    w = np.roots([a3, a2, a1, -load])
    w = float(w[np.isreal(w)].real[0])
    assert np.mean(iced[4:]) == pytest.approx(w, rel=1e-3)
    assert np.mean(iced[4:]) == pytest.approx(0.01795, abs=5e-5)
    start, _ = reported_coordinates(f, q, np.zeros_like(q))
    assert start[7] == pytest.approx(f.sag_difference + iced[7], rel=1e-12)
    assert start[7] == pytest.approx(0.880, abs=5e-4)


@pytest.mark.parametrize("bundle, hinge", [("triple", 1000.0), ("quad", 100.0),
                                           ("quad", 1e4)])
def test_the_clamp_forces_at_rest_carry_the_spacer_weight(bundle, hinge):
    # A free-body balance of frame + arms: at rest the pins carry exactly their weight.  A soft
    # hinge (100 N m/rad) turns its arms 1.9 deg under that weight, still short of the stop.
    f = frame(bundle, **{"spacer.hinge_stiffness": hinge})
    q = iced_equilibrium(f)
    pins = clamp_forces(f, q, np.zeros_like(q), f.iced_cables)   # force ON each subconductor
    total = pins.sum(axis=0)
    weight = (f.frame_mass + f.n * f.arm_mass) * f.gravity
    assert total == pytest.approx([0.0, weight], abs=1e-8 * weight)


@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
def test_one_arm_with_the_frame_held_swings_at_its_closed_form_frequency(bundle):
    # Frame held: only beta_i moves.  About the all-iced rest state, the arm with its point mass
    # on the cable springs is a pendulum-spring,
    #   omega^2 = [K_theta + a^2 (c_x f_x^2 + k_z f_z^2) + a F . e + m_a g (a/2) e_z] / J_h,
    #   J_h = J_a + m_a a^2/4 + m_i a^2,
    # with f = R'(beta) e0 the clamp's direction of travel, k_z the cubic's slope at the static
    # sag, F the cable force there (the pin's preload) and e the arm's direction: the hinge,
    # the cable's tangent stiffness, the geometric stiffness of the preloaded pin and the
    # arm's own weight (z down).  The route here is the closed form; the code's is a numerical
    # linearisation of its mass matrix and generalised forces.
    f = frame(bundle)
    q0 = iced_equilibrium(f)
    cables = f.iced_cables
    i = f.n - 1
    k = 3 + i
    zero = np.zeros_like(q0)
    dq = np.zeros_like(q0)
    dq[k] = 1e-6
    stiffness = -(generalized_forces(f, q0 + dq, zero, cables)[k]
                  - generalized_forces(f, q0 - dq, zero, cables)[k]) / 2e-6
    numeric = stiffness / mass_matrix(f, q0, cables)[k, k]

    a, beta = f.arm_length, q0[k]
    c, s = math.cos(beta), math.sin(beta)
    ex0, ez0 = f.arm_direction[i]
    e = np.array([c * ex0 + s * ez0, -s * ex0 + c * ez0])
    tangent = np.array([-s * ex0 + c * ez0, -c * ex0 - s * ez0])
    _, z_static = np.split(reported_coordinates(f, q0, zero, cables)[0], 2)
    a1, a2, a3 = cables.cable_poly[i]
    w = z_static[i]
    k_z = a1 + 2 * a2 * w + 3 * a3 * w * w
    load = w * (a1 + w * (a2 + w * a3))
    x_static = reported_coordinates(f, q0, zero, cables)[0][i]
    cable_force = np.array([-cables.transverse_stiffness[i] * x_static, -load])
    j_h = f.arm_inertia + f.arm_mass * a * a / 4 + cables.mass[i] * a * a
    psi = beta - q0[2]
    assert abs(psi) < f.block_angle                     # below the stop: K_theta alone
    closed = (f.hinge_stiffness + a * a * (cables.transverse_stiffness[i] * tangent[0]**2
                                           + k_z * tangent[1]**2)
              + a * cable_force @ e + f.arm_mass * f.gravity * (a / 2) * e[1]) / j_h
    assert numeric == pytest.approx(closed, rel=1e-6)
    # And MODEL.md §15's round value for the elastomer alone: sqrt(K_theta/(m_i a^2)) ~ 9.4 rad/s.
    if bundle == "quad":
        assert math.sqrt(f.hinge_stiffness / (cables.mass[i] * a * a)) == pytest.approx(9.36, abs=0.02)


def test_past_the_stop_the_hinge_stiffness_is_k_theta_plus_k_stop():
    f = frame()
    psi_b, h = f.block_angle, 1e-7

    def torque(psi):
        q = np.zeros(7)
        q[3] = psi                                   # arm 1 turned, frame still: psi = beta
        return hinge_torque(f, q, np.zeros(7))[0]

    for psi, slope in ((0.5 * psi_b, f.hinge_stiffness),
                       (1.5 * psi_b, f.hinge_stiffness + f.stop_stiffness),
                       (-1.5 * psi_b, f.hinge_stiffness + f.stop_stiffness)):
        assert -(torque(psi + h) - torque(psi - h)) / (2 * h) == pytest.approx(slope, rel=1e-6)
    # Continuous at the block angle: the stop adds stiffness, no step.
    for psi in (psi_b * (1 - 1e-12), psi_b * (1 + 1e-12)):
        expected = -f.hinge_stiffness * psi - f.stop_stiffness * max(psi - psi_b, 0.0)
        assert torque(psi) == pytest.approx(expected, rel=1e-12)
        assert torque(psi) == pytest.approx(-f.hinge_stiffness * psi_b, rel=1e-6)


@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
@pytest.mark.parametrize("law,transverse", [("polynomial", "linear"), ("exact", "linear"),
                                            ("polynomial", "exact")])
def test_plain_float_rhs_equals_the_array_form(bundle, law, transverse):
    f = frame(bundle, **{"model.cable_law": law, "model.transverse_law": transverse})
    fast = FrameRhs(f, f.cables)
    rng = np.random.default_rng(7)
    branches = set()
    for _ in range(30):
        q = np.concatenate([rng.normal(0, 0.05, 3), rng.normal(0, 0.12, f.n)])
        y = np.concatenate([q, rng.normal(0, 1.0, f.n + 3)])
        branches |= {bool(b) for b in np.abs(q[3:] - q[2]) > f.block_angle}
        exact = rhs(0.0, y, f, f.cables)
        assert fast(0.0, y) == pytest.approx(exact, rel=1e-11, abs=1e-11 * np.max(np.abs(exact)))
    assert branches == {True, False}          # both hinge branches were reached


@pytest.mark.parametrize("transverse", ["linear", "exact"])
def test_energy_is_conserved_with_every_damper_off_through_the_stop_impacts(transverse):
    off = {"conductor.damping_ratio": 0.0, "conductor.drag_coefficient": 0.0,
           "spacer.hinge_damping": 0.0, "ice.thickness": 0.03, "model.transverse_law": transverse}
    f = frame(**off)
    # DOP853: its samples are integrated states (the LSODA path inserts one Hermite-interpolated
    # sample at the force peak, 1e-3 J off the energy), and undamped it takes big steps.
    run = solve_frame(f, "DOP853", rtol=1e-12, atol=1e-14, t_end=0.2)
    q, u = run.extras["minimal_coordinates"], run.extras["minimal_velocities"]
    energy = mechanical_energy(f, q, u)
    blocked = np.abs(run.extras["hinge_rotation_deg"]).max() > np.degrees(f.block_angle)
    assert blocked                            # the run did strike the stops
    swing = np.ptp(mechanical_energy(f, q, np.zeros_like(u)))   # potential energy exchanged
    assert np.ptp(energy) < 1e-7 * swing


def test_energy_falls_with_the_dampers_on():
    f = frame()
    run = solve_frame(f, "LSODA", rtol=1e-10, atol=1e-12, t_end=0.2)
    energy = mechanical_energy(f, run.extras["minimal_coordinates"],
                               run.extras["minimal_velocities"])
    assert energy[-1] < energy[0] and np.all(np.diff(energy) < 1e-6 * abs(energy[0]))


def test_the_clamp_force_is_the_pin_force_of_newtons_law():
    # Independently of clamp_forces: the net force on subconductor i is the pin force plus the
    # cable tie, and it equals m_i times the clamp's acceleration, here by differences of the
    # clamp's velocity along a run (at 30 ms, before the arms reach their stops, where the
    # 5e-5 s samples resolve the motion).
    f = frame()
    run = solve_frame(f, "LSODA", rtol=1e-11, atol=1e-13, t_end=0.05)
    t = run.times
    k = np.searchsorted(t, 0.03)
    q, u = run.extras["minimal_coordinates"], run.extras["minimal_velocities"]
    _, vel = reported_coordinates(f, q, u)
    acc = (vel[k + 1] - vel[k - 1]) / (t[k + 1] - t[k - 1])
    pin = clamp_forces(f, q[k], u[k])
    from reference.frame_ode import cable_forces, clamp_points
    r, v = clamp_points(f, q[k], u[k])
    net = pin + cable_forces(f, f.cables, r, v)
    assert net[:, 0] == pytest.approx(f.cables.mass * acc[:4], rel=1e-4, abs=1e-3)
    assert net[:, 1] == pytest.approx(f.cables.mass * acc[4:], rel=1e-4, abs=1e-3)


def test_the_quad_at_30_mm_meets_the_independent_prototype():
    # MODEL.md §15: an independent minimal-coordinate model gives a peak clamp force of
    # 23.7 kN and a max rotation of 50.5 deg for the quad at 30 mm with the defaults.
    f = frame()
    run = solve_frame(f, "LSODA", t_end=2.5)     # the max rotation comes at 2.26 s
    from comparison.metrics import rotation_deg
    assert run.member_forces.max() == pytest.approx(23.7e3, rel=3e-3)
    assert np.abs(rotation_deg(f, run.coordinates)).max() == pytest.approx(50.5, abs=0.1)


def test_an_implicit_run_on_finite_differences_agrees_with_an_explicit_one():
    # The finite-difference Jacobian steers Newton only: Radau on it and DOP853 (no Jacobian)
    # reach the same state to their tolerance.
    f = frame("triple", **{"spacer.stop_stiffness": 5e4})
    implicit = solve_frame(f, "Radau", rtol=1e-9, atol=1e-11, t_end=0.3)
    explicit = solve_frame(f, "DOP853", rtol=1e-11, atol=1e-13, t_end=0.3)
    assert np.abs(explicit.extras["hinge_rotation_deg"]).max() > np.degrees(f.block_angle)
    assert implicit.coordinates[-1] == pytest.approx(explicit.coordinates[-1], abs=1e-7)
    assert implicit.member_forces.max() == pytest.approx(explicit.member_forces.max(), rel=1e-5)


def test_the_static_state_after_the_run_is_an_equilibrium_of_the_bare_system():
    f = frame("twin")
    run = solve_frame(f, "LSODA", t_end=20.0)
    static = static_frame(f, run)
    assert static.converged
    q = run.extras["minimal_coordinates"][-1]
    # Settled: the end of the run is near the equilibrium the solver finds.
    assert static.coordinates == pytest.approx(run.coordinates[-1], abs=1e-3)
    zero = np.zeros(f.n_minimal)
    assert np.abs(accelerations(f, q, zero)).max() < 1.0   # nearly at rest already


def test_the_animation_places_the_hinges_where_the_minimal_coordinates_put_them():
    # The animation rebuilds each hinge from what both engines report (clamp position, psi,
    # phi); the reference's minimal coordinates give it directly: C + (x_C, z_C) + R(phi) h_i0.
    from comparison.output.animation import frames_of
    from reference.frame_system import rotation
    f = frame(**{"ice.thickness": 0.06})
    run = solve_frame(f, "LSODA", t_end=0.1)
    times = run.times[::20]
    frames = frames_of(f, run, times)
    q = run.extras["minimal_coordinates"][::20]
    hinges = (f.centre + q[:, None, :2]
              + np.einsum("fab,nb->fna", rotation(q[:, 2]), f.hinge_offset))
    order = np.argsort(np.arctan2(f.hinge_offset[:, 1], f.hinge_offset[:, 0]))
    assert frames.outline[:, 0] == pytest.approx(hinges[:, order], abs=1e-9)
    psi = np.abs(run.extras["hinge_rotation_deg"][::20][:, order])
    assert np.array_equal(frames.blocked[:, 0], psi > 1.01 * np.degrees(f.block_angle))
    assert frames.blocked.any()                  # the 60 mm quad strikes its stops by 0.1 s
