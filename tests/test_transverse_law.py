"""``model.transverse_law = "exact"``: the transverse cable law that docs/model.md §4 linearises.

Each route checked against an independent one: the reference's closed-form root against the §3
compatibility equation solved by bracketing, its slope and potential against finite differences
and quadrature, the multibody engine's Newton steps against the closed form, the two engines'
runs against each other, and the default (linear) law against its own arithmetic, bit for bit.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad as integrate
from scipy.optimize import brentq

from comparison.agreement import ENGINE_TOLERANCES, Tolerances, compare_outcomes
from comparison.engines import MethodSpec, run
from multibody.build import build
from multibody.laws import PLAIN_MATH, TRANSVERSE_NEWTON_STEPS, cable_law, transverse_cable_load
from reference import cable
from reference.lumping import lump
from reference.ode import Equations, cable_transverse_law, mechanical_energy
from reference.scene import SceneError, preset
from reference.solve import solve

from conftest import lumped, run_cli

ROOT = Path(__file__).resolve().parents[1]

EXACT = {"model.transverse_law": "exact"}
UNDAMPED = {"conductor.damping_ratio": 0.0, "spacer.damping_ratio": 0.0,
            "conductor.drag_coefficient": 0.0}


def _states(bundle="quad", mm=30):
    s = lumped(bundle, mm)
    return {"iced": s.iced, "bare": s.bare}


def _law(state, u):
    return cable.transverse_load_and_slope(u, state.weight_per_length, state.span,
                                           state.tension, state.axial_stiffness)


def _increment_by_bracketing(state, p):
    """h from docs/model.md §3's compatibility equation with the qP term dropped, by brentq."""
    q, span, tension, ea = (state.weight_per_length, state.span, state.tension,
                            state.axial_stiffness)

    def residual(h):
        return (h * span / ea - (q**2 * span**3 / 12 + p**2 * span / 4) / (2 * (tension + h)**2)
                + q**2 * span**3 / (24 * tension**2))
    return brentq(residual, 0.0, 10.0 * tension + abs(p), xtol=1e-12, rtol=4 * np.finfo(float).eps)


@pytest.mark.parametrize("name", ["iced", "bare"])
def test_the_closed_form_satisfies_model_md_section_4(name):
    state = _states()[name]
    for u in (1e-3, 0.05, 0.3, 1.0, 2.5, 5.0):
        p, _ = _law(state, u)
        h = _increment_by_bracketing(state, p)
        # u = P L / (4 (H + h)), h of the §3 cubic without its qP term at that P.
        assert p * state.span / (4 * (state.tension + h)) == pytest.approx(u, rel=1e-11)
        assert h >= 0.0                            # the law stiffens
    assert _law(state, 0.0) == (0.0, pytest.approx(4 * state.tension / state.span, rel=1e-13))


@pytest.mark.parametrize("name", ["iced", "bare"])
def test_the_law_is_odd_stiffening_and_its_slope_is_its_derivative(name):
    state = _states()[name]
    u = np.array([-5.0, -1.3, -0.2, 0.2, 1.3, 5.0])
    load, slope = _law(state, u)
    mirrored, mirrored_slope = _law(state, -u)
    np.testing.assert_array_equal(load, -mirrored)
    np.testing.assert_array_equal(slope, mirrored_slope)
    assert np.all(np.diff(slope[3:]) > 0) and np.all(slope > 4 * state.tension / state.span)
    step = 1e-5
    numeric = (_law(state, u + step)[0] - _law(state, u - step)[0]) / (2 * step)
    np.testing.assert_allclose(slope, numeric, rtol=1e-7)


@pytest.mark.parametrize("bundle,mm", [("twin", 0), ("quad", 30), ("quad", 60), ("triple", 90)])
def test_the_plain_float_closed_form_equals_the_companion_matrix_root(bundle, mm):
    # The right-hand sides' Cardano/trigonometric root against the array form's eigenvalues,
    # on both branches of the closed form (one real root of the depressed cubic, or three).
    s = lumped(bundle, mm)
    u = np.concatenate([np.linspace(-8.0, 8.0, 321), np.geomspace(1e-9, 1.0, 40)])
    branches = set()
    for state in (s.iced, s.bare):
        constants = (state.weight_per_length, state.span, state.tension, state.axial_stiffness)
        load, slope = _law(state, u)
        scalar = np.array([cable.transverse_load_and_slope_float(float(x), *constants) for x in u])
        np.testing.assert_allclose(scalar[:, 0], load, rtol=1e-14, atol=0.0)
        np.testing.assert_allclose(scalar[:, 1], slope, rtol=1e-13, atol=0.0)
        q, span, tension, ea = constants
        g = ea * q**2 * span**2 / (24 * tension**2)
        c2 = g - tension - 2 * ea * u**2 / span**2
        branches |= set((0.25 * (2 * c2**3 / 27 - g * tension**2)**2 - c2**6 / 729 >= 0).tolist())
    assert branches == {True, False}


