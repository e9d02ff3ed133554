# commission and verify from Python against `bumpless commission` (slow: two commissioning runs).
import ast
import json
import subprocess

import pytest

import bumpless


def test_commission_gives_the_clis_specification(tmp_path, cli, data_dir):
    log = data_dir / "logs" / "rig.csv"
    subprocess.run([str(cli), "commission", "--log", str(log), "--out", str(tmp_path / "out"),
                    "--seed", "1", "--quiet"], check=True, capture_output=True)
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    criteria = report["sections"]["summary"]["tables"]["criteria"]

    run = bumpless.commission(log, seed=1, out=tmp_path / "py")
    assert run.ok == (report["verdict"] == "PASS"), run.message
    assert [s.state for s in run.steps] == [bumpless.StepState.done] * 5
    assert run.identification is not None and run.identification.usable
    spec = run.specification
    assert [c.criterion for c in spec] == [c["criterion"] for c in criteria]
    for mine, theirs in zip(spec, criteria):
        assert mine.unit == theirs["unit"] and mine.limit == pytest.approx(theirs["limit"])
        assert mine.value == pytest.approx(theirs["value"], rel=1e-5), mine.criterion
        assert mine.passed == (theirs["result"] == "PASS")
        assert (mine.cause or None) == theirs["cause"], mine.criterion
    assert run.verification is not None and run.verification.rows
    assert run.program is not None and run.program.ok

    # The report written from Python is the CLI's: the same sections (apart from the provenance,
    # which records how it was asked for), the same run.csv byte for byte.
    mine = json.loads((tmp_path / "py" / "report.json").read_text())
    assert mine["verdict"] == report["verdict"] and mine["failed_step"] == report["failed_step"]
    assert list(mine["sections"]) == list(report["sections"])
    for key in report["sections"]:
        if key != "provenance":
            assert mine["sections"][key] == report["sections"][key], key
    provenance = mine["provenance"]
    assert provenance["command"].startswith("bumpless.commission(")
    assert "seed=1" in provenance["command"]
    assert provenance["log_sha256"] == report["provenance"]["log_sha256"]
    assert (tmp_path / "py" / "run.csv").read_bytes() == (tmp_path / "out" / "run.csv").read_bytes()
    html = (tmp_path / "py" / "report.html").read_text()
    assert html.startswith("<!DOCTYPE html>") and "<svg" in html

    # The switch zooms (issue 14): every switch of every policy's run, with its heading in the
    # HTML, and no control-sample trace above the sub-step peak that the tables report.
    tables = mine["sections"]["policies"]["tables"]
    zooms = tables["switch_zooms"]
    switches = len(mine["sections"]["program"]["tables"]["switches"])
    for policy in tables["policies"]:
        rows = [z for z in zooms if z["policy"] == policy["policy"]]
        assert len(rows) >= switches, policy["policy"]
        back = [z["peak_force_deviation_N"] for z in rows if z["direction"] == "S2→S1"]
        assert max(back) == policy["switch_back_peak_N"], policy["policy"]
    for z in zooms:
        assert f'id="{z["zoom"]}"' in html
        assert z["window_begin_s"] < z["t_switch_s"] < z["window_end_s"]
        assert z["trace_peak_force_deviation_N"] <= z["peak_force_deviation_N"]


def test_commission_checks_the_report_directory_before_the_run(tmp_path, data_dir):
    log = data_dir / "logs" / "rig.csv"
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory\n")
    with pytest.raises(ValueError, match="out: not a directory"):
        bumpless.commission(log, out=blocker)
    # A report file that would overwrite the log is refused, and the log is untouched.
    copy = tmp_path / "run.csv"
    copy.write_bytes(log.read_bytes())
    with pytest.raises(RuntimeError, match="run.csv"):
        bumpless.commission(copy, out=tmp_path)
    assert copy.read_bytes() == log.read_bytes()


def test_verify_simulation_check_on_the_default_scenario():
    report = bumpless.verify(bumpless.default_scenario(), method="simulation",
                             stiffness_factors=[1.0], threads=2)
    assert report.rows and all(r.verdict == bumpless.Verdict.holds for r in report.rows)
    assert all(r.margin_unit == "N" and r.margin > 0.0 for r in report.rows)
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.verify(bumpless.default_scenario(), method="guess")
    assert info.value.field == "method"


