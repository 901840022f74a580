#!/usr/bin/env python3
"""Peer benchmark: undulate against the paper's SciPy pipeline and numbalsoda, side by side in one run.

Everything runs on the paper's default network (12 pairs, 48 equations, the listing's initial state)
on this machine, in one invocation, so that the ratios compare like with like whatever the CPU.

1. Single runs at equal accuracy, t in [0, 2000] on the paper's grid (20001 samples). The baseline is
   the paper's pipeline: `scipy.integrate.odeint` on `FHND` (bench/_paper.py) at its default
   tolerances. Every other solver is timed at the loosest tolerance (rtol = 10^-3, 10^-3.5, ...,
   atol = rtol / 100) at which its worst deviation from data/reference/trajectory_reference.csv is no
   worse than the baseline's: numbalsoda's DOP853 and LSODA on a numba `cfunc` right-hand side of the
   same 48 equations, `undulate simulate` (a fresh process; the solve's own wall time from run.json)
   and `examples/profile_solve` (best of 20 solves in one process), for both native methods.
2. Ensembles at the sweep's settings: rtol 1e-6, atol 1e-9, 4001 samples over [0, 2000], `--runs`
   runs over `coupling.gap` = linspace(0, 0.1, runs). numbalsoda DOP853 and LSODA in a numba
   `prange` over all cores (bare integration: the samples are computed and kept, no metrics), against
   `undulate sweep` on a spec with the same gap values (engine "ensemble", metrics included, all
   cores; timed as the whole process) and `examples/profile_ensemble` (the ensemble integrator
   alone, one thread, 64 runs with 2 and with 4001 samples: the cost of the steps and of the samples).
3. The NeuroML engines (bench/_neuroml.py): the default model exported by `undulate export neuroml`
   and run by jNeuroML (jLEMS, RK4) and NEURON (CVODE) beside `undulate simulate`; skipped, with a
   note, without them. `python3 bench/_neuroml.py` runs this part alone.
4. The closed loop (`body.mechanics = elastic`) on agar and in water: the solve's wall time from
   run.json with its step and evaluation counts, against part 1's SciPy solve of the network alone
   and, with `--old-undulate BINARY`, against another build timed interleaved with this one.

Every timing is reported as wall time and as CPU time (user + system of the process or of its
threads). On a shared machine the wall time moves with the load and the CPU time much less, so both
ratios are printed; the load average at the start and at the end is in the header.

Install the peers with `python3 -m pip install -r bench/requirements-peers.txt` and build undulate
with `cargo build --release -p undulate --bins` and
`cargo build --release -p undulate-core -p undulate-sweep --features examples --examples`.

Usage: python3 bench/peers.py [--runs 201] [--repeat 3] [--quick] [--old-undulate BINARY] [--out FILE]
"""
import argparse
import json
import os
import platform
import re
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

from _paper import ROOT, FHND, initial_state, load_reference, run_undulate, worst_deviation

RELEASE = os.path.join(ROOT, "target", "release")
BINARIES = {
    "undulate": (os.path.join(RELEASE, "undulate"), "cargo build --release -p undulate --bins"),
    "profile_solve": (os.path.join(RELEASE, "examples", "profile_solve"),
                      "cargo build --release -p undulate-core --features examples --examples"),
    "profile_ensemble": (os.path.join(RELEASE, "examples", "profile_ensemble"),
                         "cargo build --release -p undulate-sweep --features examples --examples"),
}
# The tolerance scan for "equal accuracy": rtol = 10^-e, atol = rtol / 100 (compare_scipy.py's rule).
SCAN = [3 + 0.5 * i for i in range(19)]  # 1e-3 .. 1e-12
# The sweep's settings (the model's default solver tolerances, the metrics grid of [metrics] dt = 0.5).
SWEEP_RTOL, SWEEP_ATOL, SWEEP_SAMPLES = 1e-6, 1e-9, 4001
PAPER_SAMPLES = 20001
T_END = 2000.0
GAP_MAX = 0.1
MXSTEP = 100000  # numbalsoda's step limit per output interval (its default is 10000)


def fail(msg):
    print(f"bench/peers.py: {msg}", file=sys.stderr)
    sys.exit(2)


