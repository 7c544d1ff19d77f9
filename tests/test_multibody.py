"""Tests of the Exudyn formulation (multibody/): closed forms first, then invariants, then failures.

The whole file runs in well under two minutes on 2 cores: long runs are shared through
module-scoped fixtures.
"""

from __future__ import annotations

import ast
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import exudyn as exu

from conftest import cpu_limited
from reference import cable
from reference.lumping import lump
from reference.result import Status
from reference.scene import preset

from multibody.build import BuildError, build, from_exudyn, to_exudyn
from multibody.solve import METHODS, MethodError, solve
from multibody.statics import (StaticSolveError, eigenvalues, linearized_system,
                               static_equilibrium, static_residual)

ROOT = Path(__file__).resolve().parents[1]


def quad30(**changes):
    return lump(preset("quad").with_({"ice.thickness": 0.03, **changes}))


def rotation_deg(system, q):
    """Best-fit rigid rotation (2-D Procrustes about the centroid) [deg], ccw with z up, unwrapped."""
    x, z = system.positions(np.atleast_2d(q))
    y = -z
    x0, y0 = system.nominal_x - system.nominal_x.mean(), -(system.nominal_z - system.nominal_z.mean())
    xc, yc = x - x.mean(axis=1, keepdims=True), y - y.mean(axis=1, keepdims=True)
    angle = np.unwrap(np.arctan2((x0 * yc - y0 * xc).sum(axis=1), (x0 * xc + y0 * yc).sum(axis=1)))
    return np.degrees(angle)


def closed_form_forces(system, q):
    """Static force on every mass (x..., z...) [N] straight from docs/model.md §3-5, gravity dropped."""
    n = system.n
    x, z = system.positions(q)
    i, j = system.members[:, 0], system.members[:, 1]
    dx, dz = x[j] - x[i], z[j] - z[i]
    length = np.hypot(dx, dz)
    dl = length - system.rest_length
    fs = np.where(np.abs(dl) < system.critical_elongation, system.spacer_cubic * dl**3,
                  np.sign(dl) * system.spacer_offset + system.spacer_stiffness * dl)
    f = np.zeros(2 * n)
    np.add.at(f, i, fs * dx / length)
    np.add.at(f, n + i, fs * dz / length)
    np.add.at(f, j, -fs * dx / length)
    np.add.at(f, n + j, -fs * dz / length)
    a1, a2, a3 = system.cable_poly.T
    w = q[n:]
    f[:n] -= system.transverse_stiffness * q[:n]
    f[n:] -= a1 * w + a2 * w**2 + a3 * w**3
    return f


@pytest.fixture(scope="module")
def system():
    return quad30()


@pytest.fixture(scope="module")
def default_run(system):
    return solve(system)


# ------------------------------------------------------------------ building

@pytest.mark.parametrize("bundle,n", [("twin", 2), ("triple", 3), ("quad", 4)])
def test_build_has_exactly_2n_coordinates(bundle, n):
    model = build(lump(preset(bundle)))
    assert model.n_ode2 == 2 * n
    assert len(model.cable_connectors) == n
    assert len(model.spacer_connectors) == n * (n - 1) // 2
    assert len(model.mbs.systemData.GetODE1Coordinates()) == 0
    assert len(model.mbs.systemData.GetAECoordinates()) == 0


def test_unknown_uf_mode_is_rejected(system):
    with pytest.raises(BuildError, match="symbolic, python"):
        build(system, uf="numba")


def test_coordinate_flip_round_trips(system):
    q = np.arange(1.0, 9.0)
    xy = to_exudyn(system, q)
    assert xy[3].tolist() == [4.0, -8.0]          # node 4: (x_4, -z_4)
    np.testing.assert_array_equal(from_exudyn(system, xy), q)


@pytest.mark.parametrize("bundle", ["twin", "triple", "quad"])
def test_every_member_starts_at_rest_length(bundle):
    system = lump(preset(bundle))
    model = build(system)
    ovt = exu.OutputVariableType
    for member, rest in zip(model.spacer_connectors, system.rest_length):
        assert model.mbs.GetObjectOutput(member, ovt.Distance) == pytest.approx(rest, abs=1e-12)
        assert model.mbs.GetObjectOutput(member, ovt.ForceLocal) == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(model.current_coordinates(), system.q0, atol=1e-15)
    run = solve(system, "RK44", step=1e-4, t_end=1e-3)
    np.testing.assert_allclose(run.member_forces[0], 0.0, atol=1e-9)
    np.testing.assert_array_equal(run.coordinates[0], system.q0)


