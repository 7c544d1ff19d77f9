"""Every scene input declared once: key, default, unit, rule, plausible range and meaning.

The table :data:`PARAMETERS` is the one place a key is defined (in the order of docs/model.md
§9, then the span formulation's of §13 and the design checks); :mod:`reference.scene` validates
values against it, ``spacer-xcheck keys`` prints it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

from reference import units

BUNDLES: dict[str, int] = {"single": 1, "twin": 2, "triple": 3, "quad": 4}
"""Bundle name -> number of subconductors n."""

DEFAULT_SHEDDING: dict[str, int] = {"single": 1, "twin": 2, "triple": 3, "quad": 4}
"""docs/model.md §1 [choice]: a bottom subconductor sheds (1-based index); the single
conductor of docs/model.md §16 sheds itself."""

MAX_ICE_THICKNESS_M = 0.2
"""Upper bound of ``ice.thickness`` [m]: radial glaze beyond 200 mm is outside any design code."""

# Inputs as engineers give them: a named conductor, the bare state as sag, tension or % RTS,
# plausible ranges that catch unit slips (28.1 typed for a diameter in mm).
DEFAULT_CONDUCTOR = "Bersfort"
"""The source paper's conductor; its catalogue row holds the docs/model.md §9 values."""

BARE_STATE_KEYS = ("span.bare_sag", "span.bare_tension", "span.bare_tension_rts")
"""Exactly one of these gives the bare state; span.bare_sag = 6 m when none is given."""

SAG_RATIO_RANGE = (0.001, 0.25)
"""Plausible bare sag / span [-]: 0.1 % is a bar, not a cable; span/4 is the shallow-cable limit
of the parabolic statics (the upper end is a hard rule of docs/model.md §2)."""

CABLE_LAWS = ("polynomial", "exact", "catenary")
CABLE_DAMPINGS = ("paper", "modal")
ICE_STIFFNESSES = ("load-only", "composite")
"""``model.ice_stiffness``: ice adds load only (docs/model.md §2 [choice], default), or the iced
cable stretches as conductor and ice together, EA + E_ice A_ice (an alternative reading)."""
SPACER_DAMPING_MODULI = ("secant", "youngs")
DIAGONAL_CONSTANTS = ("spacer-length", "member-length")
"""``spacer.diagonal_constants``: every member's law built with l_s (docs/model.md §5 [choice],
default), or each member's with its own rest length (the quad's diagonals sqrt(2) l_s)."""
TRANSVERSE_LAWS = ("linear", "exact")
"""``model.transverse_law``: docs/model.md §4's linearised c_x = 4H/L (default), or the exact
P_x(u) it linearises (lumped formulation only)."""
FIT_RANGE_NAMES = ("auto", "delta-f")
"""Named values of ``model.fit_half_range``: max(1 m, 2 Delta f) (default), or Delta f itself."""
FORMULATIONS = ("lumped", "span")
SPACER_MODELS = ("bars", "frame")
"""``spacer.model``: the paper's axial bars (docs/model.md §5) or the rigid frame with hinged
arms (§15)."""
# The frame's keys whose default is derived from other keys (docs/model.md §15): None means
# "derive it", and reference.frame_system works the value out.
DERIVED_KEYS = ("spacer.frame_mass", "spacer.frame_inertia", "spacer.arm_mass",
                "spacer.block_angle_deg", "spacer.stop_stiffness")
SPAN_DAMPINGS = ("lumped-equivalent", "modal")
LINK_LAWS = ("tension-only", "linear")
"""docs/model.md §16: a link cannot push (default), or the §13 linear law as a reading."""
SHEDDING_MODES = ("instant", "propagating")
"""docs/model.md §16: all ice at t = 0, or a wave along the span (span formulation only)."""
# Design checks (comparison/design.py): optional, None = not given.
DESIGN_KEYS = ("spacer.rated_load", "model.rotation_limit_deg")
"""Keys that judge a run, not drive it; None means "not given" (no utilisation / the bundle's
own limit)."""
OPTIONAL_KEYS = BARE_STATE_KEYS + DESIGN_KEYS + DERIVED_KEYS
"""Keys whose value may be None."""
DAMPING_RATIO_MAX = 10.0
"""Upper bound of the damping ratios [-]: ten times critical is far past any dashpot's reading;
beyond it the damping constants grow without limit (1e308 overflows them)."""
POSITION_GRID_TOLERANCE = 1e-9
"""How far s N may be from an integer for a spacer position s to count as on the node grid."""


