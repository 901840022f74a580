#!/usr/bin/env python3
"""Side-by-side benchmark: the paper's SciPy pipeline against undulate, at equal accuracy.

The baseline is what a user of the paper would run: `scipy.integrate.odeint` (LSODA) on the 48
equations of the paper's code listing (`FHND`, written out here for all 12 pairs exactly as the
listing's pattern), at odeint's default tolerances, on t = linspace(0, 2000, 20001). Its accuracy is
measured against the independent reference in data/reference/trajectory_reference.csv (worst
absolute deviation over the grid). undulate is then timed at the loosest tolerance at which it is at
least as close to the reference (found by scanning rtol from 1e-6 in steps of 10^0.5, atol = rtol/100),
for each native method (dop853, dopri5), with the solver's own wall time as recorded in run.json
(`wall_s`, the solve only), best of N runs each. Prints one table and the speed ratios.

Two timings of undulate are reported:
- fresh process: best of N `undulate simulate` processes, each solving once (a CLI user's case);
- in one process: best of 20 solves in one process (`profile_solve`, the library's case, e.g. a
  program or sweep that solves many times). This is how the baseline itself is timed: best of 3
  odeint calls in this one Python process.
A fresh process's first solve is 0.2-1 ms slower than later ones (first touch of the output
buffer, cold caches and predictors), and on a shared machine the fresh-process figure moves most.

Usage: python3 bench/compare_scipy.py [--undulate target/release/undulate] [--repeat 5]
(the in-process timing needs `cargo build --release --features examples --examples -p undulate-core`).
"""
import argparse
import os
import sys
import time

import numpy as np
from scipy.integrate import odeint

from _paper import ROOT, FHND, initial_state, load_reference, run_in_process, run_undulate, worst_deviation


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--undulate", default=os.path.join(ROOT, "target", "release", "undulate"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--baseline-repeat", type=int, default=3)
    ap.add_argument("--profile-solve", default=os.path.join(ROOT, "target", "release", "examples", "profile_solve"))
    args = ap.parse_args()

    ref = load_reference()
    t = np.linspace(0, 2000, 20001)
    y0 = initial_state()

    # Baseline: the paper's pipeline.
    times = []
    for _ in range(args.baseline_repeat):
        start = time.perf_counter()
        sol, info = odeint(FHND, y0, t, full_output=True)
        times.append(time.perf_counter() - start)
    base_s = min(times)
    base_err = worst_deviation(sol, ref)
    base_nfe = int(info["nfe"][-1])

    # undulate at the loosest tolerance that is at least as accurate, for each native method.
    results = []
    for method in ["dop853", "dopri5"]:
        rows = []
        chosen = None
        for exp in [6, 6.5, 7, 7.5, 8, 8.5, 9, 9.5, 10]:
            rtol = 10.0 ** -exp
            atol = rtol / 100.0
            sets = [f"solver.method={method}", f"solver.rtol={rtol:.3e}", f"solver.atol={atol:.3e}"]
            wall, states, solver = run_undulate(args.undulate, sets, 1)
            err = worst_deviation(states, ref)
            rows.append((rtol, atol, err))
            if err <= base_err:
                chosen = sets
                break
        if chosen is None:
            print(f"undulate {method} did not reach the baseline's accuracy in the scanned range", file=sys.stderr)
            return 1
        wall, states, solver = run_undulate(args.undulate, chosen, args.repeat)
        warm = run_in_process(args.profile_solve, method, rows[-1][0], rows[-1][1])
        results.append((method, rows[-1][0], rows[-1][1], worst_deviation(states, ref), wall, solver, rows, warm))
    default_wall, default_states, default_solver = run_undulate(args.undulate, [], args.repeat)

    print("Paper's default network, t 0..2000, 20001 samples; worst |deviation| from the SciPy DOP853 reference over the grid")
    print(f"{'pipeline':52} {'worst dev':>10} {'fresh proc.':>11} {'in process':>13} {'rhs evals':>10}")
    print(f"{'SciPy odeint (LSODA), default tolerances':52} {base_err:10.2e} {'':>11} {base_s * 1e3:10.1f} ms {base_nfe:10d}")
    fmt_warm = lambda w: f"{w * 1e3:10.2f} ms" if w is not None else f"{'(no example)':>13}"
    for method, rtol, atol, err, wall, solver, _, warm in results:
        label = f"{solver['integrator']} rtol {rtol:.1e} atol {atol:.1e}"
        print(f"{label:52} {err:10.2e} {wall * 1e3:8.2f} ms {fmt_warm(warm)} {solver['rhs_evaluations']:10d}")
    print(f"{'undulate default (dop853, rtol 1e-6, atol 1e-9)':52} {worst_deviation(default_states, ref):10.2e} {default_wall * 1e3:8.2f} ms {'':>13} {default_solver['rhs_evaluations']:10d}")
    for method, _, _, _, wall, _, rows, warm in results:
        in_process = f", {base_s / warm:.0f}x in one process" if warm is not None else ""
        print(f"{method}: speed ratio at equal accuracy {base_s / wall:.0f}x in a fresh process{in_process}; tolerance scan:",
              ", ".join(f"rtol {r:.1e}: {e:.2e}" for r, _, e in rows))
    best = min(results, key=lambda r: r[4])
    line = f"speed ratio at equal accuracy, fastest method ({best[0]}): {base_s / best[4]:.0f}x in a fresh process"
    if best[7] is not None:
        line += f", {base_s / best[7]:.0f}x in one process as odeint is timed"
    print(line + "  (target: 500x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
