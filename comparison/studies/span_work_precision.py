"""Speed against accuracy on the span formulation (docs/model.md §13): chains of point masses.

::

    from comparison.studies.span_work_precision import SPAN
    from comparison.studies.line_study import run_line_study
    result = run_line_study(SPAN, scene, Store("out/store"))

The span is where the axial links make the system stiff (their modes at ~145 Hz and up; the
explicit methods' steps sit at their stability limit after the impact window) and large (quad,
N = 20: 456 first-order states).  Each *line* is one method swept over its accuracy parameter:
the reference's scipy methods over rtol (Radau and BDF on the banded or sparse analytic
Jacobian, LSODA on it densified, DOP853 explicit), Exudyn's DOPRI5 over rtol, and Exudyn's
GeneralizedAlpha over its step through the impact window, :data:`GA_LATE_FACTOR` times it
after, with its Newton tolerance in newtons (:data:`GA_NEWTON_TOL_N`): Exudyn's default
1e-10 N lies below the round-off of link forces of ~1e4 N, where Newton crawls on numerical
Jacobians (docs/performance.md).

Errors are relative, against a converged reference (Radau, the span's default method, at
:data:`REFERENCE_RTOL`), of the max rotation, the static rotation and the peak spacer force, as
the runs report them.  The machinery (the check run and noise floor, CPU time, failed points
kept) is :mod:`comparison.studies.line_study`'s.
"""

from __future__ import annotations

from comparison.studies.line_study import Design, Line

T_END_S = 5.0
"""End time [s]: the max rotation and the peak member force come within the first 2.5 s; the
static solve starts from the end state."""

REFERENCE_RTOL = 1e-10
CHECK_RTOL = 1e-9
"""The converged reference (Radau) and its check one decade looser."""

GA_LATE_FACTOR = 25.0
"""GeneralizedAlpha's step after the impact window over the one in it [-]: the pair
docs/performance.md measured (2e-4 / 5e-3 s).  It follows the swept step: with the late step
held, the max rotation (reached after the window) stops improving along the line (twin 30 mm,
N = 6, 1 s: 1.630e-4 at 1e-3 s and 1.629e-4 at 2e-4 s with 5e-3 s after)."""
GA_NEWTON_TOL_N = 1e-4
"""GeneralizedAlpha's absolute Newton tolerance [N]."""

_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
_GA_STEPS = (1e-3, 5e-4, 2e-4, 1e-4, 5e-5)
"""In the impact window [s]; after it :data:`GA_LATE_FACTOR` times that."""
_GA_SETTINGS = {"newton_tol": GA_NEWTON_TOL_N}
_GA_SCALED = {"late_step": GA_LATE_FACTOR}

LINES: tuple[Line, ...] = (
    Line("reference", "Radau", "rtol", _RTOLS),
    Line("reference", "BDF", "rtol", _RTOLS[:4]),
    Line("reference", "LSODA", "rtol", _RTOLS[:4]),
    Line("reference", "DOP853", "rtol", _RTOLS[:4]),
    Line("multibody", "DOPRI5", "rtol", (1e-5, 1e-6, 1e-7, 1e-8)),
    Line("multibody", "GeneralizedAlpha", "step", _GA_STEPS, settings=_GA_SETTINGS,
         scaled=_GA_SCALED),
)
"""Every line of the study."""

SPAN = Design(
    name="span", title="span model", section="§13", reference_method="Radau",
    reference_rtol=REFERENCE_RTOL, check_rtol=CHECK_RTOL,
    measures={"max_rotation": ("max_rotation_deg", "max rotation"),
              "static_rotation": ("static_rotation_deg", "static rotation"),
              "peak_spacer_force": ("max_spacer_force_N", "peak spacer force")},
    lines=LINES,
    # Two points of one line per engine: the study's plumbing, for tests.
    quick_lines=(Line("reference", "Radau", "rtol", (1e-4, 1e-6)),
                 Line("multibody", "GeneralizedAlpha", "step", (1e-3, 2e-4),
                      settings=_GA_SETTINGS, scaled=_GA_SCALED)),
    t_end=T_END_S, study="span-work-precision-v1",
    markers="circles: reference (scipy), squares: Exudyn (mass points and link connectors)")
"""The span's study."""
