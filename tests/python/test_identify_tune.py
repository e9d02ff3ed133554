# identify (from a file, from numpy arrays with units) and tune from Python.
import json
import pathlib
import subprocess

import numpy as np
import pytest

import bumpless

CHANNELS = ["t", "u", "y", "v", "p1", "p2", "F"]


def rig_arrays(data_dir, channels=CHANNELS):
    header = (data_dir / "logs" / "rig.csv").read_text().splitlines()[0].split(",")
    columns = {h.split(" [")[0]: i for i, h in enumerate(header)}
    raw = np.loadtxt(data_dir / "logs" / "rig.csv", delimiter=",", skiprows=1)
    return {c: raw[:, columns[c]].copy() for c in channels}


def test_identify_from_arrays_equals_identify_from_the_file(data_dir):
    from_file = bumpless.identify(data_dir / "logs" / "rig.csv")
    assert from_file.usable, from_file.message
    assert [p.name for p in from_file.parameters if p.free] == ["k", "b", "F_C", "ra"]
    k = from_file.parameter("k")
    assert k.unit == "N/m" and k.ci_lower < k.value < k.ci_upper
    from_arrays = bumpless.identify(rig_arrays(data_dir))
    assert from_arrays.status == from_file.status
    for a, b in zip(from_arrays.parameters, from_file.parameters):
        assert (a.name, a.value, a.ci_lower, a.ci_upper) == (b.name, b.value, b.ci_lower, b.ci_upper)
    assert "k" in repr(from_file)


def test_identify_reads_a_raw_export_with_the_cli_mapping(data_dir, tmp_path):
    # The mapping of `bumpless identify --skip --no-header --delimiter --map` (issue 16, logs as
    # they come): rig.csv as a raw DAQ export (two lines of preamble, no header, semicolons, y
    # in units of 1/1024 m, a scale exact in binary) read with the same mapping gives the
    # canonical file's estimate; a bad item raises FieldError naming the keyword.
    si = rig_arrays(data_dir)
    rows = ["DAQ export", "rate 1000 Hz"]
    columns = [si["t"], si["u"], si["y"] * 1024.0, si["v"], si["p1"], si["p2"], si["F"]]
    for i in range(len(si["t"])):
        rows.append(";".join(repr(float(c[i])) for c in columns))
    raw = tmp_path / "raw.txt"
    raw.write_text("\n".join(rows) + "\n")
    mapping = dict(skip=2, no_header=True, delimiter="semicolon",
                   map=["t=1,u=2,y=3:0.0009765625:0:m", "v=4,p1=5,p2=6,F=7"])
    from_raw = bumpless.identify(raw, **mapping)
    from_file = bumpless.identify(data_dir / "logs" / "rig.csv")
    assert from_raw.status == from_file.status
    for a, b in zip(from_raw.parameters, from_file.parameters):
        assert (a.name, a.value, a.ci_lower, a.ci_upper) == (b.name, b.value, b.ci_lower, b.ci_upper)
    with pytest.raises(bumpless.FieldError, match="map: 'y=0': field numbers start at 1") as info:
        bumpless.identify(raw, skip=2, no_header=True, map="t=1,y=0")
    assert info.value.field == "map"
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.identify(raw, no_header=True)
    assert info.value.field == "no_header"
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.identify(si, map="y=3")
    assert info.value.field == "map"
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.commission(raw, skip=2, no_header=True, map="t=1,q=2")
    assert info.value.field == "map"


def test_identify_arrays_in_other_units(data_dir):
    si = rig_arrays(data_dir)
    scaled = dict(si, y=si["y"] * 1e3, p1=si["p1"] / 1e5, p2=si["p2"] / 1e5)
    r = bumpless.identify(scaled, units={"y": "mm", "p1": "bar", "p2": "bar"},
                          free=["k", "b"], method="shooting")
    ref = bumpless.identify(si, free=["k", "b"])
    assert r.parameter("k").value == pytest.approx(ref.parameter("k").value, rel=1e-6)


