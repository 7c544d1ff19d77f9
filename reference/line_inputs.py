"""The line as engineers give it: a catalogue conductor, the bare state as a sag, a tension or
a fraction of RTS, and the ``--ice-mm`` flag's unit-slip check.

These rules read several keys at once (a conductor name supplies five; one of three keys gives
the bare state), so they stand apart from the per-key table of :mod:`reference.parameters`.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from reference import cable, conductors, units
from reference.common import short_repr
from reference.parameters import (BARE_STATE_KEYS, BY_KEY, DEFAULT_CONDUCTOR,
                                  MAX_ICE_THICKNESS_M, SAG_RATIO_RANGE, SceneError)

def bare_state_key(values: Mapping[str, Any]) -> str:
    """The one bare-state key given (span.bare_sag if none), or SceneError naming two."""
    given = [k for k in BARE_STATE_KEYS if values.get(k) is not None]
    if len(given) > 1:
        raise SceneError(f"{given[0]} = {values[given[0]]!r} and {given[1]} = {values[given[1]]!r}: "
                         f"give exactly one of {', '.join(BARE_STATE_KEYS)} (the bare state)")
    return given[0] if given else "span.bare_sag"


def conductor_defaults(values: Mapping[str, Any]) -> tuple[str, dict[str, float]]:
    """The conductor name (catalogue spelling) and the catalogue values it supplies."""
    name = values.get("conductor.name", DEFAULT_CONDUCTOR)
    if not isinstance(name, str) or not name.strip():
        raise SceneError(f"conductor.name = {name!r}: must be a conductor name, e.g. 'Drake'")
    row = conductors.find(name)
    if row is not None:
        return row.name, row.values
    missing = [k for k in conductors.CATALOGUE_KEYS if k not in values]
    if missing:
        raise SceneError(f"conductor.name = {name!r}: not in the catalogue; "
                         f"{conductors.unknown_name_hint(name)} (a conductor of your own needs "
                         f"{', '.join(missing)})")
    return name.strip(), {}


def bare_tension(scene: Mapping[str, Any]) -> float:
    """The bare horizontal tension H_0 [N] from whichever bare-state key the scene gives.

    ``span.bare_tension`` is H_0 itself; ``span.bare_tension_rts`` is H_0 / RTS (taken as the
    horizontal tension: at a sag of 3 % of the span the support tension is 0.7 % higher);
    ``span.bare_sag`` gives H_0 = q_0 L^2 / (8 f_0) (docs/model.md §2).

    Parameters
    ----------
    scene : Scene or mapping of validated values
    """
    if scene["span.bare_tension"] is not None:
        return scene["span.bare_tension"]
    if scene["span.bare_tension_rts"] is not None:
        return scene["span.bare_tension_rts"] * scene["conductor.rated_tensile_strength"]
    q0 = scene["conductor.mass_per_length"] * scene["environment.gravity"]
    return cable.bare_tension(q0, scene["span.length"], scene["span.bare_sag"])


def check_bare_state(v: Mapping[str, Any]) -> None:
    """The bare sag, given or implied by a tension, is a shallow but real sag."""
    key = bare_state_key(v)
    span = v["span.length"]
    q0 = v["conductor.mass_per_length"] * v["environment.gravity"]
    h0 = bare_tension(v)
    sag = v[key] if key == "span.bare_sag" else cable.sag(q0, span, h0)
    low, high = SAG_RATIO_RANGE
    if key == "span.bare_sag" and sag >= high * span:
        raise SceneError(
            f"span.bare_sag = {sag!r}: must be < span.length/4 = {high * span:g} m (the parabolic "
            f"cable statics need a shallow cable){_bare_state_hint(key, sag, span)}")
    if not low * span <= sag < high * span:
        raise SceneError(
            f"{key} = {v[key]!r}: gives a bare sag of {sag:.4g} m = {100 * sag / span:.3g} % of "
            f"span.length; must be in [{100 * low:g} %, {100 * high:g} %) (a shallow but real "
            f"cable){_bare_state_hint(key, v[key], span, q0=q0, rts=v['conductor.rated_tensile_strength'])}")
    if h0 >= v["conductor.rated_tensile_strength"]:
        raise SceneError(
            f"{key} = {v[key]!r}: gives H_0 = {h0:.4g} N, at or above conductor."
            f"rated_tensile_strength = {v['conductor.rated_tensile_strength']:g} N")


def _bare_state_hint(key: str, value: float, span: float, q0: float = 0.0, rts: float = 0.0) -> str:
    """The slip hint of a bare-state key, judged by the sag ratio its slip reading would give."""
    param = BY_KEY[key]
    low, high = SAG_RATIO_RANGE
    for slip in param.slips:
        read = value * units.factor(slip, param.unit)
        if key == "span.bare_sag":
            sag = read
        elif key == "span.bare_tension":
            sag = cable.sag(q0, span, read)
        else:
            sag = cable.sag(q0, span, read * rts) if read > 0 else math.inf
        if low * span <= sag < high * span:
            return f"; did you mean {value:g} {slip}?"
    return ""


MIN_ICE_FLAG_MM = 0.5
"""``--ice-mm`` below this (and above 0) is read as metres typed into a millimetre flag."""


def ice_thickness_from_mm(value_mm: float) -> float:
    """The ``--ice-mm`` flag in metres, refusing a value that looks like metres typed as mm.

    Parameters
    ----------
    value_mm : float
        Radial ice thickness as typed [mm].

    Returns
    -------
    float
        Thickness [m]; its range is the scene's ``ice.thickness`` rule.

    Raises
    ------
    SceneError
        Not finite, or in (0, 0.5) mm: 0.025 mm of ice is nothing, 0.025 m is a design case.
    """
    try:        # a string, or an integer too large for a float (10**400), is no thickness
        finite = not isinstance(value_mm, (bool, str)) and math.isfinite(value_mm)
    except (TypeError, OverflowError):
        finite = False
    if not finite:
        raise SceneError(f"--ice-mm = {short_repr(value_mm)}: must be a finite number [mm]")
    if 0.0 < value_mm < MIN_ICE_FLAG_MM:
        hint = (f"; did you mean --ice-mm {value_mm * 1000:g}?"
                if 1.0 <= value_mm * 1000 <= 1000 * MAX_ICE_THICKNESS_M else "")
        raise SceneError(f"--ice-mm = {value_mm!r}: the flag is in millimetres; must be 0 or >= "
                         f"{MIN_ICE_FLAG_MM:g} mm{hint}")
    return value_mm / 1000.0