def check_prerequisites():
    for name, (path, build) in BINARIES.items():
        if not os.path.exists(path):
            fail(f"{path} is missing: build it with `{build}` in {ROOT}")
    missing = []
    for mod in ["scipy", "numba", "numbalsoda"]:
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        fail(f"Python package(s) {', '.join(missing)} missing: "
             f"`python3 -m pip install -r {os.path.join('bench', 'requirements-peers.txt')}`")


# --- the machine -----------------------------------------------------------------------------------

def cpu_header():
    model, flags = platform.processor() or "unknown", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and model == (platform.processor() or "unknown"):
                    model = value.strip()
                elif key.strip() == "flags" and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    yes = lambda f: "yes" if f in flags else "no"
    return (f"CPU: {model}; {os.cpu_count()} cores (os.cpu_count); avx2: {yes('avx2')}, "
            f"avx512f: {yes('avx512f')}, fma: {yes('fma')}; {platform.machine()}, {platform.system()}")


def load_line(when):
    one, five, fifteen = os.getloadavg()
    n = os.cpu_count() or 1
    state = "loaded" if one > 0.5 * n else "quiet"
    return f"load average at {when}: {one:.2f} {five:.2f} {fifteen:.2f} (1, 5, 15 min) on {n} cores: {state}"


# --- timing ----------------------------------------------------------------------------------------

def children_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed_process(cmd):
    """Runs cmd; returns (wall s, CPU s of the child, completed process)."""
    c0, w0 = children_cpu(), time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - w0, children_cpu() - c0
    if p.returncode != 0:
        fail(f"`{' '.join(cmd)}` failed ({p.returncode}): {p.stderr.strip().splitlines()[-1:] or ''}")
    return wall, cpu, p


def best_of(fn, repeat):
    """Best wall and best CPU time of `repeat` calls of fn (in this process, all threads)."""
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        c0, w0 = time.process_time(), time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus), out


# --- numbalsoda: the same 48 equations as a numba cfunc ---------------------------------------------

def make_peers():
    """The right-hand side as a numba cfunc (data[0] = coupling.gap, data[1] counts its evaluations)
    and the single-run and prange-ensemble drivers of numbalsoda's DOP853 and LSODA."""
    import numba as nb
    from numbalsoda import dop853, lsoda, lsoda_sig

    @nb.cfunc(lsoda_sig)
    def rhs(t, v, dvdt, p):
        # FHND of bench/_paper.py term for term, with Dgap from the data array.
        e0 = 0.08
        e1 = 0.08
        g = 0.8
        b0 = 0.46
        b1 = 0.47
        Dhead = -0.2
        Drest = 0.0
        Dgap = p[0]
        J = 0.0
        p[1] += 1.0
        vx0, vy0, dx0, dy0 = v[0], v[1], v[2], v[3]
        dvdt[0] = vx0 - (vx0 ** 3 / 3) - vy0 + Dhead * max(dx0 - vx0, 0.0) + J
        dvdt[1] = e0 * (vx0 - g * vy0 + b0)
        dvdt[2] = dx0 - (dx0 ** 3 / 3) - dy0 + Dhead * max(vx0 - dx0, 0.0) + J
        dvdt[3] = e0 * (dx0 - g * dy0 + b0)
        for k in range(1, 12):
            vx, vy, dx, dy = v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]
            vxu, dxu = v[4 * k - 4], v[4 * k - 2]
            dvdt[4 * k] = vx - (vx ** 3 / 3) - vy + Drest * max(dx - vx, 0.0) + Dgap * max(vxu - vx, 0.0) + J
            dvdt[4 * k + 1] = e1 * (vx - g * vy + b1)
            dvdt[4 * k + 2] = dx - (dx ** 3 / 3) - dy + Drest * max(vx - dx, 0.0) + Dgap * max(dxu - dx, 0.0) + J
            dvdt[4 * k + 3] = e1 * (dx - g * dy + b1)

    funcptr = rhs.address

    def single(solver):
        @nb.njit
        def run(u0, t_eval, gap, rtol, atol):
            data = np.array([gap, 0.0])
            usol, ok = solver(funcptr, u0, t_eval, data, rtol, atol, MXSTEP)
            return usol, ok, data[1]
        return run

    def ensemble(solver):
        @nb.njit(parallel=True)
        def run(u0, t_eval, gaps, rtol, atol):
            n = gaps.shape[0]
            ok = np.zeros(n, np.bool_)
            evals = np.zeros(n)
            last = np.empty((n, u0.shape[0]))
            for i in nb.prange(n):
                data = np.array([gaps[i], 0.0])
                usol, success = solver(funcptr, u0, t_eval, data, rtol, atol, MXSTEP)
                ok[i] = success
                evals[i] = data[1]
                last[i, :] = usol[-1, :]
            return ok, evals, last
        return run

    return {
        "DOP853": (single(dop853), ensemble(dop853)),
        "LSODA": (single(lsoda), ensemble(lsoda)),
    }, nb.get_num_threads()