def test_commission_records_the_logs_mapping_in_its_provenance(tmp_path, data_dir):
    # A raw DAQ export of rig.csv (two lines before the data, no header, semicolons, a sample
    # number first, y in 1/1024 m and the pressures in 65536 Pa: powers of two, so the mapped
    # values are rig.csv's to the bit), read through the mapping keywords. The report's provenance
    # records them as `bumpless commission` records its log flags (commission_test.cc,
    # CommissionRunTest.ARawExport...), in Python's syntax: the recorded call reads the same log.
    lines = (data_dir / "logs" / "rig.csv").read_text().splitlines()
    header = [h.split(" [")[0] for h in lines[0].split(",")]
    fields = [("u", 1.0), ("t", 1.0), ("y", 1024.0), ("p2", 1.0 / 65536), ("p1", 1.0 / 65536),
              ("v", 1.0), ("F", 1.0), ("y_d", 1.0)]
    raw = ["DAQ export, channel list below", "rate 1000 Hz"]
    for sample, line in enumerate(lines[1:], start=1):
        values = dict(zip(header, (float(x) for x in line.split(","))))
        raw.append(";".join([str(sample)] + [repr(values[name] * factor)
                                             for name, factor in fields]))
    log = tmp_path / "raw.txt"
    log.write_text("\n".join(raw) + "\n")
    mapping = {"skip": 2, "no_header": True, "delimiter": "semicolon",
               "map": ["u=2,t=3:1:0:s", "y=4:0.0009765625:0:m", "p2=5:65536", "p1=6:65536:0:Pa",
                       "v=7", "F=8", "y_d=9"]}
    run = bumpless.commission(log, out=tmp_path / "py", seed=1, **mapping)
    assert run.identification is not None and run.identification.usable, run.message
    provenance = json.loads((tmp_path / "py" / "report.json").read_text())["provenance"]
    joined = "u=2,t=3:1:0:s,y=4:0.0009765625:0:m,p2=5:65536,p1=6:65536:0:Pa,v=7,F=8,y_d=9"
    assert provenance["command"] == (
        f"bumpless.commission({str(log)!r}, out={str(tmp_path / 'py')!r}, seed=1, "
        f"tune_gains=False, threads=2, skip=2, no_header=True, delimiter='semicolon', "
        f"map='{joined}')")
    # The recorded call's keywords are the mapping given (map as one comma-separated string,
    # which the keyword takes as it takes the list).
    call = ast.parse(provenance["command"], mode="eval").body
    recorded = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
    assert {k: recorded[k] for k in mapping} == {**mapping, "map": joined}

    # Arrays are named by their channels: their units (and dt, when given) are how they were read.
    columns = list(zip(*[[float(x) for x in line.split(",")] for line in lines[1:]]))
    arrays = {name: list(columns[header.index(name)])
              for name in ("t", "u", "y", "v", "p1", "p2", "F", "y_d")}
    arrays["y"] = [1e3 * y for y in arrays["y"]]
    bumpless.commission(arrays, units={"y": "mm"}, out=tmp_path / "arrays", seed=1)
    provenance = json.loads((tmp_path / "arrays" / "report.json").read_text())["provenance"]
    assert provenance["command"] == (
        f"bumpless.commission({{arrays}}, out={str(tmp_path / 'arrays')!r}, seed=1, "
        f"tune_gains=False, threads=2, units={{'y': 'mm'}})")


def test_commission_records_free_and_timestamp_in_its_provenance(tmp_path, data_dir):
    # `free` replaces the bench's [commission] free (which the CLI's bench file carries, named
    # in its provenance) and changes every result; `timestamp` is printed in the report (the
    # CLI's command line records --timestamp). Both are recorded in the call when given, so that
    # the recorded call is the one that made the report.
    log = data_dir / "logs" / "rig.csv"
    stamp = "2026-12-25 run 3"
    run = bumpless.commission(log, out=tmp_path / "py", seed=1, free=["k", "b"], timestamp=stamp)
    assert run.identification is not None, run.message
    assert [p.name for p in run.identification.parameters if p.free] == ["k", "b"]
    provenance = json.loads((tmp_path / "py" / "report.json").read_text())["provenance"]
    assert provenance["timestamp"] == stamp
    assert provenance["command"] == (
        f"bumpless.commission({str(log)!r}, out={str(tmp_path / 'py')!r}, seed=1, "
        f"tune_gains=False, threads=2, free=['k', 'b'], timestamp={stamp!r})")
    call = ast.parse(provenance["command"], mode="eval").body
    recorded = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
    assert recorded["free"] == ["k", "b"] and recorded["timestamp"] == stamp
