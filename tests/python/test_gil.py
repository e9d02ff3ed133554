# simulate releases the GIL. ctest runs this file alone (RUN_SERIAL).
import os
import threading
import time

import pytest

import bumpless


def spin(seconds):
    """Python work done in `seconds` of wall time (needs the GIL)."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        n += 1
    return n


def test_python_runs_while_a_simulation_runs():
    # Holding the GIL, a simulation (0.3 s or more) would stop this thread for the whole spin;
    # released, the spin keeps most of its rate. Robust to a loaded machine: both spins share it.
    s = bumpless.default_scenario()
    baseline = spin(0.2)
    worker = threading.Thread(target=lambda: bumpless.simulate(s))
    worker.start()
    during = spin(0.2)
    worker.join()
    print(f"spin rate during a simulation: {during / baseline:.2f} of the idle rate")
    assert during / baseline > 0.2


def test_two_threads_take_about_the_time_of_one():
    if (os.cpu_count() or 1) < 2:
        pytest.skip("needs 2 cores")
    s = bumpless.default_scenario()
    bumpless.simulate(s)  # warm up
    ratios = []
    for _ in range(3):  # best of three: another process may take a core for a moment
        t0 = time.perf_counter()
        bumpless.simulate(s)
        one = time.perf_counter() - t0
        results = []
        threads = [threading.Thread(target=lambda: results.append(bumpless.simulate(s)))
                   for _ in range(2)]
        t0 = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        two = time.perf_counter() - t0
        assert len(results) == 2 and all(r.ok for r in results)
        ratios.append(two / one)
        print(f"one run {one:.3f} s, two threads {two:.3f} s, ratio {two / one:.2f}")
        if two / one < 1.6:
            break
    load = os.getloadavg()[0]
    if min(ratios) >= 1.6 and load > 1.5:
        # Other processes hold the cores (this suite runs alone in ctest: RUN_SERIAL).
        pytest.skip(f"machine loaded (1-min load average {load:.1f}): ratios {ratios}")
    # Serialised by the GIL the ratio would be 2; the loose bound leaves room for noise.
    assert min(ratios) < 1.6
