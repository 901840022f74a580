"""undulate.sweep against `undulate sweep`: the same rows, the same errors, resumable."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pandas as pd
import pytest

import undulate

from conftest import SMALL_SPEC


def test_sweep_equals_cli_parquet(small_spec, cli_small_parquet, tmp_path):
    want = pd.read_parquet(cli_small_parquet)
    assert len(want) == 6
    # A path, the TOML text and a dict with the spec's shape give the same table.
    for spec in (small_spec, str(small_spec), SMALL_SPEC):
        got = undulate.sweep(spec, progress=False)
        assert got.equals(want), spec
    as_dict = {
        "set": ["simulation.t_end=300", "simulation.samples=601"],
        "batch": 2,
        "parameters": {"coupling.gap": [0.05, 0.07, 0.09], "coupling.head_inhibition": [-0.15, -0.25]},
    }
    assert undulate.sweep(as_dict, progress=False).equals(want)
    out = tmp_path / "kept.parquet"
    got = undulate.sweep(small_spec, out=out, progress=False)
    assert out.exists() and got.equals(want)
    assert pd.read_parquet(out).equals(want)


def cli_error(cli, *args):
    r = cli(*args)
    assert r.returncode != 0
    return r.stderr.strip().splitlines()[-1][len("error: "):]


@pytest.mark.parametrize(
    "text",
    [
        "[parameters]\n\"coupling.gpa\" = [0.1]\n",  # unknown model key
        "bacth = 3\n",  # unknown spec key
        "[parameters]\n\"coupling.gap\" = { from = 0.1, to = 0.0, step = 0.01 }\n",
        "[parameters\n",  # not TOML
    ],
)
def test_sweep_errors_are_the_clis(cli, tmp_path, text):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    with pytest.raises(undulate.SweepError) as e:
        undulate.sweep(spec, progress=False)
    assert str(e.value) == cli_error(cli, "sweep", spec, "--out", tmp_path / "never.parquet", "--quiet")
    assert not (tmp_path / "never.parquet").exists()


def test_missing_spec_file(cli, tmp_path):
    spec = tmp_path / "missing.toml"
    with pytest.raises(undulate.SweepError) as e:
        undulate.sweep(spec)
    assert str(e.value) == cli_error(cli, "sweep", spec, "--out", tmp_path / "x.parquet")


# Long enough (2802 runs, about 4.5 s on two idle cores) that the interrupt lands mid-sweep.
LONG_SPEC = """\
batch = 64
[parameters]
"coupling.gap" = { from = 0.03, to = 0.1, step = 0.00005 }
"coupling.head_inhibition" = [-0.15, -0.25]
"""

INTERRUPT = """
import glob, os, signal, sys, threading, time
import undulate
spec, out = sys.argv[1], sys.argv[2]
# A process started as a background job inherits SIGINT ignored, and Python then leaves it
# ignored; Ctrl-C in a terminal is what this stands for, so take Python's own handler.
signal.signal(signal.SIGINT, signal.default_int_handler)
sent = []
def interrupt():
    # Ctrl-C once the first batch is on disk, so that there is something to keep.
    deadline = time.time() + 300
    while not glob.glob(out + ".parts/*.parquet") and time.time() < deadline:
        time.sleep(0.01)
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=interrupt, daemon=True).start()
try:
    undulate.sweep(spec, out=out, progress=False)
    print("finished")
except KeyboardInterrupt:
    print("interrupted", time.perf_counter() - sent[0])
"""


def test_ctrl_c_interrupts_and_the_sweep_resumes(cli, tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG_SPEC)
    out = tmp_path / "long.parquet"
    r = subprocess.run(
        [sys.executable, "-c", INTERRUPT, str(spec), str(out)], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    word, *latency = r.stdout.split()
    assert word == "interrupted", r.stdout
    # Within a second on an idle machine (the runner stops at its next finished run); the bound
    # is looser since the cores may be shared.
    assert float(latency[0]) < 5.0, latency
    parts = tmp_path / "long.parquet.parts"
    assert not out.exists() and parts.is_dir()
    finished = [p for p in os.listdir(parts) if p.endswith(".parquet")]
    assert finished, "no batch was kept"
    got = undulate.sweep(spec, out=out, progress=False)
    cli_out = tmp_path / "cli.parquet"
    rc = cli("sweep", spec, "--out", cli_out, "--quiet")
    assert rc.returncode == 0, rc.stderr
    assert got.equals(pd.read_parquet(cli_out))
    assert not parts.exists()
