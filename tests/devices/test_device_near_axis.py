"""The devices' open-loop poles near the axis (``near_axis_poles_ab``, what the GNC lays its
local grids around): the stator path's stator-flux mode with R_s against the device's
state-space eigenvalues on seeded random cases; aggregates and tabulated data."""

from __future__ import annotations

import numpy as np

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.core.response import FrequencyResponse
from dfiglab.devices.device import ResponseDevice, ScaledDevice, admittance
from dfiglab.devices.fitting import FittedDevice
from dfiglab.devices.system import build_system
from dfiglab.grids.pcc import near_axis_poles_ab
from dfiglab.modal.statespace import device_model


def test_stator_flux_pole_is_the_state_space_eigenvalue_on_random_cases():
    """12 seeded cases (R_s 0.001-0.03 p.u., L_m 2-4 p.u., P_ref -1..1, SCR 2.5-6, K_p,PLL
    0.5-5, each reshaping mode): the two poles given (alpha-beta, near 0 and 2 f_1) are the
    device state space's eigenvalues near dq -+j w_1 within 1e-8 relative (the same model;
    Newton stops at 1e-11)."""
    rng = np.random.default_rng(5)
    for _ in range(12):
        over = {"model.include_stator_resistance": True,
                "machine.r_s_pu": float(rng.uniform(0.001, 0.03)),
                "machine.l_m_pu": float(rng.uniform(2.0, 4.0)),
                "operating.p_ref_pu": float(rng.uniform(-1.0, 1.0)),
                "grid.scr": float(rng.uniform(2.5, 6.0)),
                "pll.kp_pu": float(rng.uniform(0.5, 5.0)),
                "reshaping.mode": str(rng.choice(["none", "gz1", "gz2", "ideal"]))}
        sy = build_system(with_overrides(PAPER_CASE, over))
        ol = np.linalg.eigvals(device_model(sy.case).a)
        w1 = 2 * np.pi * sy.device.f1_hz
        ref = ol[(np.abs(ol.real) < 10.0) & (np.abs(np.abs(ol.imag) - w1) < 30.0)] + 1j * w1
        got = np.array(sy.device.near_axis_poles_ab(10.0))
        assert ref.size == 2 and got.size == 2, over
        for q in ref:
            assert np.abs(got - q).min() < 1e-8 * abs(q), (over, q, got)


def test_without_stator_resistance_the_mode_is_an_axis_pole():
    """R_s neglected: the mode is on the axis, declared for the indentation, not given."""
    sy = build_system(PAPER_CASE)
    assert sy.device.near_axis_poles_ab(10.0) == ()
    assert sy.device.axis_poles_ab_hz() == (0.0, 100.0)


def test_aggregates_and_data():
    """A scaled device has its unit's poles; the bound is applied; tabulated data and a side
    without the method give none."""
    sy = build_system(with_overrides(PAPER_CASE, {"model.include_stator_resistance": True}))
    unit = sy.device.near_axis_poles_ab(10.0)
    assert ScaledDevice(sy.device, 12.0).near_axis_poles_ab(10.0) == unit
    assert sy.device.near_axis_poles_ab(0.1) == ()                  # |Re p| = 0.41 1/s
    y = admittance(sy.device, np.linspace(1.0, 500.0, 50))
    tab = ResponseDevice(FrequencyResponse(y.f_hz, y.values, "alphabeta", "admittance"))
    assert near_axis_poles_ab(tab, 10.0) == () and near_axis_poles_ab(sy.grid, 10.0) == ()


def test_a_rational_fit_gives_its_own_poles():
    """A fitted device (form y) gives its poles within the bound, both of each pair, shifted
    to alpha-beta; the scattering form (poles of Y not located) gives none."""
    poles = np.array([complex(-0.05, 200.0), complex(-30.0, 50.0), complex(-0.2, 0.0)])
    fit = FittedDevice(poles, np.ones((3, 2, 2), complex), np.eye(2), 50.0, 0.0, (1.0, 100.0))
    w1 = 2j * np.pi * 50.0
    got = sorted(fit.near_axis_poles_ab(10.0), key=lambda q: q.imag)
    want = sorted([complex(-0.05, 200.0) + w1, complex(-0.05, -200.0) + w1, -0.2 + w1],
                  key=lambda q: q.imag)
    assert np.allclose(got, want, rtol=0, atol=1e-12)
    s_form = FittedDevice(poles, np.ones((3, 2, 2), complex), np.eye(2), 50.0, 0.0,
                          (1.0, 100.0), form="s")
    assert s_form.near_axis_poles_ab(10.0) is None and near_axis_poles_ab(s_form, 10.0) == ()
