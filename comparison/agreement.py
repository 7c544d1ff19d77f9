"""Do two runs of the same scene agree?  Metrics and time histories, against declared tolerances.

Two checks, both against :class:`Tolerances`:

* **metrics** (docs/model.md §8): absolute and relative difference per key; a key with a declared
  tolerance passes or fails, the times of the maxima are reported only (a flat-topped peak
  makes its time ill-conditioned; the history tube below judges timing instead);
* **histories** (rotation angle, every x_i and z_i, every member force): max and RMS error on a
  common grid, and a *tube* test.  At each grid time t the tested history must lie within the
  min/max of the other history over ``[t - tube_dt_s, t + tube_dt_s]``, widened by a value
  tolerance, and the same the other way round.  A peak shifted by a fraction of a step, or
  sampled at slightly different times, stays inside the tube; a different response does not.

The first run given is the baseline; every other run is compared with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from comparison.formulations import outcome_histories
from comparison.engines import RunOutcome
from comparison.histories import Histories, resample
from comparison.files import digest
from reference.sampling import sample_times

if TYPE_CHECKING:  # annotations only: the store stands above agreement
    from comparison.store import RunRecord


@dataclass(frozen=True)
class Tolerances:
    """Declared agreement tolerances; printed with every verdict.

    The defaults are the project's acceptance bar: 0.05 deg on the max and static rotation and
    0.5 % on the peak spacer force.  Relative tolerances have an absolute floor: a force
    difference below ``force_abs_N`` (1 mN) or an amplitude difference below
    ``amplitude_abs_m`` (1 um) always agrees, so round-off at near-zero loads (0.1 mm of ice:
    2.88 mN against 2.87 mN) is never a disagreement.

    Attributes
    ----------
    rotation_deg : float
        Metrics ``max_rotation_deg`` and ``static_rotation_deg``: largest |difference| [deg].
    force_rel : float
        Metrics ``max_spacer_force_N`` and ``static_max_spacer_force_N``: largest relative
        difference [-] (of the baseline value).
    amplitude_rel : float
        Metrics ``max_vertical_amplitude_m``, ``max_transverse_amplitude_m`` and
        ``sag_difference_m``: largest relative difference [-].
    tube_dt_s : float
        Half width in time of the tube [s].
    tube_rotation_deg : float
        Value widening of the rotation tube [deg].
    tube_position_m : float
        Value widening of the x_i and z_i tubes [m].
    tube_force_rel : float
        Value widening of the member-force tubes, relative to the baseline's peak |force| over
        all members [-]; never less than ``force_abs_N``.
    force_abs_N : float
        Absolute floor of the force tolerances [N]: a smaller |difference| always passes.
    amplitude_abs_m : float
        Absolute floor of the amplitude tolerance [m]: a smaller |difference| always passes.
    """

    rotation_deg: float = 0.05
    force_rel: float = 0.005
    amplitude_rel: float = 0.005
    tube_dt_s: float = 1e-3
    tube_rotation_deg: float = 0.05
    tube_position_m: float = 1e-3
    tube_force_rel: float = 0.005
    force_abs_N: float = 1e-3
    amplitude_abs_m: float = 1e-6

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"tolerance {f.name} = {value!r}: must be a finite number >= 0")

    def metric_floor(self, key: str) -> float:
        """Absolute floor of a relatively judged metric [its unit]; 0 if it has none."""
        # By unit suffix, so a formulation's own force metrics (the span's link tension,
        # per-spacer peaks) take the same floor as the spacer force.
        if key.endswith("_N"):
            return self.force_abs_N
        if key.endswith("amplitude_m"):
            return self.amplitude_abs_m
        return 0.0

    def metric_tolerance(self, key: str) -> tuple[str, float] | None:
        """``("abs", tol)`` or ``("rel", tol)`` for a judged metric key, None if only reported."""
        if key in ("max_rotation_deg", "static_rotation_deg", "max_hinge_rotation_deg"):
            return "abs", self.rotation_deg
        # The clamp force and hinge torque of the spacer-damper frame (docs/model.md §15) are
        # its spacer loads: judged as the spacer force is.
        if key in ("max_spacer_force_N", "static_max_spacer_force_N", "max_clamp_force_N",
                   "max_hinge_torque_Nm"):
            return "rel", self.force_rel
        if key in ("max_vertical_amplitude_m", "max_transverse_amplitude_m", "max_jump_m",
                   "jump_at_reporting_station_m"):  # the jumps of docs/model.md §16 too
            return "rel", self.amplitude_rel
        # sag_difference_m is a constant of the shared lumped system (equal by construction),
        # the times of the maxima are ill-defined on flat peaks: reported, never judged.
        return None

    def describe(self) -> str:
        """One line listing every tolerance with its unit."""
        return (f"tolerances: rotation {self.rotation_deg:g} deg, spacer force {self.force_rel:.3%}, "
                f"amplitudes {self.amplitude_rel:.3%}; tube +-{self.tube_dt_s:g} s in time, "
                f"+-{self.tube_rotation_deg:g} deg, +-{self.tube_position_m:g} m, "
                f"+-{self.tube_force_rel:.3%} of peak force in value; absolute floors "
                f"{self.force_abs_N:g} N, {self.amplitude_abs_m:g} m")


ENGINE_TOLERANCES = Tolerances()
"""Two engines of one formulation: the project's acceptance bar (0.05 deg, 0.5 %)."""

