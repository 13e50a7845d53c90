"""The network GNC with a turbine's open-loop poles near the axis (the local grids of
dfiglab.stability.nyquist, "Near-axis poles", laid by dfiglab.network.stability.network_gnc):
GSC DC loops by a hair on either side of the axis, as one-turbine networks, against the
network state space of the same network."""

from __future__ import annotations

import tomllib

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.network.netfile import network_from_dict
from dfiglab.network.nodal import build_network_system
from dfiglab.network.stability import network_gnc
from dfiglab.network.statespace import network_model, network_modes
from dfiglab.network.templates import case_network_text
from tests.stability.test_gnc_near_axis import BASE, _hard_cases

_KEYS = ("gsc.dc_kp", "gsc.dc_ki", "gsc.dc_time_constant_s", "operating.p_ref_pu",
         "gsc.pll_kp_pu", "gsc.delay_samples")


def _counts(sets: dict) -> tuple[int, int, int]:
    """(network GNC count, its open-loop count, state-space RHP eigenvalues) of the
    one-turbine network of the case ``BASE + sets`` (the grid's SCR and X/R from the case)."""
    case = with_overrides(PAPER_CASE, {**BASE, **sets})
    turbine_sets = {k: v for k, v in {**BASE, **sets}.items()
                    if not k.startswith("grid.") and k != "converter.pade_order"}
    net = network_from_dict(tomllib.loads(case_network_text(case, "paper", turbine_sets)))
    nsys = build_network_system(net)
    g = network_gnc(nsys)
    lam = network_modes(network_model(nsys)).eigenvalues
    return g.closed_loop_rhp_poles, g.open_loop_rhp_poles, int((lam.real > 0).sum())


def test_documented_pair_as_a_network():
    """The near-axis pair of tests/modal/test_gsc_statespace.py in a network: P = 2, Z = 0,
    as the network's eigenvalues (the seed grid alone counts Z = 2)."""
    z, p, n_ss = _counts({})
    assert (z, p, n_ss) == (0, 2, 0)


def test_seeded_near_axis_networks():
    """Four seeded DC loops, one per class (open loop right/left of the axis, closed loop
    stable/unstable by 0.002-0.05 1/s): the network GNC count is the state-space count."""
    for sy, _ in _hard_cases(1, 21):
        c = sy.case
        sets = {k: float(getattr(getattr(c, k.split(".")[0]), k.split(".")[1])) for k in _KEYS}
        sets["grid.scr"] = c.grid.scr
        z, _, n_ss = _counts(sets)
        assert z == n_ss, sets