# --- part 1: single runs at equal accuracy ---------------------------------------------------------

def loosest(solve, base_err):
    """Scans SCAN; returns (rtol, atol, err, scan rows) of the first tolerance as accurate as base_err."""
    rows = []
    for e in SCAN:
        rtol = 10.0 ** -e
        atol = rtol / 100.0
        err = solve(rtol, atol)
        rows.append((rtol, err))
        if err <= base_err:
            return rtol, atol, err, rows
    return None, None, None, rows


def in_process_undulate(binary, method, rtol, atol, repeat=20):
    """profile_solve: best solve wall time of `repeat` (its own line) and the process's CPU / repeat."""
    wall, cpu, p = timed_process([binary, str(repeat), f"{rtol:.3e}", f"{atol:.3e}", "detect", method])
    best = float(p.stdout.split("best of")[1].split(":")[1].split("ms")[0]) / 1e3
    isa = p.stdout.split(":")[0].strip()
    return best, cpu / repeat, isa


def part1(args, peers, out):
    ref = load_reference()
    t = np.linspace(0.0, T_END, PAPER_SAMPLES)
    y0 = initial_state()
    from scipy.integrate import odeint

    out("## 1. Single runs at equal accuracy (t 0..2000, 20001 samples; worst |deviation| from the reference)")
    base_wall, base_cpu, (sol, info) = best_of(lambda: odeint(FHND, y0, t, full_output=True), args.baseline_repeat)
    base_err = worst_deviation(sol, ref)
    rows = [("SciPy odeint (LSODA), default tolerances (the paper)", "1.5e-08", base_err, base_wall, base_cpu,
             int(info["nfe"][-1]))]
    scans = []
    # numbalsoda
    for name, (single, _) in peers.items():
        single(y0, t[:3], 0.05, 1e-6, 1e-9)  # compile outside the timing
        rtol, atol, err, scan = loosest(lambda r, a: worst_deviation(single(y0, t, 0.05, r, a)[0], ref), base_err)
        scans.append((f"numbalsoda {name}", scan))
        if rtol is None:
            out(f"numbalsoda {name} did not reach the baseline's accuracy in the scanned range")
            continue
        wall, cpu, (usol, ok, evals) = best_of(lambda: single(y0, t, 0.05, rtol, atol), args.repeat)
        rows.append((f"numbalsoda {name} (numba cfunc), rtol {rtol:.1e} atol {atol:.1e}", f"{rtol:.1e}", err,
                     wall, cpu, int(evals)))
    # undulate
    binary = BINARIES["undulate"][0]
    for method in ["dop853", "dopri5"]:
        def solve_u(r, a, repeat=1):
            sets = [f"solver.method={method}", f"solver.rtol={r:.3e}", f"solver.atol={a:.3e}"]
            return run_undulate(binary, sets, repeat)
        rtol, atol, err, scan = loosest(lambda r, a: worst_deviation(solve_u(r, a)[1], ref), base_err)
        scans.append((f"undulate {method}", scan))
        if rtol is None:
            out(f"undulate {method} did not reach the baseline's accuracy in the scanned range")
            continue
        wall, states, solver = solve_u(rtol, atol, args.repeat)
        rows.append((f"undulate simulate {method}, rtol {rtol:.1e} atol {atol:.1e} (fresh process)", f"{rtol:.1e}",
                     err, wall, None, solver["rhs_evaluations"]))
        warm, warm_cpu, isa = in_process_undulate(BINARIES["profile_solve"][0], method, rtol, atol)
        rows.append((f"undulate {method} in one process (profile_solve, {isa})", f"{rtol:.1e}", err, warm, warm_cpu,
                     solver["rhs_evaluations"]))
    wall, states, solver = run_undulate(binary, [], args.repeat)
    default_err = worst_deviation(states, ref)
    rows.append(("undulate default (dop853, rtol 1e-6, atol 1e-9), fresh process", "1.0e-06", default_err, wall, None,
                 solver["rhs_evaluations"]))
    warm, warm_cpu, isa = in_process_undulate(BINARIES["profile_solve"][0], "dop853", 1e-6, 1e-9)
    rows.append((f"undulate default in one process (profile_solve, {isa})", "1.0e-06", default_err, warm, warm_cpu,
                 solver["rhs_evaluations"]))

    out("")
    out("| pipeline | worst dev | wall ms | CPU ms | rhs evals | SciPy / it (wall) | SciPy / it (CPU) |")
    out("|---|--:|--:|--:|--:|--:|--:|")
    for label, _, err, w, c, nfe in rows:
        cpu = f"{c * 1e3:.2f}" if c is not None else "-"
        rc = f"{base_cpu / c:.0f}x" if c else "-"
        out(f"| {label} | {err:.2e} | {w * 1e3:.2f} | {cpu} | {nfe} | {base_wall / w:.0f}x | {rc} |")
    out("")
    out("Tolerance scans (rtol: worst deviation; the last one is the first as accurate as SciPy's "
        f"{base_err:.2e}):")
    for name, scan in scans:
        out(f"- {name}: " + ", ".join(f"{r:.1e}: {e:.2e}" for r, e in scan))
    out("")
    # The single-solve goal: undulate's fastest in-process solve at equal accuracy against SciPy.
    eq = [r for r in rows if r[0].startswith("undulate") and "in one process" in r[0] and "default" not in r[0]]
    best = min(eq, key=lambda r: r[3]) if eq else None
    peer = [r for r in rows if r[0].startswith("numbalsoda")]
    best_peer = min(peer, key=lambda r: r[3]) if peer else None
    summary = []
    if best:
        line = (f"single solve at equal accuracy, undulate / SciPy: {base_wall / best[3]:.0f}x wall, "
                f"{base_cpu / best[4]:.0f}x CPU (goal 1000x; {best[0]})")
        if best_peer:
            line += (f"; undulate / fastest numbalsoda ({best_peer[0].split(' (')[0]}): "
                     f"{best_peer[3] / best[3]:.1f}x wall, {best_peer[4] / best[4]:.1f}x CPU")
        summary.append(line)
    return summary, base_wall, base_cpu