ADEQUACY_TOLERANCES = Tolerances(rotation_deg=2.0, force_rel=0.05, amplitude_rel=0.05)
"""Two formulations (different models: lumped and span) of one scene: the lumped model is
*adequate* for a metric when it is within 2 deg / 5 % of the span model (issue 10).  Only the
metrics are judged; their histories are reported (:mod:`comparison.formulation_agreement`).
Member forces within the absolute floor (1e-3 N) pass: also the span static solves' own force
tolerance (docs/model.md §13)."""


@dataclass(frozen=True)
class MetricDiff:
    """One §8 metric of two runs.

    Attributes
    ----------
    key : str
    baseline, other : float
        Values in the key's unit.
    abs_diff : float
        other - baseline.
    rel_diff : float
        abs_diff / |baseline| (NaN if baseline is 0).
    tolerance : str
        E.g. ``"abs 0.05"``, ``"rel 0.5%"``, or ``"reported"``.
    verdict : {"pass", "fail", "info"}
    """

    key: str
    baseline: float
    other: float
    abs_diff: float
    rel_diff: float
    tolerance: str
    verdict: str


@dataclass(frozen=True)
class HistoryDiff:
    """One compared time history of two runs.

    Attributes
    ----------
    name, unit : str
        E.g. ``"rotation"``, ``"deg"``; ``"F1-4"``, ``"N"``.
    max_error, rms_error : float
        Max and time-weighted RMS of |other - baseline| on the common grid [unit].
    tube_tolerance : float
        The value widening of the tube [unit].
    tube_excess : float
        Largest distance outside the tube, either direction [unit]; 0 inside.
    passed : bool
        ``tube_excess == 0``.
    """

    name: str
    unit: str
    max_error: float
    rms_error: float
    tube_tolerance: float
    tube_excess: float
    passed: bool


@dataclass(frozen=True)
class PairAgreement:
    """Verdict of one run against the baseline (same scene).

    Attributes
    ----------
    baseline, other : str
        Labels ``engine:method``.
    metrics : tuple of MetricDiff
    histories : tuple of HistoryDiff
    tolerances : Tolerances
    """

    baseline: str
    other: str
    metrics: tuple[MetricDiff, ...]
    histories: tuple[HistoryDiff, ...]
    tolerances: Tolerances

    @property
    def passed(self) -> bool:
        """Every judged metric and every history agree."""
        return (all(m.verdict != "fail" for m in self.metrics)
                and all(h.passed for h in self.histories))

    def failures(self) -> list[str]:
        """Names of the failed metrics and histories."""
        return ([m.key for m in self.metrics if m.verdict == "fail"]
                + [h.name for h in self.histories if not h.passed])


