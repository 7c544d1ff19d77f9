"""Two readings of docs/model.md's rules that were not keys: ice stiffness (§2), diagonal constants (§5).

Each is checked from a route of its own: the state change solved by a bracketing root finder,
the member constants written out from docs/model.md §5 with the member's length, energy
conservation, and the other engine.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from comparison.api import compare, simulate
from reference.lumping import lump
from reference.ode import Equations, mechanical_energy, spacer_law
from reference.scene import SceneError, preset
from reference.solve import solve

from conftest import lumped, run_cli

UNDAMPED = {"conductor.damping_ratio": 0.0, "spacer.damping_ratio": 0.0,
            "conductor.drag_coefficient": 0.0}


# --- model.ice_stiffness ------------------------------------------------------------------

def _composite_iced_tension(scene):
    """H_1 of docs/model.md §2's state change with EA + E_ice A_ice, by brentq on h."""
    L, g = scene["span.length"], scene["environment.gravity"]
    d, b = scene["conductor.diameter"], scene["ice.thickness"]
    mu = scene["conductor.mass_per_length"]
    ice_area = math.pi * ((d + 2 * b) ** 2 - d * d) / 4
    q0, q1 = mu * g, (mu + scene["ice.density"] * ice_area) * g
    h0 = q0 * L * L / (8 * scene["span.bare_sag"])
    ea = scene["conductor.youngs_modulus"] * scene["conductor.area"] \
        + scene["ice.youngs_modulus"] * ice_area

    def residual(h):
        return h * L / ea - L**3 / 24 * (q1**2 / (h0 + h) ** 2 - q0**2 / h0**2)
    return h0 + brentq(residual, 0.0, 10 * h0, xtol=1e-9, rtol=1e-14), q1, h0, q0, ea


@pytest.mark.parametrize("ice_mm", [10, 30, 60])
def test_composite_ice_solves_the_state_change_with_the_ice_in_ea(ice_mm):
    scene = preset("quad").with_({"ice.thickness": ice_mm / 1000,
                                  "model.ice_stiffness": "composite"})
    s = lump(scene)
    h1, q1, h0, q0, ea = _composite_iced_tension(scene)
    L = scene["span.length"]
    assert s.iced.tension == pytest.approx(h1, rel=1e-10)
    assert s.iced.axial_stiffness == pytest.approx(ea, rel=1e-14)
    assert s.sag_difference == pytest.approx(q1 * L * L / (8 * h1) - q0 * L * L / (8 * h0),
                                             rel=1e-9)
    # The small-load stiffness of docs/model.md §3's closed form, with the composite EA.
    lam2 = (q1 * L / h1) ** 2 * ea / h1
    k_z0 = 4 * h1 / L * (1 + lam2 / 12) / (1 + lam2 / 48)
    assert s.small_load_stiffness[0] == pytest.approx(k_z0, rel=1e-12)
    # The bare cable is the conductor alone, as in docs/model.md's reading.
    plain = lumped("quad", ice_mm)
    assert s.bare == plain.bare
    assert s.small_load_stiffness[s.shed_index] == plain.small_load_stiffness[s.shed_index]
    # Stiffer means a higher iced tension, a smaller sag and a smaller jump.
    assert s.iced.tension > plain.iced.tension and s.sag_difference < plain.sag_difference


@pytest.mark.parametrize("changes,needs", [
    ({"model.formulation": "span"}, "model.formulation = 'lumped'"),
    ({"model.cable_law": "catenary"}, "parabolic statics"),
])
def test_composite_ice_is_refused_where_its_model_is_not_in_use(changes, needs):
    with pytest.raises(SceneError, match="model.ice_stiffness = 'composite': needs") as err:
        preset("twin").with_({"model.ice_stiffness": "composite", **changes})
    assert needs in str(err.value)


def test_a_bad_reading_is_one_line_exit_2(capsys):
    code, out, err = run_cli(capsys, "simulate", "--bundle", "twin",
                             "--set", "model.ice_stiffness=stiff")
    assert code == 2 and out == ""
    assert err.strip().count("\n") == 0
    assert "model.ice_stiffness = 'stiff': must be one of load-only, composite" in err


# --- spacer.diagonal_constants ------------------------------------------------------------

