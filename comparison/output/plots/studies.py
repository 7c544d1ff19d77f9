"""Figures of the work-precision and stability studies (matplotlib through
:mod:`comparison.output.plots.style`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.transforms import blended_transform_factory

from typing import TYPE_CHECKING

from comparison.output.plots.labels import LabelRequest, place_labels
from comparison.output.plots.style import CLASS_COLORS, OKABE_ITO, plt, save_figure, tight_layout

if TYPE_CHECKING:  # annotations only: figures read the results they are given
    from comparison.studies.stability import StabilityResult
    from comparison.studies.work_precision import WorkPrecisionResult

DPI = 120
ERROR_FLOOR = 1e-14
"""Errors below this [-] (round-off agreement) are drawn at it, so log axes can show them."""

CHART_MEASURES = ("peak_force", "max_rotation", "rms_state")
"""Error measures of the work-precision chart.  Static rotation is not charted: every run that
ends near rest finds the same equilibrium, so its error sits at round-off for every method
(the summary says so, with its numbers)."""

FAMILIES = {
    "explicit Runge-Kutta, adaptive": ("orange", ("RK45", "DOPRI5", "DOP853", "ODE23")),
    "implicit, adaptive": ("blue", ("LSODA", "Radau", "BDF")),
    "explicit Runge-Kutta, fixed step, order >= 4": ("vermillion", ("RK4", "RK44", "RK67")),
    "explicit, fixed step, order <= 3": ("reddish purple",
                                         ("ExplicitEuler", "ExplicitMidpoint", "RK33")),
    "symplectic, fixed step": ("bluish green", ("SymplecticEuler", "VelocityVerlet")),
    "implicit, fixed step": ("sky blue", ("GeneralizedAlpha", "TrapezoidalIndex2")),
}
"""Method family -> (Okabe-Ito colour name, methods of both engines).  Within a family each
method has its own line style and a label at the end of its line."""

ENGINE_MARKERS = {"reference": "o", "multibody": "s"}
FAILURE_MARKERS = {"diverged": "X", "solver_stopped": "v", "timeout": "d", "error": "*"}
FAILURE_LABELS = {"diverged": "diverged", "solver_stopped": "solver stopped",
                  "timeout": "timed out", "error": "raised"}
_STYLES = ("-", "--", ":", "-.")
LABEL_ROOM_DECADES = 1.8
"""Empty x range [decades] right of the largest rtol of the convergence chart, for labels."""


def _family(method: str) -> tuple[str, str]:
    """(family name, colour) of a method."""
    for name, (colour, methods) in FAMILIES.items():
        if method in methods:
            return name, OKABE_ITO[colour]
    return "other", "0.4"


def _line_style(line) -> dict:
    """Colour by family, marker by engine, line style by position in the family (and the
    multibody default-fine-phase line dotted)."""
    family, colour = _family(line.method)
    members = FAMILIES.get(family, ("", ()))[1]
    k = members.index(line.method) if line.method in members else 0
    style = _STYLES[k % 2] if not line.tag.startswith("default") else ":"
    return dict(color=colour, marker=ENGINE_MARKERS.get(line.engine, "^"), linestyle=style)


def _short_label(line, shared=frozenset()) -> str:
    """The method label of a line: its method, the engine only where both engines draw a
    method of that name (``shared``), the fine phase and an alternative implementation."""
    text = line.method
    if line.method in shared:
        text += " (ref)" if line.engine == "reference" else " (mb)"
    if line.tag.startswith("default"):
        text += " + fine phase"
    if line.role == "implementation":
        text += f" ({line.variant})"
    return text


def _shared_methods(lines) -> frozenset:
    """Methods that more than one engine draws among ``lines`` (their labels name the engine)."""
    engines: dict[str, set] = {}
    for line in lines:
        engines.setdefault(line.method, set()).add(line.engine)
    return frozenset(m for m, e in engines.items() if len(e) > 1)


def _draw_lines(ax, result, measure: str, lines, *, label_steps: bool,
               shared=frozenset()) -> tuple[dict[str, int], list[LabelRequest], list[LabelRequest]]:
    """Draw the lines of one panel.

    Returns the failure counts by status, the method labels (one per line, at its
    smallest rtol or step) and, with ``label_steps``, the step labels of the fixed-step lines (at
    their largest and smallest step), for :func:`place_labels` once the layout is final.
    """
    floor = max(result.noise_floor(measure), ERROR_FLOOR)
    edge = blended_transform_factory(ax.transAxes, ax.transData)
    failures: dict[str, int] = {}
    method_labels, step_labels = [], []
    for line in lines:
        pts = sorted((p for p in result.points if p.line == line), key=lambda p: -p.value)
        style = _line_style(line)
        good = [p for p in pts if p.ok and math.isfinite(p.errors[measure])]
        xs = [max(p.errors[measure], floor) for p in good]
        ys = [chart_time(p, result) for p in good]
        ax.plot(xs, ys, markersize=5, linewidth=1.4, **style)
        # Below the reference's noise floor an error is not resolved: an open marker at the
        # floor means "at or below".
        for x, p in zip(xs, good):
            if p.errors[measure] < floor:
                ax.plot(x, chart_time(p, result), linestyle="none", marker=style["marker"],
                        markersize=5,
                        markerfacecolor="white", markeredgecolor=style["color"])
            if p.is_default:
                ax.plot(x, chart_time(p, result), linestyle="none", marker="*", markersize=16,
                        markerfacecolor="none", markeredgecolor="black", markeredgewidth=1.2)
        if good:
            method_labels.append(LabelRequest(_short_label(line, shared), (xs[-1], ys[-1]),
                                              style["color"], 7.0, _neighbour(xs, ys, -1)))
        if label_steps and line.parameter == "step":
            ends = sorted({0, len(good) - 1}) if good else []
            step_labels += [LabelRequest(f"{good[i].value:g}", (xs[i], ys[i]), style["color"], 6.0,
                                         _neighbour(xs, ys, i)) for i in ends]
        for p in pts:
            if not p.ok and math.isfinite(chart_time(p, result)):
                ax.plot(1.0, chart_time(p, result), FAILURE_MARKERS.get(p.status, "*"), color=style["color"],
                        markersize=8, markeredgecolor="black", markeredgewidth=0.6,
                        transform=edge, clip_on=False)
                failures[p.status] = failures.get(p.status, 0) + 1
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="major", alpha=0.3)
    ax.axvline(floor, color="0.5", linestyle=":", linewidth=1)
    return failures, method_labels, step_labels


def uses_cpu_time(result) -> bool:
    """The chart's time axis is CPU time when every point has one (records made before the
    worker's CPU time was kept have only wall time: then the whole chart is wall time)."""
    return all(math.isfinite(p.cpu_s) for p in result.points if p.line.role == "main")


