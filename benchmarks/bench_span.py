"""Benchmark of the span formulation (docs/model.md §13), run by hand: ``python benchmarks/bench_span.py``.

Quad bundle, 30 mm ice, N = 20 links per chain, 20 s, each engine at its defaults.  Reports
medians of ``--repeat`` timed runs after one warm-up:

* per engine: wall and CPU time of one run (span statics excluded, the engine's build
  included), steps; the reference also with its numpy right-hand side where the compiled one
  (:mod:`reference.span_kernel`, numba) is its default;
* per engine: one whole run through the harness (``comparison.engines.run``: span statics,
  integration, static solve, metrics), as ``simulate`` and every sweep run it;
* where the CPU time of one reference run goes, per kernel: right-hand sides, Jacobians,
  factorisations and solves of Radau's linear systems (:mod:`reference.span_banded`), with the
  compiled kernel its Newton iterations (:mod:`reference.span_radau`, their right-hand sides and
  solves inside) and dense output, the histories, and the rest (scipy's Radau step, the
  stepping loop);
* where the time of one multibody run goes: the span statics, the Exudyn build (incl.
  Assemble), the fine phase, the coarse phase, the sensor data -> Trajectory, the static solve;
* what the integration costs without each of its parts: without sensors, without the
  node-damping user functions (built-in linear dashpots instead: different physics, a cost
  probe only), without the blow-up guard.
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from reference.scene import preset  # noqa: E402
from reference.span_system import build_span as build_span_system  # noqa: E402

from multibody import span_solve  # noqa: E402
from multibody.solve import run_phases  # noqa: E402
from multibody.span_build import build_span  # noqa: E402


def _timed(function):
    wall, cpu = time.perf_counter(), time.process_time()
    result = function()
    return time.perf_counter() - wall, time.process_time() - cpu, result


def _medians(repeat, function):
    """Medians of (wall, cpu) over ``repeat`` runs after a warm-up, and the last result."""
    function()
    runs = [_timed(function) for _ in range(repeat)]
    return (statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs),
            runs[-1][2])


def _engines():
    engines = {"multibody DOPRI5 symbolic": lambda s, t: span_solve.solve_span(s, t_end=t),
               "multibody DOPRI5 python UF": lambda s, t: span_solve.solve_span(s, t_end=t,
                                                                                 uf="python")}
    try:
        from reference.span_solve import solve_span as reference_solve_span
    except ImportError:
        print("reference.span_solve not available: reference engine skipped")
    else:
        from reference.kernels import COMPILED_AVAILABLE
        engines["reference (defaults)"] = lambda s, t: reference_solve_span(s, t_end=t)
        if COMPILED_AVAILABLE:   # the default is then the compiled right-hand side
            engines["reference, numpy rhs"] = lambda s, t: reference_solve_span(
                s, t_end=t, kernel="numpy")
    return engines


@contextlib.contextmanager
def _timed_parts(parts):
    """Count calls and CPU time of the named functions while the block runs (then restore)."""
    totals = {label: [0, 0.0] for label in parts}
    saved = []
    for label, (owner, name) in parts.items():
        function = getattr(owner, name)
        saved.append((owner, name, function))

        def timed(*args, _function=function, _total=totals[label], **kwargs):
            start = time.process_time()
            try:
                return _function(*args, **kwargs)
            finally:
                _total[0] += 1
                _total[1] += time.process_time() - start
        setattr(owner, name, timed)
    try:
        yield totals
    finally:
        for owner, name, function in saved:
            setattr(owner, name, function)


def _reference_breakdown(system, t_end, repeat, kernel):
    """Medians over ``repeat`` reference runs of each part's CPU time, and its call count."""
    from reference import span_banded, span_solve as reference_span_solve
    newton = {}
    if kernel == "numpy":
        rhs, solves = (reference_span_solve, "rhs"), (span_banded.BandedFactor, "solve")
    else:
        # The compiled Newton iteration makes its own right-hand sides and solves inside one
        # call: the two rows below count only the step's others (f_new, the error estimate).
        from reference import span_kernel, span_radau
        rhs, solves = (span_kernel, "_span_rhs"), (span_radau, "banded_solve")
        newton = {"Newton iterations": (span_radau.CompiledRadau, "collocation"),
                  "dense output": (span_radau.LeanDenseOutput, "_call_impl")}
    parts = {"right-hand sides": rhs, **newton,
             "Jacobians": (span_banded.SpanBands, "jacobian"),
             "LU factorisations": (span_banded.BandedJacobian, "factor"),
             "linear solves": solves,
             "histories": (reference_span_solve, "finish_history"),
             "link histories": (reference_span_solve, "link_histories")}
    rows = []
    for _ in range(repeat):
        with _timed_parts(parts) as totals:
            start = time.process_time()
            reference_span_solve.solve_span(system, t_end=t_end, kernel=kernel)
            total = time.process_time() - start
        rows.append({**{k: tuple(v) for k, v in totals.items()},
                     "rest": (1, total - sum(v[1] for v in totals.values())),
                     "total": (1, total)})
    return {key: (rows[-1][key][0], statistics.median(r[key][1] for r in rows))
            for key in rows[0]}


