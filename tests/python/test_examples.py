# The Python examples (apps/examples/python) run headless and write their figures.
import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLES = pathlib.Path(__file__).resolve().parents[2] / "apps" / "examples" / "python"


@pytest.mark.parametrize("script", ["stiffness_sweep.py", "identification_intervals.py"])
def test_example_writes_its_figure(tmp_path, script):
    out = tmp_path / (pathlib.Path(script).stem + ".png")
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl"))
    run = subprocess.run([sys.executable, str(EXAMPLES / script), str(out)], env=env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert f"wrote {out}" in run.stdout
    assert out.stat().st_size > 10_000  # a PNG with axes, lines and labels
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
