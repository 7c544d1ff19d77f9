"""What the multibody engine offers: its methods and settings, declared without importing Exudyn.

The comparison harness reads these (to check a spec, to build command-line flags) before it
decides to load Exudyn at all; :mod:`multibody.solve` runs them.
"""

from __future__ import annotations

from reference.result import MethodInfo, Setting

METHODS: dict[str, MethodInfo] = {
    "GeneralizedAlpha": MethodInfo("fixed", implicit=True),
    "TrapezoidalIndex2": MethodInfo("fixed", implicit=True),
    "ExplicitEuler": MethodInfo("fixed", implicit=False),
    "ExplicitMidpoint": MethodInfo("fixed", implicit=False),
    "RK33": MethodInfo("fixed", implicit=False),
    "RK44": MethodInfo("fixed", implicit=False),
    "RK67": MethodInfo("fixed", implicit=False),
    "ODE23": MethodInfo("adaptive", implicit=False),
    "DOPRI5": MethodInfo("adaptive", implicit=False),
    "VelocityVerlet": MethodInfo("fixed", implicit=False),
}
"""Exudyn dynamic solvers that run on this model, in Exudyn's spelling
(``exu.DynamicSolverType``).  Exudyn's DVERK6 is not implemented in 1.13.6."""

DEFAULT_METHOD = "DOPRI5"

JOINT_METHODS = ("GeneralizedAlpha", "TrapezoidalIndex2")
"""The methods that solve joint constraints (the frame model, docs/model.md §15): Exudyn's
implicit integrators.  Every explicit one stops at once with "explicit integrator detected
object ... which contains constraints that cannot be solved" (checked for all eight in 1.13.6;
tests/test_frame_multibody.py)."""

USER_FUNCTIONS = ("symbolic", "python")
"""User-function modes of :func:`multibody.build.build`; the first is the default."""

SETTINGS = (
    Setting("rtol", float, "relative tolerance (adaptive methods)"),
    Setting("atol", float, "absolute tolerance [m, m/s]"),
    Setting("step", float, "fixed step size [s] (fixed-step methods)"),
    Setting("t_end", float, "end time [s]"),
    Setting("timeout", float, "wall-clock limit per run [s]"),
    Setting("fine_phase_end", float, "end of the fine first phase of adaptive runs [s]"),
    Setting("uf", str, "multibody user functions", USER_FUNCTIONS),
    Setting("options", dict, "Exudyn timeIntegration settings by dotted path"),
    Setting("solution_file", str, "write Exudyn's coordinates solution file there [path]"),
    Setting("solution_period", float, "interval of the solution file's rows [s]"),
    Setting("newton_tol", float, "Newton's absolute residual tolerance of implicit methods [N] "
                                 "(span formulation)"),
    Setting("late_step", float, "step after the impact window of fixed-step runs [s] (span "
                                "formulation)"),
    Setting("fine_step", float, "step of the fine phases [s] (frame model: the impact phase "
                                "and on while an arm strikes its stop or rings; 'step' "
                                "between them)"),
    Setting("strike_step", float, "step of the strike windows [s] (span with frames: the few "
                                  "steps around an arm meeting or leaving its stop; must "
                                  "divide fine_step)"),
)
"""The keywords :func:`multibody.solve.solve` accepts besides the method."""