def _probe(system, t_end, *, sensors=True, drag=True, guard=True) -> float:
    """CPU time [s] of the integration alone with parts switched off (see module docstring)."""
    model = build_span(system)
    ss = span_solve.span_dynamic_settings("DOPRI5", "adaptive", span_solve.DEFAULT_RTOL,
                                      span_solve.DEFAULT_ATOL, {})
    ss.solution.sensors.active = sensors
    if not drag:
        for damper in model.node_dampers.reshape(-1):
            model.mbs.SetObjectParameter(damper, "springForceUserFunction", 0)
    phases = span_solve._phases("adaptive", t_end, span_solve.MAX_STEP)
    start = time.process_time()
    run_phases(model, ss, phases, None, guard=guard)
    return time.process_time() - start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--segments", type=int, default=20)
    parser.add_argument("--t-end", type=float, default=20.0)
    args = parser.parse_args(argv)

    scene = preset("quad").with_({"ice.thickness": 0.03, "model.formulation": "span",
                                  "span.segments": args.segments})
    t_statics, _, system = _timed(lambda: build_span_system(scene))
    print(f"quad 30 mm, N = {args.segments}, {system.n_dof} DOF, t_end = {args.t_end:g} s, "
          f"medians of {args.repeat}\n")

    for name, engine in _engines().items():
        wall, cpu, tr = _medians(args.repeat, lambda e=engine: e(system, args.t_end))
        print(f"{name:>28s}: wall {wall:6.2f} s  cpu {cpu:6.2f} s  {tr.status.name}, "
              f"{tr.stats.get('steps', '?')} steps, {len(tr.times)} samples")

    from comparison.engines import ENGINES, MethodSpec, run  # noqa: E402 - after sys.path
    for engine in ("reference", "multibody"):
        spec = MethodSpec(engine, ENGINES[engine].default_for("span"), {"t_end": args.t_end})
        wall, cpu, outcome = _medians(args.repeat, lambda s=spec: run(scene, s))
        print(f"{'harness ' + spec.label:>28s}: wall {wall:6.2f} s  cpu {cpu:6.2f} s  "
              f"(statics, run, static solve, metrics; static: {outcome.static_message})")

    from reference.kernels import COMPILED_AVAILABLE, KERNELS
    for kernel in KERNELS if COMPILED_AVAILABLE else ("numpy",):
        print(f"\nreference run, {kernel} right-hand side, where the CPU goes (medians; timer "
              f"overhead in rest):")
        for key, (calls, cpu) in _reference_breakdown(system, args.t_end, args.repeat,
                                                      kernel).items():
            per_call = f"{cpu / calls * 1e6:8.1f} us x {calls}" if calls > 1 else ""
            print(f"  {key:>18s} {cpu:7.3f} s  {per_call}")

    rows = []
    for _ in range(args.repeat):
        fine = span_solve.solve_span(system, t_end=span_solve.FINE_WINDOW_S)
        full = span_solve.solve_span(system, t_end=args.t_end)
        t_static, _, _ = _timed(lambda: span_solve.static_span(system, full.final_coordinates))
        rows.append({"span statics": t_statics, "build": full.stats["build_s"],
                     "fine phase": fine.stats["integrate_s"],
                     "coarse phase": full.stats["integrate_s"] - fine.stats["integrate_s"],
                     "histories": full.stats["histories_s"], "static solve": t_static})
    print("\nmultibody run, medians of wall time [s]:")
    for key in rows[0]:
        print(f"  {key:>14s} {statistics.median(r[key] for r in rows):7.3f}")
    print(f"  steps: fine {fine.stats['steps']}, total {full.stats['steps']}, "
          f"rejected {full.stats['rejected_steps']}")

    print("\nintegration CPU time [s] with parts switched off (medians):")
    for label, kwargs in (("everything", {}), ("no sensors", {"sensors": False}),
                          ("no drag UFs", {"drag": False}), ("no guard", {"guard": False}),
                          ("none of the three", {"sensors": False, "drag": False,
                                                 "guard": False})):
        values = [_probe(system, args.t_end, **kwargs) for _ in range(args.repeat)]
        print(f"  {label:>18s} {statistics.median(values):7.3f}")


if __name__ == "__main__":
    main()