# --- part 4: the closed loop -----------------------------------------------------------------------

CLOSED_LOOP = [("agar", "1"), ("water", "0")]


def closed_loop_run(binary, medium, work):
    """One `undulate simulate` of the elastic closed loop; returns (solve wall s, process CPU s, solver)."""
    cmd = [binary, "simulate", "--out", work, "--format", "npz", "--set", "body.mechanics=elastic",
           "--set", f"environment.medium={medium}"]
    _, cpu, _ = timed_process(cmd)
    with open(os.path.join(work, "run.json")) as f:
        rec = json.load(f)
    return rec["solver"]["wall_s"], cpu, rec["solver"]


def part4(args, base_wall, out):
    """The elastic closed loop on agar and in water, against the paper's SciPy solve of the network alone
    (part 1's baseline, this run) and, with --old-undulate, against another build interleaved with it."""
    builds = [("this build", BINARIES["undulate"][0])]
    if args.old_undulate:
        builds.insert(0, ("--old-undulate", args.old_undulate))
    out("## 4. The closed loop (`--set body.mechanics=elastic --set environment.medium=M`, the default run)")
    out("")
    best = {}
    with tempfile.TemporaryDirectory() as work:
        for _ in range(args.repeat):
            for medium_name, medium in CLOSED_LOOP:
                for label, binary in builds:
                    wall, cpu, solver = closed_loop_run(binary, medium, work)
                    key = (label, medium_name)
                    if key not in best or wall < best[key][0]:
                        best[key] = (wall, cpu, solver)
    out("| build | medium | solve wall ms | process CPU ms | steps | rejected | rhs evals | jacobian evals "
        "| body path: steps/rejected/rhs | SciPy network solve / it |")
    out("|---|---|--:|--:|--:|--:|--:|--:|---|--:|")
    for medium_name, _ in CLOSED_LOOP:
        for label, _ in builds:
            wall, cpu, s = best[(label, medium_name)]
            b = s.get("body") or {}
            body = (f"{b['path']}: {b['steps']}/{b['rejected_steps']}/{b['rhs_evaluations']}" if b else "-")
            out(f"| {label} | {medium_name} | {wall * 1e3:.1f} | {cpu * 1e3:.0f} | {s['steps']} | "
                f"{s['rejected_steps']} | {s['rhs_evaluations']} | {s.get('jacobian_evaluations', '-')} | {body} | "
                f"{base_wall / wall:.1f}x |")
    out("")
    summary = []
    for medium_name, _ in CLOSED_LOOP:
        wall = best[("this build", medium_name)][0]
        line = (f"closed loop on {medium_name}: {wall * 1e3:.1f} ms, {base_wall / wall:.1f}x the paper's SciPy "
                "solve of the network alone (goal 60x on agar)")
        if args.old_undulate:
            line += f"; {best[('--old-undulate', medium_name)][0] / wall:.2f}x the --old-undulate build (goal 5x)"
        summary.append(line)
    return summary


