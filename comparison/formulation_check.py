"""How far is the other formulation?  A run's twin in the other model, and the caveat without it.

``simulate --check-formulation`` runs the *twin* of the scene (the span formulation of a lumped
scene, docs/model.md §13 with its defaults; the lumped one of a span scene) with the same
engine at its default method there, and judges the two with the adequacy tolerance
(:func:`comparison.formulation_agreement.compare_formulations`, 2 deg / 5 %).  The design checks
are then judged on the span run, the better model of the two for the peak spacer force and
the max rotation (the adequacy study, ``spacer-xcheck adequacy``).

Without the twin, a lumped run gets :func:`caveat`: one line naming the formulation, the range
the adequacy study covered, where this scene lies outside it, and the command that checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from comparison.agreement import ADEQUACY_TOLERANCES
from comparison.design import design_checks
from comparison.engines import ENGINES, MethodSpec, RunOutcome
from comparison.formulation_agreement import FormulationPair, compare_formulations
from comparison.formulations import formulation_of, outcome_histories

SHARED_SETTINGS = ("t_end", "rtol", "atol", "timeout")
"""Settings the twin takes over from the run (a step or an engine flag belongs to a method)."""

_CAVEATED = ("max_spacer_force_N", "max_rotation_deg")
"""The lumped headline numbers the adequacy study found least reliable."""


def twin_formulation(scene) -> str:
    """``"span"`` for a lumped scene, ``"lumped"`` for a span scene."""
    return "lumped" if formulation_of(scene) == "span" else "span"


def twin_of(scene, spec: MethodSpec) -> tuple[Any, MethodSpec]:
    """The scene in the other formulation, and the spec that runs it: the same engine at its
    default method in that formulation, with the run's shared settings."""
    other = twin_formulation(scene)
    settings = {k: v for k, v in spec.settings.items() if k in SHARED_SETTINGS and v is not None}
    return (scene.with_({"model.formulation": other}),
            MethodSpec(spec.engine, ENGINES[spec.engine].default_for(other), settings))


@dataclass(frozen=True)
class FormulationCheck:
    """A run and its twin, judged.

    Attributes
    ----------
    lumped, span : RunOutcome
    pair : FormulationPair
        The span run judged against the lumped one (adequacy tolerance).
    """

    lumped: RunOutcome
    span: RunOutcome
    pair: FormulationPair

    def record(self) -> dict[str, Any]:
        """The ``formulation_check`` object of ``simulate --json``: both runs' scalar metrics
        and design checks, every compared metric with its verdict, what was not compared."""
        def side(o: RunOutcome) -> dict[str, Any]:
            scalars = {k: v for k, v in o.metrics.items() if not isinstance(v, (list, tuple))}
            return {"engine": o.spec.engine, "method": o.spec.method,
                    "status": o.trajectory.status.value, "static_message": o.static_message, **scalars,
                    **design_checks(o.scene.to_dict(), o.metrics)}

        return {
            "tolerance": (f"{ADEQUACY_TOLERANCES.rotation_deg:g} deg on rotations, "
                          f"{100 * ADEQUACY_TOLERANCES.force_rel:g} % on member forces"),
            "lumped": side(self.lumped),
            "span": side(self.span),
            "metrics": [{"key": d.key, "lumped": d.baseline, "span": d.other,
                         "difference": d.abs_diff, "relative": d.rel_diff,
                         "tolerance": d.tolerance, "verdict": d.verdict}
                        for d in self.pair.pair.metrics],
            "not_compared": dict(self.pair.excluded),
            "verdict": "within" if self.pair.passed else "outside",
            "design_checks_judged_on": "span",
        }


def judge_twin(outcome: RunOutcome, twin: RunOutcome) -> FormulationCheck:
    """Judge a run against its twin (either may be the lumped one)."""
    lumped, span = ((outcome, twin) if formulation_of(outcome.scene) == "lumped"
                    else (twin, outcome))
    pair = compare_formulations(
        (lumped.spec.label, "lumped", lumped.metrics, outcome_histories(lumped)),
        (span.spec.label, "span", span.metrics, outcome_histories(span)), ADEQUACY_TOLERANCES)
    return FormulationCheck(lumped, span, pair)


def caveat(scene, command: str) -> str | None:
    """The one line a lumped run's headline numbers carry without their span twin.

    Parameters
    ----------
    scene : Scene
        The run's scene; a span scene gets None (it is the better model of the two).
    command : str
        The command line that adds the check (``simulate ... --check-formulation``).
    """
    if formulation_of(scene) != "lumped":
        return None
    from comparison.studies.adequacy import paper_coverage

    covered = paper_coverage()
    outside = covered.outside(scene)
    where = ("this scene lies outside it in " + "; ".join(outside) if outside
             else "this scene lies inside it")
    return (f"formulation: lumped (one mass per subconductor at mid-span, docs/model.md §2). "
            f"The adequacy study (spacer-xcheck adequacy) found its {' and '.join(_CAVEATED)} "
            f"outside {ADEQUACY_TOLERANCES.rotation_deg:g} deg / "
            f"{100 * ADEQUACY_TOLERANCES.force_rel:g} % of the span model at most scenes it "
            f"covered "
            f"({covered.describe()}); {where}. Check this scene: {command}")