def chart_time(point, result) -> float:
    """A point's time on the chart [s]: its CPU time (min of runs, build, integration and
    static solve), which other jobs on the machine hardly change, else its wall time."""
    return point.cpu_s if uses_cpu_time(result) else point.time_s


def machine_note(result) -> str:
    """The machine and its load on the chart: CPU, cores, load average at start and end."""
    start, end = result.machine.get("start", {}), result.machine.get("end", {})
    if not start:
        return "machine not recorded"
    load = "load average (1, 5, 15 min)"
    return (f"{start.get('CPU', '?')}, {start.get('cores (logical / usable)', '?')} cores; "
            f"load {start.get(load, '?')} at the start, {end.get(load, '?')} at the end "
            f"({start.get('time (UTC)', '')} UTC)")


def _neighbour(xs, ys, i: int):
    """The point next to the end ``i`` of a line (its label faces away from it), or None."""
    if len(xs) < 2:
        return None
    j = 1 if i == 0 else len(xs) - 2
    return xs[j], ys[j]


def _step_note(result, lines) -> str:
    """What the step labels show and what they leave out, for the chart's reader."""
    steps = [sorted({p.value for p in result.points if p.line == line and p.ok}, reverse=True)
             for line in lines if line.parameter == "step"]
    ratios = {round(a / b, 6) for s in steps for a, b in zip(s[:-1], s[1:])}
    if not ratios:
        return ""
    between = (f"the step divides by {ratios.pop():g} from point to point" if len(ratios) == 1
               else "the steps between are in the table")
    return ("Labels: each line's method at its smallest rtol or step; "
            "fixed-step lines: step h [s] at the largest and the smallest step, " + between + ".")


