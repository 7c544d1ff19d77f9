"""The stop's stiffness in the stability of the fixed-step reference methods on the frame
(docs/model.md §15).

::

    from comparison.studies.frame_stability import run_frame_stability
    result = run_frame_stability("quad", 30.0, Store("out/store"))
    result.rows          # per stop stiffness and method: predicted limit, probes, verdict

When an arm strikes its stop, the hinge's stiffness jumps from K_θ to K_θ + K_stop and the frame
rings at a mode far above anything the bars model has (§15: ~1 kHz for an arm with its
subconductor; the light frame between its blocked arms is stiffer still).  An explicit
fixed-step method is stable only while h |λ| stays inside its stability region, so the largest
stable step falls as 1/sqrt(K_stop).  For each stop stiffness (the default c_s a² times
:data:`STOP_FACTORS`) the study

1. tracks the eigenvalues of the frame's first-order right-hand side (finite-difference Jacobian
   of :class:`reference.frame_scalar.FrameRhs`) along a tight reference run (LSODA, rtol 1e-10),
   and predicts each method's largest stable step h* from its stability polynomial
   (:mod:`comparison.studies.stability_theory`, the same models as the bars' map), at the
   stiffest sample;
2. runs each method at h* × :data:`PROBE_FACTORS` and classifies the runs: *diverged* (the
   solver's runaway rule), *accurate* (max rotation and peak clamp force within ``tol`` of the
   tight run), or *inaccurate*;
3. judges the prediction: h* is *safe* when no probe below it diverged, and the table says
   from which probe above it the runs diverge (the stop is stiff only while an arm is blocked,
   so a step a little above h* may not blow up within the run).

A method whose predicted limit is below :data:`MIN_PROBE_STEP_S` is not run (its probes would
take millions of steps); the table says so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from comparison.engines import MethodSpec, run
from comparison.store import RunRecord, Store, record_from_outcome
from comparison.studies.stability_theory import STABILITY_MODELS
from comparison.sweep import plan, run_sweep
from reference.frame_scalar import FrameRhs
from reference.frame_system import FrameSystem, build_frame
from reference.sampling import IMPACT_PEAK_END_S
from reference.scene import Scene, preset

STOP_FACTORS = (0.1, 1.0, 10.0)
"""K_stop of the study as multiples of §15's default c_s a² [-]."""
PROBE_FACTORS = (0.5, 0.8, 1.25, 2.0)
"""Probe steps as multiples of the predicted limit h* [-]."""
METHODS = tuple(m for e, m in STABILITY_MODELS if e == "reference")
"""The reference engine's fixed-step methods (RK4, ExplicitEuler, SymplecticEuler)."""
T_END_S = 1.0
"""End time [s]: the first impacts on the stops come within 0.1 s, the bundle's swing later."""
TOL = 1e-2
"""Relative error of an accurate run on max rotation and peak clamp force [-]."""
MIN_PROBE_STEP_S = 2e-6
"""Smallest predicted limit [s] the study probes (1 s at 2e-6 s is 5e5 steps)."""
JUDGED = ("max_rotation_deg", "max_clamp_force_N")


@dataclass(frozen=True)
class Probe:
    """One fixed-step run of the study."""

    step: float
    factor: float          # step / predicted limit
    record: RunRecord
    kind: str              # "accurate", "inaccurate", "diverged" or the run's other status


@dataclass(frozen=True)
class Row:
    """One stop stiffness and method: the prediction, its probes and the verdict."""

    stop_factor: float
    stop_stiffness: float      # K_stop [N m/rad]
    max_eigenvalue: float      # max |λ| along the tight run [1/s]
    rest_eigenvalue: float     # max |λ| at the iced rest state, no arm on its stop [1/s]
    stiffest_oscillates: bool  # the stiffest eigenvalue along the run is complex (a ringing mode)
    blocked_frequency_hz: float  # §15's closed-form arm_blocked frequency [Hz]
    method: str
    predicted_step: float      # h* [s]
    probes: tuple[Probe, ...]

    @property
    def stop_sets_limit(self) -> bool:
        """The stiffest eigenvalue along the run is above the one at rest (by over 5 %): the
        stop's stiffness, not a mode of the free hinges, sets h*."""
        return self.max_eigenvalue > 1.05 * self.rest_eigenvalue

    @property
    def verdict(self) -> str:
        """Whether h* is a safe limit (no probe below it diverged) and where divergence starts.

        The stop's mode is stiff only while an arm is blocked, a few milliseconds per impact: a
        step a little above h* grows the error only then, and may not blow up within the run.
        """
        if not self.probes:
            return f"not probed (h* below {MIN_PROBE_STEP_S:g} s)"
        unsafe = [p for p in self.probes if p.factor < 1.0 and p.kind == "diverged"]
        above = sorted((p for p in self.probes if p.factor > 1.0 and p.kind == "diverged"),
                       key=lambda p: p.factor)
        head = ("unsafe: diverged at " + ", ".join(f"{p.factor:g} h*" for p in unsafe)
                if unsafe else "safe: nothing below h* diverged")
        tail = (f"diverges from {above[0].factor:g} h*" if above else
                f"no probe up to {max(p.factor for p in self.probes):g} h* diverged")
        return f"{head}; {tail}"