def test_sensors_are_named_lists_and_signals_follow_the_project_convention(system):
    model = build(system)
    for handed_out in (model.nodes, model.displacement_sensors, model.velocity_sensors,
                       model.force_sensors, model.spacer_connectors):
        assert isinstance(handed_out, list)            # PlotSensor rejects tuples
    names = [model.mbs.GetSensor(s)["name"] for s in model.force_sensors]
    assert names == ["F1-2", "F1-3", "F1-4", "F2-3", "F2-4", "F3-4"]
    assert [model.mbs.GetSensor(s)["name"] for s in model.displacement_sensors] == \
        ["u1", "u2", "u3", "u4"]
    # z4 is the Exudyn y component of node 4 with its sign flipped (y = -z).
    assert model.signals["z4"] == (model.displacement_sensors[3], 1, -1.0)
    assert model.signals["vx1"] == (model.velocity_sensors[0], 0, 1.0)
    assert model.signals["F3-4"] == (model.force_sensors[5], 0, 1.0)
    with pytest.raises(BuildError, match="'z5'.*valid: x1"):
        model.plot_sensors(["z5"])


def test_plot_sensors_works_headless_and_writes_a_figure(system, tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    model = build(system)
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = 0.0
    ss.timeIntegration.endTime, ss.timeIntegration.numberOfSteps = 0.05, 100
    ss.timeIntegration.verboseMode = 0
    model.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.RK44)
    _, fig, ax, _ = model.plot_sensors()                         # all member forces, no file
    assert [t.get_text() for t in fig.legends[0].get_texts()] == \
        ["F1-2", "F1-3", "F1-4", "F2-3", "F2-4", "F3-4"]
    target = tmp_path / "z4.png"
    _, _, ax, line = model.plot_sensors(["z4"], file_name=str(target))
    assert target.stat().st_size > 1000
    # The plotted z4 is the project's z (down): it starts at +Delta f.
    assert ax.get_lines()[0].get_ydata()[0] == pytest.approx(system.sag_difference, rel=1e-12)
    plt.close("all")


def test_graphics_draw_conductors_at_their_diameter_and_solve(system):
    model = build(system, graphics=True)
    diameter, ice = system.scene["conductor.diameter"], system.scene["ice.thickness"]
    for i, body in enumerate(model.bodies):
        (circle,) = model.mbs.GetObject(body, addGraphicsData=True)["VgraphicsData"]
        expected = diameter if i == system.shed_index else diameter + 2 * ice
        assert circle["type"] == "Circle"
        assert circle["radius"] == pytest.approx(expected / 2, rel=1e-6)   # stored as float32
    assert all(model.mbs.GetObject(c)["Vshow"] for c in model.spacer_connectors)
    assert not build(system, graphics=False).mbs.GetObject(model.spacer_connectors[0])["Vshow"]
    ss = exu.SimulationSettings()
    ss.solution.file.write = False
    ss.timeIntegration.endTime, ss.timeIntegration.numberOfSteps = 0.05, 500
    ss.timeIntegration.verboseMode = 0
    assert model.mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.RK44)
    assert np.all(np.isfinite(model.current_coordinates()))


# ------------------------------------------------------------------ user functions vs closed forms

SPACER_POINTS = [(0.004, 0.0), (-0.007, 0.3), (0.0099, -0.1),      # cubic branch
                 (0.02, 0.0), (-0.03, 0.05), (0.0101, 0.2)]        # linear branch


def _spacer_closed_form(system, dl, dl_t):
    if abs(dl) < system.critical_elongation:
        fs = system.spacer_cubic * dl**3
    else:
        fs = math.copysign(1.0, dl) * system.spacer_offset + system.spacer_stiffness * dl
    return fs + system.spacer_damping * dl_t