def _legend_handles(failures: dict[str, int], engines, families) -> list:
    handles = [Patch(color=OKABE_ITO[FAMILIES[f][0]], label=f) for f in families]
    handles += [Line2D([], [], color="0.3", marker=ENGINE_MARKERS[e], linestyle="none",
                       label=f"{e} engine") for e in engines]
    handles += [Line2D([], [], color="0.3", linestyle=":", label="multibody adaptive, default "
                       "fine phase (others: fine phase off)"),
                Line2D([], [], linestyle="none", marker="*", markersize=12, markerfacecolor="none",
                       markeredgecolor="black", label="engine default settings"),
                Line2D([], [], linestyle="none", marker="o", markerfacecolor="white",
                       markeredgecolor="0.3", label="at or below the noise floor"),
                Line2D([], [], color="0.5", linestyle=":", label="noise floor (10 x reference "
                       "uncertainty)")]
    handles += [Line2D([], [], linestyle="none", marker=FAILURE_MARKERS.get(k, "*"), color="0.6",
                       markeredgecolor="black", markersize=8,
                       label=f"{FAILURE_LABELS.get(k, k)} ({n}, at the right edge: no error)")
                for k, n in sorted(failures.items())]
    return handles


def _title(result) -> str:
    sc = result.scene
    return (f"{sc.bundle} bundle, {sc['ice.thickness'] * 1000:g} mm ice, t_end = "
            f"{result.t_end:g} s; error against {result.reference.record.label} rtol "
            f"{result.reference.record.settings['rtol']:g}")


def plot_work_precision(result: WorkPrecisionResult, path: str | Path) -> None:
    """CPU time (y, log; wall time for records without one) against relative error (x, log):
    one panel per error measure, the machine and its load under the legend.

    Both engines on the same axes: colour = method family (:data:`FAMILIES`, Okabe-Ito), marker
    = engine, each line labelled with its method at its smallest rtol or step, fixed-step lines
    with their step [s] at their first and last point (the chart says so);
    :func:`comparison.output.plots.labels.place_labels` keeps the labels apart.  A black star
    marks each engine's default settings; failed points sit on the right edge at the time
    they used, with a marker per kind.  Only the main lines (default implementation) are
    drawn; :func:`plot_implementations` compares implementations.
    """
    lines = list(dict.fromkeys(p.line for p in result.points if p.line.role == "main"))
    shared = _shared_methods(lines)
    fig, axes = plt.subplots(1, len(CHART_MEASURES), figsize=(6.2 * len(CHART_MEASURES), 7.4),
                             sharey=True, squeeze=False, dpi=DPI)
    failures: dict[str, int] = {}
    labels = []
    for ax, measure in zip(axes[0], CHART_MEASURES):
        counts, methods, steps = _draw_lines(ax, result, measure, lines, label_steps=True,
                                             shared=shared)
        labels.append(methods + steps)  # method labels first: they get the better places
        for k, n in counts.items():
            failures[k] = max(failures.get(k, 0), n)
        ax.set_xlabel(f"relative error of {result.measures[measure]} [-]")
        ax.set_title(result.measures[measure], fontsize=11)
    axes[0][0].set_ylabel("CPU time of the run (build, integration, static solve), min of "
                          "runs [s]" if uses_cpu_time(result) else
                          "wall time of the integration, min of runs [s]")
    families = [f for f in FAMILIES if any(_family(l.method)[0] == f for l in lines)]
    engines = [e for e in ENGINE_MARKERS if any(l.engine == e for l in lines)]
    fig.legend(handles=_legend_handles(failures, engines, families), loc="lower center",
               ncol=3, fontsize=8.5, frameon=False)
    fig.suptitle("Work-precision: " + _title(result), fontsize=12, y=0.985)
    fig.text(0.5, 0.945, _step_note(result, lines), ha="center", fontsize=9, color="0.25")
    fig.text(0.5, 0.005, "Machine: " + machine_note(result), ha="center", fontsize=8,
             color="0.25")
    tight_layout(fig, rect=(0, 0.14, 1, 0.94))
    for ax, requests in zip(axes[0], labels):  # after the layout: placing is in display units
        place_labels(ax, requests)
    save_figure(fig, path, tight=False, dpi=DPI)