def test_identify_with_the_reference_instrument(data_dir):
    # The equation-error method with the log's y_d (the reference the controller tracked) as
    # instrument and the ZOH force average, as `bumpless identify --iv-reference --zoh`: the same
    # estimate from the file and from arrays; without y_d a LogError names the channel.
    options = dict(method="equation_error", free=["M", "b", "k", "F_offset"], zoh=True,
                   reference_instrument=True)
    from_file = bumpless.identify(data_dir / "logs" / "rig.csv", **options)
    arrays = rig_arrays(data_dir, CHANNELS + ["y_d"])
    from_arrays = bumpless.identify(arrays, **options)
    m = from_arrays.parameter("M")
    assert m.value == from_file.parameter("M").value
    assert m.robust_ci_lower <= 5.9 <= m.robust_ci_upper, from_arrays.brief_report()
    least_squares = bumpless.identify(arrays, method="equation_error",
                                      free=["M", "b", "k", "F_offset"], zoh=True)
    assert least_squares.parameter("M").value != m.value
    with pytest.raises(bumpless.LogError, match="missing required column 'y_d' "
                                                r"\(needed by reference_instrument"):
        bumpless.identify(rig_arrays(data_dir), **options)


def test_identify_refuses_bad_input_naming_the_field(data_dir):
    si = rig_arrays(data_dir)
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.identify(si, units={"y": "bar"})
    assert info.value.field == "units.y"
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.identify(dict(si, w=si["y"]))
    assert info.value.field == "log.w"
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.identify(si, method="magic")
    assert info.value.field == "method"
    with pytest.raises(bumpless.LogError):
        bumpless.identify(data_dir / "no_such_log.csv")


def test_tune_seed_is_an_argument_and_echoed():
    s = bumpless.default_scenario()
    s.simulation.t_end = 9.5
    a = bumpless.tune(s, stiffness=[1000.0], max_evaluations=4, seed=3, threads=1,
                      search_widths=False)
    b = bumpless.tune(s, stiffness=[1000.0], max_evaluations=4, seed=3, threads=2,
                      search_widths=False)
    assert a.seed == 3 and a.evaluations <= 4
    assert a.variable_names[:4] == ["c1", "c2", "c3", "K_f"]
    assert a.x_best == b.x_best and a.objective_best == b.objective_best
    assert a.status in (bumpless.TuneStatus.max_evaluations, bumpless.TuneStatus.converged,
                        bumpless.TuneStatus.infeasible)
    with pytest.raises(ValueError, match="stiffness"):
        bumpless.tune(s, stiffness=[], max_evaluations=4)


def test_find_minimal_dead_zones_equals_the_clis_dead_zone_only_tune(tmp_path, cli):
    # The same search as `bumpless tune --dead-zone-only` on the built-in default, field by field.
    out = tmp_path / "tune.json"
    subprocess.run([str(cli), "tune", "--dead-zone-only", "--threads", "1", "--json", str(out)],
                   check=True, capture_output=True)
    expected = json.loads(out.read_text())
    r = bumpless.find_minimal_dead_zones(bumpless.default_scenario(), threads=2)
    assert r.status == bumpless.TuneStatus.converged, r.message
    assert r.simulations == expected["simulations"]
    assert len(r.dead_zones) == len(expected["dead_zone"]) == 2
    for z, e in zip(r.dead_zones, expected["dead_zone"]):
        assert (z.scenario, z.phase, z.switch_index) == (e["scenario"], e["phase"], e["switch"])
        assert z.minimal_found and z.analytic_feasible
        assert z.minimal_width == pytest.approx(e["minimal_s"], rel=1e-12)
        assert z.analytic_width == pytest.approx(e["analytic_s"], rel=1e-12)
        assert z.peak_at_minimal == pytest.approx(e["peak_at_minimal_N"], rel=1e-12)
        assert z.entry_peak == pytest.approx(e["entry_peak_N"], rel=1e-12)
        assert z.entry_floor == pytest.approx(e["entry_floor_N"], rel=1e-12)
        assert z.entry_within == e["entry_within_F_tol"]
        assert z.entry_floor > 0.0  # the sine accelerates the load from the switch on
        assert z.entry_within == (
            z.entry_peak - z.entry_floor <= bumpless.default_scenario().switching.F_tol)
        # The search's own claim: the peak at w_min keeps F_tol, one sample less does not.
        assert z.peak_at_minimal <= bumpless.default_scenario().switching.F_tol
        assert z.peak_below_minimal > bumpless.default_scenario().switching.F_tol
    with pytest.raises(ValueError, match="stiffness"):
        bumpless.find_minimal_dead_zones(bumpless.default_scenario(), stiffness=[-1.0])