@pytest.mark.parametrize("uf", ["symbolic", "python"])
def test_spacer_user_function_matches_closed_form(system, uf):
    model = build(system, uf=uf)
    f = model.spacer_functions[0]
    call = f.Evaluate if uf == "symbolic" else f
    for dl, dl_t in SPACER_POINTS:
        got = call(model.mbs, 0.0, 0, dl, dl_t, 0.0, 0.0, 0.0)
        assert got == pytest.approx(_spacer_closed_form(system, dl, dl_t), rel=1e-12)
    # Both branches meet with value and slope at dl_0 (C^1 law): the member law is continuous.
    dl0 = system.critical_elongation
    lo = call(model.mbs, 0.0, 0, dl0 * (1 - 1e-9), 0.0, 0.0, 0.0, 0.0)
    hi = call(model.mbs, 0.0, 0, dl0 * (1 + 1e-9), 0.0, 0.0, 0.0, 0.0)
    assert hi == pytest.approx(lo, rel=1e-7)


@pytest.mark.parametrize("uf", ["symbolic", "python"])
def test_cable_user_function_matches_closed_form(system, uf):
    model = build(system, uf=uf)
    for i in (0, system.shed_index):
        f = model.cable_functions[i]
        call = f.Evaluate if uf == "symbolic" else f
        a1, a2, a3 = system.cable_poly[i]
        cx, d1, d2 = (system.transverse_stiffness[i], system.structural_damping[i],
                      system.aero_damping[i])
        for x, z, vx, vz in [(0.1, 0.3, 0.2, -0.5), (-0.2, -0.7, -1.1, 0.4), (0.0, 1.5, 0.0, 0.0)]:
            # Exudyn frame: displacement (x, -z), velocity (vx, -vz); returned f acts as -f on the node.
            got = call(model.mbs, 0.0, 0, [x, -z, 0.0], [vx, -vz, 0.0], [0.0] * 3, [0.0] * 3,
                       [0.0] * 3)
            force_x = -cx * x - d1 * vx - d2 * vx * abs(vx)
            force_z = -(a1 * z + a2 * z**2 + a3 * z**3) - system.weight[i] - d1 * vz - d2 * vz * abs(vz)
            assert -got[0] == pytest.approx(force_x, rel=1e-12)
            assert got[1] == pytest.approx(force_z, rel=1e-12)   # -(-F_z) : y = -z and f -> -f
            assert got[2] == 0.0


@pytest.mark.parametrize("uf", ["symbolic", "python"])
def test_exact_cable_table_matches_root_solve(uf):
    system = quad30(**{"model.cable_law": "exact"})
    model = build(system, uf=uf)
    scene = system.scene
    span = scene["span.length"]
    ea = scene["conductor.youngs_modulus"] * scene["conductor.area"]
    for i, state in ((0, system.iced), (system.shed_index, system.bare)):
        f = model.cable_functions[i]
        call = f.Evaluate if uf == "symbolic" else f
        for w in (-1.7, -0.8, -0.3, 0.05, 0.3, 0.8, 1.2, 1.7, 2.5):
            got = call(model.mbs, 0.0, 0, [0.0, -w, 0.0], [0.0] * 3, [0.0] * 3, [0.0] * 3,
                       [0.0] * 3)
            load = -got[1] - system.weight[i]
            exact = cable.point_load_from_displacement(w, state.weight_per_length, span,
                                                       state.tension, ea)
            assert load == pytest.approx(exact, rel=1e-6)


@pytest.mark.parametrize("law,transverse", [("polynomial", "linear"), ("exact", "linear"),
                                            ("polynomial", "exact")])
def test_symbolic_and_python_user_functions_give_identical_histories(law, transverse):
    # Same operations in the same order (libm's pow in both for the exact transverse law's
    # Newton steps): the histories agree bit for bit.
    system = quad30(**{"model.cable_law": law, "model.transverse_law": transverse})
    sym = solve(system, "DOPRI5", t_end=0.5)
    py = solve(system, "DOPRI5", t_end=0.5, uf="python")
    assert sym.status is Status.SUCCESS and py.status is Status.SUCCESS
    np.testing.assert_array_equal(sym.times, py.times)
    np.testing.assert_array_equal(sym.coordinates, py.coordinates)
    np.testing.assert_array_equal(sym.velocities, py.velocities)
    np.testing.assert_array_equal(sym.member_forces, py.member_forces)