def plot_implementations(result: WorkPrecisionResult, path: str | Path) -> None:
    """The same integrators with another implementation choice (finite-difference Jacobian,
    Python user functions) beside their default implementation: RMS state error against time.

    Same colours and markers as :func:`plot_work_precision`; solid = the default
    implementation, dashed = the alternative.  The error must not move (same integrator), the
    time does: this is an implementation comparison, not an integrator one.
    """
    alt = list(dict.fromkeys(p.line for p in result.points if p.line.role == "implementation"))
    base = [l for l in dict.fromkeys(p.line for p in result.points if p.line.role == "main")
            if any((a.engine, a.method, a.extra) == (l.engine, l.method, l.extra) for a in alt)]
    fig, ax = plt.subplots(figsize=(7.0, 4.6), dpi=DPI)
    measure = "rms_state"
    requests = []
    floor = max(result.noise_floor(measure), ERROR_FLOOR)
    for line in base + alt:
        pts = sorted((p for p in result.points if p.line == line and p.ok
                      and math.isfinite(p.errors[measure])), key=lambda p: -p.value)
        style = dict(_line_style(line), linestyle="--" if line.role == "implementation" else "-")
        xs = [max(p.errors[measure], floor) for p in pts]
        ax.plot(xs, [p.time_s for p in pts], markersize=4, linewidth=1.2, **style)
        if pts:
            requests.append(LabelRequest(
                ("ref:" if line.engine == "reference" else "mb:") + _short_label(line) + (
                    f" ({line.variant})" if line.role == "main" and line.variant else ""),
                (xs[-1], pts[-1].time_s), style["color"], 6.5,
                _neighbour(xs, [p.time_s for p in pts], -1)))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="major", alpha=0.3)
    ax.set_xlabel(f"relative error of {result.measures[measure]} [-]")
    ax.set_ylabel("wall time, min of runs [s]")
    ax.set_title("Implementations: solid default (analytic Jacobian / symbolic user functions),\n"
                 "dashed alternative (finite differences / Python user functions)", fontsize=9)
    place_labels(ax, requests)
    save_figure(fig, path, dpi=DPI)


def plot_convergence(result: WorkPrecisionResult, path: str | Path) -> None:
    """Error against requested tolerance for the adaptive methods: one panel per measure.

    Same colours and markers as :func:`plot_work_precision`; the grey diagonal is error = rtol.
    An integrator whose error control works has a line roughly parallel to it; a line flat
    over the tolerance means something else (a step cap, sampling) sets the error.
    """
    lines = list(dict.fromkeys(p.line for p in result.points
                               if p.line.role == "main" and p.line.adaptive))
    shared = _shared_methods(lines)
    fig, axes = plt.subplots(1, len(CHART_MEASURES), figsize=(6.2 * len(CHART_MEASURES), 5.0),
                             sharey=True, squeeze=False, dpi=DPI)
    labels = []
    rtols = sorted({p.value for p in result.points if p.line in lines})
    for ax, measure in zip(axes[0], CHART_MEASURES):
        floor = max(result.noise_floor(measure), ERROR_FLOOR)
        requests = []
        for line in lines:
            pts = sorted((p for p in result.points if p.line == line and p.ok
                          and math.isfinite(p.errors[measure])), key=lambda p: p.value)
            style = _line_style(line)
            ys = [max(p.errors[measure], floor) for p in pts]
            ax.plot([p.value for p in pts], ys, markersize=4, linewidth=1.2, **style)
            if pts:
                # Right of the end point (every line ends at the same rtol), not along the line.
                requests.append(LabelRequest(_short_label(line, shared), (pts[-1].value, ys[-1]),
                                             style["color"], 6.5))
        labels.append(requests)
        if rtols:
            ax.plot(rtols, rtols, color="0.6", linewidth=1, label="error = rtol")
            # Every line ends at the largest rtol: room on its right for a column of labels.
            ax.set_xlim(rtols[0] / 10 ** 0.3, rtols[-1] * 10 ** LABEL_ROOM_DECADES)
        ax.axhline(floor, color="0.5", linestyle=":", linewidth=1)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(True, which="major", alpha=0.3)
        ax.set_xlabel("rtol [-]")
        ax.set_title(result.measures[measure], fontsize=10)
    axes[0][0].set_ylabel("relative error [-]")
    axes[0][0].legend(fontsize=8, loc="upper left")
    fig.suptitle("Convergence of the adaptive methods: " + _title(result), fontsize=10)
    tight_layout(fig, rect=(0, 0, 1, 0.94))
    for ax, requests in zip(axes[0], labels):  # after the layout and the legend
        place_labels(ax, requests)
    save_figure(fig, path, tight=False, dpi=DPI)


