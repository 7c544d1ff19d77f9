"""Wall time of the 18-run paper sweep with the default reference method (run by hand).

    python benchmarks/bench_reference.py [--repeats 3]

Prints the median over repeats of the sweep's wall time, and a breakdown of one
quad 30 mm run: lumping, integration (RHS, Jacobian and scipy's own stepping),
static solve.  Goal (issue 2): sweep under 10 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import statistics
import time

from comparison.engines import MethodSpec, run
from reference.lumping import lump
from reference.scene import preset
from reference.solve import solve
from reference.statics import static_equilibrium

BUNDLES = ("twin", "triple", "quad")
THICKNESSES_MM = (10, 20, 30, 40, 50, 60)


def sweep_seconds(thicknesses_mm=THICKNESSES_MM, settings=None) -> float:
    """One pass over the paper scenes (18 by default), lumping to static solve included [s]."""
    start = time.perf_counter()
    for bundle in BUNDLES:
        for mm in thicknesses_mm:
            run(preset(bundle).with_({"ice.thickness": mm / 1000}),
                MethodSpec("reference", "LSODA", dict(settings or {})))
    return time.perf_counter() - start


def breakdown(t_end: float = 60.0) -> None:
    """Where one quad 30 mm run spends its time."""
    scene = preset("quad").with_({"ice.thickness": 0.03})
    t0 = time.perf_counter()
    system = lump(scene)
    t1 = time.perf_counter()
    profile = cProfile.Profile()
    profile.enable()
    trajectory = solve(system, t_end=t_end)
    profile.disable()
    t2 = time.perf_counter()
    static_equilibrium(system, trajectory.final_coordinates)
    t3 = time.perf_counter()
    stats = pstats.Stats(profile)
    table = {f"{func[0].split('/')[-1]}:{func[2]}": row[3] for func, row in stats.stats.items()}
    rhs = table.get("ode.py:rhs", 0.0)
    jac = table.get("ode.py:jacobian", 0.0)
    integ = t2 - t1
    print(f"quad 30 mm: lumping {t1 - t0:.3f} s, integration {integ:.3f} s "
          f"(profiled; {trajectory.stats}), static {t3 - t2:.3f} s")
    print(f"  inside the integration (cProfile cumulative): RHS {rhs:.3f} s, Jacobian {jac:.3f} s, "
          f"the rest (scipy stepping, dense output, sampling) {max(integ - rhs - jac, 0):.3f} s")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--thicknesses-mm", type=float, nargs="+", default=THICKNESSES_MM,
                        help="ice of the sweep's scenes [mm] (default: the paper's six)")
    parser.add_argument("--t-end", type=float, default=None,
                        help="end time [s] (default: the engine's)")
    args = parser.parse_args(argv)
    settings = {} if args.t_end is None else {"t_end": args.t_end}
    n_runs = len(BUNDLES) * len(args.thicknesses_mm)
    sweep_seconds(args.thicknesses_mm, settings)  # warm-up: imports, caches
    times = [sweep_seconds(args.thicknesses_mm, settings) for _ in range(args.repeats)]
    print(f"{n_runs}-run paper sweep, reference LSODA defaults: median "
          f"{statistics.median(times):.2f} s (min {min(times):.2f}, max {max(times):.2f}, "
          f"{args.repeats} repeats)")
    breakdown(60.0 if args.t_end is None else args.t_end)


if __name__ == "__main__":
    main()
