# Ctrl-C stops the long calls (issue 13): compare, verify and commission run the library on a
# worker thread while the calling thread looks for a signal every 50 ms; a signal requests the
# library's stop (std::stop_token) and raises KeyboardInterrupt. _thread.interrupt_main is the
# signal a Ctrl-C in the terminal delivers (SIGINT's handler runs in the main thread).
import _thread
import threading
import time

import pytest

import bumpless


def long_scenario(hold):
    """The default scenario with a hold of `hold` seconds appended to its program."""
    s = bumpless.default_scenario()
    s.program = bumpless.Program(y_start=s.program.y_start,
                                 segments=s.program.segments + [bumpless.HoldSegment(duration=hold)])
    s.simulation.t_end = s.program.duration
    return s


def interrupted(call, after):
    """Wall time [s] of call() when Ctrl-C arrives `after` seconds into it."""
    timer = threading.Timer(after, _thread.interrupt_main)
    t0 = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
    finally:
        timer.cancel()
    return time.perf_counter() - t0


def test_ctrl_c_stops_compare_within_its_check_period():
    s = long_scenario(60.0)
    t0 = time.perf_counter()
    one = bumpless.simulate(s)
    one_run = time.perf_counter() - t0
    assert one.ok
    # Uninterrupted, compare runs six such programs on two threads: at least 3 x one_run.
    elapsed = interrupted(lambda: bumpless.compare(s, threads=2), after=0.1 * one_run)
    print(f"one run {one_run:.2f} s; compare stopped after {elapsed:.2f} s")
    assert elapsed < 1.5 * one_run
    # The module is usable afterwards: the same call completes.
    runs = bumpless.compare(bumpless.default_scenario(), threads=2)
    assert all(r.status == bumpless.SimulationStatus.completed for r in runs)


def test_ctrl_c_stops_verify_and_commission(data_dir):
    elapsed = interrupted(lambda: bumpless.verify(bumpless.default_scenario()), after=0.2)
    print(f"verify stopped after {elapsed:.2f} s")
    elapsed = interrupted(lambda: bumpless.commission(data_dir / "logs" / "rig.csv"), after=0.2)
    print(f"commission stopped after {elapsed:.2f} s")


def test_without_ctrl_c_the_calls_return_their_results():
    report = bumpless.verify(bumpless.default_scenario(), method="simulation",
                             stiffness_factors=[1.0])
    assert report.rows and not report.cancelled


def test_ctrl_c_stops_identify_at_the_solvers_next_iteration(data_dir):
    log = data_dir / "logs" / "rig.csv"
    t0 = time.perf_counter()
    full = bumpless.identify(log)
    full_time = time.perf_counter() - t0
    assert full.status != bumpless.IdentificationStatus.cancelled
    elapsed = interrupted(lambda: bumpless.identify(log), after=0.1 * full_time)
    print(f"identify takes {full_time:.2f} s; stopped after {elapsed:.2f} s")
    assert elapsed < 0.8 * full_time