# --- part 2: ensembles at the sweep's settings -----------------------------------------------------

def sweep_spec(gaps):
    values = ", ".join(repr(float(g)) for g in gaps)
    return f'# bench/peers.py: coupling.gap over linspace(0, {GAP_MAX}, {len(gaps)})\n[parameters]\n"coupling.gap" = [{values}]\n'


def run_sweep(gaps, repeat):
    """Best of `repeat` whole `undulate sweep` processes on a fresh output: (wall, CPU, own runs/s)."""
    binary = BINARIES["undulate"][0]
    best = None
    with tempfile.TemporaryDirectory() as work:
        spec = os.path.join(work, "peers.toml")
        with open(spec, "w") as f:
            f.write(sweep_spec(gaps))
        for i in range(repeat):
            outp = os.path.join(work, f"out{i}.parquet")
            wall, cpu, p = timed_process([binary, "sweep", spec, "--out", outp, "--quiet"])
            m = re.search(r"\((\d+) runs/s\)", p.stderr)
            own = float(m.group(1)) if m else None
            errors = re.search(r"(\d+) with an error", p.stderr)
            if errors and int(errors.group(1)) > 0:
                fail(f"undulate sweep: {errors.group(1)} runs failed: {p.stderr.strip()}")
            if best is None or wall < best[0]:
                best = (wall, cpu, own)
    return best


def run_profile_ensemble(runs, samples):
    """profile_ensemble: (its own ms/run, best of 3 passes; steps/run; rejected/run; CPU ms/run)."""
    wall, cpu, p = timed_process([BINARIES["profile_ensemble"][0], str(runs), str(samples)])
    m = re.search(r"\(([\d.]+) ms/run\), (\d+) steps/run, (\d+) rejected/run", p.stdout)
    if not m:
        fail(f"profile_ensemble printed an unexpected line: {p.stdout.strip()}")
    # Four passes (three timed, one that checksums every sample).
    return float(m.group(1)), int(m.group(2)), int(m.group(3)), cpu * 1e3 / (4 * runs)