class SceneError(ValueError):
    """A scene input breaks a rule; the message names key, value and rule."""


@dataclass(frozen=True)
class Parameter:
    """One scene input.

    Parameters
    ----------
    key : str
        Dotted name, e.g. ``"conductor.diameter"``.
    default : object
        Value of the paper's case (docs/model.md §9).
    unit : str
        SI unit, ``"-"`` for dimensionless, ``""`` for names.
    rule : str
        Human-readable rule, used verbatim in error messages.
    check : callable
        ``check(value) -> bool`` for a value already of the right type.
    kind : type
        ``float``, ``int``, ``str`` or ``tuple`` (of floats: a TOML array, or ``V1,V2,...`` on
        the command line); ``float`` also accepts int.
    doc : str
        One line of meaning.
    plausible : (float, float) or None
        Range [unit] a real line's value lies in; outside it is an error (a unit slip, mostly).
    slips : tuple of str
        Units a person may have typed the number in (``("mm", "in")``): the error then asks
        "did you mean 28.1 mm?" when that reading lands in ``hint_range``.
    hint_range : (float, float) or None
        Where a slip reading must land to be suggested [unit]; default ``plausible``.
    """

    key: str
    default: Any
    unit: str
    rule: str
    check: Callable[[Any], bool]
    kind: type
    doc: str
    plausible: tuple[float, float] | None = None
    slips: tuple[str, ...] = ()
    hint_range: tuple[float, float] | None = None

    def slip_hint(self, value: float) -> str:
        """``"; did you mean 28.1 mm?"`` or ``""`` (see ``slips``)."""
        low, high = self.hint_range or self.plausible or (-math.inf, math.inf)
        return units.slip_hint(value, self.unit, self.slips, low, high) if self.slips else ""

    def full_rule(self) -> str:
        """The rule and the plausible range, as ``keys`` prints them."""
        if self.plausible is None:
            return self.rule
        low, high = self.plausible
        return f"{self.rule}; plausible in [{low:g}, {high:g}] {self.unit}"


def _positive(v: float) -> bool:
    return v > 0.0


def _non_negative(v: float) -> bool:
    return v >= 0.0


def _fraction(v: float) -> bool:
    return 0.0 < v <= 1.0


def _p(key, default, unit, doc, rule="must be > 0", check=_positive, kind=float, **plausibility):
    return Parameter(key, default, unit, rule, check, kind, doc, **plausibility)


def _even_segments(v: int) -> bool:
    return v >= 2 and v % 2 == 0


def _distinct_fractions(v: tuple[float, ...]) -> bool:
    return len(v) >= 1 and len(set(v)) == len(v) and all(0.0 < s < 1.0 for s in v)


