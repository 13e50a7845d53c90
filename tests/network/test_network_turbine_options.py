"""A network turbine is the same device as the single turbine of its case: the outer loops,
the drive train and the RSC decoupling enter the network's frequency-domain model (the
general nodal path, not the one-turbine shortcut of ``assess_network``), and the scope note
of a network verdict says which of them the result has."""

import tomllib
from dataclasses import replace

import numpy as np
import pytest

from dfiglab.devices.device import device_parts
from dfiglab.devices.drive_train import DriveTrainDFIGDevice
from dfiglab.devices.outer_loops import OuterLoopDFIGDevice
from dfiglab.network.netfile import network_from_dict
from dfiglab.network.nodal import build_network_system
from dfiglab.network.stability import bus_view, network_gnc
from dfiglab.network.templates import case_network_text
from dfiglab.params import PAPER_CASE, ParameterError, with_overrides
from dfiglab.stability import assess
from dfiglab.stability.nyquist import generalized_nyquist
from dfiglab.verdicts.verdict import _subsynchronous_scope

OPTIONS = [
    ({"outer.enabled": True}, OuterLoopDFIGDevice, "outer P/Q loops included"),
    ({"outer.enabled": True, "outer.q_control": "voltage"}, OuterLoopDFIGDevice,
     "outer P/Q loops included"),
    ({"drive_train.enabled": True}, DriveTrainDFIGDevice, "two-mass drive train"),
    ({"drive_train.enabled": True, "outer.enabled": True}, DriveTrainDFIGDevice,
     "outer P/Q loops"),
    ({"current_control.decoupling": "feed_forward"}, DriveTrainDFIGDevice, "RSC decoupling feed-forward"),
]


def _net(case, sets):
    return network_from_dict(tomllib.loads(case_network_text(case, "paper", sets)))


@pytest.mark.parametrize("base", [{"pll.kp_pu": 2.57},                         # PLL mode unstable
                                  {"grid.series_compensation": 0.05, "grid.x_over_r": 10.0}])
@pytest.mark.parametrize("sets,kind,scope", OPTIONS)
def test_network_turbine_carries_the_case_options(base, sets, kind, scope):
    """The network's GNC at the turbine's bus gives the single-turbine GNC of the same case:
    the same closed-loop RHP count and the same crossings (to the load flow's round-off; the
    paper's SCR 2 sits on the nose of the P-V curve, so SCR 2.3 as the stability tests do)."""
    case = with_overrides(PAPER_CASE, {**base, **sets, "grid.scr": 2.3})
    nsys = build_network_system(_net(case, {k: v for k, v in {**base, **sets}.items()
                                             if not k.startswith("grid.")}))
    (tm,) = nsys.turbines
    assert any(isinstance(p, kind) for p in device_parts(tm.device))
    a = assess(case)
    assert network_gnc(nsys).closed_loop_rhp_poles == a.gnc.closed_loop_rhp_poles
    dev, grid = bus_view(nsys, "pcc")
    g = generalized_nyquist(dev, grid)
    np.testing.assert_allclose(g.oscillation_hz, a.gnc.oscillation_hz, rtol=1e-6)
    # and the device differs from the paper's (the test could fail): the admittances differ
    s = 2j * np.pi * np.array([2.0, 10.0, 30.0])
    plain = build_network_system(_net(with_overrides(PAPER_CASE, {**base, "grid.scr": 2.3}),
                                      {k: v for k, v in base.items()
                                       if not k.startswith("grid.")}))
    assert not np.allclose(tm.device.admittance_s(s),
                           plain.turbines[0].device.admittance_s(s), rtol=1e-3)
    assert scope in _subsynchronous_scope(tm.device)     # what a network verdict's note reads


def test_network_refuses_a_combination_the_models_lack_by_name():
    case = with_overrides(PAPER_CASE, {"outer.enabled": True, "gsc.enabled": True,
                                       "grid.scr": 2.3})
    with pytest.raises(ParameterError, match=r"outer\.enabled: true cannot be combined"):
        build_network_system(_net(case, {"outer.enabled": True, "gsc.enabled": True}))


@pytest.mark.parametrize("sets", [o[0] for o in OPTIONS])
def test_network_state_space_of_a_turbine_with_options_is_the_single_turbine_one(sets):
    """The network's descriptor model carries the options too: its eigenvalues are the
    single-turbine closed-loop model's (tolerance: the load flow's Newton round-off moves
    the operating point by ~1e-12, the outer loops' slow modes amplify it to ~1e-9)."""
    from dfiglab.modal.statespace import closed_loop_model
    from dfiglab.network.statespace import network_model, network_modes
    sets = {**sets, "pll.kp_pu": 2.57, "converter.delay_model": "pade"}
    case = with_overrides(PAPER_CASE, {**sets, "grid.scr": 2.3})
    net = _net(case, sets)
    # a network turbine's jump terms (the RSC decoupling's sample v_s(t_k^-), eq. (F2'), as
    # the sampled PLL's measurement) sit behind its own case's line (docs/turbine.md): the
    # single case's here, like for like
    net = replace(net, turbines=tuple(replace(t, case=with_overrides(t.case, {"grid.scr": 2.3}))
                                      for t in net.turbines))
    md = network_modes(network_model(build_network_system(net)))
    ref = np.linalg.eigvals(closed_loop_model(case).a)
    assert md.eigenvalues.size == ref.size
    for z in ref:
        assert np.min(np.abs(md.eigenvalues - z)) <= 1e-7 * max(1.0, abs(z))
