"""Speed of the Python package beside the command line (a benchmark, not a test).

  python python/bench.py [--runs N] [--repeat K]

1. The default solve: `Model().simulate()` from Python (wall time of the call, best and median
   of 20) against the same library call, `undulate_core::simulate`, timed from Rust in a process
   of its own (`cargo build --release -p undulate-py --example simulate_timing`), interleaved K
   times; and the extra cost of `run.states` (the one transposition into the CSV's layout).
2. A sweep of N runs: `undulate.sweep(spec)` against `undulate sweep SPEC` (a fresh process),
   interleaved K times, runs/s of each (the CLI's is from its own summary line; the Python one
   is the wall time of the call, reading the Parquet back into pandas included).
3. The same sweep on Dask (`undulate.dask.sweep`, LocalCluster with one single-threaded worker
   per core), when distributed is installed.

Needs the `undulate` binary (UNDULATE_BIN or target/release/undulate).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import re
import statistics
import subprocess
import tempfile
import time

import undulate

try:
    import undulate.dask as undulate_dask
except ImportError:  # without distributed
    undulate_dask = None

REPO = pathlib.Path(__file__).resolve().parents[1]


def spec_text(runs: int) -> str:
    step = 0.07 / max(1, runs - 1)
    return f'batch = 256\n[parameters]\n"coupling.gap" = {{ from = 0.03, to = {0.03 + step * (runs - 1):.12g}, step = {step:.12g} }}\n'


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true")
    a = ap.parse_args()
    exe = os.environ.get("UNDULATE_BIN", str(REPO / "target" / "release" / "undulate"))

    # The same library call from Rust, in its own process (crates/undulate-py/examples).
    timing = os.environ.get("UNDULATE_TIMING", str(REPO / "target" / "release" / "examples" / "simulate_timing"))
    m = undulate.Model()
    m.simulate()
    for rep in range(a.repeat):
        calls, inside, states = [], [], []
        for _ in range(20):
            t0 = time.perf_counter()
            run = m.simulate()
            calls.append(time.perf_counter() - t0)
            inside.append(run.info["solver"]["wall_s"])
            t0 = time.perf_counter()
            run.states
            states.append(time.perf_counter() - t0)
        rust = subprocess.run([timing, "20"], capture_output=True, text=True, check=True).stdout.split()
        rust_best, rust_median = float(rust[1]), float(rust[3])
        print(f"default solve, repeat {rep + 1}: Python m.simulate() best {min(calls) * 1e3:.2f} ms "
              f"(median {statistics.median(calls) * 1e3:.2f}); undulate_core::simulate from Rust best "
              f"{rust_best:.2f} ms (median {rust_median:.2f}): {100 * (min(calls) * 1e3 / rust_best - 1):+.1f}% "
              f"on the best; the integration alone {min(inside) * 1e3:.2f} ms; run.states {min(states) * 1e3:.2f} ms more")

    with tempfile.TemporaryDirectory() as tmp:
        spec = pathlib.Path(tmp) / "spec.toml"
        spec.write_text(spec_text(a.runs))
        cli_rates, py_rates, dask_rates = [], [], []
        client = cluster = None
        if not a.no_dask:
            try:
                import distributed

                cluster = distributed.LocalCluster(
                    n_workers=os.cpu_count() or 1, threads_per_worker=1, processes=True,
                    host="127.0.0.1", dashboard_address=None,
                )
                client = distributed.Client(cluster)
            except ImportError:
                pass
        for k in range(a.repeat):
            out = pathlib.Path(tmp) / f"cli-{k}.parquet"
            r = subprocess.run([exe, "sweep", str(spec), "--out", str(out), "--quiet"],
                               capture_output=True, text=True, check=True)
            cli_rates.append(float(re.search(r"\(([\d.]+) runs/s\)", r.stderr).group(1)))
            t0 = time.perf_counter()
            df = undulate.sweep(spec, progress=False)
            py_rates.append(len(df) / (time.perf_counter() - t0))
            if client is not None:
                t0 = time.perf_counter()
                df = undulate_dask.sweep(spec, client=client)
                dask_rates.append(len(df) / (time.perf_counter() - t0))
        print(f"sweep of {a.runs} runs, runs/s over {a.repeat} interleaved repeats:")
        print(f"  undulate sweep (CLI)  {' '.join(f'{x:.0f}' for x in cli_rates)}  median {statistics.median(cli_rates):.0f}")
        print(f"  undulate.sweep        {' '.join(f'{x:.0f}' for x in py_rates)}  median {statistics.median(py_rates):.0f}"
              f"  ({100 * statistics.median(py_rates) / statistics.median(cli_rates):.0f}% of the CLI)")
        if dask_rates:
            print(f"  undulate.dask.sweep   {' '.join(f'{x:.0f}' for x in dask_rates)}  median {statistics.median(dask_rates):.0f}"
                  f"  ({100 * statistics.median(dask_rates) / statistics.median(cli_rates):.0f}% of the CLI)")
            client.close()
            cluster.close()


if __name__ == "__main__":
    main()
