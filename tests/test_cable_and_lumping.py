"""Cable statics and lumping against docs/model.md §10 and independent routes."""

import numpy as np
import pytest

from reference import cable
from reference.ode import cable_vertical_law

from conftest import lumped

# docs/model.md §10: b [mm] -> H, sag, Delta f, m_i twin, d1, d2, c_x, k_z0, (a1, a2, a3)
CHECK = {
    10: (28814, 6.229, 0.229, 367.6, 470.2, 8.97, 576.3, 1776.0, (1777.2, 746.1, 249.6)),
    30: (56714, 6.862, 0.862, 795.1, 861.4, 15.42, 1134.3, 3118.0, (3132.2, 904.1, 174.7)),
    60: (113902, 8.005, 2.005, 1860.5, 2206.3, 25.09, 2278.0, 5602.1, (5713.7, 1078.5, 109.3)),
}


def _digits(value, reference):
    """Agreement to the digits docs/model.md prints (half a unit of the last printed digit)."""
    text = f"{reference}"
    decimals = len(text.split(".")[1]) if "." in text else 0
    return abs(value - reference) <= 0.5 * 10.0**-decimals + 1e-12


@pytest.mark.parametrize("mm", sorted(CHECK))
def test_check_values_of_model_md(mm):
    s = lumped("twin", mm)
    h, f, df, m, d1, d2, cx, kz0, poly = CHECK[mm]
    iced = 0  # twin: subconductor 1 stays iced, 2 sheds
    assert abs(s.iced.tension - h) <= 0.5
    assert _digits(s.iced.sag, f) and _digits(s.sag_difference, df)
    assert _digits(s.mass[iced], m) and _digits(s.structural_damping[iced], d1)
    assert _digits(s.aero_damping[iced], d2) and _digits(s.transverse_stiffness[iced], cx)
    assert _digits(s.small_load_stiffness[iced], kz0)
    for got, want in zip(s.cable_poly[iced], poly):
        assert _digits(got, want)


def test_bare_check_values():
    s = lumped("twin", 30)
    bare = s.shed_index
    assert abs(s.bare.tension - 19375) <= 0.5 and s.bare.sag == pytest.approx(6.0)
    assert _digits(s.mass[bare], 238.7) and _digits(s.structural_damping[bare], 437.6)
    assert _digits(s.aero_damping[bare], 5.74) and _digits(s.transverse_stiffness[bare], 387.5)
    assert _digits(s.small_load_stiffness[bare], 1268.4)
    for got, want in zip(s.cable_poly[bare], (1290.3, 747.4, 260.8)):
        assert _digits(got, want)


def test_spacer_constants_and_mass_share():
    s = lumped("quad", 30)
    assert s.spacer_stiffness == pytest.approx(3.5e8)
    assert s.spacer_cubic == pytest.approx(1.167e12, rel=5e-4)
    assert s.spacer_offset == pytest.approx(-2.333e6, rel=5e-4)
    assert round(s.spacer_damping) == 7937
    for bundle, share in (("twin", 1.688), ("triple", 3.375), ("quad", 5.761)):
        sys_ = lumped(bundle, 30)
        spacer_share = sys_.mass[sys_.shed_index] - 0.5 * 2.37 * 200.0
        assert _digits(spacer_share, share)


def test_spacer_law_is_continuous_and_c1_at_the_knee():
    from reference.ode import spacer_law
    s = lumped("quad", 30)
    d0 = s.critical_elongation
    f, k = spacer_law(s, np.array([d0 * (1 - 1e-9), d0 * (1 + 1e-9), -d0 * (1 - 1e-9), -d0 * (1 + 1e-9)]))
    assert f[0] == pytest.approx(f[1], rel=1e-7) and f[2] == pytest.approx(f[3], rel=1e-7)
    assert k[0] == pytest.approx(k[1], rel=1e-7) and f[0] == pytest.approx(-f[2])


@pytest.mark.parametrize("mm", [0, 30, 60])
def test_small_load_stiffness_matches_slope_of_exact_law(mm):
    s = lumped("twin", mm)
    st = s.iced
    ea = 67.6e9 * 747.1e-6
    eps = 1e-5
    slope = (cable.point_load_from_displacement(eps, st.weight_per_length, 200.0, st.tension, ea)
             - cable.point_load_from_displacement(-eps, st.weight_per_length, 200.0, st.tension, ea)) / (2 * eps)
    assert slope == pytest.approx(s.small_load_stiffness[0], rel=1e-6)


def test_exact_inverse_round_trips_the_forward_displacement():
    st = lumped("quad", 40).iced
    ea = 67.6e9 * 747.1e-6
    for w in (-1.5, -0.3, 0.2, 1.0, 2.5):
        p = cable.point_load_from_displacement(w, st.weight_per_length, 200.0, st.tension, ea)
        back = cable.point_load_displacement(p, st.weight_per_length, 200.0, st.tension, ea)
        assert back == pytest.approx(w, rel=1e-10, abs=1e-12)


