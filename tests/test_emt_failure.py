"""Divergence handling and the optional converter limits (item 7 of issue 4)."""

import math

import numpy as np
import pytest

from dfiglab import PAPER_CASE
from dfiglab.emt import SimEvent, SimOptions, SimulationDivergedError, simulate_case
from dfiglab.params import ParameterError

UNSTABLE = [SimEvent(0.0, set=(("pll.kp_pu", 4.0),), grid_phase_step_deg=0.5)]


def test_divergence_stops_with_time_and_state_and_keeps_the_partial_result():
    with pytest.raises(SimulationDivergedError) as info:
        simulate_case(PAPER_CASE, 3.0, events=UNSTABLE, options=SimOptions(state_bound_pu=3.0))
    msg = str(info.value)
    assert "diverged at t = " in msg
    assert any(q in msg for q in ("|i_s|", "|i_r|", "|v_s|", "|P + jQ|", "|f_PLL - f_1|"))
    res = info.value.result
    assert res.diverged and 0 < res.simulated_s < 3.0
    assert res.timeseries.t_s.size == res.steps            # decimation 1: one row a sample
    assert np.all(np.isfinite(res.timeseries.values))


def test_divergence_can_be_returned_instead_of_raised():
    res = simulate_case(PAPER_CASE, 3.0, events=UNSTABLE, options=SimOptions(state_bound_pu=3.0),
                        raise_on_divergence=False)
    assert res.diverged and res.summary()["diverged"] is True


def test_voltage_limit_bounds_the_converter_voltage():
    """With the optional limit the unstable case stays bounded; |v_r| never exceeds it."""
    lim = 0.12
    res = simulate_case(PAPER_CASE, 1.5, events=UNSTABLE,
                        options=SimOptions(voltage_limit_pu=lim, state_bound_pu=1e3),
                        raise_on_divergence=False)
    ts = res.timeseries
    v_r = np.hypot(ts.column("v_rd"), ts.column("v_rq"))
    assert v_r.max() <= lim * (1 + 1e-12)
    assert v_r.max() == pytest.approx(lim)                 # and it was reached


def test_current_trip():
    with pytest.raises(SimulationDivergedError, match="over-current trip"):
        simulate_case(PAPER_CASE, 3.0, events=UNSTABLE,
                      options=SimOptions(current_trip_pu=2.0, voltage_bound_pu=1e6,
                                         power_bound_pu=1e6, pll_frequency_bound_hz=1e6))


def test_limits_are_off_by_default():
    # behaviour, not the field values: with default options the unstable run is neither
    # clipped (|v_r| passes the level the limit test above clips at) nor tripped (it runs
    # until the state bound stops it, with the divergence message, not a trip)
    opt = SimOptions(state_bound_pu=1e3)
    res = simulate_case(PAPER_CASE, 1.5, events=UNSTABLE, options=opt, raise_on_divergence=False)
    ts = res.timeseries
    v_r = np.hypot(ts.column("v_rd"), ts.column("v_rq"))
    assert v_r.max() > 10 * 0.12
    assert "trip" not in res.message
    assert math.isinf(opt.voltage_limit_pu) and math.isinf(opt.current_trip_pu)


@pytest.mark.parametrize("kwargs, field", [({"pll": "analog"}, "simulation.pll"),
                                           ({"substeps": 0}, "simulation.substeps"),
                                           ({"voltage_limit_pu": -1.0}, "voltage_limit_pu")])
def test_bad_options_name_the_field(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        SimOptions(**kwargs)


def test_event_without_operating_point_is_a_clear_error():
    with pytest.raises(ParameterError, match=r"t = 0.01 s.*SCR"):
        simulate_case(PAPER_CASE, 0.02, events=[SimEvent(0.01, set=(("grid.scr", 1.5),))])
