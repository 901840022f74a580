#!/usr/bin/env python3
"""Regenerates the SciPy reference data in this folder, independently of undulate.

The paper's 12-pair network as its code listing writes it (FitzHugh-Nagumo neurons, rectified
diffusive coupling D * max(v_pre - v_post, 0)), solved with SciPy's DOP853 at rtol = atol = 1e-12,
and the muscle stage as scipy.ndimage.gaussian_filter1d. See README.md in this folder for what
each file holds. Needs numpy and scipy:

    python3 data/reference/generate.py            # writes the three CSV files beside this script
    python3 data/reference/generate.py --out DIR  # elsewhere
"""

import argparse
import os

import numpy as np
from scipy.integrate import solve_ivp
from scipy.ndimage import gaussian_filter1d
from scipy.optimize import brentq

PAIRS = 12
EPS_HEAD, EPS_BODY = 0.08, 0.08
GAMMA = 0.8
ALPHA_HEAD, ALPHA_BODY = 0.46, 0.47
D_HEAD, D_REST, D_GAP, J = -0.2, 0.0, 0.05, 0.0


def rhs(_t, s):
    """The listing's equations; state order V0_v, V0_w, D0_v, D0_w, V1_v, ... as in `v=[...]`."""
    vx, vy = s[0::4], s[1::4]
    dx, dy = s[2::4], s[3::4]
    out = np.empty_like(s)
    for k in range(PAIRS):
        if k == 0:
            fv = vx[0] - (vx[0] ** 3 / 3) - vy[0] + D_HEAD * max(dx[0] - vx[0], 0) + J
            fd = dx[0] - (dx[0] ** 3 / 3) - dy[0] + D_HEAD * max(vx[0] - dx[0], 0) + J
            e, a = EPS_HEAD, ALPHA_HEAD
        else:
            fv = (vx[k] - (vx[k] ** 3 / 3) - vy[k] + D_REST * max(dx[k] - vx[k], 0)
                  + D_GAP * max(vx[k - 1] - vx[k], 0) + J)
            fd = (dx[k] - (dx[k] ** 3 / 3) - dy[k] + D_REST * max(vx[k] - dx[k], 0)
                  + D_GAP * max(dx[k - 1] - dx[k], 0) + J)
            e, a = EPS_BODY, ALPHA_BODY
        out[4 * k] = fv
        out[4 * k + 1] = e * (vx[k] - GAMMA * vy[k] + a)
        out[4 * k + 2] = fd
        out[4 * k + 3] = e * (dx[k] - GAMMA * dy[k] + a)
    return out


def resting_state(alpha):
    """The stable fixed point of an uncoupled neuron: f(v) = w on the w-nullcline
    w = (v + alpha) / gamma, the root with the lowest v (the only one for alpha = 0.47)."""
    g = lambda v: v - v ** 3 / 3 - (v + alpha) / GAMMA
    v = brentq(g, -3.0, -0.5, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    return v, (v + alpha) / GAMMA


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=here, help="folder for the CSV files (default: beside this script)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    rest = resting_state(ALPHA_BODY)
    y0 = np.empty(4 * PAIRS)
    y0[0:4] = [1.0, -0.49, 1.0, -0.51]  # vx0, vy0, dx0, dy0: the listing's symmetry breaking
    for k in range(1, PAIRS):
        y0[4 * k:4 * k + 4] = [rest[0], rest[1], rest[0], rest[1]]

    # The listing's grid, t = 0, 0.1, ..., 2000; the files take every 10th sample (t = 0, 1, ...)
    # and the samples in [980, 1120].
    t_all = np.linspace(0, 2000, 20001)
    sol = solve_ivp(rhs, (0.0, 2000.0), y0, method="DOP853", rtol=1e-12, atol=1e-12,
                    t_eval=t_all)
    assert sol.success, sol.message
    t_grid, y_grid = t_all[::10], sol.y[:, ::10].T
    t_muscle, m = t_all[9800:11201], sol.y[:, 9800:11201].T

    names = []
    for k in range(PAIRS):
        names += [f"V{k}_v", f"V{k}_w", f"D{k}_v", f"D{k}_w"]

    traj = np.column_stack([t_grid, y_grid])
    np.savetxt(os.path.join(args.out, "trajectory_reference.csv"), traj, fmt="%.17g",
               delimiter=",", header="t," + ",".join(names), comments="")

    v = m[:, 0::4]
    d = m[:, 2::4]
    cols = [f"V{k}_v" for k in range(PAIRS)] + [f"D{k}_v" for k in range(PAIRS)]
    np.savetxt(os.path.join(args.out, "muscle_input_reference.csv"),
               np.column_stack([t_muscle, v, d]), fmt="%.17g", delimiter=",",
               header="t," + ",".join(cols), comments="")

    # The bending drive: 40 samples = 4.0 time units at dt = 0.1, SciPy's defaults otherwise
    # (mode 'reflect', truncate 4.0), on the rectified potentials.
    relu = lambda x: np.maximum(x, 0.0)
    g = lambda x: gaussian_filter1d(relu(x), sigma=40, axis=0, mode="reflect", truncate=4.0)
    b = g(v) - g(d)
    with open(os.path.join(args.out, "muscle_reference.csv"), "w") as f:
        f.write("t," + ",".join(f"b_{k}" for k in range(PAIRS)) + "\n")
        for t, row in zip(t_muscle[200:1201], b[200:1201]):  # t in [1000, 1100]
            f.write(",".join([f"{t:.10g}", *(repr(float(x)) for x in row)]) + "\n")


if __name__ == "__main__":
    main()
