"""The paper's SciPy pipeline and the undulate runners shared by the benchmarks in bench/.

- `FHND`: the 48 equations of the paper's code listing, written out for all 12 pairs exactly as the
  listing's pattern, in SciPy's `odeint` signature (the baseline every benchmark compares against);
- `initial_state`: the paper's initial state (head pair as in the listing, body neurons at their
  resting equilibrium for alpha = 0.47, solved rather than typed in);
- `load_reference` / `worst_deviation`: the independent reference in
  data/reference/trajectory_reference.csv and the accuracy measure used for "equal accuracy" (worst
  absolute deviation over the reference's grid, every state);
- `run_undulate` / `run_in_process`: one `undulate simulate` process (its solve's own wall time from
  run.json) and the in-process timing of `examples/profile_solve`.

Used by bench/compare_scipy.py and bench/peers.py.
"""
import json
import os
import subprocess
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


# The paper's listing, all 12 pairs written out as in its pattern.
def FHND(v, t):
    e0 = 0.08
    e1 = 0.08
    g = 0.8
    b0 = 0.46
    b1 = 0.47
    Dhead = -0.2
    Drest = 0
    Dgap = 0.05
    J = 0
    dvdt = [0.0] * 48
    vx0, vy0, dx0, dy0 = v[0], v[1], v[2], v[3]
    dvdt[0] = vx0 - (vx0 ** 3 / 3) - vy0 + Dhead * max(dx0 - vx0, 0) + J
    dvdt[1] = e0 * (vx0 - g * vy0 + b0)
    dvdt[2] = dx0 - (dx0 ** 3 / 3) - dy0 + Dhead * max(vx0 - dx0, 0) + J
    dvdt[3] = e0 * (dx0 - g * dy0 + b0)
    for k in range(1, 12):
        vx, vy, dx, dy = v[4 * k], v[4 * k + 1], v[4 * k + 2], v[4 * k + 3]
        vxu, dxu = v[4 * k - 4], v[4 * k - 2]
        dvdt[4 * k] = vx - (vx ** 3 / 3) - vy + Drest * max(dx - vx, 0) + Dgap * max(vxu - vx, 0) + J
        dvdt[4 * k + 1] = e1 * (vx - g * vy + b1)
        dvdt[4 * k + 2] = dx - (dx ** 3 / 3) - dy + Drest * max(vx - dx, 0) + Dgap * max(dxu - dx, 0) + J
        dvdt[4 * k + 3] = e1 * (dx - g * dy + b1)
    return dvdt


def initial_state():
    # Body neurons at their resting equilibrium for alpha = 0.47 (solved, not typed in).
    from scipy.optimize import brentq

    a, g = 0.47, 0.8
    vr = brentq(lambda v: v - v ** 3 / 3 - (v + a) / g, -3, 0, xtol=1e-15)
    wr = (vr + a) / g
    y0 = [1.0, -0.49, 1.0, -0.51]
    for _ in range(11):
        y0 += [vr, wr, vr, wr]
    return np.array(y0)


def load_reference():
    path = os.path.join(ROOT, "data", "reference", "trajectory_reference.csv")
    return np.loadtxt(path, delimiter=",", skiprows=1)


def worst_deviation(states, ref):
    """states: 20001 x 48 on the 0.1 grid; ref: 2001 x 49 (t first) on the 1.0 grid."""
    return float(np.max(np.abs(states[::10] - ref[:, 1:])))


def run_undulate(binary, sets, repeat):
    best = None
    with tempfile.TemporaryDirectory() as out:
        for _ in range(repeat):
            cmd = [binary, "simulate", "--out", out, "--format", "npz"]
            for s in sets:
                cmd += ["--set", s]
            subprocess.run(cmd, check=True, capture_output=True)
            with open(os.path.join(out, "run.json")) as f:
                rec = json.load(f)
            wall = rec["wall_s"]
            if best is None or wall < best[0]:
                data = np.load(os.path.join(out, "trajectory.npz"))
                best = (wall, data["states"], rec["solver"])
    return best


def run_in_process(binary, method, rtol, atol, repeat=20):
    """Best solve time (s) of `repeat` solves in one process, or None without the example."""
    if not os.path.exists(binary):
        return None
    out = subprocess.run([binary, str(repeat), f"{rtol:.3e}", f"{atol:.3e}", "detect", method],
                         check=True, capture_output=True, text=True).stdout
    # "<isa>: best of N: X ms, ..."
    return float(out.split("best of")[1].split(":")[1].split("ms")[0]) / 1e3
