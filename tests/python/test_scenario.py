# Scenarios in Python: keyword construction, the TOML reader and writer, invalid input.
import subprocess

import pytest

import bumpless

RIG_TOML = """
[plant]
M = "7.5 kg"
k = "2000 N/m"
b = "150 N s/m"
pP = "200 bar"
piston_diameter = "50 mm"
rod_diameter = "30 mm"

[controller]
Ts = "1 ms"
K_f = "800 1/s"
velocity_prediction = false

[switching]
policy = "fixed"
fixed_width = "0.3 s"
F_tol = "2 N"

[program]
y_start = "0 mm"

[[program.segment]]
type = "move"
target = "20 mm"
duration = "1 s"

[[program.segment]]
type = "force_sine"
amplitude = "30 N"
frequency = "2 Hz"
periods = 3

[[program.segment]]
type = "hold"
duration = "0.5 s"
"""


def rig_in_python():
    plant = bumpless.PlantParams(M=7.5, k=2000.0, b=150.0, pP=200e5)
    return bumpless.Scenario(
        plant=plant,
        controller=bumpless.ControllerOptions(
            Ts=1e-3, velocity_prediction=False, force=bumpless.ForceGains(K_f=800.0)),
        switching=bumpless.SwitchingOptions(
            policy=bumpless.SwitchPolicy.fixed, fixed_width=0.3, F_tol=2.0),
        program=bumpless.Program(y_start=0.0, segments=[
            bumpless.MoveSegment(target=0.020, duration=1.0),
            bumpless.ForceSineSegment(amplitude=30.0, frequency=2.0, periods=3.0),
            bumpless.HoldSegment(duration=0.5),
        ]))


def test_toml_equals_the_scenario_built_in_python(tmp_path):
    path = tmp_path / "rig.toml"
    path.write_text(RIG_TOML)
    from_file = bumpless.load_scenario(path)
    built = rig_in_python()
    # Field by field (the units converted to SI by the reader) ...
    assert from_file.plant.M == 7.5
    assert from_file.plant.pP == 200e5
    assert from_file.plant.S == bumpless.default_plant().S
    assert from_file.controller.force.K_f == 800.0
    assert from_file.switching.policy == bumpless.SwitchPolicy.fixed
    assert [type(s).__name__ for s in from_file.program.segments] == [
        "MoveSegment", "ForceSineSegment", "HoldSegment"]
    assert from_file.program.segments[0].target == 0.020
    # ... and as a whole (every value bit for bit, through the writer).
    assert from_file == built
    built.plant.M = 7.25
    assert from_file != built


def test_writer_reads_back_bit_for_bit(tmp_path):
    s = rig_in_python()
    s.plant.k = 1234.5678901234567
    s.simulation.noise.seed = 2**64 - 1
    path = tmp_path / "written.toml"
    s.save(path, comment="written by test_scenario")
    back = bumpless.load_scenario(path)
    assert back.plant.k == 1234.5678901234567
    assert back.simulation.noise.seed == 2**64 - 1
    assert back == s
    assert bumpless.scenario_from_toml(s.to_toml()) == s


def test_default_scenario_is_the_shipped_file(data_dir):
    assert bumpless.load_scenario(data_dir / "programs" / "default.toml") == \
        bumpless.default_scenario()


def test_nested_fields_change_in_place():
    s = bumpless.default_scenario()
    s.plant.k = 5e4
    s.controller.position.c1 = 60.0
    assert s.plant.k == 5e4 and s.controller.position.c1 == 60.0
    assert s.model is None
    s.model = bumpless.PlantParams(M=6.0)
    assert s.model.M == 6.0


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="unexpected keyword argument 'mass'"):
        bumpless.PlantParams(mass=5.0)


def test_invalid_field_raises_value_error_naming_it():
    s = bumpless.default_scenario()
    s.plant.M = -1.0
    with pytest.raises(ValueError) as info:
        bumpless.simulate(s)
    e = info.value
    assert isinstance(e, bumpless.FieldError)
    assert e.field == "plant.M"
    assert e.got == "-1" and "kg" in e.expected
    # The library's message (the CLI prints the same after "bumpless: ").
    assert str(e) == f"plant.M: {e.expected} (got -1)"


def test_file_error_has_the_clis_text(tmp_path, cli):
    path = tmp_path / "bad.toml"
    path.write_text("[plant]\n\nM = \"-5 kg\"\n")
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.load_scenario(path)
    e = info.value
    assert (e.field, e.line, e.file) == ("plant.M", 3, str(path))
    run = subprocess.run([str(cli), "simulate", str(path), "--out", str(tmp_path / "x.csv")],
                         capture_output=True, text=True)
    assert run.returncode != 0
    # The CLI prints "bumpless: <the library's message>".
    assert run.stderr.strip() == "bumpless: " + str(e)


def test_docstrings_carry_units():
    assert "[kg]" in bumpless.PlantParams.M.__doc__
    assert "[N s/m]" in bumpless.PlantParams.b.__doc__
    assert "[s]" in bumpless.SwitchingOptions.fixed_width.__doc__
    doc = bumpless.simulate.__doc__
    for unit in ("[s]", "[m]", "[m/s]", "[N]", "[Pa]", "[V]"):
        assert unit in doc
    assert "PlantParams(M=5.9" in repr(bumpless.default_plant())
