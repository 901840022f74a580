"""The command line's guards, kept by the Python package: the memory refusal, the frame-step and
thread-count checks, `set` values that cannot carry a second key, Ctrl-C during long calls."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

import undulate


def have_meminfo():
    return os.path.isfile("/proc/meminfo")


@pytest.mark.skipif(not have_meminfo(), reason="no /proc/meminfo: the memory check is skipped")
@pytest.mark.parametrize("key, value", [("simulation.samples", 10**9), ("network.pairs", 10**6)])
def test_runs_too_large_for_the_machine_are_refused(key, value):
    m = undulate.Model().set(key, value)
    with pytest.raises(undulate.ModelError) as e:
        m.simulate()
    assert "memory" in str(e.value) or "MiB" in str(e.value) or "GiB" in str(e.value), str(e.value)
    assert "\n" not in str(e.value)


@pytest.fixture(scope="module")
def run():
    return undulate.Model().set("simulation.t_end", 50.0).set("simulation.samples", 501).simulate()


@pytest.mark.parametrize("step", [0.0, -1.0, 1e-9, float("nan"), float("inf")])
def test_frame_steps_are_checked_as_the_command_line_checks_them(run, step):
    for call in (
        lambda: run.posture(step=step),
        lambda: run.frame_indices(step=step),
        lambda: run.analyze(frame_step=step, lyapunov_time=0.0),
    ):
        with pytest.raises(ValueError) as e:
            call()
        assert "\n" not in str(e.value)


def test_a_valid_step_still_works(run):
    assert len(run.frame_indices(step=0.5)) == 101
    assert run.posture(step=1.0).shape == (51, 49, 2)


@pytest.mark.parametrize("threads", [0, 100000])
def test_sweep_threads_are_bounded(tmp_path, threads):
    spec = '[parameters]\n"coupling.gap" = [0.05]\n'
    with pytest.raises(ValueError) as e:
        undulate.sweep(spec, threads=threads)
    assert "threads" in str(e.value) and "1024" in str(e.value)


@pytest.mark.parametrize(
    "value", ["0.06\nsimulation.t_end = 7", "0.06\x00", "0x10", "1_000"]
)
def test_set_values_cannot_carry_another_key_or_another_reading(value):
    with pytest.raises(undulate.ModelError) as e:
        undulate.Model().set("coupling.gap", value)
    assert "\n" not in str(e.value)


def test_quoted_keys_are_the_same_key():
    assert undulate.Model().set('"coupling.gap"', 0.06)["coupling.gap"] == 0.06
    assert undulate.Model().set('coupling."gap"', 0.06)["coupling.gap"] == 0.06


INTERRUPT = """
import os, signal, sys, threading, time
import undulate
signal.signal(signal.SIGINT, signal.default_int_handler)
sent = []
def interrupt():
    time.sleep(0.5)
    sent.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
m = undulate.Model().set("simulation.t_end", 200000.0).set("simulation.samples", 2000001)
# The signal comes during the solve, not while the model is being built.
threading.Thread(target=interrupt, daemon=True).start()
try:
    m.simulate()
    print("finished")
except KeyboardInterrupt:
    print("interrupted", time.perf_counter() - sent[0])
os._exit(0)
"""


def test_ctrl_c_interrupts_a_long_simulate():
    r = subprocess.run([sys.executable, "-c", INTERRUPT], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    word, *latency = r.stdout.split()
    assert word == "interrupted", r.stdout
    # "interrupted", not "finished": the solve (minutes long) was stopped by the signal. The
    # latency (about 5 ms alone on this machine; seconds when abandoned work of earlier tests
    # still holds the cores) is printed, not asserted: no timing assertions in tests.
    print("Ctrl-C latency", latency[0], "s")


INTERRUPT_ANALYZE = """
import os, signal, sys, threading, time
import undulate
signal.signal(signal.SIGINT, signal.default_int_handler)
def threads():
    return len(os.listdir("/proc/self/task"))
run = undulate.Model().set("simulation.t_end", 400.0).set("simulation.samples", 4001).simulate()
before = threads()
def interrupt():
    time.sleep(1.0)
    os.kill(os.getpid(), signal.SIGINT)
threading.Thread(target=interrupt, daemon=True).start()
try:
    # A Lyapunov estimate over 1e5 time units: minutes of work.
    run.analyze(lyapunov_time=100000.0)
    print("finished")
except KeyboardInterrupt:
    # The abandoned estimate stops at its next report: its worker thread ends.
    deadline = time.monotonic() + 60
    while threads() > before and time.monotonic() < deadline:
        time.sleep(0.05)
    print("interrupted", "stopped" if threads() <= before else "still-running")
os._exit(0)
"""


def test_ctrl_c_stops_a_long_analysis_and_its_worker():
    r = subprocess.run(
        [sys.executable, "-c", INTERRUPT_ANALYZE], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["interrupted", "stopped"], r.stdout