def test_correlation_and_clipped_flags_equal_the_clis_bench(tmp_path, cli, data_dir):
    import tomllib
    log = data_dir / "logs" / "rig.csv"
    bench = tmp_path / "bench.toml"
    subprocess.run([str(cli), "identify", str(log), "--out-bench", str(bench)], check=True,
                   capture_output=True)
    written = tomllib.loads(bench.read_text())["uncertainty"]
    r = bumpless.identify(log)
    free = [p.name for p in r.parameters if p.free]
    # The bench adds the fields tied to a free one (F_S = F_C) after the free ones.
    n = len(free)
    assert written["names"][:n] == free
    c = np.asarray(r.correlation)
    assert c.shape == (n, n)
    assert np.allclose(c, c.T) and np.allclose(np.diag(c), 1.0)
    # The bench file holds each number in its shortest round-trip form.
    assert np.array_equal(c, np.asarray(written["correlation"])[:n, :n])
    for p, s in zip(r.parameters, written["std_error"]):
        assert (p.robust_std_error if p.robust_std_error > 0 else p.std_error) == s
        assert isinstance(p.ci_clipped, bool) and isinstance(p.robust_ci_clipped, bool)
        # A cut interval ends at the bound; an uncut one reaches past no bound.
        lo, hi = p.bounds
        assert lo <= p.ci_lower and p.ci_upper <= hi
        assert p.ci_clipped == (p.ci_lower == lo or p.ci_upper == hi)


def tiled_rig(data_dir):
    # rig.csv twice, the second copy's t shifted so that t stays uniform: the state jumps at the
    # joint (tests/identification/discontinuity_test.cc, TiledRig).
    rig = rig_arrays(data_dir)
    n = len(rig["t"])
    dt = rig["t"][1] - rig["t"][0]
    tiled = {c: np.concatenate([x, x]) for c, x in rig.items()}
    tiled["t"][n:] = rig["t"] + n * dt
    return rig, tiled


def test_identify_reports_the_joints_and_records(data_dir):
    # Issue 16: the result's discontinuities and records; equation error over the two records of
    # the tiled log gives rig.csv's own estimates (rows whose filter stencil lies inside one
    # record), and with the search for state jumps off it is one record and the estimates move.
    rig, tiled = tiled_rig(data_dir)
    options = dict(method="equation_error", free=["M", "b", "k", "F_offset"], windows=0)
    one = bumpless.identify(rig, **options)
    assert one.discontinuities == [] and len(one.records) == 1
    r = bumpless.identify(tiled, **options)
    assert len(r.discontinuities) == 1, r.brief_report()
    d = r.discontinuities[0]
    assert (d.sample, d.channel) == (len(rig["t"]), "y, v")
    assert d.t == pytest.approx(tiled["t"][d.sample])
    assert "the log has a discontinuity at t = 8.026 s" in d.message
    assert r.records_split
    assert [(x.first, x.last, x.used) for x in r.records] == [
        (0, d.sample, True), (d.sample, len(tiled["t"]), True)]
    assert r.records[1].t_begin == pytest.approx(d.t)
    assert r.samples_used == 2 * one.samples_used
    for p in one.parameters:
        if p.free:
            assert r.parameter(p.name).value == pytest.approx(p.value, abs=1e-3 * p.std_error)
    joined = bumpless.identify(tiled, discontinuity_check=False, **options)
    assert joined.discontinuities == [] and len(joined.records) == 1
    assert abs(joined.parameter("M").value - one.parameter("M").value) > 0.25 * \
        one.parameter("M").std_error


def test_identify_with_the_past_sample_instruments(data_dir):
    # iv_past=K is `bumpless identify --iv-past K`: K lags of the raw y, u, p1, p2 before each
    # equation's filter windows as instruments. It reaches the estimator (another estimate than
    # least squares with the same settings; the robust interval of M holds the truth on rig.csv),
    # and a bad K, or two instruments, is refused naming the option.
    rig = rig_arrays(data_dir)
    options = dict(method="equation_error", free=["M", "b", "k", "F_offset"], zoh=True,
                   half_window=2)
    past = bumpless.identify(rig, iv_past=8, **options)
    assert past.usable, past.message
    m = past.parameter("M")
    assert m.robust_ci_lower <= 5.9 <= m.robust_ci_upper, past.brief_report()
    least_squares = bumpless.identify(rig, **options)
    assert least_squares.parameter("M").value != m.value
    for bad in (0, 65):
        with pytest.raises(bumpless.FieldError) as info:
            bumpless.identify(rig, iv_past=bad, **options)
        assert info.value.field == "past_instruments"
    with pytest.raises(bumpless.FieldError, match="past_instruments: give one instrument"):
        bumpless.identify(rig, iv_past=8, iv_lag=60, **options)
    with pytest.raises(TypeError):
        bumpless.identify(rig, iv_past=2.5, **options)


