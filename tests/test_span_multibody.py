"""The Exudyn span chain (docs/model.md §13): build, statics, conservation, symmetry, statuses.

Every number is checked by a route that does not go through the Exudyn build: the shared
statics (the chain starts exactly at rest), the iced statics' own support reactions, an energy
balance and link/member geometry computed here with numpy, the bundle's mirror symmetry, the
string frequency, a 10x tighter run, and the reference span engine (which shares the
SpanSystem, never the forces): the cross-check at the end, fast at N = 6 and with N = 20
behind ``-m slow``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from comparison.agreement import Histories, Tolerances, compare_histories, compare_metrics
from comparison.span_metrics import compute_span_metrics, section_rotation
from reference.result import MethodError, Status
from reference.scene import preset
from reference.span_solve import solve_span as reference_solve_span
from reference.span_solve import static_span as reference_static_span
from reference.span_system import build_span as build_span_system

from multibody.build import BuildError
from multibody.span_build import build_span, from_exudyn, to_exudyn
from multibody.span_solve import (STATIC_FORCE_TOLERANCE, solve_span,
                                  static_residual, static_span)

ROOT = Path(__file__).resolve().parents[1]


def span(bundle: str = "quad", segments: int = 8, **changes):
    return build_span_system(preset(bundle).with_({"span.segments": segments, **changes}))


def at_rest(system):
    """The same system without shedding: every chain keeps its ice."""
    return dataclasses.replace(system, mass=system.mass_iced,
                               weight=system.mass_iced * system.gravity)


def undamped(system):
    zero = np.zeros_like(system.dashpot)
    return dataclasses.replace(system, dashpot=zero, drag=zero, link_damping=0.0,
                               spacer_damping=0.0)


def node_positions(system, q):
    """All node positions, supports included, (..., n, N+1, 3) [m]."""
    q = np.asarray(q)
    p = np.broadcast_to(system.static_positions, q.shape[:-1] + system.static_positions.shape).copy()
    p[..., 1:-1, :] += q.reshape(q.shape[:-1] + (system.n, system.segments - 1, 3))
    return p


def link_forces(system, q):
    """Axial spring force of every link from the geometry, (..., n, N) [N], tension positive."""
    length = np.linalg.norm(np.diff(node_positions(system, q), axis=-2), axis=-1)
    return system.link_stiffness * (length - system.link_length)


def spacer_energy(system, dl):
    """Potential of the docs/model.md §5 elastic law at elongation dl [J] (its integral, by hand)."""
    a, d0 = np.abs(dl), system.critical_elongation
    inner = system.spacer_cubic * a**4 / 4.0
    outer = (system.spacer_cubic * d0**4 / 4.0 + system.spacer_offset * (a - d0)
             + system.spacer_stiffness / 2.0 * (a**2 - d0**2))
    return np.where(a < d0, inner, outer)


def mechanical_energy(system, tr):
    p = node_positions(system, tr.coordinates)
    v = tr.velocities.reshape(len(tr.times), system.n, system.segments - 1, 3)
    kinetic = 0.5 * np.sum(system.mass * np.sum(v**2, axis=-1), axis=(1, 2))
    links = np.sum(0.5 * system.link_stiffness
                   * (np.linalg.norm(np.diff(p, axis=-2), axis=-1) - system.link_length)**2,
                   axis=(1, 2))
    gravity = -np.sum(system.weight * p[:, :, 1:-1, 2], axis=(1, 2))     # z down
    spacers = sum(spacer_energy(system, np.linalg.norm(p[:, i, s] - p[:, j, s], axis=-1) - rest)
                  for s in system.stations
                  for (i, j), rest in zip(system.members, system.rest_length))
    return kinetic + links + gravity + spacers, kinetic


# ------------------------------------------------------------------ frame and layout

def test_frame_mapping_puts_the_cross_section_in_exudyns_xy_plane_and_inverts():
    # (x, y, z down) -> (X, Y up, Z along the span) = (x, -z, y): a proper rotation.
    v = np.array([[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]])
    np.testing.assert_array_equal(to_exudyn(v), [[1.0, -3.0, 2.0], [-4.0, 6.0, 5.0]])
    np.testing.assert_array_equal(from_exudyn(to_exudyn(v)), v)
    e = to_exudyn(np.eye(3))
    assert np.linalg.det(e) == 1.0


def test_build_has_the_chain_dof_and_the_iced_statics_as_reference():
    system = span(segments=6)
    model = build_span(system)
    assert model.n_ode2 == system.n_dof == 3 * 4 * 5
    assert model.links.shape == (4, 6) and model.members.shape == (1, 6)
    # Reference position of node (i, k) = iced static position of free node k+1, Y up, Z along the span.
    import exudyn as exu
    ref = model.mbs.GetNodeOutput(model.nodes[2, 1], exu.OutputVariableType.Position,
                                  configuration=exu.ConfigurationType.Reference)
    np.testing.assert_allclose(from_exudyn(ref), system.static_positions[2, 2], atol=1e-12)
    np.testing.assert_array_equal(model.current_coordinates(), np.zeros(system.n_dof))


def test_unknown_uf_and_method_are_rejected():
    system = span(segments=6)
    with pytest.raises(BuildError, match="uf = 'fast'"):
        build_span(system, uf="fast")
    with pytest.raises(MethodError, match="method = 'RK99'"):
        solve_span(system, "RK99", t_end=0.1)
    with pytest.raises(MethodError, match="t_end"):
        solve_span(system, t_end=-1.0)


# ------------------------------------------------------------------ statics and rest

def test_without_shedding_the_chain_stays_at_rest():
    # The build (links of length l_0 between the shared statics' positions, weights, damper
    # anchors at the reference positions) must reproduce the statics exactly.  Tight tolerance:
    # at the default 1e-7 the integrator's own error lets ~1e-8 m through at N = 20.
    system = at_rest(span(segments=10))
    tr = solve_span(system, t_end=5.0, rtol=1e-10, atol=1e-10)
    assert tr.status is Status.SUCCESS and tr.times[-1] == pytest.approx(5.0)
    assert np.max(np.abs(tr.coordinates)) < 1e-9
    assert np.max(np.abs(tr.member_forces)) < 1e-6


def test_exudyn_residual_of_the_iced_statics_is_round_off():
    system = at_rest(span(segments=20))
    residual = static_residual(build_span(system))
    assert residual.shape == (system.n_dof,)
    assert np.max(np.abs(residual)) < 1e-6            # link forces ~6e4 N


def test_support_reactions_and_link_tension_at_release_are_the_iced_statics():
    # At t = 0 the nodes sit in the iced statics: each support carries H_iced along the span
    # and half its chain's iced weight (symmetric chain), whatever the shedding does later.
    system = span(segments=8)
    tr = solve_span(system, t_end=0.05)
    reactions = tr.extras["support_reactions_N"]
    assert reactions.shape == (len(tr.times), 4, 2, 3)
    half = system.mass_iced.sum(axis=1) * system.gravity / 2.0
    h = system.iced_tension
    for i in range(system.n):
        np.testing.assert_allclose(reactions[0, i, 0], [0.0, h, half[i]], rtol=1e-9, atol=1e-6)
        np.testing.assert_allclose(reactions[0, i, 1], [0.0, -h, half[i]], rtol=1e-9, atol=1e-6)
    # The end links carry the largest tension of a hanging chain: sqrt(H^2 + V^2).
    assert tr.extras["max_link_tension_N"][0] == pytest.approx(math.hypot(h, half.max()),
                                                               rel=1e-9)
    assert np.all(tr.member_forces[0] == 0.0)
    assert tr.member_forces.shape == (len(tr.times), 6)


def test_link_tension_history_matches_the_link_geometry():
    system = span(segments=8)
    tr = solve_span(system, t_end=0.3)
    # Spring part from the geometry; the dashpot part c_ax dL/dt is small but not zero.
    spring = link_forces(system, tr.coordinates).max(axis=(1, 2))
    np.testing.assert_allclose(tr.extras["max_link_tension_N"], spring, rtol=2e-3)


def test_static_solve_lands_on_a_force_balance_with_the_weights_on_the_supports():
    system = span(segments=10)
    tr = solve_span(system, t_end=1.0)
    q, forces = static_span(system, tr.final_coordinates)
    assert forces.shape == (6,)
    # Independent of Exudyn: link forces from the geometry balance every node's weight...
    p = node_positions(system, q)
    d = np.diff(p, axis=-2)
    f = (link_forces(system, q) / np.linalg.norm(d, axis=-1))[..., None] * d
    net = f[:, 1:] - f[:, :-1]
    net[..., 2] += system.weight
    # ... up to the spacer members at the station (their forces come from Exudyn).
    st = system.stations[0]
    for (i, j), force in zip(system.members, forces):
        e = p[i, st] - p[j, st]
        e /= np.linalg.norm(e)
        net[i, st - 1] -= force * e
        net[j, st - 1] += force * e
    assert np.max(np.abs(net)) < 10 * STATIC_FORCE_TOLERANCE
    # the shedding chain rose: its mid-span node is higher (z smaller) than in the iced statics
    assert q.reshape(4, 9, 3)[system.shed_index, 4, 2] < -0.1
    # and Newton started elsewhere finds the same equilibrium
    q2, _ = static_span(system, 0.5 * tr.final_coordinates)
    assert np.max(np.abs(q2 - q)) < 1e-6


def test_static_solve_rejects_a_bad_start():
    system = span(segments=6)
    with pytest.raises(ValueError, match="shape"):
        static_span(system, np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        static_span(system, np.full(system.n_dof, np.nan))


def test_first_transverse_frequency_is_the_string_value():
    # docs/model.md §13: the iced chain's first transverse (x) mode is the string value
    # (1/2L) sqrt(H/mu~) (out of the sag plane a sagging cable swings like a string).  The
    # spacer's mass is left off so that mu~ is uniform; its tangent stiffness is zero at rest
    # (cubic law).  Exudyn linearises about the reference state, the iced statics.
    import exudyn as exu
    system = undamped(at_rest(span(segments=12)))
    node_mass = float(system.mass_iced[0, 0])              # a node without a spacer
    assert system.stations == (6,)
    uniform = dataclasses.replace(system, mass=np.full_like(system.mass, node_mass))
    model = build_span(uniform)
    ss = exu.SimulationSettings()
    values, _ = model.mbs.ComputeODE2Eigenvalues(ss, useSparseSolver=False,
                                                  convert2Frequencies=True)
    values = np.sort(np.abs(np.asarray(values)))
    string = math.sqrt(system.iced_tension * system.link_length / node_mass) / (2 * system.span)
    assert string == pytest.approx(0.211, abs=2e-3)
    # the four chains' swing modes come first, within the N = 12 discretisation (~0.3 %)
    np.testing.assert_allclose(values[:4], string, rtol=5e-3)


# ------------------------------------------------------------------ dynamics

def test_without_damping_energy_is_conserved_to_the_integrator_tolerance():
    system = undamped(span(segments=8))
    drift = {}
    for tol in (1e-7, 1e-9):
        tr = solve_span(system, t_end=2.0, rtol=tol, atol=tol)
        energy, kinetic = mechanical_energy(system, tr)
        assert kinetic.max() > 1e3                          # it really moves (~2.5 kJ)
        drift[tol] = np.max(np.abs(energy - energy[0])) / kinetic.max()
    assert drift[1e-9] < 1e-8
    assert drift[1e-9] < drift[1e-7] / 5                   # shrinks with the tolerance


def test_damping_dissipates():
    system = span(segments=8)
    tr = solve_span(system, t_end=2.0)
    energy, _ = mechanical_energy(system, tr)
    assert energy[-1] < energy[0]
    assert np.all(np.diff(energy) < 1e-6 * abs(energy[0]))


def _mirror(system):
    """Subconductor permutation and member permutation of the quad's x -> s - x mirror."""
    x = system.nominal_x
    perm = np.array([int(np.flatnonzero((np.isclose(x, x.max() + x.min() - x[i]))
                                        & np.isclose(system.nominal_z, system.nominal_z[i]))[0])
                     for i in range(system.n)])
    pairs = [tuple(sorted(p)) for p in system.members.tolist()]
    member_perm = np.array([pairs.index(tuple(sorted((perm[i], perm[j]))))
                            for i, j in system.members])
    return perm, member_perm


