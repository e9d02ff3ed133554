"""Identification from numpy arrays, with the 95 % intervals plotted.

A commissioning-like record is made by simulating the default bench (sensor noise, seed given)
with a stiffer load than the default; its t, u, y, p1, p2 arrays (pressures handed over in bar,
position in mm, to show the units argument) are identified by multiple shooting. The figure
shows each free parameter's estimate with its classical and robust 95 % intervals, relative to
the true value the record was made with.

Run (headless: MPLBACKEND=Agg):
  PYTHONPATH=build/release/python /usr/bin/python3 apps/examples/python/identification_intervals.py out.png
"""
import sys

import matplotlib.pyplot as plt

import bumpless


def main(out="identification_intervals.png", seed="5"):
    s = bumpless.default_scenario()
    s.plant.k = 2500.0   # the "true" rig [N/m]
    s.plant.b = 140.0    # [N s/m]
    s.simulation.t_end = 8.0  # [s]
    s.simulation.noise = bumpless.SensorNoise(sigma_y=2e-6, sigma_p=2e3, feed_back=True)
    record = bumpless.simulate(s, seed=int(seed))
    assert record.ok, record.message
    series = record.series
    arrays = {
        "t": series["t"],
        "u": series["u"],
        "y": series["y"] * 1e3,   # [mm]
        "p1": series["p1"] / 1e5,  # [bar]
        "p2": series["p2"] / 1e5,  # [bar]
    }
    r = bumpless.identify(arrays, units={"y": "mm", "p1": "bar", "p2": "bar"},
                          free=["k", "b", "ra"])
    print(r.brief_report())
    truth = {"k": s.plant.k, "b": s.plant.b, "ra": s.plant.ra}

    fig, ax = plt.subplots(figsize=(6, 4))
    free = [p for p in r.parameters if p.free]
    for i, p in enumerate(free):
        ref = truth[p.name]
        ax.errorbar([i - 0.1], [p.value / ref],
                    yerr=[[(p.value - p.ci_lower) / ref], [(p.ci_upper - p.value) / ref]],
                    fmt="o", capsize=4, color="C0", label="95 % (classical)" if i == 0 else None)
        if p.robust_std_error > 0.0:
            ax.errorbar([i + 0.1], [p.value / ref],
                        yerr=[[(p.value - p.robust_ci_lower) / ref],
                              [(p.robust_ci_upper - p.value) / ref]],
                        fmt="s", capsize=4, color="C1", label="95 % (robust)" if i == 0 else None)
    ax.axhline(1.0, color="k", linestyle="--", label="true value")
    ax.set_xticks(range(len(free)))
    ax.set_xticklabels([f"{p.name} [{p.unit}]" for p in free])
    ax.set_ylabel("estimate / true value [1]")
    ax.set_title(f"Identified from numpy arrays ({r.status.name}, seed {seed})")
    ax.legend(fontsize="small")
    fig.tight_layout()
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(*sys.argv[1:])