def plot_stability(result: StabilityResult, path: str | Path) -> None:
    """Class map per method (step size x ice thickness) with the predicted limits drawn on it.

    Cells: run classes of the coarse grid (:data:`comparison.output.plots.style.CLASS_COLORS`,
    Okabe-Ito).  Black solid line: the step limit predicted from the eigenvalues at the
    stiffest instant; dashed: at the end state.  Located limits (bisection to 2 % in h) over
    them: a black diamond per thickness for the largest stable step, a white circle for the
    largest accurate one.
    """
    methods = list(result.methods)
    ncol = 4
    nrow = math.ceil(len(methods) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.4 * nrow + 0.8), squeeze=False,
                             sharex=True, sharey=True)
    steps = np.array(sorted(result.steps))
    ice = np.array(sorted(result.ice_mm))
    # Cell edges halfway (in log step / linear ice) between grid points.
    ls = np.log10(steps)
    sx = 10 ** np.concatenate([[ls[0] - (ls[1] - ls[0]) / 2], (ls[1:] + ls[:-1]) / 2,
                               [ls[-1] + (ls[-1] - ls[-2]) / 2]]) if len(ls) > 1 else \
        np.array([steps[0] / 2, steps[0] * 2])
    di = (ice[1] - ice[0]) if len(ice) > 1 else 10.0
    iy = np.concatenate([[ice[0] - di / 2], (ice[1:] + ice[:-1]) / 2, [ice[-1] + di / 2]])
    for k, (engine, method) in enumerate(methods):
        ax = axes[k // ncol][k % ncol]
        for run in result.runs:
            if (run.engine, run.method) != (engine, method) or run.probe:
                continue
            i, j = int(np.searchsorted(steps, run.step)), int(np.searchsorted(ice, run.ice_mm))
            ax.fill_between([sx[i], sx[i + 1]], iy[j], iy[j + 1],
                            color=CLASS_COLORS[run.run_class.value], linewidth=0)
        lims = sorted((lim for lim in result.limits if (lim.engine, lim.method) == (engine, method)),
                      key=lambda lim: lim.ice_mm)
        ys = [lim.ice_mm for lim in lims]
        for attr, style in (("predicted_peak", "-"), ("predicted_end", "--")):
            xs = [getattr(lim, attr) for lim in lims]
            if all(math.isfinite(x) and x > 0 for x in xs):
                ax.plot(xs, ys, style, color="black", linewidth=1.4)
        for attr, marker, face in (("stable_located", "D", "black"),
                                   ("accurate_located", "o", "white")):
            pts = [(getattr(lim, attr), lim.ice_mm) for lim in lims
                   if math.isfinite(getattr(lim, attr))]
            if pts:
                ax.plot(*zip(*pts), linestyle="none", marker=marker, markersize=6,
                        markerfacecolor=face, markeredgecolor="black", markeredgewidth=1.0)
        ax.set_xscale("log")
        ax.set_xlim(sx[0], sx[-1])
        ax.set_ylim(iy[0], iy[-1])
        ax.set_title(f"{engine}:{method}", fontsize=10)
        if k % ncol == 0:
            ax.set_ylabel("ice thickness [mm]")
        if k // ncol == nrow - 1 or k + ncol >= len(methods):
            ax.set_xlabel("step size h [s]")
            ax.tick_params(labelbottom=True)
    for k in range(len(methods), nrow * ncol):
        axes[k // ncol][k % ncol].axis("off")
    handles = [Patch(color=color, label=name) for name, color in CLASS_COLORS.items()]
    handles += [Line2D([], [], color="black", linestyle="-", label="predicted limit (stiffest instant)"),
                Line2D([], [], color="black", linestyle="--", label="predicted limit (end state)"),
                Line2D([], [], linestyle="none", marker="D", markerfacecolor="black",
                       markeredgecolor="black", label="located stable limit (2 % in h)"),
                Line2D([], [], linestyle="none", marker="o", markerfacecolor="white",
                       markeredgecolor="black", label="located accurate limit (2 % in h)")]
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=9, frameon=False)
    fig.suptitle(f"Fixed-step stability map, {result.bundle} bundle, t_end = {result.t_end:g} s, "
                 f"accurate = within {result.tol * 100:g} % of the converged reference; cells: "
                 "coarse grid, markers: located limits", fontsize=11)
    tight_layout(fig, rect=(0, 0.07, 1, 0.96))
    save_figure(fig, path, tight=False, dpi=DPI)