@pytest.mark.parametrize("name", ["iced", "bare"])
def test_the_potential_is_the_integral_of_the_load(name):
    state = _states()[name]
    constants = (state.weight_per_length, state.span, state.tension, state.axial_stiffness)
    for u in (-4.0, -0.7, 1e-4, 0.3, 2.0):
        area, _ = integrate(lambda x: _law(state, x)[0], 0.0, u, epsabs=0.0, epsrel=1e-13)
        assert cable.transverse_energy(u, *constants) == pytest.approx(area, rel=1e-10)


@pytest.mark.parametrize("bundle", ["twin", "quad"])
@pytest.mark.parametrize("mm", [0, 30, 60])
def test_the_multibody_newton_steps_equal_the_closed_form(bundle, mm):
    system = lumped(bundle, mm, **EXACT)
    u = np.linspace(-5.0, 5.0, 201)
    for i in range(system.n):
        state = system.transverse_states[i]
        law = cable_law(system, i)
        exact, _ = _law(state, u)
        newton = np.array([transverse_cable_load(PLAIN_MATH, law, float(x)) for x in u])
        np.testing.assert_allclose(newton, exact, rtol=1e-12, atol=0.0)


def test_one_newton_step_fewer_is_not_enough_on_the_bare_cable(monkeypatch):
    # The step count is measured, not idle: one fewer leaves ~2e-8 at 5 m.
    import multibody.laws as laws

    system = lumped("quad", 30, **EXACT)
    i = system.shed_index
    exact, _ = _law(system.transverse_states[i], 5.0)
    monkeypatch.setattr(laws, "TRANSVERSE_NEWTON_STEPS", TRANSVERSE_NEWTON_STEPS - 1)
    fewer = laws.transverse_cable_load(PLAIN_MATH, cable_law(system, i), 5.0)
    assert abs(fewer / exact - 1.0) > 1e-9


@pytest.mark.parametrize("uf", ["symbolic", "python"])
def test_the_exudyn_cable_tie_uses_the_exact_law(uf):
    system = lumped("quad", 30, **EXACT)
    model = build(system, uf=uf)
    for i in (0, system.shed_index):
        f = model.cable_functions[i]
        call = f.Evaluate if uf == "symbolic" else f
        for x in (-4.0, -0.3, 0.0, 0.2, 1.1, 5.0):
            got = call(model.mbs, 0.0, 0, [x, 0.0, 0.0], [0.0] * 3, [0.0] * 3, [0.0] * 3,
                       [0.0] * 3)
            # Exudyn applies -f on the node: f_x = +P_x(x) with the damping at rest zero.
            exact, _ = _law(system.transverse_states[i], x)
            assert got[0] == pytest.approx(exact, rel=1e-12, abs=1e-9)


def test_the_linear_default_is_unchanged_bit_for_bit():
    default = lumped("quad", 30)
    explicit = lumped("quad", 30, **{"model.transverse_law": "linear"})
    assert default.transverse_states is None and default.transverse_law == "linear"
    a = solve(default, "LSODA", t_end=3.0)
    b = solve(explicit, "LSODA", t_end=3.0)
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.coordinates, b.coordinates)
    np.testing.assert_array_equal(a.member_forces, b.member_forces)
    # The linear law is c_x x in every route, the arithmetic it had before the key existed.
    x = np.random.default_rng(3).normal(0, 0.3, (6, default.n))
    load, slope = cable_transverse_law(default, x)
    np.testing.assert_array_equal(load, default.transverse_stiffness * x)
    np.testing.assert_array_equal(slope, np.broadcast_to(default.transverse_stiffness, x.shape))
    one_state = Equations(default).one_state
    assert one_state.transverse is None
    assert one_state._transverse(x[0].tolist())[0] == (default.transverse_stiffness * x[0]).tolist()
    for i in range(default.n):
        law = cable_law(default, i)
        assert law.transverse is None
        assert transverse_cable_load(PLAIN_MATH, law, x[0, i]) == law.transverse_stiffness * x[0, i]


