"""docs/model.md §16: tension-only links, propagating shedding and the single conductor, both engines.

Small chains (N = 8) and short runs keep this file at seconds; the §16 check values at N = 20
are in ``tests/test_section_checks.py`` behind ``slow``.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from comparison.jump_metrics import lumped_jump_metrics, slack_time, span_jump_metrics
from reference.lumping import lump
from reference.scene import Scene, SceneError
from reference.solve import solve
from reference.span_ode import SpanEquations, link_kinematics, link_tensions
from reference.span_solve import solve_span
from reference.span_system import build_span

SPAN = {"model.formulation": "span", "span.segments": 8}


def _system(bundle="single", **changes):
    return build_span(Scene(bundle, {**SPAN, **changes}))


def _rise(system, trajectory):
    q = trajectory.coordinates.reshape(len(trajectory.times), system.n, system.n_free, 3)
    return -q[:, system.shed_index, :, 2]


# --- tension-only links ------------------------------------------------------------------------

SLACK = {"ice.thickness": 0.06}  # single conductor, 60 mm: the free span's links go slack


@pytest.fixture(scope="module")
def slack_runs():
    runs = {}
    for law in ("tension-only", "linear"):
        system = _system(**SLACK, **{"span.link_law": law})
        runs[law] = (system, solve_span(system, t_end=1.5))
    return runs


def test_a_tension_only_link_never_pushes(slack_runs):
    system, tr = slack_runs["tension-only"]
    eq = SpanEquations(system)
    _, length, _, _ = link_kinematics(eq, tr.coordinates, tr.velocities)
    tension = link_tensions(eq, tr.coordinates, tr.velocities)
    short = length < system.link_length
    assert short.any(), "the scene must slacken a link, or the test checks nothing"
    assert np.all(tension[short] == 0.0)
    # The same scene with linear links pushes (docs/model.md §16: the prototype's compression).
    lin_system, lin = slack_runs["linear"]
    assert float(np.min(lin.extras["min_link_tension_N"])) < -1e3
    metrics = span_jump_metrics(system, tr)
    assert metrics["time_slack_s"] > 0.0
    assert metrics["min_link_tension_N"] == pytest.approx(
        float(np.min(link_tensions(eq, tr.coordinates, tr.velocities))))


def test_slack_time_counts_the_sample_intervals_with_a_short_link():
    system = _system()
    q = np.zeros((4, system.n_dof))
    # Node 1 pushed 0.1 m towards the left support (the iced stretch is ~1 cm): link 1 is
    # short at samples 1 and 2.
    direction = system.free_static_positions[0, 0] - system.static_positions[0, 0]
    q[1:3, :3] = -0.1 * direction / np.linalg.norm(direction)
    tr = replace(solve_span(system, t_end=0.01), times=np.array([0.0, 1.0, 3.0, 6.0]),
                 coordinates=q)
    # Intervals 0-1 and 2-3 have one short end (half each), 1-3 both: 0.5 + 2 + 1.5.
    assert slack_time(system, tr) == pytest.approx(4.0)


def test_without_a_slack_link_tension_only_is_linear_bit_for_bit():
    runs = [solve_span(_system("twin", **{"span.link_law": law}), t_end=0.3)
            for law in ("tension-only", "linear")]
    assert float(np.min(runs[0].extras["min_link_tension_N"])) > 0.0
    np.testing.assert_array_equal(runs[0].coordinates, runs[1].coordinates)
    np.testing.assert_array_equal(runs[0].member_forces, runs[1].member_forces)


# --- propagating shedding ----------------------------------------------------------------------

def test_release_times_are_distance_over_speed_and_shared_by_mirrored_nodes():
    system = _system(**{"shedding.mode": "propagating", "shedding.speed": 40.0})
    y = system.free_static_positions[0, :, 1]
    np.testing.assert_allclose(system.release_time[0], np.abs(y - 100.0) / 40.0, atol=1e-9)
    # N = 8 free nodes 1..7 about mid-span: 4 distinct times, the middle node's is 0.
    assert system.release_time[0, 3] == 0.0
    assert len(system.release_instants(10.0)) == 3
    instant = _system()
    assert np.all(instant.release_time == 0.0) and instant.release_instants(10.0) == ()


def test_a_wave_at_infinite_speed_is_the_instant_shed():
    instant = _system("twin")
    wave = _system("twin", **{"shedding.mode": "propagating", "shedding.speed": 1e4})
    # As v_s grows every t_j goes to 0; at 0 the run is the instant one, bit for bit.
    assert max(wave.release_instants(1.0)) < 0.0101
    at_zero = replace(wave, release_time=np.where(np.isfinite(wave.release_time), 0.0, np.inf))
    a, b = solve_span(instant, t_end=1.0), solve_span(at_zero, t_end=1.0)
    np.testing.assert_array_equal(a.coordinates, b.coordinates)
    fast = solve_span(wave, t_end=1.0)
    assert _rise(wave, fast).max() == pytest.approx(_rise(instant, a).max(), rel=2e-3)


def test_a_wave_slower_than_t_end_leaves_the_far_nodes_iced():
    system = _system(**{"shedding.mode": "propagating", "shedding.speed": 20.0})
    t_end = 1.5  # the wave covers 30 m each way: nodes 4 (0 m) only; node 3, 5 at 25 m too
    tr = solve_span(system, t_end=t_end)
    mass, _, _, _ = system.node_values_at(t_end)
    reached = np.abs(system.free_static_positions[0, :, 1] - 100.0) <= 20.0 * t_end
    np.testing.assert_array_equal(mass[0] == system.mass[0], reached)
    assert reached.sum() == 3 and tr.settings["release_instants"] == 1
    # The far nodes still carry the ice: they barely move against the shed middle.
    rise = _rise(system, tr)
    assert rise[:, 3].max() > 5.0 * rise[:, 0].max()


def _mirrored(system, q):
    """q of the chain mirrored about mid-span: node k <-> node N-k, y displacement negated."""
    nodes = q.reshape(len(q), system.n, system.n_free, 3)[:, :, ::-1, :] * np.array([1, -1, 1])
    return nodes.reshape(len(q), -1)


def test_a_wave_from_one_end_mirrors_the_wave_from_the_other():
    runs = []
    for start in (0.0, 1.0):
        system = _system(**{"shedding.mode": "propagating", "shedding.speed": 100.0,
                            "shedding.start": start})
        runs.append(solve_span(system, t_end=1.5))
    np.testing.assert_allclose(runs[1].times, runs[0].times)
    # The two runs take mirrored but not bit-equal steps: equal within the tolerances.
    np.testing.assert_allclose(_mirrored(system, runs[1].coordinates), runs[0].coordinates,
                               atol=1e-4)


def test_a_released_node_keeps_its_velocity_and_loses_the_ice_share_of_its_momentum():
    scene = Scene("single", {**SPAN, "shedding.mode": "propagating", "shedding.speed": 100.0})
    system = build_span(scene)
    tr = solve_span(system, t_end=0.6)
    t_j = system.release_instants(0.6)[0]
    k = int(np.flatnonzero(tr.times == t_j)[0])  # the run stops and restarts at t_j
    released = (system.release_time[0] == t_j)
    before, after = system.node_values_at(0.99 * t_j)[0], system.node_values_at(t_j)[0]
    # Continuous velocity: the restart begins from the stop's state; the step after it starts
    # from that velocity (no jump of more than a step's worth of acceleration).
    v = tr.velocities[k].reshape(system.n_free, 3)
    assert np.linalg.norm(tr.velocities[k + 1] - tr.velocities[k]) < 0.05 * np.linalg.norm(v)
    # Momentum drops by the ice's share: rho_ice A_ice l_0 per released node (docs/model.md §2).
    d, b = scene["conductor.diameter"], scene["ice.thickness"]
    ice_per_node = scene["ice.density"] * math.pi * ((d + 2 * b) ** 2 - d**2) / 4 * \
        system.link_length
    drop = (before[0, :, None] - after[0, :, None]) * v
    np.testing.assert_allclose(drop[released], ice_per_node * v[released], rtol=1e-12)
    assert np.all(drop[~released] == 0.0)


def test_propagating_needs_the_span_formulation():
    with pytest.raises(SceneError, match=r"shedding.mode = 'propagating': needs "
                                         r"model.formulation = 'span'.*cannot express a wave"):
        Scene("quad", {"shedding.mode": "propagating"})


# --- the single conductor ----------------------------------------------------------------------

def test_the_lumped_single_conductor_jumps_to_its_energy_turning_point():
    # Undamped, released from rest at z = Delta f below its bare equilibrium on the cubic fit
    # P(z) = a1 z + a2 z^2 + a3 z^3: it turns where the spring energy equals the start's.
    scene = Scene("single", {"conductor.damping_ratio": 0.0, "conductor.drag_coefficient": 0.0})
    system = lump(scene)
    assert system.n == 1 and len(system.members) == 0
    a1, a2, a3 = system.cable_poly[0]
    energy = np.poly1d([a3 / 4, a2 / 3, a1 / 2, 0.0, 0.0])
    z0 = system.sag_difference
    roots = (energy - energy(z0)).roots
    turning = max(r.real for r in roots if abs(r.imag) < 1e-9 and r.real < 0)
    tr = solve(system, t_end=3.0)
    metrics = lumped_jump_metrics(system, tr)
    assert metrics["max_jump_m"] == pytest.approx(z0 - turning, rel=1e-5)
    assert metrics["jump_station"] == 0.5


def test_the_span_single_conductor_is_one_chain_with_mid_span_reporting():
    system = _system(**{"spacer.positions": (0.25, 0.75)})
    assert system.n == 1 and len(system.members) == 0
    assert system.stations == (4,) and system.reporting_station == 0
    # No spacer, so no spacer mass: every node carries mu~ l_0.
    np.testing.assert_allclose(system.mass_iced, system.mass_iced[0, 0])


@pytest.mark.parametrize("bundle, changes", [
    ("single", {"shedding.mode": "propagating", "shedding.speed": 50.0}),
    ("single", SLACK),
    ("twin", {"shedding.mode": "propagating", "shedding.speed": 50.0, "shedding.start": 0.0}),
])
def test_engines_agree_on_waves_slack_links_and_the_single_conductor(bundle, changes):
    from multibody.span_solve import solve_span as solve_exudyn
    system = _system(bundle, **changes)
    ref = solve_span(system, t_end=1.0, rtol=1e-7, atol=1e-9)
    mb = solve_exudyn(system, t_end=1.0)
    a, b = span_jump_metrics(system, ref), span_jump_metrics(system, mb)
    assert b["max_jump_m"] == pytest.approx(a["max_jump_m"], rel=1e-4)
    assert b["jump_station"] == a["jump_station"]
    assert b["max_support_tension_N"] == pytest.approx(a["max_support_tension_N"], rel=1e-4)
    # Exudyn's displacements at its own step ends against the reference's dense output there.
    from scipy.interpolate import interp1d
    q_ref = interp1d(ref.times, ref.coordinates, axis=0)(mb.times)
    assert np.max(np.abs(q_ref - mb.coordinates)) < 2e-3 * np.max(np.abs(ref.coordinates))
    if len(system.members):
        assert np.max(np.abs(mb.member_forces)) == pytest.approx(
            np.max(np.abs(ref.member_forces)), rel=2e-3)
