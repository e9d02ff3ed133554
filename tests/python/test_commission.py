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

    run = bumpless.commission(log, seed=1)
    assert run.ok == (report["verdict"] == "PASS"), run.message
    assert [s.state for s in run.steps] == [bumpless.StepState.done] * 5
    assert run.identification is not None and run.identification.usable
    spec = run.specification
    assert [c.criterion for c in spec] == [c["criterion"] for c in criteria]
    for mine, theirs in zip(spec, criteria):
        assert mine.unit == theirs["unit"] and mine.limit == pytest.approx(theirs["limit"])
        assert mine.value == pytest.approx(theirs["value"], rel=1e-5), mine.criterion
        assert mine.passed == (theirs["result"] == "PASS")
    assert run.verification is not None and run.verification.rows
    assert run.program is not None and run.program.ok


def test_verify_simulation_check_on_the_default_scenario():
    report = bumpless.verify(bumpless.default_scenario(), method="simulation",
                             stiffness_factors=[1.0], threads=2)
    assert report.rows and all(r.verdict == bumpless.Verdict.holds for r in report.rows)
    assert all(r.margin_unit == "N" and r.margin > 0.0 for r in report.rows)
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.verify(bumpless.default_scenario(), method="guess")
    assert info.value.field == "method"