def shared_scalar_keys(baseline: Mapping[str, object], other: Mapping[str, object]) -> list[str]:
    """The metric keys of ``baseline`` (in its order) that ``other`` has too, numbers on both
    sides: a list-valued metric (a span extra along the span) is not one number to judge."""
    return [k for k, v in baseline.items() if k in other
            and not isinstance(v, (list, tuple)) and not isinstance(other[k], (list, tuple))]


def compare_metrics(baseline: Mapping[str, float], other: Mapping[str, float],
                    tolerances: Tolerances = Tolerances(),
                    keys: Sequence[str] | None = None) -> tuple[MetricDiff, ...]:
    """Differences of the metrics of two runs, judged where a tolerance is declared.

    Parameters
    ----------
    baseline, other : mapping
        Metric key -> value (the runs' formulations' metrics).
    tolerances : Tolerances
    keys : sequence of str, optional
        The keys to compare; default :func:`shared_scalar_keys` (for two lumped runs the
        docs/model.md §8 keys in :data:`comparison.metrics.METRIC_KEYS` order).

    Returns
    -------
    tuple of MetricDiff
        In ``keys`` order.  A NaN on one side fails a judged metric; NaN on both is a quantity
        neither run defines ("not defined", info).
    """
    out = []
    for key in (shared_scalar_keys(baseline, other) if keys is None else keys):
        a, b = float(baseline[key]), float(other[key])
        diff = b - a
        rel = diff / abs(a) if a != 0 else (0.0 if diff == 0 else math.nan)
        tol = tolerances.metric_tolerance(key)
        if tol is None:
            out.append(MetricDiff(key, a, b, diff, rel, "reported", "info"))
            continue
        if math.isnan(a) and math.isnan(b):
            # Neither run defines it (the single conductor's rotation and spacer force,
            # docs/model.md §16); a run that failed is caught as a failed run, not here.
            out.append(MetricDiff(key, a, b, diff, rel, "not defined", "info"))
            continue
        kind, value = tol
        measured = abs(diff) if kind == "abs" else abs(rel)
        ok = math.isfinite(measured) and measured <= value
        if kind == "rel":  # the absolute floor: round-off at near-zero values always agrees
            ok = ok or (math.isfinite(diff) and abs(diff) <= tolerances.metric_floor(key))
        text = f"abs {value:g}" if kind == "abs" else f"rel {value:.3%}"
        out.append(MetricDiff(key, a, b, diff, rel, text, "pass" if ok else "fail"))
    return tuple(out)


def common_grid(t_end: float) -> np.ndarray:
    """The comparison grid on [0, t_end] [s]: the reference's own output grid (fine over the
    impact window, coarse after), so resampling never thins the finely sampled impact."""
    return sample_times(t_end)