def _hand_constants(scene, length):
    """(c_s, c_s3, c_s0) of docs/model.md §5 written out for a member of this length."""
    e_a = scene["spacer.youngs_modulus"] * scene["spacer.area"]
    dl0 = scene["spacer.critical_elongation"]
    return e_a / length, e_a / (3 * length * dl0**2), -2 * e_a * dl0 / (3 * length)


def test_member_length_constants_soften_only_the_quads_diagonals():
    scene = preset("quad").with_({"spacer.diagonal_constants": "member-length"})
    s = lump(scene)
    ls = scene["spacer.length"]
    diagonal = np.isclose(s.rest_length, math.sqrt(2) * ls)
    assert diagonal.sum() == 2 and np.isclose(s.rest_length[~diagonal], ls).all()
    d0 = scene["spacer.critical_elongation"]
    for dl in (0.4 * d0, -0.7 * d0, 3 * d0, -5 * d0):
        force, tangent = spacer_law(s, np.full(len(s.members), dl), s.member_scale)
        for k, length in enumerate(np.where(diagonal, math.sqrt(2) * ls, ls)):
            c_s, c_s3, c_s0 = _hand_constants(scene, length)
            if abs(dl) < d0:
                want, slope = c_s3 * dl**3, 3 * c_s3 * dl**2
            else:
                want, slope = np.sign(dl) * c_s0 + c_s * dl, c_s
            assert force[k] == pytest.approx(want, rel=1e-12)
            assert tangent[k] == pytest.approx(slope, rel=1e-12)


def test_member_length_constants_change_nothing_without_diagonals():
    for bundle in ("twin", "triple"):
        s = lumped(bundle, 30, **{"spacer.diagonal_constants": "member-length"})
        assert np.allclose(s.member_scale, 1.0, rtol=1e-15, atol=0)
    assert (lumped("quad", 30).member_scale == 1.0).all()


def test_member_length_constants_conserve_energy_without_damping():
    s = lumped("quad", 30, **UNDAMPED, **{"spacer.diagonal_constants": "member-length"})
    tr = solve(s, "DOP853", rtol=1e-10, atol=1e-12, t_end=2.0)
    energy = mechanical_energy(Equations(s), tr.coordinates, tr.velocities)
    assert np.max(np.abs(energy / energy[0] - 1.0)) <= 1e-8
    # The energy sees the diagonals' softer law: with the constants of l_s it is another number.
    plain = Equations(lumped("quad", 30, **UNDAMPED))
    stretched = tr.coordinates[np.argmax(np.abs(tr.member_forces).max(axis=1))]
    assert mechanical_energy(plain, stretched, 0 * stretched) \
        != pytest.approx(mechanical_energy(Equations(s), stretched, 0 * stretched), rel=1e-6)


def test_member_length_constants_are_refused_on_the_frame():
    with pytest.raises(SceneError, match=r"spacer.diagonal_constants = 'member-length': needs "
                                         r"spacer.model = 'bars', not 'frame'"):
        preset("quad").with_({"spacer.diagonal_constants": "member-length",
                              "spacer.model": "frame"})


# --- both readings in both engines ------------------------------------------------------------

@pytest.mark.parametrize("changes", [
    {"model.ice_stiffness": "composite"},
    {"spacer.diagonal_constants": "member-length"},
    {"spacer.diagonal_constants": "member-length", "model.formulation": "span",
     "span.segments": 6},
    {"model.ice_stiffness": "composite", "spacer.model": "frame"},
], ids=["ice-lumped", "diagonals-lumped", "diagonals-span", "ice-frame"])
def test_both_engines_agree_under_the_reading(changes):
    # 0.3 s: the impact (the force peak, within 0.1 s) and the start of the swing.
    result = compare(bundle="quad", ice_mm=30, changes=changes, t_end=0.3)
    assert result.passed, result.pairs[0]
    # The reading reached the model: the quad's peak force is not docs/model.md's.
    plain = simulate(bundle="quad", ice_mm=30, t_end=0.3,
                     changes={k: v for k, v in changes.items()
                              if k in ("model.formulation", "span.segments", "spacer.model")})
    ours = result.metrics[result.names[0]]["max_spacer_force_N"]
    assert ours != pytest.approx(plain.metrics["max_spacer_force_N"], rel=1e-3)
