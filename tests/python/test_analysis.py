# compare, compute_dead_zone and the residual analysis from Python.
import math

import pytest

import bumpless


def test_compute_dead_zone_is_the_supervisors():
    s = bumpless.default_scenario()
    r = bumpless.simulate(s)
    for d in r.dead_zones:
        dz, description = bumpless.compute_dead_zone(s, d.y_sp, d.y0, d.v0, d.e_F0)
        assert dz.feasible and dz.convergence.ok
        assert dz.width == d.width  # the same computation, bit for bit
        assert description.startswith("analytic (sampled")


def test_convergence_time_and_friction_analysis():
    load = bumpless.ResidualLoad(M=6.0, b=100.0, k=1000.0)
    c = bumpless.convergence_time(load, eps_y=1e-4, eps_v=1e-3, eps_F=0.01, y0=1e-3, v0=0.0)
    assert c.ok and c.T == max(c.T_y, c.T_v) and c.T > 0.0
    far = bumpless.convergence_time(load, eps_y=1e-4, eps_v=1e-3, eps_F=0.01, y0=1e-2, v0=0.0)
    assert far.T > c.T
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.convergence_time(bumpless.ResidualLoad(M=-1.0, b=1.0, k=1.0), 1e-4, 1e-3, 0.01,
                                  1e-3, 0.0)
    assert info.value.field.endswith("M")
    phases = bumpless.analyse_phase_friction(bumpless.default_scenario())
    assert [(p, y) for p, y, _ in phases] == [(0, 0.05), (1, 0.02)]
    assert all(a.rest == bumpless.ResidualRest.no_friction for _, _, a in phases)


def test_compare_runs_every_policy_the_same_for_any_thread_count():
    s = bumpless.default_scenario()
    s.simulation.t_end = 9.5  # the first force phase and its switch back
    one = bumpless.compare(s, threads=1)
    two = bumpless.compare(s, threads=2)
    assert [r.name for r in one] == ["naive", "hysteresis", "fixed", "analytic-paper",
                                     "analytic", "reinitialised"]
    for a, b in zip(one, two):
        assert a.status == b.status and a.dead_zone == b.dead_zone
        assert a.peak_force_deviation == b.peak_force_deviation
    analytic = one[4]
    assert analytic.switch_back.count == 1
    assert analytic.switch_back.force_deviation <= s.switching.F_tol
    # Both directions count: the switch back by its peak, the S1 -> S2 switches by their excess
    # over the hold-ripple floor (core/switch_floor.h). The default controller (the sampled-data
    # force law, the bumpless force start; issue 14) keeps the excess within F_tol while the raw
    # peak is above it.
    # The floor takes Kh at the load's position (switch_floor.h): no peak below its floor.
    assert 0.0 < analytic.switch_to_force_floor <= analytic.switch_to_force_excess_peak
    assert analytic.switch_to_force_excess_peak <= analytic.switch_to_force.force_deviation
    assert analytic.switch_to_force_excess == (analytic.switch_to_force_excess_peak
                                               - analytic.switch_to_force_floor)
    assert analytic.switch_to_force_excess <= (analytic.switch_to_force.force_deviation
                                               - analytic.switch_to_force_floor) + 1e-12
    assert analytic.switch_to_force.force_deviation > s.switching.F_tol
    assert analytic.switch_to_force_excess <= s.switching.F_tol
    assert analytic.within_tolerance(s.switching.F_tol) == (
        analytic.switch_back.force_deviation <= s.switching.F_tol
        and analytic.switch_to_force_excess <= s.switching.F_tol and analytic.residual_rests)
    assert analytic.within_tolerance(s.switching.F_tol)
    # The continuous-time force law and the program's sine from the switch on (the paper's
    # configuration of the force phase): its tracking of the sine adds a bump above the floor.
    paper_start = bumpless.default_scenario()
    paper_start.simulation.t_end = 9.5
    paper_start.controller.force.sampled_force_law = False
    paper_start.switching.force_start_periods = 0.0
    assert not paper_start.controller.force.sampled_force_law  # (set through the references)
    continuous = bumpless.compare(paper_start, threads=2)[4]
    assert continuous.name == "analytic"
    assert continuous.switch_to_force_excess > s.switching.F_tol
    assert not continuous.within_tolerance(s.switching.F_tol)
    assert one[0].switch_back.force_deviation > s.switching.F_tol  # naive: no dead zone
    tuned = bumpless.compare(s, tuned_widths=[1.0, 1.0])
    assert tuned[-1].name == "tuned"
    with pytest.raises(bumpless.FieldError) as info:
        bumpless.compare(s, threads=-1)
    assert info.value.field == "compare.threads"
    assert math.isfinite(analytic.cycle_time)


def test_check_model_margin_flags_a_model_outside_it():
    # What compare, simulate and tune check before their runs (model_margin.h).
    s = bumpless.default_scenario()
    exact = bumpless.check_model_margin(s)
    assert exact.exact and exact.inside and exact.message.startswith("model exact")
    assert [p.parameter for p in exact.parameters] == ["b", "k", "M"]
    assert all(p.margin is None for p in exact.parameters)
    # The plant's damping 4x the model's: b outside its margin, so no policy claims F_tol.
    s.model = bumpless.PlantParams(b=s.plant.b)
    s.plant = bumpless.PlantParams(b=4.0 * s.plant.b)
    c = bumpless.check_model_margin(s)
    b = c.parameters[0]
    assert not c.exact and not c.inside and not b.inside
    assert b.ratio == 4.0 and b.margin.upper < 4.0 < b.margin.upper * 10
    assert b.margin.upper_limit != bumpless.CycleLimit.none
    assert c.parameters[1].exact and c.parameters[1].margin is None
    assert "b / b_model = 4 OUTSIDE" in c.message
