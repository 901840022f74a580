#!/usr/bin/env python3
"""Speed of `undulate chaos` and of nolds side by side (docs/perf/2026-12-24-chaos.md).

1. `undulate chaos` on 100,000 samples of the Lorenz x coordinate (dt 0.01), pinned to one core.
2. `undulate lyapunov --fit nolds` against `nolds.lyap_r` at equal settings (emb_dim, lag,
   min_tsep, trajectory_len) on the same series, and `undulate chaos` (the whole pipeline,
   correlation dimension included) against `nolds.corr_dim` alone at the same embedding
   dimension, delay and radii (nolds has no Theiler window).
3. The correlation sum alone at equal settings: `chaos::dimension::correlation_dimension` (the
   example `corr_dim`, Theiler window 0 as nolds has none) against `nolds.corr_dim` on the same
   series, embedding dimension and delay, at 2000 samples (both use every pair: undulate pairs
   at most 2000 reference points with every point) and at --n samples (undulate then pairs 2000
   references with every point, nolds every pair). Each call is timed in its own process (the
   Rust one without reading the file).

Usage: python3 bench/chaos.py [--undulate target/release/undulate] [--n 5000]
       [--corr-dim target/release/examples/corr_dim]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time

import numpy as np


def lorenz_x(n: int, dt: float = 0.01, h: float = 0.0025) -> np.ndarray:
    def f(s: np.ndarray) -> np.ndarray:
        return np.array([10 * (s[1] - s[0]), s[0] * (28 - s[2]) - s[1], s[0] * s[1] - 8 / 3 * s[2]])

    sub = int(round(dt / h))
    s = np.array([1.0, 1.0, 20.0])
    out = np.empty(n)
    for i in range(n + 5000):
        if i >= 5000:
            out[i - 5000] = s[0]
        for _ in range(sub):
            k1 = f(s)
            k2 = f(s + h / 2 * k1)
            k3 = f(s + h / 2 * k2)
            k4 = f(s + h * k3)
            s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return out


def write_csv(path: str, x: np.ndarray, dt: float) -> None:
    with open(path, "w") as f:
        f.write("t,x\n")
        for i, v in enumerate(x):
            f.write(f"{i * dt!r},{float(v)!r}\n")


def timed(cmd: list[str]) -> tuple[float, str]:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return time.perf_counter() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--undulate", default="target/release/undulate")
    ap.add_argument("--n", type=int, default=5000, help="samples of the side-by-side runs")
    ap.add_argument("--corr-dim", default="target/release/examples/corr_dim",
                    help="the corr_dim example (cargo build --release -p undulate-analysis "
                         "--example corr_dim)")
    ap.add_argument("--only-corr-dim", action="store_true",
                    help="run part 3 only")
    a = ap.parse_args()
    if a.only_corr_dim:
        corr_dim_side_by_side(a)
        return
    one_core = ["taskset", "-c", "0"] if shutil_which("taskset") else []
    with tempfile.TemporaryDirectory() as d:
        big = os.path.join(d, "big.csv")
        x = lorenz_x(100_000)
        write_csv(big, x, 0.01)
        t, out = timed(one_core + [a.undulate, "chaos", "--series", big, "--column", "x", "--json"])
        r = json.loads(out)
        print(f"undulate chaos, 100000 samples, one core: {t:.2f} s "
              f"(verdict {r['verdict']}, lyapunov_max {r['lyapunov_max']:.3f}, "
              f"D2 {r['correlation_dimension']})")
        small = os.path.join(d, "small.csv")
        xs = x[: a.n]
        write_csv(small, xs, 0.01)
        emb, lag, tsep, tlen = 3, 17, 150, 60
        t_u, out = timed(one_core + [a.undulate, "lyapunov", "--series", small, "--column", "x",
                                     "--fit", "nolds", "--emb-dim", str(emb), "--lag", str(lag),
                                     "--min-tsep", str(tsep), "--trajectory-len", str(tlen),
                                     "--json"])
        lam_u = json.loads(out)["lyapunov_max"]
        import nolds

        t0 = time.perf_counter()
        lam_n = nolds.lyap_r(xs, emb_dim=emb, lag=lag, min_tsep=tsep, trajectory_len=tlen,
                             fit="poly") / 0.01
        t_n = time.perf_counter() - t0
        print(f"lyap_r, {a.n} samples: undulate {t_u:.3f} s ({lam_u:.4f}), nolds {t_n:.3f} s "
              f"({lam_n:.4f}): {t_n / t_u:.1f}x")
        t_c, out = timed(one_core + [a.undulate, "chaos", "--series", small, "--column", "x",
                                     "--json"])
        r = json.loads(out)
        m = r["largest"]["emb_dim"]
        lg = r["largest"]["lag"]
        reg = r["dimension"]["region"]
        rvals = np.exp(np.linspace(np.log(reg[0]), np.log(reg[1]), 10)) if reg else None
        t0 = time.perf_counter()
        d_n = nolds.corr_dim(xs, m, lag=lg, rvals=rvals, fit="poly")
        t_n = time.perf_counter() - t0
        print(f"corr_dim, {a.n} samples: undulate chaos (whole pipeline) {t_c:.3f} s "
              f"(D2 {r['correlation_dimension']}), nolds.corr_dim alone {t_n:.3f} s ({d_n:.3f}): "
              f"{t_n / t_c:.1f}x")
    corr_dim_side_by_side(a)


def corr_dim_side_by_side(a: argparse.Namespace) -> None:
    """Part 3: the correlation sum alone, undulate and nolds, equal settings."""
    import nolds

    one_core = ["taskset", "-c", "0"] if shutil_which("taskset") else []
    x = lorenz_x(max(a.n, 2000))
    emb, lag = 3, 17
    with tempfile.TemporaryDirectory() as d:
        for n in sorted({2000, a.n}):
            xs = x[:n]
            path = os.path.join(d, f"x{n}.txt")
            with open(path, "w") as f:
                f.write("\n".join(repr(float(v)) for v in xs))
            out = subprocess.run(one_core + [a.corr_dim, path, str(emb), str(lag), "0"],
                                 check=True, capture_output=True, text=True).stdout
            r = json.loads(out)
            t0 = time.perf_counter()
            d_n = nolds.corr_dim(xs, emb, lag=lag, fit="poly")
            t_n = time.perf_counter() - t0
            print(f"corr_dim alone, {n} samples, emb {emb}, lag {lag}: undulate "
                  f"{r['seconds']:.4f} s (D2 {r['dimension']}), nolds {t_n:.4f} s "
                  f"(D2 {d_n:.3f}, its own radii): {t_n / r['seconds']:.1f}x")


def shutil_which(name: str) -> bool:
    import shutil

    return shutil.which(name) is not None


if __name__ == "__main__":
    main()