def test_quad_shedding_from_2_mirrors_shedding_from_4():
    right = span(segments=6)
    left = span(segments=6, **{"ice.shedding_subconductor": 2})
    # Fixed steps, so that both runs take the same steps (an adaptive controller's choices
    # differ at round-off level between the two orderings and then move the histories ~1e-5 m).
    a = solve_span(right, "RK44", step=1e-3, t_end=1.0)
    b = solve_span(left, "RK44", step=1e-3, t_end=1.0)
    perm, member_perm = _mirror(right)
    assert perm.tolist() == [2, 3, 0, 1]
    grid = np.linspace(0.0, 1.0, 501)

    def on_grid(tr, columns):
        return np.column_stack([np.interp(grid, tr.times, c) for c in columns.T])

    qa = a.coordinates.reshape(len(a.times), 4, 5, 3)
    qb = b.coordinates.reshape(len(b.times), 4, 5, 3)[:, perm] * np.array([-1.0, 1.0, 1.0])
    assert np.max(np.abs(qa)) > 0.1
    np.testing.assert_allclose(on_grid(b, qb.reshape(len(b.times), -1)),
                               on_grid(a, qa.reshape(len(a.times), -1)), atol=1e-9)
    np.testing.assert_allclose(on_grid(b, b.member_forces[:, member_perm]),
                               on_grid(a, a.member_forces), atol=1e-6 * np.abs(a.member_forces).max())


