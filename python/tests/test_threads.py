"""Solves release the GIL: Python threads run while Rust solves, and two threads solve at the same
time (measured by the threads' own CPU clocks, so that the test holds on a busy machine)."""

from __future__ import annotations

import threading
import time

import pytest

import undulate

# A solve long enough (about 0.1-0.2 s on an idle core) that thread start-up is noise.
MODEL = undulate.Model().set("simulation.t_end", 16000, "simulation.samples", 16001)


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


# A longer solve (about 0.3 s on an idle core): holding the GIL through it would stop the
# monitor below for longer than the windows it counts.
LONG = undulate.Model().set("simulation.t_end", 40000, "simulation.samples", 40001)
# The monitor's windows that count are at most this long (a longer one means it was kept from
# running), and are summed into segments of about this length before the two threads' CPU
# times are compared (on a busy machine each thread runs in slices of a few ms).
WINDOW_MAX = 0.1
SEGMENT = 0.2


@pytest.mark.skipif(not hasattr(time, "pthread_getcpuclockid"), reason="needs per-thread CPU clocks")
def test_two_solves_run_at_the_same_time():
    """Two threads solving at once both consume CPU in the same stretches of time.

    A monitor thread reads each solving thread's own CPU clock every 5 ms. Over a stretch of
    0.2 s in which both clocks advance, both solves ran (on two cores at once, or time-sliced
    when the machine is busy); a solve that held the GIL would keep the other thread, blocked on
    the GIL, at almost no CPU, and the monitor itself from running (so that its window would
    last a whole solve, and such windows are not counted). This measures overlap rather than
    speed-up, so it holds however loaded the machine is; the speed-up on two idle cores is
    measured by bench/python_speed.py --two-threads.
    """
    clocks = [None, None]
    ready = threading.Barrier(3)
    done = [False, False]

    def solve(k):
        clocks[k] = time.pthread_getcpuclockid(threading.get_ident())
        ready.wait()
        LONG.simulate()
        done[k] = True

    threads = [threading.Thread(target=solve, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    ready.wait()
    samples = []
    while not all(done):
        cpu = [None if d else time.clock_gettime(c) for c, d in zip(clocks, done)]
        samples.append((time.perf_counter(), *cpu))
        time.sleep(0.005)
    for t in threads:
        t.join()
    both = total_a = total_b = 0.0
    seg = [0.0, 0.0, 0.0]  # wall, CPU of a, CPU of b
    for (w0, a0, b0), (w1, a1, b1) in zip(samples, samples[1:]):
        if None in (a0, b0, a1, b1):
            break
        da, db = a1 - a0, b1 - b0
        total_a, total_b = total_a + da, total_b + db
        if w1 - w0 > WINDOW_MAX:
            seg = [0.0, 0.0, 0.0]
            continue
        seg = [seg[0] + w1 - w0, seg[1] + da, seg[2] + db]
        if seg[0] >= SEGMENT:
            both += min(seg[1], seg[2])
            seg = [0.0, 0.0, 0.0]
    both += min(seg[1], seg[2])
    # While both were solving, at least a quarter of the smaller CPU total was spent in
    # stretches in which the other thread solved too (about all of it on two idle cores; near
    # none if a solve held the GIL).
    assert min(total_a, total_b) > 0, samples[:5]
    assert both > 0.25 * min(total_a, total_b), (both, total_a, total_b, len(samples))