def _window_extrema(times: np.ndarray, values: np.ndarray, lo: np.ndarray,
                    hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Min and max of the piecewise-linear history over each window [lo_k, hi_k].

    The extremum of a linear interpolant over an interval is at a sample inside it or at an end,
    so the samples in each window (range queries on a sparse table of doubling spans) and the
    interpolated ends are enough.  ``values`` is (n_t,) or (n_t, k): every column at once.
    """
    column = values.ndim == 1
    v = values[:, None] if column else values
    ends_lo, ends_hi = resample(lo, times, v), resample(hi, times, v)
    vmin, vmax = np.minimum(ends_lo, ends_hi), np.maximum(ends_lo, ends_hi)
    first = np.searchsorted(times, lo, side="left")
    count = np.searchsorted(times, hi, side="right") - first
    has = count > 0
    level = np.zeros_like(count)
    level[has] = np.floor(np.log2(count[has])).astype(int)
    tables_min, tables_max = [v], [v]
    for k in range(1, int(level.max(initial=0)) + 1):
        span = 1 << (k - 1)
        prev_min, prev_max = tables_min[-1], tables_max[-1]
        tables_min.append(np.minimum(prev_min[:-span], prev_min[span:]))
        tables_max.append(np.maximum(prev_max[:-span], prev_max[span:]))
    for k in np.unique(level[has]):
        sel = has & (level == k)
        a, b = first[sel], first[sel] + count[sel] - (1 << k)
        vmin[sel] = np.minimum(vmin[sel], np.minimum(tables_min[k][a], tables_min[k][b]))
        vmax[sel] = np.maximum(vmax[sel], np.maximum(tables_max[k][a], tables_max[k][b]))
    return (vmin[:, 0], vmax[:, 0]) if column else (vmin, vmax)


def _excess(grid, t_test, test, t_ref, ref, dt, value_tol) -> np.ndarray:
    """Per column: largest distance of ``test`` outside the tube around ``ref`` (0 inside)."""
    lo, hi = _window_extrema(t_ref, ref, grid - dt, grid + dt)
    value = resample(grid, t_test, test)
    outside = np.maximum(lo - value_tol - value, value - hi - value_tol)
    return np.maximum(outside.max(axis=0, initial=0.0), 0.0)


def tube_excess(grid: np.ndarray, t_test: np.ndarray, test: np.ndarray, t_ref: np.ndarray,
                ref: np.ndarray, dt: float, value_tol: float) -> float:
    """Largest distance of ``test`` outside the tube around ``ref``, on the grid [unit].

    Parameters
    ----------
    grid : numpy.ndarray
        Times where the tested history is evaluated (linear interpolation) [s].
    t_test, test, t_ref, ref : numpy.ndarray
        The two histories at their own sample times, shape (n_t,).
    dt : float
        Tube half width in time [s].
    value_tol : float
        Tube widening in value [unit].

    Returns
    -------
    float
        0 if ``test(t)`` lies in ``[min ref - tol, max ref + tol]`` over ``[t - dt, t + dt]`` for
        every grid time t.
    """
    return float(_excess(grid, t_test, test[:, None], t_ref, ref[:, None], dt, value_tol)[0])


def compare_histories(baseline: Histories, other: Histories,
                      tolerances: Tolerances = Tolerances()) -> tuple[HistoryDiff, ...]:
    """Max/RMS error and the two-way tube test of every channel over the common time range.

    Parameters
    ----------
    baseline, other : Histories
        Runs of the same scene (same number of subconductors and members).
    tolerances : Tolerances

    Returns
    -------
    tuple of HistoryDiff
        In :meth:`Histories.channels` order.  A non-finite value fails its channel, unless the
        channel is NaN throughout on both sides (a quantity neither run defines).
    """
    t_end = min(baseline.times[-1], other.times[-1])
    grid = common_grid(t_end)
    peak_force = float(np.max(np.abs(baseline.member_forces), initial=0.0))
    widen = {"deg": tolerances.tube_rotation_deg, "m": tolerances.tube_position_m,
             "N": max(tolerances.tube_force_rel * peak_force, tolerances.force_abs_N)}
    names = [(name, unit) for name, unit, _ in baseline.channels()]
    if len(names) != len(other.channels()):
        raise ValueError("histories of different bundles: agreement compares runs of one scene")
    a = np.stack([v for _, _, v in baseline.channels()], axis=1)
    b = np.stack([v for _, _, v in other.channels()], axis=1)
    tol = np.array([widen[unit] for _, unit in names])
    err = np.abs(resample(grid, other.times, b) - resample(grid, baseline.times, a))
    dt = tolerances.tube_dt_s
    excess = np.maximum(_excess(grid, other.times, b, baseline.times, a, dt, tol),
                        _excess(grid, baseline.times, a, other.times, b, dt, tol))
    # Time-weighted RMS on the non-uniform grid: the trapezoid mean of the squared error.
    rms = np.sqrt(np.trapezoid(err**2, grid, axis=0) / (grid[-1] - grid[0]))
    finite = np.all(np.isfinite(a), axis=0) & np.all(np.isfinite(b), axis=0)
    # A channel NaN throughout on both sides is one neither run defines (the rotation of the
    # single conductor, docs/model.md §16): nothing to disagree on.
    undefined = np.all(np.isnan(a), axis=0) & np.all(np.isnan(b), axis=0)
    excess = np.where(finite | undefined, np.where(undefined, 0.0, excess), math.inf)
    return tuple(HistoryDiff(name, unit, float(err[:, k].max()),
                             float(rms[k]), float(tol[k]),
                             float(excess[k]), bool(excess[k] == 0.0))
                 for k, (name, unit) in enumerate(names))


def compare_pair(baseline_label: str, baseline_metrics: Mapping[str, float],
                 baseline_histories: Histories, other_label: str,
                 other_metrics: Mapping[str, float], other_histories: Histories,
                 tolerances: Tolerances = Tolerances(),
                 keys: Sequence[str] | None = None) -> PairAgreement:
    """Metrics (``keys``, default the shared scalar ones) and histories of one run against the
    baseline run of the same scene."""
    return PairAgreement(baseline_label, other_label,
                         compare_metrics(baseline_metrics, other_metrics, tolerances, keys),
                         compare_histories(baseline_histories, other_histories, tolerances),
                         tolerances)


def compare_outcomes(outcomes: Sequence[RunOutcome],
                     tolerances: Tolerances = Tolerances()) -> tuple[PairAgreement, ...]:
    """Every outcome after the first against the first (all of the same scene).

    Raises
    ------
    ValueError
        If fewer than two outcomes are given or their scenes differ.
    """
    if len(outcomes) < 2:
        raise ValueError(f"{len(outcomes)} run(s) given: agreement needs at least two")
    base = outcomes[0]
    for o in outcomes[1:]:
        if o.scene != base.scene:
            raise ValueError(f"{o.spec.label} ran another scene than {base.spec.label}: "
                             "agreement compares runs of one scene")
    h0 = outcome_histories(base)
    return tuple(compare_pair(base.spec.label, base.metrics, h0, o.spec.label, o.metrics,
                              outcome_histories(o), tolerances) for o in outcomes[1:])


@dataclass(frozen=True)
class SceneAgreement:
    """Agreement of the runs of one scene.

    Attributes
    ----------
    bundle : str
    ice_mm : float
    pairs : tuple of PairAgreement
        Every other method against the first, for the runs that reached t_end (a failed static
        solve leaves NaN static metrics, which fail; the dynamics are still compared).
    failed : tuple of str
        Labels of runs that failed or whose static solve failed.
    """

    bundle: str
    ice_mm: float
    pairs: tuple[PairAgreement, ...]
    failed: tuple[str, ...]

    @property
    def verdict(self) -> str:
        """"agree", "disagree", "run failed" or "single run" (nothing to compare)."""
        if self.failed:
            return "run failed"
        if not self.pairs:
            return "single run"
        return "agree" if all(p.passed for p in self.pairs) else "disagree"


def agreements(records: Sequence[RunRecord], tolerances: Tolerances) -> list[SceneAgreement]:
    """Group runs by scene (first label = baseline) and judge every other run against it."""
    groups: dict[str, list[RunRecord]] = {}
    for r in records:
        groups.setdefault(digest(r.scene), []).append(r)
    out = []
    for runs in groups.values():
        failed = tuple(r.label for r in runs if not r.ok)
        base = runs[0]
        finished = [r for r in runs[1:] if r.status == "success"]
        pairs = () if base.status != "success" else tuple(
            compare_pair(base.label, base.metrics, base.histories, r.label, r.metrics,
                         r.histories, tolerances) for r in finished)
        out.append(SceneAgreement(base.bundle, base.ice_mm, pairs, failed))
    return out