def test_python_and_symbolic_user_functions_agree():
    system = span(segments=6)
    sym = solve_span(system, t_end=0.3)
    py = solve_span(system, t_end=0.3, uf="python")
    assert len(sym.times) == len(py.times)
    np.testing.assert_allclose(py.coordinates, sym.coordinates, rtol=0, atol=1e-12)
    np.testing.assert_allclose(py.member_forces, sym.member_forces, rtol=1e-9, atol=1e-9)


def test_default_tolerance_is_converged_against_a_10x_tighter_run():
    system = span(segments=8)
    default = solve_span(system, t_end=2.0)
    tight = solve_span(system, t_end=2.0, rtol=1e-8, atol=1e-8)
    grid = np.linspace(0.0, 2.0, 1001)
    st = system.stations[system.reporting_station] - 1
    qd, qt = (tr.coordinates.reshape(len(tr.times), 4, 7, 3)[:, :, st, :]
              for tr in (default, tight))
    diff = max(np.max(np.abs(np.interp(grid, default.times, qd[:, i, c])
                             - np.interp(grid, tight.times, qt[:, i, c])))
               for i in range(4) for c in (0, 2))
    assert diff < 1e-4                                              # m, amplitudes ~1 m
    peak = np.abs(default.member_forces).max()
    assert peak == pytest.approx(np.abs(tight.member_forces).max(), rel=1e-3)


