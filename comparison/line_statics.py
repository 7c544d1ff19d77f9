"""The line's cable statics, the numbers an engineer checks first, for every report.

Iced and bare horizontal tension H [N] and in % of the conductor's rated tensile strength,
iced and bare mid-span sag [m] and their difference Delta f [m], from the lumped system's cable
statics (docs/model.md §2; the elastic catenary's with ``model.cable_law = "catenary"``), the
very values ``explain`` prints.  A span scene gets them from its lumped twin: the span chain
hangs as the discrete catenary of the same cable, whose own Delta f the span run reports as
``sag_difference_m``.
"""

from __future__ import annotations

from typing import Any

from reference.conductors import tension_in_rts
from reference.lumping import lump
from reference.scene import Scene

LINE_STATICS_KEYS = ("iced_tension_N", "bare_tension_N", "iced_tension_rts_percent",
                     "bare_tension_rts_percent", "iced_sag_m", "bare_sag_m", "sag_difference_m")
"""The keys of :func:`line_statics`, in the order reports print them."""


def line_statics(scene: Scene) -> dict[str, Any]:
    """The cable statics of the scene's line (lumped system, docs/model.md §2).

    Returns
    -------
    dict
        :data:`LINE_STATICS_KEYS`: tensions [N] and [% RTS], sags and Delta f [m].
    """
    if scene["model.formulation"] != "lumped":
        # The line's statics do not depend on how the ice sheds or on the section's other
        # spans: the lumped twin sheds at once, in one span (the only scene it can express).
        scene = scene.with_({"model.formulation": "lumped", "shedding.mode": "instant",
                             "section.spans": 1, "shedding.span": 1})
    system = lump(scene)
    return {
        "iced_tension_N": float(system.iced.tension),
        "bare_tension_N": float(system.bare.tension),
        "iced_tension_rts_percent": tension_in_rts(scene, system.iced.tension),
        "bare_tension_rts_percent": tension_in_rts(scene, system.bare.tension),
        "iced_sag_m": float(system.iced.sag),
        "bare_sag_m": float(system.bare.sag),
        "sag_difference_m": float(system.sag_difference),
    }


def statics_sentence(values: dict[str, Any]) -> str:
    """One sentence of the statics: ``"H iced 61.2 kN (43.8 % RTS), bare 28.0 kN (20.0 %) ..."``."""
    return (f"H iced {values['iced_tension_N'] / 1000:.1f} kN "
            f"({values['iced_tension_rts_percent']:.1f} % RTS), bare "
            f"{values['bare_tension_N'] / 1000:.1f} kN ({values['bare_tension_rts_percent']:.1f} % "
            f"RTS); sag iced {values['iced_sag_m']:.2f} m, bare {values['bare_sag_m']:.2f} m; "
            f"Δf {values['sag_difference_m']:.2f} m")
