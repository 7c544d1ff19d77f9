"""The reference engine's default LSODA run four ways, on the same machine in one run (by hand).

    python benchmarks/bench_lsoda.py [--repeats 7] [--bundle quad] [--ice-mm 40] [--t-end 60]

All four are ODEPACK's LSODA on the same right-hand side and analytic Jacobian, at the
engine's default rtol 1e-7 / atol 1e-9, over the same output grid
(:func:`reference.sampling.sample_times`):

``engine``
    :func:`reference.solve.solve`: ``odeint`` in chunks with the wall-clock limit, the runaway
    stop and the peak refinement (:mod:`reference.odeint_run`).
``solve_ivp``
    scipy's ``LSODA`` class stepped from Python by ``solve_ivp`` and sampled from each step's
    dense output (``t_eval``): how the engine ran LSODA before.
``odeint``
    one ``odeint`` call over the whole grid, nothing else: the floor.
``ode``
    ``scipy.integrate.ode("lsoda")`` called once per output time (it keeps ODEPACK's state
    between calls, but has no single-step mode for LSODA).

Printed per way: median wall and CPU time over interleaved repeats, steps, right-hand-side
calls, and the accuracy against a tight run (rtol 1e-12): relative error of the largest
|member force| on the samples and the largest coordinate error [m].
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from scipy.integrate import ode, odeint, solve_ivp

from reference.lumping import lump
from reference.ode import Equations, jacobian, member_forces, rhs
from reference.sampling import sample_times
from reference.scene import preset
from reference.solve import DEFAULT_ATOL, DEFAULT_RTOL, solve


def engine(system, eq, y0, grid):
    tr = solve(system, "LSODA", t_end=grid[-1])
    return (tr.times, np.hstack([tr.coordinates, tr.velocities]), tr.stats["steps"],
            tr.stats["rhs_calls"])


def stepped(system, eq, y0, grid):
    sol = solve_ivp(rhs, (0.0, grid[-1]), y0, method="LSODA", t_eval=grid, args=(eq,),
                    jac=jacobian, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL)
    return sol.t, sol.y.T, None, sol.nfev


def one_odeint(system, eq, y0, grid):
    y, info = odeint(rhs, y0, grid, args=(eq,), Dfun=jacobian, rtol=DEFAULT_RTOL,
                     atol=DEFAULT_ATOL, tfirst=True, full_output=True)
    return grid, y, int(info["nst"][-1]), int(info["nfe"][-1])


def per_output_time(system, eq, y0, grid):
    solver = ode(rhs, jacobian).set_integrator("lsoda", rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL)
    solver.set_initial_value(y0, 0.0).set_f_params(eq).set_jac_params(eq)
    ys = [y0] + [solver.integrate(t).copy() for t in grid[1:]]
    return grid, np.array(ys), None, None


WAYS = {"engine": engine, "solve_ivp": stepped, "odeint": one_odeint, "ode": per_output_time}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--bundle", default="quad")
    parser.add_argument("--ice-mm", type=float, default=40.0)
    parser.add_argument("--t-end", type=float, default=60.0)
    args = parser.parse_args(argv)
    system = lump(preset(args.bundle).with_({"ice.thickness": args.ice_mm / 1000.0}))
    eq = Equations(system)
    y0 = np.concatenate([system.q0, system.v0])
    grid = sample_times(args.t_end)
    tight = solve(system, "LSODA", rtol=1e-12, atol=1e-14, t_end=args.t_end)
    tight_y = np.hstack([tight.coordinates, tight.velocities])
    tight_peak = float(np.max(np.abs(tight.member_forces)))
    n2 = system.n_dof
    walls = {name: [] for name in WAYS}
    cpus = {name: [] for name in WAYS}
    last = {}
    load_start = os.getloadavg()
    for _ in range(args.repeats):
        for name, way in WAYS.items():  # interleaved: a load change hits every way alike
            c0, w0 = time.process_time(), time.perf_counter()
            last[name] = way(system, eq, y0, grid)
            walls[name].append(time.perf_counter() - w0)
            cpus[name].append(time.process_time() - c0)
    load_end = os.getloadavg()
    print(f"{args.bundle} {args.ice_mm:g} mm, t_end {args.t_end:g} s, rtol {DEFAULT_RTOL:g}, "
          f"atol {DEFAULT_ATOL:g}; medians of {args.repeats}; load {load_start[0]:.2f} -> "
          f"{load_end[0]:.2f}")
    print(f"{'way':14s} {'wall [s]':>9s} {'CPU [s]':>9s} {'steps':>7s} {'rhs':>7s} "
          f"{'peak force err':>15s} {'max |dq| [m]':>13s}")
    base = statistics.median(walls["engine"])
    for name in WAYS:
        times, y, steps, calls = last[name]
        peak = float(np.max(np.abs(member_forces(eq, y[:, :n2], y[:, n2:]))))
        on_grid = np.array([np.interp(times, tight.times, tight_y[:, k]) for k in range(n2)]).T
        dq = float(np.max(np.abs(y[:, :n2] - on_grid)))
        wall = statistics.median(walls[name])
        print(f"{name:14s} {wall:9.3f} {statistics.median(cpus[name]):9.3f} "
              f"{steps if steps is not None else '-':>7} {calls if calls is not None else '-':>7} "
              f"{abs(peak - tight_peak) / tight_peak:15.2e} {dq:13.2e}   "
              f"x{wall / base:.2f} of the engine's")


if __name__ == "__main__":
    main()