# ------------------------------------------------------------------ statuses

def test_timeout_is_a_status_with_partial_history():
    system = span(segments=10)
    tr = solve_span(system, t_end=60.0, timeout=0.2)
    assert tr.status is Status.TIMEOUT
    assert 0.0 < tr.times[-1] < 60.0
    assert tr.coordinates.shape == (len(tr.times), system.n_dof)


def test_a_blow_up_is_diverged_not_success():
    system = span(segments=6)
    tr = solve_span(system, "ExplicitEuler", step=5e-2, t_end=5.0)
    assert tr.status is Status.DIVERGED
    assert tr.message


# ------------------------------------------------------------------ the two span engines

def _span_histories(system, tr) -> Histories:
    """The reporting station's theta, clamped-node x and z, and every member force."""
    report = system.stations[system.reporting_station] - 1
    static_xz = system.free_static_positions[:, report, [0, 2]]
    current = system.positions(tr.coordinates)[:, :, report][..., [0, 2]]
    theta, _ = section_rotation(static_xz, current)
    q = tr.coordinates.reshape(len(tr.times), system.n, system.n_free, 3)[:, :, report]
    labels = tuple(f"s{st}:{i + 1}-{j + 1}" for st in system.stations for i, j in system.members)
    return Histories(tr.times, theta, q[..., 0], q[..., 2], tr.member_forces, labels)


IMPLICIT = {"method": "GeneralizedAlpha", "step": 2e-4, "late_step": 5e-3, "newton_tol": 1e-4}
"""The implicit Exudyn run of issue 21: a force tolerance in newtons, 2e-4 s steps through the
impact window and 5e-3 s after (DOPRI5 is held near 2.5e-3 s by the axial link modes)."""


