"""The span with a spacer-damper frame at every station (docs/model.md §13, §15), both engines.

Independent routes: the clamped nodes' positions from the arm geometry written out here; the
all-iced statics against the free-body balance of frame and arms (the pins carry their
weight); energy conserved with every damper off; the two engines against each other on a
small span; the span-frame scene through the CLI.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from reference.scene import preset
from reference.span_frame_ode import (SpanFrameEquations, chain_state,
                                      clamp_forces, energy, jacobian_sparsity, rhs,
                                      static_residual)
from reference.span_frame_solve import iced_equilibrium, solve_span_frame
from reference.span_frame_system import build_span_frame, span_frame_sample_times

SMALL = {"model.formulation": "span", "spacer.model": "frame", "span.segments": 6}


def _system(bundle="quad", **changes):
    return build_span_frame(preset(bundle).with_({**SMALL, **changes}))


def test_the_clamped_nodes_are_the_arms_clamp_ends():
    system = _system("triple", **{"spacer.positions": (1 / 3, 2 / 3)})
    eqf = SpanFrameEquations(system)
    rng = np.random.default_rng(3)
    q = rng.normal(0.0, 0.05, eqf.n_minimal)
    q_full, _ = chain_state(eqf, q, np.zeros_like(q))
    frame, chains = system.frame, system.chains
    positions = chains.positions(q_full)
    for s, station in enumerate(chains.stations):
        xc, zc, phi, *beta = q[eqf.n_kept + s * (system.n + 3):][:system.n + 3]
        for i in range(system.n):
            # Written out: R(a) turns counter-clockwise seen with z up, i.e. in (x, z-down)
            # components [[cos, sin], [-sin, cos]] (docs/model.md §15).
            h0, e0 = frame.hinge_offset[i], frame.arm_direction[i]
            hinge = [math.cos(phi) * h0[0] + math.sin(phi) * h0[1],
                     -math.sin(phi) * h0[0] + math.cos(phi) * h0[1]]
            arm = [math.cos(beta[i]) * e0[0] + math.sin(beta[i]) * e0[1],
                   -math.sin(beta[i]) * e0[0] + math.cos(beta[i]) * e0[1]]
            expected = (system.station_centres[s] + [xc, zc] + hinge
                        + frame.arm_length * np.array(arm))
            np.testing.assert_allclose(positions[i, station - 1, [0, 2]], expected, atol=1e-12)
    # The rest state is the iced statics of the bars model: nothing moved.
    zero_full, _ = chain_state(eqf, np.zeros(eqf.n_minimal), np.zeros(eqf.n_minimal))
    assert np.max(np.abs(zero_full)) < 1e-15


def test_the_pins_carry_the_weight_of_frame_and_arms_at_the_iced_rest():
    system = _system()
    q = iced_equilibrium(system)
    from dataclasses import replace
    iced = replace(system, chains=replace(system.chains, mass=system.chains.mass_iced,
                                          weight=system.chains.mass_iced * system.gravity))
    eqf = SpanFrameEquations(iced)
    assert np.max(np.abs(static_residual(eqf, q))) < 1e-3
    pins = clamp_forces(eqf, q[None], np.zeros((1, eqf.n_minimal)))[0]     # (S, n, 2) on nodes
    frame = system.frame
    carried = (frame.frame_mass + system.n * frame.arm_mass) * system.gravity
    # Free body of frame and arms: the pins pull the nodes down (z down) by their weight,
    # and the horizontal pulls cancel.
    np.testing.assert_allclose(pins[..., 1].sum(axis=-1), carried, rtol=1e-9)
    assert abs(pins[..., 0].sum()) < 1e-9 * carried


def test_energy_is_conserved_with_every_damper_off_through_the_stop_impacts():
    off = {"conductor.damping_ratio": 0.0, "conductor.drag_coefficient": 0.0,
           "span.axial_damping_ratio": 0.0, "spacer.hinge_damping": 0.0,
           "span.link_law": "linear"}
    system = _system(**off)
    assert np.all(system.chains.dashpot == 0) and system.chains.link_damping == 0
    run = solve_span_frame(system, "DOP853", rtol=1e-9, atol=1e-11, t_end=0.1)
    assert np.abs(run.extras["hinge_rotation_deg"]).max() > np.degrees(system.block_angle)
    eqf = SpanFrameEquations(system)
    q, u = _minimal(eqf, run)
    e = energy(eqf, q, u)
    swing = np.ptp(energy(eqf, q, np.zeros_like(u)))   # potential energy exchanged [J]
    assert swing > 1e2                                  # the shedding really moves the span
    assert np.ptp(e) < 1e-7 * swing                     # measured: 2e-9


def _minimal(eqf, run):
    # Kept coordinates straight from the node state; the frames' from the run's extras.
    n, frame = eqf.system.n, eqf.system.frame
    q_full, v_full = run.coordinates, run.velocities
    kept_q, kept_u = q_full[:, eqf.kept], v_full[:, eqf.kept]
    frames_q = run.extras["frame_coordinates"]
    frames_u = run.extras["frame_velocities"]
    assert frames_q.shape[-1] == eqf.system.n_stations * (n + 3) and frame.n == n
    return (np.concatenate([kept_q, frames_q], axis=1),
            np.concatenate([kept_u, frames_u], axis=1))


def test_jacobian_pattern_holds_every_nonzero_of_the_true_jacobian():
    system = _system("twin")
    eqf = SpanFrameEquations(system)
    rng = np.random.default_rng(5)
    k = eqf.n_minimal
    y = np.concatenate([rng.normal(0.0, 0.01, k), rng.normal(0.0, 0.2, k)])
    numeric = np.empty((2 * k, 2 * k))
    for j in range(2 * k):
        step = np.zeros(2 * k)
        step[j] = 1e-7
        numeric[:, j] = (rhs(0.0, y + step, eqf) - rhs(0.0, y - step, eqf)) / 2e-7
    pattern = jacobian_sparsity(eqf).toarray() != 0
    assert np.all(pattern[np.abs(numeric) > 1e-9 * np.abs(numeric).max()])
    assert pattern.mean() < 0.5


def test_both_engines_agree_on_a_small_span():
    pytest.importorskip("exudyn")
    from comparison.span_frame_metrics import span_frame_metrics
    from multibody.span_frame import solve_span_frame as mb_solve
    system = _system("twin", **{"ice.thickness": 0.03})
    ref = solve_span_frame(system, "Radau", rtol=1e-8, atol=1e-10, t_end=0.12)
    mb = mb_solve(system, t_end=0.12)
    assert ref.status.ok and mb.status.ok
    from reference.result import StaticResult
    none = StaticResult(None, None, "not solved")
    a, b = span_frame_metrics(system, ref, none), span_frame_metrics(system, mb, none)
    assert abs(a["max_rotation_deg"] - b["max_rotation_deg"]) < 0.05
    assert b["max_clamp_force_N"] == pytest.approx(a["max_clamp_force_N"], rel=5e-3)
    assert b["max_hinge_rotation_deg"] == pytest.approx(a["max_hinge_rotation_deg"], abs=0.05)
    # The clamp forces over time, on the reference's samples (the same instants, §15 grid).
    t = ref.times
    mb_force = np.stack([np.interp(t, mb.times, mb.member_forces[:, j])
                         for j in range(mb.member_forces.shape[1])], axis=1)
    assert np.max(np.abs(mb_force - ref.member_forces)) < 0.01 * ref.member_forces.max()


def test_the_sample_grid_is_fine_then_medium_then_coarse():
    t = span_frame_sample_times(3.0)
    dt = np.diff(t)
    assert np.allclose(dt[t[:-1] < 0.2 - 1e-9], 5e-5)
    assert np.allclose(dt[(t[:-1] >= 0.2 - 1e-12) & (t[:-1] < 2.5 - 1e-9)], 2e-4)
    assert np.allclose(dt[t[:-1] >= 2.5 - 1e-12], 2e-3)
    assert t[-1] == 3.0


def test_simulate_prints_the_span_and_frame_outputs(tmp_path):
    args = [sys.executable, "-m", "comparison", "simulate", "--bundle", "twin", "--ice-mm", "30",
            "--set", "model.formulation=span", "--set", "spacer.model=frame",
            "--set", "span.segments=6", "--t-end", "0.05", "--json"]
    done = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout)
    for key in ("max_clamp_force_N", "max_hinge_rotation_deg", "theta_along_span_max_deg",
                "max_link_tension_N", "time_blocked_s"):
        assert key in out
    assert out["max_clamp_force_N"] == out["max_spacer_force_N"] > 0


def test_an_explicit_exudyn_method_is_refused_before_any_run(tmp_path):
    args = [sys.executable, "-m", "comparison", "simulate", "--bundle", "twin",
            "--set", "model.formulation=span", "--set", "spacer.model=frame",
            "--engine", "multibody", "--method", "DOPRI5", "--t-end", "0.05"]
    done = subprocess.run(args, capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "GeneralizedAlpha" in lines[0] and "Traceback" not in done.stderr


def test_the_relaxed_static_state_is_the_references_static_state():
    # The multibody static after a run may come from a dynamic relaxation (Exudyn's static
    # Newton diverges from some end states): from the release, relaxed to rest, it must be the
    # equilibrium the reference's own Newton finds after the shed.
    pytest.importorskip("exudyn")
    import multibody.span_frame as mb
    from reference.span_frame_solve import _static
    system = _system("twin")
    model = mb.build_span_frame(system)
    mb._start_from(model, mb.iced_state(system))
    mb._relax(model)
    relaxed = model.chains.current_coordinates()
    q = _static(system, iced_equilibrium(system))
    reference, _ = chain_state(SpanFrameEquations(system), q, np.zeros_like(q))
    assert np.max(np.abs(reference)) > 0.1                   # the shed moved the span [m]
    np.testing.assert_allclose(relaxed, reference, atol=1e-6)


@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
def test_the_float_path_is_the_array_form(bundle):
    # accelerations() runs the frames on floats (reference.span_frame_scalar); the array form
    # assembled here from the definitions: chain state, chains' forces, Lagrange's equations.
    from reference.frame_ode import body_forces, body_mass_matrix
    from reference.span_ode import nodal_forces
    system = _system(bundle, **{"spacer.positions": (1 / 3, 2 / 3)})
    eqf = SpanFrameEquations(system)
    rng = np.random.default_rng(11)
    frame, k = system.frame, eqf.n_minimal
    branches = set()
    for _ in range(6):
        q, u = rng.normal(0.0, 0.02, k), rng.normal(0.0, 0.5, k)
        frames = q[eqf.n_kept:].reshape(system.n_stations, system.n + 3)
        frames[:, 3:] += rng.choice([-1.0, 1.0], frames[:, 3:].shape) * 1.05 * frame.block_angle
        psi = frames[:, 3:] - frames[:, 2:3]
        branches |= set((np.abs(psi) > frame.block_angle).ravel().tolist())
        q_full, v_full = chain_state(eqf, q, u)
        force = nodal_forces(eqf.chain_equations, q_full, v_full)
        on_clamps = np.stack([force[eqf.slaved_x], force[eqf.slaved_z]], axis=-1)
        fq, fu = eqf.split(q)[1], eqf.split(u)[1]
        generalized = body_forces(frame, fq, fu, eqf.node_mass, on_clamps)
        frame_acc = np.linalg.solve(body_mass_matrix(frame, fq, eqf.node_mass),
                                    generalized[..., None])[..., 0]
        expected = np.concatenate([force[eqf.kept] * eqf.inv_mass_kept, frame_acc.ravel()])
        got = rhs(0.0, np.concatenate([q, u]), eqf)[k:]
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert branches == {True, False}          # both hinge branches were reached