def part2(args, peers, threads, out):
    n = args.runs
    gaps = np.linspace(0.0, GAP_MAX, n)
    t = np.linspace(0.0, T_END, SWEEP_SAMPLES)
    y0 = initial_state()
    out(f"## 2. Ensembles at the sweep's settings ({n} runs over coupling.gap = linspace(0, {GAP_MAX}, {n}); "
        f"rtol {SWEEP_RTOL:g}, atol {SWEEP_ATOL:g}; {SWEEP_SAMPLES} samples over [0, {T_END:g}])")
    rows = []
    for name, (_, ens) in peers.items():
        ens(y0, t[:3], gaps[:2], SWEEP_RTOL, SWEEP_ATOL)  # compile outside the timing
        wall, cpu, (ok, evals, _) = best_of(lambda: ens(y0, t, gaps, SWEEP_RTOL, SWEEP_ATOL), args.repeat)
        if not ok.all():
            out(f"numbalsoda {name}: {int((~ok).sum())} of {n} runs failed")
        rows.append((f"numbalsoda {name}, numba prange on {threads} threads (integration only)", wall, cpu,
                     f"{evals.mean():.0f} rhs evals/run"))
    s_wall, s_cpu, own = run_sweep(gaps, args.repeat)
    cores = os.cpu_count() or 1
    rows.append((f"undulate sweep, {cores} threads (metrics included, whole process)", s_wall, s_cpu,
                 f"its own summary: {own:.0f} runs/s" if own else ""))
    out("")
    out("| ensemble | wall s | runs/s (wall) | CPU s | runs per CPU s | notes |")
    out("|---|--:|--:|--:|--:|---|")
    for label, w, c, note in rows:
        out(f"| {label} | {w:.3f} | {n / w:.1f} | {c:.3f} | {n / c:.1f} | {note} |")
    pe = {}
    for samples in (2, SWEEP_SAMPLES):
        pe[samples] = run_profile_ensemble(args.profile_runs, samples)
    out("")
    out(f"`profile_ensemble {args.profile_runs} N` (the ensemble integrator alone, one thread, gap 0.04..0.06, "
        "best of 3 passes):")
    out("")
    out("| samples | ms/run (wall) | ms/run (CPU, 4 passes) | steps/run | rejected/run |")
    out("|--:|--:|--:|--:|--:|")
    for samples, (ms, steps, rej, cpu_ms) in pe.items():
        out(f"| {samples} | {ms:.2f} | {cpu_ms:.2f} | {steps} | {rej} |")
    out("")
    best_peer = min(rows[:-1], key=lambda r: r[1])
    best_peer_cpu = min(rows[:-1], key=lambda r: r[2])
    summary = [
        f"whole sweep / best peer's bare ensemble: {best_peer[1] / s_wall:.1f}x wall (best peer: "
        f"{best_peer[0].split(',')[0]}), {best_peer_cpu[2] / s_cpu:.1f}x CPU (goal 20x)",
    ]
    ms2, ms4001 = pe[2][0], pe[SWEEP_SAMPLES][0]
    summary.append(f"ensemble integrator per run, one thread: the steps {ms2:.2f} ms, the {SWEEP_SAMPLES} samples "
                   f"{ms4001 - ms2:.2f} ms more; a whole sweep run (metrics included) costs {s_cpu * 1e3 / n:.2f} CPU ms")
    return summary


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=201, help="ensemble runs over coupling.gap (default 201)")
    ap.add_argument("--repeat", type=int, default=3, help="best of this many timings of each (default 3)")
    ap.add_argument("--baseline-repeat", type=int, default=2, help="odeint timings (default 2; several s each)")
    ap.add_argument("--profile-runs", type=int, default=64, help="runs of profile_ensemble (default 64)")
    ap.add_argument("--quick", action="store_true", help="smoke run: 16 ensemble runs, every timing once")
    ap.add_argument("--out", help="also write the report (Markdown) to this file")
    ap.add_argument("--old-undulate", metavar="BINARY",
                    help="another build of undulate to time the closed loop against, interleaved (part 4)")
    args = ap.parse_args()
    if args.quick:
        args.runs, args.repeat, args.baseline_repeat, args.profile_runs = 16, 1, 1, 8
    if args.runs < 2 or args.repeat < 1 or args.baseline_repeat < 1 or args.profile_runs < 1:
        fail("--runs must be at least 2 and --repeat, --baseline-repeat, --profile-runs at least 1")
    check_prerequisites()

    lines = []

    def out(s):
        print(s, flush=True)
        lines.append(s)

    import numba
    import numbalsoda  # noqa: F401  (its version is not exported; pip's record names it)
    import scipy
    version = subprocess.run([BINARIES["undulate"][0], "--version"], capture_output=True, text=True).stdout.strip()
    out(f"# bench/peers.py: {' '.join(sys.argv[1:]) or '(defaults)'}")
    out("")
    out(f"- {cpu_header()}")
    out(f"- {load_line('start')}")
    out(f"- Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"numba {numba.__version__} ({numba.config.THREADING_LAYER} threading), numbalsoda "
        f"{_dist_version('numbalsoda')}; {version}")
    out("")
    peers, threads = make_peers()
    s1, base_wall, _ = part1(args, peers, out)
    out("")
    s2 = part2(args, peers, threads, out)
    out("")
    from _neuroml import part as part3
    s2 += part3(BINARIES["undulate"][0], timed_process, out)
    out("")
    s2 += part4(args, base_wall, out)
    out("")
    out("## Ratios, side by side in this run")
    out("")
    for line in s1 + s2:
        out(f"- {line}")
    out(f"- {load_line('end')}")
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    return 0


def _dist_version(name):
    try:
        from importlib.metadata import version
        return version(name)
    except Exception:
        return "unknown"


if __name__ == "__main__":
    sys.exit(main())
