"""bench/peers.py's NeuroML part: the exported default model in jNeuroML (jLEMS, RK4) and NEURON
(CVODE) beside `undulate simulate` of the same model, side by side in one run.

Each engine runs the files `undulate export neuroml` writes (docs/neuroml.md), as a fresh process,
timed as wall and CPU time of the whole process (NEURON's includes generating and compiling its
mod files), and the engine's own report of its integration time where it prints one. Skipped,
with a note, when jnml or NEURON is missing (`pip install pyneuroml neuron`; a Java runtime).
"""
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

JLEMS_STEP = 0.0025  # the step at which jLEMS's lags are within 1% (docs/neuroml.md)


def _neuron_home():
    try:
        import neuron  # noqa: F401
    except ImportError:
        return None
    home = sys.prefix
    return home if os.path.exists(os.path.join(home, "bin", "nrnivmodl")) else None


def part(undulate, timed_process, out):
    """Times each engine on the default model; returns the summary lines."""
    out("## NeuroML engines on the exported default model (t in [0, 2000])")
    out("")
    if shutil.which("jnml") is None or shutil.which("pynml") is None:
        out("skipped: jnml/pynml not found (`python3 -m pip install pyneuroml`, and a Java runtime)")
        return []
    home = _neuron_home()
    summary = []
    with tempfile.TemporaryDirectory() as d:
        wall, cpu, p = timed_process([undulate, "simulate", "--out", os.path.join(d, "run")])
        out(f"- undulate simulate (DOP853, rtol 1e-6, 20001 samples): {wall:.3f} s wall, {cpu:.3f} s CPU")
        base = wall
        jl = os.path.join(d, "jlems")
        timed_process([undulate, "export", "neuroml", "--step", str(JLEMS_STEP), "--out", jl])
        lems = os.path.join(jl, "LEMS_paper.xml")
        # jLEMS writes the .dat relative to its working folder: run it in the export's.
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        w0 = time.perf_counter()
        p = subprocess.run(["jnml", lems, "-nogui"], capture_output=True, text=True, cwd=jl)
        wall = time.perf_counter() - w0
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
        if p.returncode != 0:
            out(f"- jNeuroML: failed ({p.returncode})")
            return summary
        m = re.search(r"Finished (\d+) steps in ([0-9.]+) seconds", p.stdout + p.stderr)
        own = f"; its integration {float(m.group(2)):.2f} s for {m.group(1)} steps" if m else ""
        out(f"- jNeuroML (jLEMS, RK4, step {JLEMS_STEP}): {wall:.2f} s wall, {cpu:.2f} s CPU{own}")
        summary.append(f"jLEMS / undulate (wall, whole processes): {wall / base:.0f}x")
        if home is None:
            out("- NEURON: skipped (`python3 -m pip install neuron`)")
        else:
            nrn = os.path.join(d, "neuron")
            timed_process([undulate, "export", "neuroml", "--out", nrn])
            env = dict(os.environ, NEURON_HOME=home)
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            w0 = time.perf_counter()
            p = subprocess.run(["pynml", os.path.join(nrn, "LEMS_paper.xml"), "-neuron", "-run", "-nogui"],
                               capture_output=True, text=True, env=env, cwd=nrn)
            wall = time.perf_counter() - w0
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (r1.ru_utime + r1.ru_stime) - (r0.ru_utime + r0.ru_stime)
            if p.returncode != 0:
                out(f"- NEURON: failed ({p.returncode})")
            else:
                m = re.search(r"Finished NEURON simulation in ([0-9.]+) seconds", p.stdout + p.stderr)
                own = f"; its simulation {float(m.group(1)):.2f} s" if m else ""
                out(f"- NEURON (CVODE, rtol 1e-6; via pynml -neuron -run, mod files compiled): "
                    f"{wall:.2f} s wall, {cpu:.2f} s CPU{own}")
                summary.append(f"NEURON / undulate (wall, whole processes): {wall / base:.0f}x")
    return summary


if __name__ == "__main__":
    from peers import BINARIES, timed_process

    lines = part(BINARIES["undulate"][0], timed_process, print)
    for line in lines:
        print(f"- {line}")