def test_identify_takes_the_cli_equation_error_settings(data_dir):
    # The settings of `bumpless identify` for equation error: each reaches the estimator (the
    # estimate moves, or a bad value is refused naming it).
    rig = rig_arrays(data_dir)
    options = dict(method="equation_error", free=["M", "b", "k", "F_offset"], windows=0,
                   filter_check=0, sampling_check=False)
    base = bumpless.identify(rig, **options)
    assert base.usable, base.message
    wide = bumpless.identify(rig, half_window=40, **options)
    assert wide.parameter("M").value != base.parameter("M").value
    lagged = bumpless.identify(rig, iv_lag=60, **options)
    assert lagged.parameter("M").value != base.parameter("M").value
    huber = bumpless.identify(rig, loss="huber", **options)
    assert huber.parameter("M").value != base.parameter("M").value
    # sigma_F only weights the residuals: the same estimate, the same scaled interval.
    weighted = bumpless.identify(rig, sigma_F=10.0, **options)
    assert weighted.parameter("M").value == pytest.approx(base.parameter("M").value, rel=1e-9)
    capped = bumpless.identify(rig, max_iterations=1, loss="cauchy", **options)
    assert capped.iterations <= 1
    with pytest.raises(bumpless.FieldError, match="loss"):
        bumpless.identify(rig, loss="l1", **options)
    with pytest.raises(bumpless.FieldError, match="half_window"):
        bumpless.identify(rig, half_window=1, **options)
    with pytest.raises(bumpless.FieldError, match="filter_check"):
        bumpless.identify(rig, method="equation_error", filter_check=1)


SHORT_PROGRAM = pathlib.Path(__file__).parents[1] / "apps" / "data" / "robustness_short.toml"


def short_with_model(b_plant):
    # The short program with [plant] b = b_plant against the repro's [model] (model_margin.h).
    return (SHORT_PROGRAM.read_text() + f"\n[plant]\nk = 997.83\nb = {b_plant}\nM = 5.9127\n"
            "\n[model]\nk = 1000\nb = 100\nM = 5.9\n")


def test_check_tuned_model_margin_reports_the_grid_scenario_outside_as_the_cli(tmp_path, cli):
    # tune's check after the search (optim::CheckTunedModelMargin): b / b_model = 1.4, grid
    # amplitudes x1 and x1.3. The scenario is inside its margin, the x1.3 scenario outside its
    # own: not trustworthy, grid scenario 1 named; the same checks as `bumpless tune
    # --dead-zone-only` (which keeps the gains) writes.
    text = short_with_model(140.0)
    s = bumpless.scenario_from_toml(text)
    c = bumpless.check_tuned_model_margin(s, amplitude_scale=[1.0, 1.3])
    assert c.tuned.inside, c.tuned.message
    assert [g.grid.amplitude_scale for g in c.grid] == [1.0, 1.3]
    assert [g.grid.stiffness for g in c.grid] == [997.83, 997.83]
    assert [g.check.inside for g in c.grid] == [True, False]
    assert not c.trustworthy and c.first_outside == 1
    assert c.outside == "grid scenario 1 (k = 997.83 N/m, frequency x1, amplitude x1.3)"
    assert c.message.startswith(c.outside + ": OUTSIDE")
    b = c.grid[1].check.parameters[0]
    assert b.parameter == "b" and b.margin.upper < b.ratio

    (tmp_path / "s.toml").write_text(text)
    (tmp_path / "grid.toml").write_text("[grid]\nstiffness = [997.83]\n"
                                        "amplitude_scale = [1.0, 1.3]\n")
    out = tmp_path / "t.json"
    done = subprocess.run([str(cli), "tune", str(tmp_path / "s.toml"), "--dead-zone-only",
                           "--grid", str(tmp_path / "grid.toml"), "--json", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 1, done.stderr
    assert c.message in done.stderr
    j = json.loads(out.read_text())
    assert j["trustworthy"] is False
    assert j["model_margin"]["tuned"]["message"] == c.tuned.message
    for g, e in zip(c.grid, j["model_margin"]["grid"], strict=True):
        assert g.index == e["index"] and g.check.inside == e["check"]["inside"]
        assert g.check.message == e["check"]["message"]

    # Without the x1.3 scenario: trustworthy, nothing named. An invalid grid names its field.
    inside = bumpless.check_tuned_model_margin(s)
    assert inside.trustworthy and inside.first_outside is None and inside.outside == ""
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.check_tuned_model_margin(s, stiffness=[0.0])
    assert info.value.field == "tune.grid.stiffness[0]"