def _engines_agree(system, t_end: float, **multibody) -> None:
    ref = reference_solve_span(system, t_end=t_end)
    mb = solve_span(system, t_end=t_end, **multibody)
    assert ref.status is Status.SUCCESS and mb.status is Status.SUCCESS, (ref.message, mb.message)
    ref_m = compute_span_metrics(system, ref, *reference_static_span(system, ref.final_coordinates))
    mb_m = compute_span_metrics(system, mb, *static_span(system, mb.final_coordinates))
    tol = Tolerances()
    failed = [d for d in compare_metrics(ref_m, mb_m, tol) if d.verdict == "fail"]
    assert not failed, failed
    # the docs/model.md §13 extras, at the same bar
    for key in ("max_link_tension_N", "max_support_reaction_N"):
        assert mb_m[key] == pytest.approx(ref_m[key], rel=tol.force_rel), key
    np.testing.assert_allclose(mb_m["peak_spacer_force_by_station_N"],
                               ref_m["peak_spacer_force_by_station_N"], rtol=tol.force_rel)
    np.testing.assert_allclose(mb_m["theta_along_span_max_deg"], ref_m["theta_along_span_max_deg"],
                               atol=tol.rotation_deg)
    if len(system.stations) > 1:
        assert abs(mb_m["max_torsion_between_spacers_deg"]
                   - ref_m["max_torsion_between_spacers_deg"]) < tol.rotation_deg
    outside = [h for h in compare_histories(_span_histories(system, ref),
                                            _span_histories(system, mb), tol) if not h.passed]
    assert not outside, outside
    # and the link/support histories in the same kind of tube (0.5 % of their peak)
    grid = np.linspace(0.0, t_end, 2001)
    for key in ("max_link_tension_N", "support_reactions_N"):
        a = ref.extras[key].reshape(len(ref.times), -1)
        b = mb.extras[key].reshape(len(mb.times), -1)
        peak = np.max(np.abs(a))
        for k in range(a.shape[1]):
            diff = np.interp(grid, mb.times, b[:, k]) - np.interp(grid, ref.times, a[:, k])
            assert np.max(np.abs(diff)) < tol.force_rel * peak, (key, k)


def test_engines_agree_quad_small_n():
    _engines_agree(span(segments=6), t_end=1.0)


def test_the_implicit_run_with_a_newton_tolerance_in_newtons_agrees():
    _engines_agree(span(segments=6), t_end=1.0, **IMPLICIT)


def test_a_newton_tolerance_in_newtons_saves_iterations_and_is_recorded():
    # Counted, not timed: Exudyn's default 1e-10 lies below the round-off of these forces,
    # so for the same steps Newton needs more iterations to stop.
    system = span(segments=6)
    fixed = {k: v for k, v in IMPLICIT.items() if k != "newton_tol"}
    default = solve_span(system, t_end=0.5, **fixed)
    newtons = solve_span(system, t_end=0.5, **IMPLICIT)
    assert default.stats["steps"] == newtons.stats["steps"]
    assert newtons.stats["newton_iterations"] < default.stats["newton_iterations"]
    assert newtons.settings["newton_tol"] == 1e-4 and newtons.settings["late_step"] == 5e-3
    # Two phases of fixed steps: 2e-4 s to the window's end, 5e-3 s after.
    assert np.isclose(np.diff(newtons.times).max(), 5e-3) and np.diff(newtons.times).min() < 3e-4
    with pytest.warns(UserWarning, match="newton_tol is ignored"):
        solve_span(system, "DOPRI5", t_end=0.05, newton_tol=1e-4)
    with pytest.raises(MethodError, match="newton_tol"):
        solve_span(system, "GeneralizedAlpha", t_end=0.05, newton_tol=-1.0)


def test_engines_agree_triple_three_spacers_small_n():
    system = span("triple", segments=8, **{"spacer.positions": (0.25, 0.5, 0.75)})
    assert system.stations == (2, 4, 6)
    _engines_agree(system, t_end=1.0)


@pytest.mark.slow
@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
def test_engines_agree_n20(bundle):
    _engines_agree(span(bundle, segments=20), t_end=20.0)


@pytest.mark.slow
@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
def test_the_implicit_run_agrees_n20(bundle):
    _engines_agree(span(bundle, segments=20), t_end=20.0, **IMPLICIT)
