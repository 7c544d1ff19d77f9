"""Design checks of one run: spacer utilisation against a rated load, and roll-over.

* **Utilisation** = peak |member force| / ``spacer.rated_load`` (tension or compression, the
  §8 metric ``max_spacer_force_N``, damping force included); "pass" at or below 1.  Without a
  rated load there is no utilisation and the check says so ("no rated load").
* **Roll-over**, judged twice against the rotation limit, ``model.rotation_limit_deg`` or the
  bundle's own (90 deg twin and quad, 120 deg triple: where the geometry repeats or a
  subconductor passes another, docs/model.md §11):

  - *transient*: the bundle "rolls over" when its max rotation during the vibration passes the
    limit (``rolls_over``); it may swing back;
  - *permanent*: the bundle "stays over" when its static rotation after the vibration has
    decayed passes the limit (``stays_over``): the bundle hangs rolled over until the ice on
    the other subconductors sheds too, whatever the vibration did.

* **Formulation**: ``check_formulation`` names the formulation (``model.formulation``,
  docs/model.md §2 lumped or §13 span) whose metrics were judged.

The checks read the scene (as a :meth:`reference.scene.Scene.to_dict` mapping) and the run's
metrics; they are computed where outputs are written, so a rated load changed after a run
needs no new run to be judged (it does start one: the scene, rated load included, is the
store key).
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from comparison.bundles import ROTATION_LIMIT_DEG

DESIGN_COLUMNS = ("rotation_limit_deg", "rotation_utilisation", "rolls_over",
                  "spacer_rated_load_N", "spacer_utilisation", "spacer_check",
                  "static_rotation_utilisation", "stays_over", "check_formulation")
"""Columns the results tables append, in this order (the permanent roll-over and the
formulation came later: they follow, so the older columns keep their places)."""

NO_RATED_LOAD = "no rated load"
"""The spacer check's value when ``spacer.rated_load`` is not given."""


def rotation_limit_deg(scene: Mapping[str, Any]) -> float:
    """``model.rotation_limit_deg`` if given, else the bundle's limit [deg]."""
    given = scene.get("model.rotation_limit_deg")
    return float(given) if given is not None else ROTATION_LIMIT_DEG[scene["bundle"]]


def design_checks(scene: Mapping[str, Any], metrics: Mapping[str, float]) -> dict[str, Any]:
    """The design checks of one run, keyed by :data:`DESIGN_COLUMNS`.

    Parameters
    ----------
    scene : mapping
        ``Scene.to_dict()`` (``bundle`` and every key).
    metrics : mapping
        The run's metrics (``max_rotation_deg`` and ``static_rotation_deg`` [deg],
        ``max_spacer_force_N`` [N]).

    Returns
    -------
    dict
        ``rotation_limit_deg`` [deg]; ``rotation_utilisation`` = max rotation / limit [-];
        ``rolls_over`` "yes" / "no" ("" if the rotation is NaN); ``spacer_rated_load_N`` [N] or
        None; ``spacer_utilisation`` [-] (NaN without a rated load); ``spacer_check`` "pass",
        "fail", :data:`NO_RATED_LOAD` or "" (force is NaN); ``static_rotation_utilisation`` =
        |static rotation| / limit [-]; ``stays_over`` "yes" / "no" ("" if the static solve
        failed); ``check_formulation`` "lumped" or "span".
    """
    limit = rotation_limit_deg(scene)
    rotation = float(metrics.get("max_rotation_deg", math.nan))
    static = abs(float(metrics.get("static_rotation_deg", math.nan)))
    force = float(metrics.get("max_spacer_force_N", math.nan))
    rated = scene.get("spacer.rated_load")
    utilisation = force / rated if rated is not None else math.nan
    if rated is None:
        check = NO_RATED_LOAD
    elif math.isnan(utilisation):
        check = ""
    else:
        check = "pass" if utilisation <= 1.0 else "fail"
    return {
        "rotation_limit_deg": limit,
        "rotation_utilisation": rotation / limit,
        "rolls_over": "" if math.isnan(rotation) else ("yes" if rotation > limit else "no"),
        "spacer_rated_load_N": rated,
        "spacer_utilisation": utilisation,
        "spacer_check": check,
        "static_rotation_utilisation": static / limit,
        "stays_over": "" if math.isnan(static) else ("yes" if static > limit else "no"),
        "check_formulation": scene.get("model.formulation") or "lumped",
    }


def describe_checks(checks: Mapping[str, Any]) -> list[str]:
    """Three lines of text, each naming the formulation judged: the transient roll-over (max
    rotation), the permanent one (static rotation), the spacer against its rated load (one
    roll-over line, "not applicable", for the single conductor)."""
    form = checks.get("check_formulation") or "lumped"
    limit = f"{checks['rotation_limit_deg']:g} deg limit"
    rolls = {"yes": "ROLLS OVER (transient: it may swing back)", "no": "does not roll over",
             "": "rotation not available"}
    stays = {"yes": "STAYS OVER (permanent)", "no": "does not stay over",
             "": "static rotation not available"}
    if math.isnan(checks["rotation_limit_deg"]):   # the single conductor (docs/model.md §16)
        lines = [f"roll-over ({form}): not applicable (a single conductor has no bundle to "
                 f"roll over)"]
    else:
        lines = [f"roll-over, transient ({form}): max rotation is "
                 f"{100 * checks['rotation_utilisation']:.0f} % of the {limit}: "
                 f"{rolls[checks['rolls_over']]}",
                 f"roll-over, permanent ({form}): static rotation is "
                 f"{100 * checks['static_rotation_utilisation']:.0f} % of the {limit}: "
                 f"{stays[checks['stays_over']]}"]
    if checks["spacer_rated_load_N"] is None:
        lines.append(f"spacer ({form}): no rated load given (set spacer.rated_load): "
                     f"no utilisation")
    else:
        lines.append(f"spacer ({form}): peak |force| is "
                     f"{100 * checks['spacer_utilisation']:.0f} % of the "
                     f"rated load {checks['spacer_rated_load_N']:g} N: "
                     f"{checks['spacer_check'].upper() or 'not available'}")
    return lines