PARAMETERS: tuple[Parameter, ...] = (
    _p("conductor.name", DEFAULT_CONDUCTOR, "", "catalogue conductor (reference/conductors.csv) "
       "that sets D, A, mu, E and RTS; keys given explicitly override it",
       "must be a catalogue name, or any name with all five catalogue keys given",
       lambda v: True, str),
    _p("conductor.diameter", 0.0356, "m", "bare conductor diameter D",
       plausible=(0.005, 0.08), slips=("mm", "in")),
    _p("conductor.area", 747.1e-6, "m^2", "conductor cross-section A",
       plausible=(10e-6, 2500e-6), slips=("mm^2",)),
    _p("conductor.mass_per_length", 2.37, "kg/m", "bare mass per length mu",
       plausible=(0.03, 10.0), slips=("kg/km", "g/m")),
    _p("conductor.youngs_modulus", 67.6e9, "Pa", "conductor Young's modulus E",
       plausible=(20e9, 250e9), slips=("GPa", "MPa")),
    _p("conductor.rated_tensile_strength", 180e3, "N", "rated tensile strength RTS "
       "(Bersfort: estimated, unverified; see conductors.csv)",
       plausible=(1e3, 2e6), slips=("kN",)),
    _p("conductor.damping_ratio", 0.02, "-", "structural damping ratio xi_c",
       "must be >= 0", _non_negative, plausible=(0.0, DAMPING_RATIO_MAX), slips=("%",)),
    _p("conductor.drag_coefficient", 1.25, "-", "drag coefficient C_D",
       "must be >= 0", _non_negative, plausible=(0.0, 5.0)),
    _p("span.length", 200.0, "m", "span length L",
       plausible=(5.0, 3000.0), slips=("km", "mm")),
    _p("span.bare_sag", 6.0, "m", "bare mid-span sag f_0 (docs/model.md §9 [choice]); one of the "
       "three bare-state keys", "must be > 0; sag/span in [0.1 %, 25 %)",
       slips=("mm", "cm")),
    _p("span.bare_tension", None, "N", "bare horizontal tension H_0, instead of the sag",
       "must be > 0; the sag it gives in [0.1 %, 25 %) of the span", slips=("kN",)),
    _p("span.bare_tension_rts", None, "-", "bare horizontal tension as a fraction of "
       "conductor.rated_tensile_strength, instead of the sag ('20 %' or 0.2)",
       "must be in (0, 1)", lambda v: 0.0 < v < 1.0,
       plausible=(0.02, 0.6), slips=("%",)),
    _p("ice.thickness", 0.030, "m", "radial ice thickness b",
       f"must be in [0, {MAX_ICE_THICKNESS_M}] m",
       lambda v: 0.0 <= v <= MAX_ICE_THICKNESS_M, slips=("mm",),
       hint_range=(0.001, MAX_ICE_THICKNESS_M)),
    _p("ice.density", 900.0, "kg/m^3", "ice density rho_ice",
       plausible=(50.0, 1000.0), slips=("g/cm^3",)),
    _p("ice.youngs_modulus", 10e9, "Pa", "ice Young's modulus E_ice",
       plausible=(1e6, 1e11), slips=("GPa", "MPa")),
    _p("ice.shedding_subconductor", None, "", "1-based index of the cable that sheds "
       "(default: bottom one, twin 2 / triple 3 / quad 4)",
       "must be an integer in 1..n", lambda v: True, int),
    _p("spacer.length", 0.5, "m", "subconductor spacing l_s (member length, diagonals sqrt(2) l_s)",
       plausible=(0.1, 2.0), slips=("mm", "cm")),
    _p("spacer.area", 0.0025, "m^2", "spacer member cross-section A_s",
       plausible=(1e-7, 0.1), slips=("mm^2", "cm^2")),
    _p("spacer.density", 2700.0, "kg/m^3", "spacer density rho_s",
       plausible=(100.0, 25000.0), slips=("g/cm^3",)),
    _p("spacer.youngs_modulus", 70e9, "Pa", "spacer Young's modulus E_s",
       plausible=(1e6, 1e12), slips=("GPa", "MPa")),
    _p("spacer.damping_ratio", 0.20, "-", "spacer damping ratio xi_s",
       "must be >= 0", _non_negative, plausible=(0.0, DAMPING_RATIO_MAX), slips=("%",)),
    _p("spacer.critical_elongation", 0.01, "m", "elongation Delta l_0 where the arm blocks "
       "(docs/model.md §9 [choice])", plausible=(1e-6, 2.0), slips=("mm",)),
    _p("spacer.diagonal_constants", "spacer-length", "", "length in the member constants c_s, "
       "c_s3, c_s0: spacer-length (l_s for every member, docs/model.md §5 [choice]) or "
       "member-length (each member's own, the quad's diagonals sqrt(2) l_s; bars model)",
       f"must be one of {', '.join(DIAGONAL_CONSTANTS)}", lambda v: v in DIAGONAL_CONSTANTS, str),
    _p("environment.air_density", 1.29, "kg/m^3", "air density rho_air",
       "must be >= 0", _non_negative, plausible=(0.0, 10.0)),
    _p("environment.gravity", 9.81, "m/s^2", "gravitational acceleration g",
       plausible=(0.1, 100.0)),
    _p("model.cable_law", "polynomial", "", "cable statics and vertical law: paper's cubic fit, "
       "exact inverse of the parabola, or elastic catenary (docs/model.md §14)",
       f"must be one of {', '.join(CABLE_LAWS)}", lambda v: v in CABLE_LAWS, str),
    _p("model.cable_damping", "paper", "", "cable dashpots d_1, d_2: paper (docs/model.md §6) or "
       "modal, the first span mode's (docs/model.md §14)",
       f"must be one of {', '.join(CABLE_DAMPINGS)}", lambda v: v in CABLE_DAMPINGS, str),
    _p("model.fit_half_range", "auto", "m", "half range R of the cubic fit; 'auto' = max(1 m, "
       "2 Delta f), 'delta-f' = Delta f (the range the shedding cable moves, docs/model.md §14)",
       "must be 'auto', 'delta-f' or a number > 0 (at most 1e4 m)",
       lambda v: v in FIT_RANGE_NAMES or (not isinstance(v, str) and 0 < v <= 1e4), float),
    _p("model.modal_mass_fraction", 0.5, "-", "share of the span mass lumped at mid-span "
       "(docs/model.md §2 [choice: 1/2])", "must be in (0, 1]", _fraction),
    _p("model.ice_stiffness", "load-only", "", "axial stiffness of an iced cable: load-only (EA, "
       "ice adds load but no stiffness, docs/model.md §2 [choice]) or composite (EA + E_ice A_ice, "
       "the ice stretches with the conductor; lumped formulation, parabolic statics)",
       f"must be one of {', '.join(ICE_STIFFNESSES)}", lambda v: v in ICE_STIFFNESSES, str),
    _p("model.spacer_damping_modulus", "secant", "", "modulus in d_s: secant E_s/3 (docs/model.md §5) "
       "or E_s (alternative reading)",
       f"must be one of {', '.join(SPACER_DAMPING_MODULI)}",
       lambda v: v in SPACER_DAMPING_MODULI, str),
    _p("model.transverse_law", "linear", "", "transverse cable spring: linear c_x = 4H/L "
       "(docs/model.md §4 [choice]) or exact, the law it linearises (lumped formulation)",
       f"must be one of {', '.join(TRANSVERSE_LAWS)}", lambda v: v in TRANSVERSE_LAWS, str),
    # The span formulation (docs/model.md §13): a chain of links per subconductor.
    _p("model.formulation", "lumped", "", "lumped masses (docs/model.md §2-7) or chains along the "
       "span (docs/model.md §13)", f"must be one of {', '.join(FORMULATIONS)}",
       lambda v: v in FORMULATIONS, str),
    _p("span.segments", 20, "-", "links N per subconductor chain (span formulation)",
       "must be an even integer >= 2", _even_segments, int),
    _p("spacer.positions", (0.5,), "-", "spacer stations as fractions of span.length, each on a "
       "node of the chain (span formulation)",
       "must be distinct fractions in (0, 1), at least one", _distinct_fractions, tuple),
    _p("model.span_damping", "lumped-equivalent", "", "cable damping of the chain nodes: "
       "lumped-equivalent (decays like the lumped mass) or modal (docs/model.md §13 [choice])",
       f"must be one of {', '.join(SPAN_DAMPINGS)}", lambda v: v in SPAN_DAMPINGS, str),
    _p("span.axial_damping_ratio", 0.05, "-", "axial link dashpot zeta_ax (docs/model.md §13 [choice])",
       "must be >= 0", _non_negative, plausible=(0.0, DAMPING_RATIO_MAX), slips=("%",)),
    # The spacer-damper frame (docs/model.md §15): a rigid frame with one hinged arm per
    # subconductor.  Derived defaults (None) are worked out by reference.frame_system.
    _p("spacer.model", "bars", "", "the spacer as the paper's axial bars (docs/model.md §5) or as "
       "a rigid frame with hinged arms (docs/model.md §15)",
       f"must be one of {', '.join(SPACER_MODELS)}", lambda v: v in SPACER_MODELS, str),
    _p("spacer.frame_mass", None, "kg", "mass m_f of the central frame (frame model; default "
       "1/2 of the bars' spacer mass, docs/model.md §15 [choice])",
       plausible=(0.05, 200.0), slips=("g",)),
    _p("spacer.frame_inertia", None, "kg m^2", "polar inertia of the frame about its centre "
       "(frame model; default m_f r_h^2, a ring through the hinges [choice])",
       plausible=(1e-5, 100.0)),
    _p("spacer.arm_length", 0.12, "m", "arm length a, hinge to clamp (frame model, "
       "docs/model.md §15 [choice])", plausible=(0.01, 1.0), slips=("mm", "cm")),
    _p("spacer.arm_mass", None, "kg", "mass of one arm, at its midpoint (frame model; default "
       "1/2 of the bars' spacer mass / n [choice])", plausible=(0.005, 50.0), slips=("g",)),
    _p("spacer.arm_inclination_deg", 0.0, "deg", "turn of each arm from the radial direction "
       "at rest, about its clamp end, counter-clockwise seen with z up (frame model)",
       "must be in (-90, 90) deg", lambda v: -90.0 < v < 90.0),
    _p("spacer.hinge_stiffness", 1000.0, "N m/rad", "elastomer hinge stiffness K_theta "
       "(frame model; published range 1e2-1e4, docs/model.md §15 [choice])",
       plausible=(1.0, 1e6)),
    _p("spacer.block_angle_deg", None, "deg", "hinge rotation psi_b where the arm blocks on its "
       "stop (frame model; default Delta l_0 / a, 4.77 deg [choice])",
       plausible=(0.05, 60.0)),
    _p("spacer.stop_stiffness", None, "N m/rad", "extra hinge stiffness K_stop past the block "
       "angle (frame model; default c_s a^2, as stiff at the clamp as the bars' linear branch "
       "[choice])", plausible=(1.0, 1e10)),
    _p("spacer.hinge_damping", 50.0, "N m s/rad", "hinge damping c_theta (frame model; loss "
       "factor 0.3 at 1 Hz with the default stiffness [choice])", "must be >= 0",
       _non_negative, plausible=(0.0, 1e5)),
    # docs/model.md §16: links that cannot push, shedding that runs along the span.
    _p("span.link_law", "tension-only", "", "chain links: tension-only (no force, no dashpot "
       "while shorter than l_0; a cable cannot push) or linear (the §13 law, docs/model.md §16)",
       f"must be one of {', '.join(LINK_LAWS)}", lambda v: v in LINK_LAWS, str),
    _p("shedding.mode", "instant", "", "instant (all ice at t = 0) or propagating (node j sheds "
       "at |y_j - y_s| / v_s; span formulation only, docs/model.md §16)",
       f"must be one of {', '.join(SHEDDING_MODES)}", lambda v: v in SHEDDING_MODES, str),
    _p("shedding.start", 0.5, "-", "where a propagating shed starts, as a fraction of the span "
       "(0.5: from mid-span towards both supports; 0: end to end)", "must be in [0, 1]",
       lambda v: 0.0 <= v <= 1.0),
    _p("shedding.speed", 100.0, "m/s", "speed v_s of a propagating shed along the span "
       "(docs/model.md §16 [choice])", plausible=(0.1, 1e4), slips=("km/h",)),
    # docs/model.md §16: a line section of equal spans on suspension strings.
    _p("section.spans", 1, "-", "equal spans in a row, dead-ended at both ends (span formulation)",
       "must be an integer >= 1", lambda v: v >= 1, int),
    _p("section.insulator_length", 0.0, "m", "suspension string length between two spans "
       "(0: fixed supports, the one span of docs/model.md §13; 3 m is typical)", "must be >= 0",
       _non_negative, plausible=(0.0, 15.0), slips=("mm", "cm")),
    _p("section.insulator_stiffness", 1e7, "N/m", "axial stiffness of a suspension string "
       "(tension-only)", plausible=(1e4, 1e10), slips=("kN/m", "kN/mm")),
    _p("section.insulator_mass", 100.0, "kg", "mass of a suspension string, at its lower end "
       "(docs/model.md §16 [choice])", "must be >= 0", _non_negative, plausible=(0.0, 2000.0)),
    _p("shedding.span", None, "", "1-based span of the section where the ice sheds (default: "
       "the middle one, (section.spans + 1) // 2)", "must be an integer in 1..section.spans",
       lambda v: True, int),
    # Design checks: they judge a run (utilisation, roll-over), the dynamics do not see them.
    _p("spacer.rated_load", None, "N", "rated axial load of a spacer member; the peak |member "
       "force| over it is the utilisation (default: none given, no utilisation)",
       plausible=(100.0, 500e3), slips=("kN",)),
    _p("model.rotation_limit_deg", None, "deg", "rotation past which the bundle rolls over "
       "(default: 90 twin and quad, 120 triple, docs/model.md §11)",
       plausible=(10.0, 360.0)),
)
"""Every scene input, in the order of docs/model.md §9, then the span formulation's (§13)."""

BY_KEY: dict[str, Parameter] = {p.key: p for p in PARAMETERS}
KEYS: tuple[str, ...] = tuple(BY_KEY)
GROUPS: tuple[str, ...] = tuple(dict.fromkeys(k.split(".")[0] for k in KEYS))