@dataclass(frozen=True)
class FrameStability:
    """A finished study."""

    bundle: str
    ice_mm: float
    t_end: float
    rows: tuple[Row, ...]
    n_run: int
    n_cached: int


def stop_scene(bundle: str, ice_mm: float, factor: float) -> Scene:
    """The frame scene with K_stop = factor × its default (c_s a², docs/model.md §15)."""
    scene = preset(bundle).with_({"ice.thickness": ice_mm / 1000.0, "spacer.model": "frame"})
    default = build_frame(scene).stop_stiffness
    return scene.with_({"spacer.stop_stiffness": factor * default})


def eigenvalue_track(scene: Scene, t_end: float,
                     samples: int = 300) -> tuple[RunRecord, np.ndarray, FrameSystem]:
    """A tight reference run, the eigenvalues of the Jacobian at ``samples`` of its samples in
    the impact span and ``samples`` spread over the rest, shape (k, 2 (n + 3)) [1/s] (row 0 is
    the iced rest state the run starts from, no arm on its stop), and the run's frame system.

    Past the stop the hinge's stiffness is K_θ + K_stop whatever the angle, so any sample inside
    a blocked interval (each lasts about a millisecond, several samples at 0.2 ms) gives the
    stiff eigenvalues: the impact span need not be taken sample by sample.
    """
    spec = MethodSpec("reference", "LSODA", {"rtol": 1e-10, "atol": 1e-12, "t_end": t_end})
    outcome = run(scene, spec)
    traj = outcome.trajectory
    if not traj.status.ok:
        raise RuntimeError(f"tight reference run of the frame failed: {traj.message}")
    system = outcome.system
    rhs = FrameRhs(system, system.cables)
    y = np.hstack([traj.extras["minimal_coordinates"], traj.extras["minimal_velocities"]])
    times = traj.times
    impact = np.flatnonzero(times <= IMPACT_PEAK_END_S)
    impact = impact[::max(1, len(impact) // samples)]
    pick = np.unique(np.concatenate([impact,
                                     np.linspace(0, len(times) - 1, samples).astype(int)]))
    eigenvalues = np.array([np.linalg.eigvals(_jacobian(rhs, y[k])) for k in pick])
    return record_from_outcome(outcome, ""), eigenvalues, system


def _jacobian(rhs, y: np.ndarray) -> np.ndarray:
    # Central differences, step relative to each coordinate's scale (angles ~1e-2 rad, speeds).
    jac = np.empty((len(y), len(y)))
    for k in range(len(y)):
        h = 1e-7 * max(1.0, abs(y[k]))
        up, down = y.copy(), y.copy()
        up[k] += h
        down[k] -= h
        jac[:, k] = (np.asarray(rhs(0.0, up)) - np.asarray(rhs(0.0, down))) / (2 * h)
    return jac


def _kind(record: RunRecord, reference: RunRecord, tol: float) -> str:
    if record.status != "success":
        return record.status
    for key in JUDGED:
        value, ref = record.metrics.get(key), reference.metrics[key]
        if value is None or not math.isfinite(value) or abs(value - ref) > tol * abs(ref):
            return "inaccurate"
    return "accurate"


def run_frame_stability(bundle: str, ice_mm: float, store: Store, *,
                        stop_factors=STOP_FACTORS, methods=METHODS, t_end: float = T_END_S,
                        tol: float = TOL, timeout: float | None = None,
                        workers: int | None = None, progress: bool | None = None
                        ) -> FrameStability:
    """Predict and probe every (stop stiffness, method); see the module docstring."""
    predictions, tasks, where = [], [], []
    for factor in stop_factors:
        scene = stop_scene(bundle, ice_mm, factor)
        reference, eigenvalues, system = eigenvalue_track(scene, t_end)
        stiffest = eigenvalues.ravel()[np.argmax(np.abs(eigenvalues))]
        oscillates = bool(abs(stiffest.imag) > 1e-6 * abs(stiffest))
        rest = float(np.max(np.abs(eigenvalues[0])))
        for method in methods:
            model = STABILITY_MODELS[("reference", method)]
            h_star = min(model.step_limit(lam) for lam in eigenvalues)
            predictions.append((factor, system, reference, eigenvalues, method, h_star, rest,
                                oscillates))
            if not h_star >= MIN_PROBE_STEP_S:
                continue
            for pf in PROBE_FACTORS:
                settings = {"step": pf * h_star, "t_end": t_end}
                if timeout is not None:
                    settings["timeout"] = timeout
                tasks += plan([scene], [MethodSpec("reference", method, settings)])
                where.append((len(predictions) - 1, pf))
    sweep = run_sweep(tasks, store, workers=workers, progress=progress)
    probes: dict[int, list[Probe]] = {}
    for (i, pf), record in zip(where, sweep.records):
        reference = predictions[i][2]
        probes.setdefault(i, []).append(Probe(pf * predictions[i][5], pf, record,
                                              _kind(record, reference, tol)))
    rows = tuple(
        Row(factor, system.stop_stiffness, float(np.max(np.abs(eigenvalues))), rest, oscillates,
            system.rest_frequencies_hz["arm_blocked"], method, h_star,
            tuple(probes.get(i, ())))
        for i, (factor, system, _, eigenvalues, method, h_star, rest, oscillates)
        in enumerate(predictions))
    return FrameStability(bundle, ice_mm, t_end, rows, sweep.n_run, sweep.n_cached)
