"""Overhead of the Python module's simulate against the C++ Simulate (issue 13's benchmark).

Run from the checkout after the release build (never run by ctest):
  PYTHONPATH=build/release/python /usr/bin/python3 tests/benchmarks/python_simulate_benchmark.py \
      build/release/tests/benchmarks/core_benchmark

Both sides on the default scenario: the C++ figure is BM_SimulateDefaultProgram/0's CPU time per
run (google benchmark, min of --benchmark_repetitions); the Python figure is the minimum thread
CPU time of bumpless.simulate(default_scenario()) over the same number of calls. CPU time, not
wall time, so that other processes on the machine weigh less. Then the cost of the series in
numpy: every column as a view (series[name]) and the one copy, series.to_array().
"""
import json
import subprocess
import sys
import time

import bumpless

REPEATS = 15


def cpu_seconds(f, repeats):
    best = float("inf")
    for _ in range(repeats):
        t0 = time.thread_time()
        f()
        best = min(best, time.thread_time() - t0)
    return best


def cxx_seconds(core_benchmark):
    out = subprocess.run(
        [core_benchmark, "--benchmark_filter=^BM_SimulateDefaultProgram/0/real_time$",
         f"--benchmark_repetitions={REPEATS}", "--benchmark_format=json"],
        check=True, capture_output=True, text=True).stdout
    runs = [b for b in json.loads(out)["benchmarks"] if b.get("run_type") == "iteration"]
    scale = {"ms": 1e-3, "us": 1e-6, "ns": 1e-9, "s": 1.0}[runs[0]["time_unit"]]
    return min(b["cpu_time"] for b in runs) * scale


def main():
    s = bumpless.default_scenario()
    bumpless.simulate(s)  # warm up
    py = cpu_seconds(lambda: bumpless.simulate(s), REPEATS)
    r = bumpless.simulate(s)
    views = cpu_seconds(lambda: [r.series[c] for c in r.series.columns], 200)
    copy = cpu_seconds(lambda: r.series.to_array(), 50)
    print(f"python simulate: {py * 1e3:.1f} ms CPU (min of {REPEATS})")
    print(f"all {len(r.series.columns)} columns as numpy views: {views * 1e6:.1f} us; "
          f"to_array copy ({r.series.rows} x {len(r.series.columns)}): {copy * 1e3:.2f} ms")
    if len(sys.argv) > 1:
        cxx = cxx_seconds(sys.argv[1])
        print(f"C++ Simulate: {cxx * 1e3:.1f} ms CPU (BM_SimulateDefaultProgram/0, min of "
              f"{REPEATS}); Python overhead {100.0 * (py / cxx - 1.0):+.1f} %")


if __name__ == "__main__":
    main()
