# commission and verify from Python against `bumpless commission` (slow: two commissioning runs).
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
