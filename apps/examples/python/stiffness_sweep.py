"""Switch-back force peaks per switching policy over a sweep of the load stiffness.

For each stiffness k the default scenario's first force phase (and its switch back) is run under
every switching policy (bumpless.compare); the figure shows the worst switch-back peak
|F - F_expected| [N] per policy against k [N/m], with the tolerance F_tol.

Run (headless: MPLBACKEND=Agg):
  PYTHONPATH=build/release/python /usr/bin/python3 apps/examples/python/stiffness_sweep.py out.png
"""
import copy
import sys

import matplotlib.pyplot as plt
import numpy as np

import bumpless


def main(out="stiffness_sweep.png"):
    stiffnesses = np.geomspace(1e3, 1e5, 5)  # [N/m]
    peaks = {}  # policy -> switch-back peak [N] per stiffness (nan: run not completed)
    base = bumpless.default_scenario()
    base.simulation.t_end = 9.5  # the first force phase and its switch back [s]
    for k in stiffnesses:
        s = copy.copy(base)
        s.plant.k = float(k)
        for run in bumpless.compare(s, threads=2):
            peak = run.switch_back.force_deviation if run.switch_back else float("nan")
            peaks.setdefault(run.name, []).append(peak)
            print(f"k = {k:8.0f} N/m  {run.name:15s} switch-back peak {peak:9.4f} N  "
                  f"dead zone {run.dead_zone:.3f} s")

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, values in peaks.items():
        ax.loglog(stiffnesses, values, marker="o", label=name)
    ax.axhline(base.switching.F_tol, color="k", linestyle="--", label="F_tol")
    ax.set_xlabel("load stiffness k [N/m]")
    ax.set_ylabel("switch-back peak |F - F_expected| [N]")
    ax.set_title("Switch-back peaks per policy (default bench)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
