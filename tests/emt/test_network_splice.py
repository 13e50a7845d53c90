"""The network EMT kernel built with its templates and steps pasted in at the source level
(``emt.jit.splice_calls``, as :func:`dfiglab.emt.network.control.network_kernels_for`
builds it) gives the waveforms of the same kernel built with numba's IR inlining
(``emt.jit.inline_calls``, the way it was built before) bit for bit: the same
floating-point operations in the same order, only the calls are gone."""

import tomllib

import numpy as np
import pytest

from dfiglab.emt.jit import inline_calls
from dfiglab.emt.network import control as C
from dfiglab.emt.network.assembly import assemble
from dfiglab.emt.network.simulate import Channels, simulate_network
from dfiglab.network.events import resolve_events
from dfiglab.network.netfile import network_from_dict
from dfiglab.network.nodal import build_network_system
from dfiglab.network.templates import case_network_text, farm_template
from dfiglab.params import PAPER_CASE, with_overrides

RS = {"model.include_stator_resistance": True}


def _one_turbine():
    case = with_overrides(PAPER_CASE, {"grid.scr": 2.5, "reshaping.mode": "gz1"})
    net = network_from_dict(tomllib.loads(case_network_text(case, "paper",
                                                            {"reshaping.mode": "gz1"})))
    return build_network_system(net, RS)


def _mixed_farm():
    """One string of three turbines, three PLL types: T1_1 the GSC with its own PLL
    (symmetrical PLL), T1_2 the outer loops (voltage control) and the drive train (speed
    PI, sampled PLL), T1_3 the drive train (MPPT) and the decoupling feed-forward
    (continuous PLL)."""
    data = tomllib.loads(farm_template(1, 3, 0.3))
    sets = [{"gsc.enabled": True, "gsc.pll": "own", "pll.discretization": "symmetrical"},
            {"outer.enabled": True, "outer.q_control": "voltage", "drive_train.enabled": True,
             "drive_train.torque_control": "speed_pi", "pll.discretization": "sampled"},
            {"drive_train.enabled": True, "current_control.decoupling": "feed_forward"}]
    for tb, s, f in zip(data["turbine"], sets, (47.0, 50.0, 53.0), strict=True):
        tb["set"] = {**tb.get("set", {}), **s, "machine.rotor_frequency_hz": f}
    return build_network_system(network_from_dict(data), RS)


def _run(nsys):
    acts = resolve_events(["t=0.01 source.grid.phase=1"], nsys)
    names = tuple(tm.turbine.name for tm in nsys.turbines)
    r = simulate_network(nsys, 0.05, actions=acts, channels=Channels(names, None, None))
    assert not r.diverged
    return [r.turbines[n].values for n in names] + [r.buses.values, r.branches.values,
                                                    r.totals.values]


@pytest.mark.parametrize("build, n_pll", [
    (_one_turbine, 1),
    pytest.param(_mixed_farm, 3, marks=pytest.mark.slow),   # two more cold compiles
])
def test_spliced_network_kernel_is_the_ir_inlined_kernel_bit_for_bit(monkeypatch, build,
                                                                      n_pll):
    """A 1 deg grid phase step: every recorded column of every turbine, bus and branch
    equal exactly."""
    nsys = build()
    assert len(set(assemble(nsys).steps)) == n_pll
    spliced = _run(nsys)
    monkeypatch.setattr(C, "_KERNELS", {})
    monkeypatch.setattr(C, "splice_calls", inline_calls)
    inlined = _run(nsys)
    for a, b in zip(spliced, inlined, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.ptp(spliced[0][:, 1:], axis=0).max() > 1e-3     # the step moved the run