# ------------------------------------------------------------------ the default run

def test_default_run_shape_and_physics(system, default_run):
    run = default_run
    assert run.status is Status.SUCCESS, run.message
    assert run.engine == "multibody" and run.method == "DOPRI5"
    assert run.settings["uf"] == "symbolic" and run.settings["rtol"] == 1e-10
    n_t = len(run.times)
    assert run.coordinates.shape == (n_t, 8) and run.velocities.shape == (n_t, 8)
    assert run.member_forces.shape == (n_t, 6)
    assert np.all(np.diff(run.times) > 0)            # the phase boundary is kept once
    assert run.times[0] == 0.0 and run.times[-1] == pytest.approx(60.0)
    theta = rotation_deg(system, run.coordinates)
    k = int(np.argmax(np.abs(theta)))
    assert 10.0 < abs(theta[k]) < 90.0 and 0.5 <= run.times[k] <= 2.5
    peak = np.unravel_index(np.argmax(np.abs(run.member_forces)), run.member_forces.shape)
    assert 0.015 <= run.times[peak[0]] <= 0.055
    assert run.stats["steps"] > 0 and run.wall_time_s > 0


def test_default_settings_are_converged(system, default_run):
    # Against a 10x tighter run: max rotation within 0.01 deg, peak member force within 0.1 %.
    tight = solve(system, rtol=1e-11, atol=1e-11)
    assert tight.status is Status.SUCCESS
    theta_d = np.max(np.abs(rotation_deg(system, default_run.coordinates)))
    theta_t = np.max(np.abs(rotation_deg(system, tight.coordinates)))
    assert abs(theta_d - theta_t) < 0.01
    peak_d = np.max(np.abs(default_run.member_forces))
    peak_t = np.max(np.abs(tight.member_forces))
    assert abs(peak_d - peak_t) < 1e-3 * peak_t


