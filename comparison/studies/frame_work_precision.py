"""Speed against accuracy on the frame with hinged arms (docs/model.md §15): a constrained system.

::

    from comparison.studies.frame_work_precision import FRAME
    from comparison.studies.line_study import run_line_study
    result = run_line_study(FRAME, scene, Store("out/store"))

The frame is where the two engines integrate different equations: the reference its minimal
coordinates (an ODE, n + 3 DOF) with scipy's integrators, the multibody engine rigid bodies on
revolute joints (an index-3 DAE) with Exudyn's implicit integrators, the only ones that take
joints.  Each *line* is one method swept over its accuracy parameter: the reference's adaptive
methods over rtol (atol = rtol × :data:`comparison.studies.line_study.ATOL_PER_RTOL`),
Exudyn's GeneralizedAlpha at several spectral radii ρ∞ and TrapezoidalIndex2 (no numerical
damping) over the step of the fine phases (``fine_step``: the impact phase and while the arms
strike or ring; the coarse step stays at its default, 1 ms).

Errors are relative, against a converged reference (LSODA at :data:`REFERENCE_RTOL`), of the max
rotation, the static rotation and the peak clamp force, as the runs report them (the reference
refines its force peak on its dense output; Exudyn's is its largest sample, at most ~0.2 %
below the true peak of the ~1 kHz stop impact at a 2e-5 s step: (π f h)²/2).  The machinery
(the check run and noise floor, CPU time, failed points kept) is
:mod:`comparison.studies.line_study`'s.
"""

from __future__ import annotations

from comparison.studies.line_study import Design, Line

T_END_S = 5.0
"""End time [s]: the max rotation comes within 2.5 s and the stop impacts in the first 2 s; the
static solve starts from the end state (it converges from a swinging one, docs/model.md §8)."""

REFERENCE_RTOL = 1e-10
CHECK_RTOL = 1e-9
"""The converged reference (LSODA) and its check one decade looser."""

_RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
_FINE_STEPS = (2e-4, 1e-4, 5e-5, 2e-5, 1e-5)

LINES: tuple[Line, ...] = (
    Line("reference", "LSODA", "rtol", _RTOLS),
    Line("reference", "Radau", "rtol", _RTOLS[:4]),
    Line("reference", "BDF", "rtol", _RTOLS[:4]),
    Line("reference", "DOP853", "rtol", _RTOLS),
    *(Line("multibody", "GeneralizedAlpha", "fine_step", _FINE_STEPS,
           {"generalizedAlpha.spectralRadius": rho}) for rho in (0.6, 0.9, 1.0)),
    Line("multibody", "TrapezoidalIndex2", "fine_step", _FINE_STEPS),
)
"""Every line of the study (GeneralizedAlpha's default ρ∞ is 0.9)."""

FRAME = Design(
    name="frame", title="frame model", section="§15", reference_method="LSODA",
    reference_rtol=REFERENCE_RTOL, check_rtol=CHECK_RTOL,
    measures={"max_rotation": ("max_rotation_deg", "max rotation"),
              "static_rotation": ("static_rotation_deg", "static rotation"),
              "peak_clamp_force": ("max_clamp_force_N", "peak clamp force")},
    lines=LINES,
    # Two points of one line per engine: the study's plumbing, for tests.
    quick_lines=(Line("reference", "LSODA", "rtol", (1e-4, 1e-6)),
                 Line("multibody", "GeneralizedAlpha", "fine_step", (1e-4, 5e-5),
                      {"generalizedAlpha.spectralRadius": 0.9})),
    t_end=T_END_S, study="frame-work-precision-v1",
    markers="circles: reference (scipy, minimal coordinates), squares: Exudyn (rigid bodies "
            "and joints)")
"""The frame's study (the store key of its points is the one this study always had)."""
