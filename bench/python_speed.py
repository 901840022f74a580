"""Speed of the Python package beside the command line (a benchmark, not a test).

  python bench/python_speed.py [--runs N] [--dask-runs M] [--repeat K] [--no-dask] [--two-threads]

Every measurement is repeated K times, interleaved, and the best (minimum time, maximum rate)
of each path is compared: on a shared machine the other processes only ever slow a repeat down,
so the best repeat is the one closest to the idle machine. The medians are printed too.

1. The default solve: `Model().simulate()` from Python (wall time of the call, 20 calls a
   repeat) against the same library call, `undulate_core::simulate`, timed inside a Rust process
   of its own (`cargo build --release -p undulate-py --features examples --example simulate_timing`), so that
   neither includes a process start; and the extra cost of `run.states` (the one transposition
   into the CSV's layout, only when asked for).
2. A sweep of N runs: `undulate.sweep(spec)` (the wall time of the call, reading the Parquet back
   into pandas included) against `undulate sweep SPEC --out FILE` (its own runs/s, from its
   summary line), on the same spec.
3. A sweep of M runs (the issue's 10,000) on Dask, `undulate.dask.sweep` on a
   `LocalCluster(n_workers=2, threads_per_worker=1, processes=True)` (cluster start-up
   excluded; tasks, transfers, the merge and the pandas read included) against the CLI on the
   same spec, when distributed is installed.
4. With --two-threads: two Python threads solving at once against one (the GIL is released, so
   on two idle cores the pair takes about the time of one).

Needs the `undulate` binary (UNDULATE_BIN or target/release/undulate) and the timing example
(UNDULATE_TIMING or target/release/examples/simulate_timing).
"""

from __future__ import annotations

import argparse
import os
import pathlib
import platform
import re
import statistics
import subprocess
import tempfile
import threading
import time

import undulate

try:
    import undulate.dask as undulate_dask
except ImportError:  # without distributed
    undulate_dask = None

REPO = pathlib.Path(__file__).resolve().parents[1]


def spec_text(runs: int) -> str:
    """A grid of `runs` values of `coupling.gap` on the default model."""
    step = 0.07 / max(1, runs - 1)
    return (
        "batch = 256\n[parameters]\n"
        f'"coupling.gap" = {{ from = 0.03, to = {0.03 + step * (runs - 1):.12g}, step = {step:.12g} }}\n'
    )


def cpu_name() -> str:
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def cli_sweep(exe: str, spec: pathlib.Path, out: pathlib.Path) -> float:
    """runs/s of `undulate sweep`, from its summary line."""
    r = subprocess.run([exe, "sweep", str(spec), "--out", str(out), "--quiet"],
                       capture_output=True, text=True, check=True)
    return float(re.search(r"\(([\d.]+) runs/s\)", r.stderr).group(1))


def line(name: str, xs, unit: str, best) -> str:
    return f"  {name:<24} {' '.join(f'{x:.2f}' for x in xs)} {unit}; best {best(xs):.2f}, median {statistics.median(xs):.2f}"


def solve_overhead(timing: str, repeat: int) -> None:
    m = undulate.Model()
    m.simulate()
    calls, rust, inside, states = [], [], [], []
    for _ in range(repeat):
        for _ in range(20):
            t0 = time.perf_counter()
            run = m.simulate()
            calls.append((time.perf_counter() - t0) * 1e3)
            inside.append(run.info["solver"]["wall_s"] * 1e3)
            t0 = time.perf_counter()
            run.states
            states.append((time.perf_counter() - t0) * 1e3)
        out = subprocess.run([timing, "20"], capture_output=True, text=True, check=True).stdout.split()
        rust.append(float(out[1]))  # best of its 20 calls
    best_py = min(calls)
    best_rust = min(rust)
    print("default solve (ms per call):")
    print(line("Python m.simulate()", [min(calls[k * 20:(k + 1) * 20]) for k in range(repeat)], "ms (best of 20 per repeat)", min))
    print(line("Rust undulate_core::simulate", rust, "ms (best of 20 per repeat)", min))
    print(f"  Python over Rust, best against best: {100 * (best_py / best_rust - 1):+.1f}%")
    print(f"  the integration alone (solver wall_s): best {min(inside):.2f} ms; run.states when asked: best {min(states):.2f} ms")