def test_run_is_silent(system, tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    solve(system, "GeneralizedAlpha", step=1e-3, t_end=0.05)
    solve(system, "GeneralizedAlpha", step=1e-2, t_end=0.05,
          options={"newton.maxIterations": 1, "adaptiveStep": False})     # a failing run
    static_equilibrium(system, np.zeros(8))
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert list(tmp_path.iterdir()) == []             # no solution/ folder, no sensor files
    assert exu.config.printToConsole is True


@pytest.mark.parametrize("method", list(METHODS))
def test_every_method_runs(system, method):
    run = solve(system, method, t_end=0.05)
    assert run.status is Status.SUCCESS, run.message
    assert run.times[-1] == pytest.approx(0.05)


# ------------------------------------------------------------------ failure is data

def test_explicit_blow_up_is_diverged_not_success(system):
    run = solve(system, "ExplicitEuler", step=0.01, t_end=2.0)   # Exudyn itself reports success
    assert run.status is Status.DIVERGED
    assert "non-finite" in run.message or "runaway" in run.message


def test_adaptive_blow_up_stops_instead_of_hanging():
    # Without the post-step guard, ODE23 at absurd tolerances blows up and then rejects its
    # minimum step forever (no timeout can stop it): run in a subprocess so a regression fails
    # instead of hanging the suite.
    code = ("from reference.scene import preset; from reference.lumping import lump; "
            "from multibody.solve import solve; "
            "r = solve(lump(preset('quad').with_({'ice.thickness': 0.06})), 'ODE23', "
            "rtol=100.0, atol=100.0); print(r.status.value)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, preexec_fn=cpu_limited(60))
    assert done.stdout.strip() == "diverged", done.stderr


def test_implicit_stop_is_solver_stopped_with_partial_history(system):
    run = solve(system, "GeneralizedAlpha", step=1e-3, t_end=1.0,
                options={"newton.relativeTolerance": 1e-30, "newton.absoluteTolerance": 1e-30})
    assert run.status is Status.SOLVER_STOPPED
    assert "minimum step size" in run.message        # Exudyn's own reason
    assert 1 < len(run.times) and run.times[-1] < 1.0
    assert run.coordinates.shape == (len(run.times), 8)


def test_timeout(system):
    run = solve(system, "RK44", step=1e-5, uf="python", timeout=0.05)
    assert run.status is Status.TIMEOUT
    assert 0.0 < run.times[-1] < 60.0
    assert exu.special.solver.timeout == -1.0        # the global limit is reset


def test_unknown_method_lists_valid_names(system):
    with pytest.raises(MethodError, match="DOPRI5") as info:
        solve(system, "RK45")
    assert isinstance(info.value, ValueError)
    for name in METHODS:
        assert name in str(info.value)


def test_bad_options_are_rejected(system):
    with pytest.raises(MethodError, match="generalizedAlpha.spectralRadiuss"):
        solve(system, "GeneralizedAlpha", options={"generalizedAlpha.spectralRadiuss": 0.5})
    with pytest.raises(MethodError, match="step"):
        solve(system, "RK44", step=-1.0)
    with pytest.warns(UserWarning, match="ignored"):
        solve(system, "RK44", step=1e-3, rtol=1e-6, t_end=0.01)


# ------------------------------------------------------------------ statics and linearisation

def test_static_equilibrium_has_zero_residual(system, default_run):
    q, _ = static_equilibrium(system, default_run.final_coordinates)
    scale = np.max(system.weight)
    assert np.max(np.abs(closed_form_forces(system, q))) < 1e-9 * scale
    assert np.max(np.abs(static_residual(system, q))) < 1e-8 * scale
    # The run has settled: its end state is the equilibrium to well under a millimetre.
    assert np.max(np.abs(q - default_run.final_coordinates)) < 1e-6
    assert static_equilibrium(system, q, uf="python")[0] == pytest.approx(q, abs=1e-9)


def test_static_failure_raises(system):
    # From 1000 km below the span Newton runs away; the plausibility check must catch it.
    # (From -1e3 m it finds a genuine, other equilibrium with zero residual: not a failure.)
    start = np.zeros(8)
    start[-1] = 1e6
    with pytest.raises(StaticSolveError, match="static solver"):
        static_equilibrium(system, start)


def test_eigenvalues_match_closed_form_linearisation(system, default_run):
    q, _ = static_equilibrium(system, default_run.final_coordinates)
    mass, stiff, damp = linearized_system(system, q)
    np.testing.assert_allclose(np.diag(mass), np.concatenate([system.mass, system.mass]))
    h = 1e-6
    k_ref = -np.column_stack([(closed_form_forces(system, q + h * e)
                               - closed_form_forces(system, q - h * e)) / (2 * h)
                              for e in np.eye(8)])
    assert np.max(np.abs(stiff - k_ref)) < 1e-5 * np.max(np.abs(k_ref))
    undamped = eigenvalues(system, q, damped=False)
    omega_ref = np.sqrt(np.linalg.eigvals(np.linalg.solve(mass, k_ref)).real)
    np.testing.assert_allclose(np.sort(np.abs(undamped.imag))[::2], np.sort(omega_ref),
                               rtol=1e-5)
    assert np.max(np.abs(undamped.real)) < 1e-6 * np.max(np.abs(undamped))
    damped = eigenvalues(system, q)
    assert damped.shape == (16,) and np.all(damped.real < 0)   # a damped, stable equilibrium


# ------------------------------------------------------------------ independence

ALLOWED_REFERENCE = {"reference.scene", "reference.cable", "reference.lumping", "reference.result",
                     "reference.common", "reference.sampling", "reference.frame_system",
                     # The span with frames: the shared system (numbers only).
                     "reference.span_frame_system",
                     # Where the frame's stops ring: a sampling rule each engine applies to its
                     # own histories (like reference.sampling), no equations of motion.
                     "reference.frame_rings"}


def test_multibody_imports_only_shared_reference_modules():
    for path in sorted((ROOT / "multibody").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                names = [node.module or ""]
                if node.module == "reference":
                    names = [f"reference.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                if name == "reference" or name.startswith("reference."):
                    assert name in ALLOWED_REFERENCE, f"{path.name} imports {name}"
            if isinstance(node, ast.ImportFrom):
                assert all(a.name != "*" for a in node.names), f"star import in {path.name}"
