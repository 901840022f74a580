"""An independent SciPy reference for undulate's Morris-Lecar neurons (docs/model.md).

Reads a JSON network from stdin and integrates it with scipy.integrate.solve_ivp (DOP853,
rtol 1e-10, atol 1e-10), written out from the equations in docs/model.md rather than from
undulate's code:

    C dV/dt = I_app - g_L (V - V_L) - g_Ca m_inf(V) (V - V_Ca) - g_K w (V - V_K)
    dw/dt   = phi (w_inf(V) - w) cosh((V - V3) / (2 V4))
    m_inf   = (1 + tanh((V - V1) / V2)) / 2,  w_inf = (1 + tanh((V - V3) / V4)) / 2

with each neuron's drive and couplings added to dV/dt after the division by C:
rectified D max(V_from - V_to, 0), plain D (V_from - V_to).

Input: {"mode": "trajectory" | "period", "neurons": [{"c": .., "g_l": .., ..., "i_app": ..,
"drive": ..}], "edges": [{"from": i, "to": j, "d": D, "rectified": bool}], "y0": [[v, w], ...],
"t": [t_start, t_end, samples]}.
Output, mode "trajectory": CSV, one row per grid time, columns t, v0, w0, v1, w1, ...
Output, mode "period": the mean period of neuron 0 over the last complete cycles, from the
times its V crosses 0 upwards (located by solve_ivp's event search), as one number.
"""

import json
import sys

import numpy as np
from scipy.integrate import solve_ivp


def main():
    spec = json.load(sys.stdin)
    neurons = spec["neurons"]
    edges = spec["edges"]
    n = len(neurons)
    par = {k: np.array([x[k] for x in neurons], dtype=float)
           for k in ["c", "g_l", "g_ca", "g_k", "v_l", "v_ca", "v_k", "v1", "v2", "v3", "v4",
                     "phi", "i_app", "drive"]}

    def rhs(_t, y):
        v, w = y[:n], y[n:]
        m_inf = 0.5 * (1.0 + np.tanh((v - par["v1"]) / par["v2"]))
        w_inf = 0.5 * (1.0 + np.tanh((v - par["v3"]) / par["v4"]))
        i_ion = (par["g_l"] * (v - par["v_l"]) + par["g_ca"] * m_inf * (v - par["v_ca"])
                 + par["g_k"] * w * (v - par["v_k"]))
        dv = (par["i_app"] - i_ion) / par["c"] + par["drive"]
        for e in edges:
            diff = v[e["from"]] - v[e["to"]]
            dv[e["to"]] += e["d"] * (max(diff, 0.0) if e["rectified"] else diff)
        dw = par["phi"] * (w_inf - w) * np.cosh((v - par["v3"]) / (2.0 * par["v4"]))
        return np.concatenate([dv, dw])

    y0 = np.array([s[0] for s in spec["y0"]] + [s[1] for s in spec["y0"]], dtype=float)
    t0, t1, samples = spec["t"]
    grid = np.linspace(t0, t1, int(samples))
    if spec["mode"] == "trajectory":
        sol = solve_ivp(rhs, (t0, t1), y0, method="DOP853", t_eval=grid, rtol=1e-10, atol=1e-10)
        if not sol.success:
            sys.exit(f"solve_ivp failed: {sol.message}")
        names = ["t"] + [f"{c}{i}" for i in range(n) for c in ("v", "w")]
        print(",".join(names))
        for j, t in enumerate(sol.t):
            row = [t] + [x for i in range(n) for x in (sol.y[i, j], sol.y[n + i, j])]
            print(",".join(repr(float(x)) for x in row))
    else:
        def up(_t, y):
            return y[0]
        up.direction = 1.0
        sol = solve_ivp(rhs, (t0, t1), y0, method="DOP853", events=up, rtol=1e-10, atol=1e-10)
        if not sol.success:
            sys.exit(f"solve_ivp failed: {sol.message}")
        times = sol.t_events[0]
        if len(times) < 4:
            sys.exit(f"only {len(times)} upward crossings of 0 mV")
        # Skip the first cycles (the approach to the limit cycle).
        late = times[len(times) // 2:]
        print(repr(float((late[-1] - late[0]) / (len(late) - 1))))


if __name__ == "__main__":
    main()