def two_threads(repeat: int) -> None:
    m = undulate.Model().set("simulation.t_end", 40000, "simulation.samples", 40001)
    m.simulate()

    def pair() -> float:
        ts = [threading.Thread(target=m.simulate) for _ in range(2)]
        t0 = time.perf_counter()
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        return time.perf_counter() - t0

    one, two = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        m.simulate()
        one.append(time.perf_counter() - t0)
        two.append(pair())
    print("two threads solving at once (s):")
    print(line("one solve", one, "s", min))
    print(line("two solves, two threads", two, "s", min))
    print(f"  pair over one, best against best: {min(two) / min(one):.2f}x (2x if the GIL were held)")


def sweeps(exe: str, runs: int, dask_runs: int, repeat: int, use_dask: bool) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        spec = pathlib.Path(tmp) / "spec.toml"
        spec.write_text(spec_text(runs))
        cli_rates, py_rates = [], []
        for k in range(repeat):
            cli_rates.append(cli_sweep(exe, spec, pathlib.Path(tmp) / f"cli-{k}.parquet"))
            t0 = time.perf_counter()
            df = undulate.sweep(spec, progress=False)
            py_rates.append(len(df) / (time.perf_counter() - t0))
        print(f"sweep of {runs} runs (runs/s):")
        print(line("undulate sweep (CLI)", cli_rates, "runs/s", max))
        print(line("undulate.sweep", py_rates, "runs/s", max))
        print(f"  undulate.sweep / CLI, best against best: {100 * max(py_rates) / max(cli_rates):.1f}%")
        if not use_dask or undulate_dask is None:
            return
        import distributed

        spec = pathlib.Path(tmp) / "dask-spec.toml"
        spec.write_text(spec_text(dask_runs))
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None)
        client = distributed.Client(cluster)
        try:
            cli_rates, dask_rates = [], []
            for k in range(repeat):
                cli_rates.append(cli_sweep(exe, spec, pathlib.Path(tmp) / f"cli-dask-{k}.parquet"))
                t0 = time.perf_counter()
                df = undulate_dask.sweep(spec, client=client)
                dask_rates.append(len(df) / (time.perf_counter() - t0))
                assert len(df) == dask_runs
            print(f"sweep of {dask_runs} runs on Dask, LocalCluster(n_workers=2, processes=True) (runs/s):")
            print(line("undulate sweep (CLI)", cli_rates, "runs/s", max))
            print(line("undulate.dask.sweep", dask_rates, "runs/s", max))
            print(f"  undulate.dask.sweep / CLI, best against best: {100 * max(dask_rates) / max(cli_rates):.1f}%")
        finally:
            client.close()
            cluster.close()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--dask-runs", type=int, default=10000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--two-threads", action="store_true")
    ap.add_argument("--skip-solve", action="store_true")
    ap.add_argument("--skip-sweep", action="store_true")
    a = ap.parse_args()
    exe = os.environ.get("UNDULATE_BIN", str(REPO / "target" / "release" / "undulate"))
    timing = os.environ.get("UNDULATE_TIMING", str(REPO / "target" / "release" / "examples" / "simulate_timing"))
    print(f"CPU: {cpu_name()}, {os.cpu_count()} logical cores; load average {os.getloadavg()[0]:.2f} at the start")
    if not a.skip_solve:
        solve_overhead(timing, a.repeat)
    if a.two_threads:
        two_threads(a.repeat)
    if not a.skip_sweep:
        sweeps(exe, a.runs, a.dask_runs, a.repeat, not a.no_dask)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
