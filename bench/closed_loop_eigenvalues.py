"""Eigenvalues of the closed loop's Jacobian along a run, block by block.

Reads the `J ...` lines that `cargo run --release -p undulate-body --features examples --example closed_loop_steps`
prints (one finite-difference Jacobian per line) and prints, per medium, the spectral radius and
the most negative real part of the eigenvalues of the whole system and of its network, muscle
activation and rod blocks (per model time unit), with the step a DOP853 step's stability bounds
them to (its real stability interval reaches about -6.0 / h).

    python3 bench/closed_loop_eigenvalues.py steps.txt
"""

import sys

import numpy as np


def main(path):
    rows = {}
    for line in open(path):
        if not line.startswith("J "):
            continue
        f = line.split()
        medium, t, dim, on, oa = float(f[1]), float(f[2]), int(f[3]), int(f[4]), int(f[5])
        j = np.array([float(x) for x in f[6:]]).reshape(dim, dim)
        blocks = {
            "whole": slice(0, dim),
            "network": slice(0, on),
            "activations": slice(on, oa),
            "rod": slice(oa, dim),
        }
        out = {}
        for name, b in blocks.items():
            ev = np.linalg.eigvals(j[b, b])
            out[name] = (np.abs(ev).max(), ev.real.min())
        rows.setdefault(medium, []).append((t, out))
    names = ["whole", "network", "activations", "rod"]
    for medium, rs in rows.items():
        print(f"environment.medium = {medium}: spectral radius / most negative real part (per time unit)")
        print(f"{'t':>8} " + " ".join(f"{n:>24}" for n in names))
        for t, out in rs:
            print(f"{t:>8.1f} " + " ".join(f"{out[n][0]:>11.4g} / {out[n][1]:>10.4g}" for n in names))
        for n in names:
            radius = max(o[n][0] for _, o in rs)
            neg = min(o[n][1] for _, o in rs)
            print(f"  {n}: largest radius {radius:.4g}, most negative real part {neg:.4g}"
                  f" (DOP853 stable for steps up to about {6.0 / max(-neg, 1e-300):.3g})")


if __name__ == "__main__":
    main(sys.argv[1])
