"""Solves release the GIL: Python threads run while Rust solves, and two threads solving at once
take about the time of one on two cores."""

from __future__ import annotations

import os
import threading
import time

import pytest

import undulate

# A solve long enough (about 0.1-0.2 s on an idle core) that thread start-up is noise.
MODEL = undulate.Model().set("simulation.t_end", 16000, "simulation.samples", 16001)


def one():
    t0 = time.perf_counter()
    MODEL.simulate()
    return time.perf_counter() - t0


def two_at_once():
    threads = [threading.Thread(target=MODEL.simulate) for _ in range(2)]
    t0 = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return time.perf_counter() - t0


def test_python_threads_run_during_a_solve():
    """A ticker thread that needs the GIL keeps ticking while the main thread solves (whether or
    not the machine has a core to spare, it gets the GIL whenever the OS runs it)."""
    ticks = []
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=ticker)
    t.start()
    time.sleep(0.05)
    t0 = time.perf_counter()
    MODEL.simulate()
    MODEL.simulate()
    t1 = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if t0 <= x <= t1]
    gaps = [b - a for a, b in zip([t0] + during, during + [t1])]
    # Holding the GIL for a solve would leave a gap as long as the solve.
    assert len(during) >= 5 and max(gaps) < 0.5 * (t1 - t0) / 2, (len(during), max(gaps), t1 - t0)


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")
def test_two_threads_take_about_the_time_of_one():
    busy = os.getloadavg()[0]
    if busy > 0.5 * (os.cpu_count() or 1):
        pytest.skip(f"the machine is busy (load {busy:.1f}): two threads cannot get two cores")
    one()  # warm up
    single = min(one() for _ in range(3))
    pair = min(two_at_once() for _ in range(3))
    # Holding the GIL would take 2x; this checks the GIL, not speed.
    assert pair < 1.6 * single, (single, pair)