def test_exact_table_matches_root_solve():
    s = lumped("quad", 30, **{"model.cable_law": "exact"})
    ea = 67.6e9 * 747.1e-6
    w = np.linspace(-2 * s.fit_half_range, 2 * s.fit_half_range, 997)
    load, _ = cable_vertical_law(s, np.column_stack([w] * 4))
    for k, st in ((0, s.iced), (3, s.bare)):
        exact = cable.point_load_from_displacement(w, st.weight_per_length, 200.0, st.tension, ea)
        assert np.max(np.abs(load[:, k] - exact)) <= 1e-6 * np.max(np.abs(exact))


def test_cubic_fit_is_close_to_the_exact_law_over_its_range():
    s = lumped("quad", 60)
    st = s.iced
    ea = 67.6e9 * 747.1e-6
    w = np.linspace(-s.fit_half_range, s.fit_half_range, 41)
    exact = cable.point_load_from_displacement(w, st.weight_per_length, 200.0, st.tension, ea)
    a1, a2, a3 = s.cable_poly[0]
    fit = a1 * w + a2 * w**2 + a3 * w**3
    assert np.max(np.abs(fit - exact)) < 0.02 * np.max(np.abs(exact))


def test_initial_state_puts_every_member_at_rest_length():
    from reference.ode import Equations, member_kinematics
    for bundle in ("twin", "triple", "quad"):
        s = lumped(bundle, 40)
        _, _, length, dl, _ = member_kinematics(Equations(s), s.q0, s.v0)
        assert np.allclose(dl, 0.0, atol=1e-15)
        assert s.q0[s.n + s.shed_index] == pytest.approx(s.sag_difference)
        assert len(s.members) == s.n * (s.n - 1) // 2


@pytest.mark.parametrize("mm", [0, 30, 60])
def test_exact_law_analytic_slope_matches_the_finite_difference(mm):
    """dP/dw by implicit differentiation against the centred difference the table used before
    (step 1e-6 R), over the table's range [-2R, 2R]."""
    s = lumped("quad", mm, **{"model.cable_law": "exact"})
    ea = 67.6e9 * 747.1e-6
    w = np.linspace(-2 * s.fit_half_range, 2 * s.fit_half_range, 41)
    eps = 1e-6 * s.fit_half_range
    for st in (s.iced, s.bare):
        _, slope = cable.point_load_and_slope(w, st.weight_per_length, 200.0, st.tension, ea)
        fd = (cable.point_load_from_displacement(w + eps, st.weight_per_length, 200.0, st.tension, ea)
              - cable.point_load_from_displacement(w - eps, st.weight_per_length, 200.0, st.tension, ea)) / (2 * eps)
        assert np.max(np.abs(slope / fd - 1)) < 1e-6


@pytest.mark.parametrize("law", ["exact", "catenary"])
def test_table_takes_the_exact_values_and_slopes_at_its_knots(law):
    s = lumped("quad", 30, **{"model.cable_law": law})
    for k, st in ((0, s.iced), (3, s.bare)):
        knots = s.cable_tables[k].knots
        load, slope = cable_vertical_law(s, np.column_stack([knots] * 4))
        exact, exact_slope = st.point_load(knots)
        assert np.allclose(load[:, k], exact, rtol=0, atol=1e-9 * np.max(np.abs(exact)))
        assert np.allclose(slope[:, k], exact_slope, rtol=1e-9)


@pytest.mark.parametrize("mm", [10, 60])
def test_catenary_table_matches_its_root_solve(mm):
    s = lumped("quad", mm, **{"model.cable_law": "catenary"})
    w = np.linspace(-2 * s.fit_half_range, 2 * s.fit_half_range, 997)
    load, _ = cable_vertical_law(s, np.column_stack([w] * 4))
    for k, st in ((0, s.iced), (3, s.bare)):
        exact, _ = st.point_load(w)
        assert np.max(np.abs(load[:, k] - exact)) <= 1e-6 * np.max(np.abs(exact))


def test_the_batched_cubic_roots_are_numpy_roots_one_cubic_at_a_time():
    # point_load_and_slope solves its cubics in one batched call: the same roots, bit for
    # bit, as numpy.roots on each (including a zero constant term, which numpy.roots splits off).
    rng = np.random.default_rng(7)
    c2, c1, c0 = rng.normal(size=(3, 200)) * [[1e5], [1e9], [1e14]]
    c0[:3] = 0.0
    batched = cable._largest_real_roots(2.0, c2, c1, c0)
    one_by_one = [cable._largest_real_root([2.0, a, b, c]) for a, b, c in zip(c2, c1, c0)]
    assert np.array_equal(batched, one_by_one)
    batched = cable._largest_real_roots(2.0, c2[3:], c1[3:], c0[3:])
    assert np.array_equal(batched, one_by_one[3:])
