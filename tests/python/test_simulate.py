# simulate from Python: the same numbers as the CLI, numpy views without a copy, the result's
# events and metrics.
import csv
import gc
import subprocess

import numpy as np
import pytest

import bumpless


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    headers, body = rows[0], rows[1:]
    return headers, [np.array([float(r[j]) for r in body]) for j in range(len(headers))]


def short_noisy_scenario():
    s = bumpless.default_scenario()
    s.simulation.t_end = 9.0  # past the first switch back (t_ZM = 8.1 s + its dead zone)
    s.simulation.noise = bumpless.SensorNoise(sigma_y=1e-6, sigma_p=1e3, seed=7)
    return s


@pytest.mark.parametrize("name", ["default", "noisy"])
def test_simulate_equals_the_clis_csv_to_the_last_digit(tmp_path, cli, name):
    if name == "default":
        s, args = bumpless.default_scenario(), []
    else:
        s = short_noisy_scenario()
        path = tmp_path / "noisy.toml"
        s.save(path)
        args = [str(path)]
    out = tmp_path / "run.csv"
    subprocess.run([str(cli), "simulate", *args, "--out", str(out)], check=True,
                   capture_output=True)
    headers, columns = read_csv(out)
    r = bumpless.simulate(s)
    assert r.ok, r.message
    assert r.series.headers == headers
    for header, column in zip(headers, columns):
        name_only = header.split(" [")[0]
        # Exact: the CSV holds each double in its shortest round-trip form.
        assert np.array_equal(r.series[name_only], column), header


def test_series_are_views_not_copies():
    r = bumpless.simulate(bumpless.default_scenario())
    f = r.series["F"]
    assert f.dtype == np.float64 and f.ndim == 1 and f.size == r.series.rows
    assert f.base is not None  # a view of the result's storage ...
    again = r.series["F"]
    assert again.ctypes.data == f.ctypes.data  # ... the same memory on every access
    assert np.shares_memory(f, r.series.to_dict()["F"])
    assert not f.flags.writeable and not f.flags.owndata
    with pytest.raises(ValueError):
        f[0] = 1.0
    # The arrays keep the result alive.
    t = bumpless.simulate(bumpless.default_scenario()).series["t"]
    gc.collect()
    assert t[0] == 0.0 and t[-1] > 16.0
    table = r.series.to_array()  # the explicit copy
    assert table.shape == (r.series.rows, len(r.series.columns))
    assert np.array_equal(table[:, r.series.columns.index("F")], f)


def test_result_columns_units_events_and_metrics():
    r = bumpless.simulate(bumpless.default_scenario())
    assert r.status == bumpless.SimulationStatus.completed
    assert r.series.columns[:7] == ["t", "y", "v", "a", "p1", "p2", "F"]
    assert r.series.units["F"] == "N" and r.series.units["p1"] == "Pa"
    assert list(r.series) == r.series.columns and "F" in r.series
    assert len(r.switches) == 4  # two force phases: in and back out of each
    back = [s for s in r.switches if s.to_mode == bumpless.Mode.position]
    assert len(back) == 2 and all(s.dead_zone > 0.0 for s in back)
    assert all(s.window_complete for s in r.switches)
    assert len(r.dead_zones) == 2 and r.dead_zones[0].width == back[0].dead_zone
    assert [p.mode for p in r.phases][:2] == [bumpless.Mode.position, bumpless.Mode.force]
    assert all(p.rms_error >= 0.0 for p in r.phases)
    assert "completed" in repr(r) and "SwitchEvent(t=" in repr(r)


def test_seed_is_an_argument():
    s = short_noisy_scenario()
    a = bumpless.simulate(s, seed=11)
    b = bumpless.simulate(s, seed=11)
    c = bumpless.simulate(s, seed=12)
    assert a.seed == 11 and c.seed == 12
    assert np.array_equal(a.series["y"], b.series["y"])
    assert not np.array_equal(a.series["y"], c.series["y"])


def test_a_domain_event_is_a_status_not_an_exception():
    s = bumpless.default_scenario()
    s.program = bumpless.Program(segments=[bumpless.HoldSegment(duration=1.0)])
    s.simulation.x0 = np.array([0.164, 0.5, 100e5, 100e5])  # at the end of the stroke, moving out
    r = bumpless.simulate(s)
    assert r.status == bumpless.SimulationStatus.left_physical_domain
    assert not r.ok and r.message


def test_control_delay_applies_each_command_one_period_later():
    s = bumpless.default_scenario()
    s.simulation.t_end = 0.5
    now = bumpless.simulate(s)
    s.simulation.control_delay = 1
    late = bumpless.simulate(s)
    assert now.ok and late.ok
    # The log's u is the applied command: 0 V over the first period, and the command the law
    # computed then over the next (the C++ test asserts it against the law itself).
    assert late.series["u"][0] == 0.0
    assert not np.array_equal(now.series["u"], late.series["u"])
    with pytest.raises(bumpless.FieldError) as info:
        s.simulation.control_delay = 2
        bumpless.simulate(s)
    assert info.value.field == "simulation.control_delay"
    assert bumpless.SimulationOptions(control_delay=1).control_delay == 1