@pytest.mark.parametrize("bundle", ["twin", "quad"])
def test_both_engines_agree_under_the_exact_law(bundle):
    scene = preset(bundle).with_({"ice.thickness": 0.03, **EXACT})
    ref = run(scene, MethodSpec("reference", "LSODA", {"t_end": 3.0}))
    mb = run(scene, MethodSpec("multibody", "DOPRI5", {"t_end": 3.0}))
    assert ref.ok and mb.ok, (ref.static_message, mb.static_message)
    (pair,) = compare_outcomes([ref, mb], Tolerances())
    assert pair.passed, pair.failures()
    # The engines agree far more closely than the law changes the run: the agreement is on
    # the exact law, not on a key both ignore.
    linear = run(scene.with_({"model.transverse_law": "linear"}),
                 MethodSpec("multibody", "DOPRI5", {"t_end": 3.0}))
    key = "max_transverse_amplitude_m"
    change = abs(linear.metrics[key] - mb.metrics[key])
    assert change > 20 * abs(ref.metrics[key] - mb.metrics[key])


def test_both_engines_agree_on_the_frame_model_under_the_exact_law():
    scene = preset("quad").with_({"spacer.model": "frame", **EXACT})
    outcomes = [run(scene, MethodSpec("reference", "LSODA", {"t_end": 0.3})),
                run(scene, MethodSpec("multibody", "GeneralizedAlpha", {"t_end": 0.3}))]
    (pair,) = compare_outcomes(outcomes, ENGINE_TOLERANCES)
    assert pair.passed, pair.failures()
    frame_states = outcomes[0].system.cables.transverse_states
    assert frame_states is not None and len(frame_states) == 4


def test_the_span_formulation_refuses_the_exact_law():
    with pytest.raises(SceneError) as info:
        preset("quad").with_({"model.formulation": "span", **EXACT})
    message = str(info.value)
    assert "model.transverse_law = 'exact'" in message
    assert "model.formulation = 'lumped'" in message and "lumped formulation" in message
    preset("quad").with_({"model.formulation": "span", "model.transverse_law": "linear"})


@pytest.mark.parametrize("bundle", ["twin", "quad"])
def test_energy_is_conserved_without_damping_under_the_exact_law(bundle):
    s = lump(preset(bundle).with_({"ice.thickness": 0.03, **UNDAMPED, **EXACT}))
    eq = Equations(s)
    tr = solve(s, "DOP853", rtol=1e-10, atol=1e-12, t_end=2.0)
    energy = mechanical_energy(eq, tr.coordinates, tr.velocities)
    assert np.max(np.abs(energy / energy[0] - 1.0)) <= 1e-8
    # The linear potential on the same history is not conserved: the test sees the law.
    linear = lump(preset(bundle).with_({"ice.thickness": 0.03, **UNDAMPED}))
    wrong = mechanical_energy(Equations(linear), tr.coordinates, tr.velocities)
    assert np.max(np.abs(wrong / wrong[0] - 1.0)) > 1e-6


def test_explain_names_the_transverse_law(capsys):
    code, out, _ = run_cli(capsys, "explain", "--bundle", "quad", "--ice-mm", "30")
    assert code == 0 and "transverse law: linear, F_cx = -c_x x" in out
    code, out, _ = run_cli(capsys, "explain", "--bundle", "quad", "--ice-mm", "30",
                           "--set", "model.transverse_law=exact")
    s = lumped("quad", 30)
    iced, bare = (4 * st.tension / st.span for st in (s.iced, s.bare))
    assert code == 0 and "transverse law: exact P_x(x)" in out
    assert f"iced {iced:.1f} (c_x {iced:.1f}), bare {bare:.1f} (c_x {bare:.1f})" in out


def test_the_numbers_docs_model_md_states_for_the_exact_law():
    text = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")
    s = lumped("quad", 30)
    excess = {(name, u): 100 * (_law(state, u)[0] / (4 * state.tension / state.span * u) - 1)
              for name, state in (("iced", s.iced), ("bare", s.bare)) for u in (0.3, 0.8)}
    assert [round(excess[k], 3) for k in (("iced", 0.3), ("bare", 0.3))] == [0.061, 0.087]
    assert [round(excess[k], 2) for k in (("iced", 0.8), ("bare", 0.8))] == [0.43, 0.62]
    assert "0.061 % on the iced cables\nand 0.087 % on the bare one (0.43 % and 0.62 % at 0.8 m" in text
    # The runs: 60 s of the reference engine's default, as simulate --json reports them.
    rotation = {}
    for law in ("linear", "exact"):
        out = run(preset("quad").with_({"ice.thickness": 0.03, "model.transverse_law": law}),
                  MethodSpec("reference", "LSODA", {}))
        rotation[law] = (round(out.metrics["max_rotation_deg"], 3),
                         round(out.metrics["static_rotation_deg"], 3),
                         round(out.metrics["max_spacer_force_N"], 2))
    assert rotation == {"linear": (51.636, 42.528, 2822.65), "exact": (51.63, 42.522, 2822.65)}
    assert "51.630° against\n51.636°, static 42.522° against 42.528°" in text
