"""The GNC with open-loop poles near the imaginary axis (dfiglab.stability.nyquist, "Near-axis
poles"): a GSC's DC loop placed by a hair on either side of the axis, open loop and closed
loop, against the state-space eigenvalues (the same Pade delay in both models)."""

from __future__ import annotations

import numpy as np
import pytest

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.devices.system import build_system
from dfiglab.modal.statespace import closed_loop_model, device_model
from dfiglab.stability.nyquist import (
    LOCAL_GROWTH,
    MAX_POINTS_PER_POLE,
    generalized_nyquist,
    local_pole_grid_hz,
)

# the documented case of tests/modal/test_gsc_statespace.py, Pade order 4 in both models
BASE = {
    "gsc.enabled": True, "converter.delay_model": "pade", "converter.pade_order": 4,
    "pll.kp_pu": 1.0, "grid.scr": 4.85, "grid.x_over_r": 5.0, "operating.p_ref_pu": -0.255,
    "operating.q_ref_pu": 0.15, "model.include_stator_resistance": True,
    "gsc.l_f_pu": 0.432, "gsc.r_f_pu": 0.0135, "gsc.kp_i": 3.1, "gsc.ki_i": 0.0,
    "gsc.delay_samples": 0.0, "gsc.dc_time_constant_s": 0.02, "gsc.dc_kp": 0.02,
    "gsc.dc_ki": 60.0, "gsc.q_ref_pu": 0.155, "gsc.pll": "own", "gsc.pll_kp_pu": 1.1}


def _dc_mode(a: np.ndarray) -> complex:
    """The DC-loop eigenvalue (upper half plane, 5-150 rad/s, the one nearest the axis)."""
    lam = np.linalg.eigvals(a)
    lam = lam[(lam.imag > 5.0) & (lam.imag < 150.0)]
    return complex(lam[np.argmin(np.abs(lam.real))])


def _closed_loop(over: dict, dc_kp: float):
    sy = build_system(with_overrides(PAPER_CASE, {**BASE, **over, "gsc.dc_kp": dc_kp}))
    return sy, _dc_mode(closed_loop_model(sy.case).a)


def _placed_case(rng, p_ref_sign: float, cl_target: float):
    """A random DC loop whose closed-loop mode has Re s = ``cl_target`` [1/s] (K_p,dc by the
    secant method, bounded), or None when the draw leaves the range."""
    over = {"gsc.dc_ki": float(rng.uniform(30.0, 90.0)),
            "gsc.dc_time_constant_s": float(rng.uniform(0.015, 0.03)),
            "grid.scr": float(rng.uniform(3.5, 6.5)),
            "operating.p_ref_pu": p_ref_sign * float(rng.uniform(0.05, 0.5)),
            "gsc.pll_kp_pu": float(rng.uniform(0.8, 1.5)),
            "gsc.delay_samples": float(rng.choice([0.0, 0.5]))}
    k0, k1 = 0.01, 0.03
    m0, (sy, m1) = _closed_loop(over, k0)[1], _closed_loop(over, k1)
    for _ in range(8):
        if abs(m1.real - cl_target) < 1e-3 * abs(cl_target):
            return sy, m1
        k0, k1 = k1, k1 - (m1.real - cl_target) * (k1 - k0) / (m1.real - m0.real)
        if not 1e-4 < k1 < 1.0:
            return None
        m0, (sy, m1) = m1, _closed_loop(over, k1)
    return None


def _hard_cases(n_per_class: int, seed: int):
    """Seeded cases in four classes: the open loop right (P_ref < 0) or left (P_ref > 0) of
    the closed loop, the closed loop stable or unstable by 0.002-0.05 1/s."""
    rng = np.random.default_rng(seed)
    out = []
    for p_sign in (-1.0, 1.0):
        for cl_sign in (-1.0, 1.0):
            got, tries = 0, 0
            while got < n_per_class and tries < 4 * n_per_class:
                tries += 1
                placed = _placed_case(rng, p_sign, cl_sign * float(rng.uniform(0.002, 0.05)))
                if placed is not None:
                    out.append(placed)
                    got += 1
    return out


def test_local_grid_resolves_the_pole_and_meets_the_seed():
    """The local grid's step is |Re p| / (8 2 pi) at the pole and grows by LOCAL_GROWTH per
    point to half the seed's spacing; at most MAX_POINTS_PER_POLE points."""
    seed = np.linspace(0.0, 100.0, 26)                    # 4 Hz apart
    p = complex(0.06, 2 * np.pi * 55.9)
    f = local_pole_grid_hz(seed, (p,))
    steps = np.diff(f)
    i = int(np.argmin(np.abs(f - 55.9)))
    assert f[i] == pytest.approx(55.9, abs=1e-12)
    assert steps[i] == pytest.approx(0.06 / (2 * np.pi * 8), rel=1e-9)
    assert steps.max() < 2.0 and steps.max() > 2.0 / LOCAL_GROWTH ** 2
    assert np.allclose(steps[i + 1:i + 5] / steps[i:i + 4], LOCAL_GROWTH)
    tiny = local_pole_grid_hz(seed, (complex(1e-12, 2 * np.pi * 55.9),))
    assert tiny.size <= MAX_POINTS_PER_POLE + 1


def test_near_axis_poles_are_the_state_space_poles():
    """The turbine's near-axis poles (the GSC's: zeros of det A, Newton from the axis; the
    stator path's stator-flux mode with R_s: zeros of 1 / det Y, Newton from seeds) vs the
    device's state-space eigenvalues with |Re| <= 10 1/s (an independent model of the same
    turbine): the same four, in the alpha-beta frame (s_dq + j w_1), within 1e-6 relative."""
    sy = build_system(with_overrides(PAPER_CASE, BASE))
    ol = np.linalg.eigvals(device_model(sy.case).a)
    w1 = 2j * np.pi * sy.device.f1_hz
    near = ol[np.abs(ol.real) <= 10.0] + w1
    assert near.size == 4 and np.abs(near.real).min() > 0.01
    got = np.array(sy.device.near_axis_poles_ab(10.0))
    assert got.size == 4
    for q in near:
        assert np.abs(got - q).min() < 1e-6 * abs(q)
    # the GSC's two are the DC loop's (dq +-37.2j), the stator path's the stator flux's
    gsc = np.array(sy.device.parts[1].near_axis_poles_ab(10.0)) - w1
    assert np.allclose(np.sort(np.abs(gsc.imag)), 37.19, atol=0.01)


@pytest.mark.parametrize("seed", [11, 12])
def test_hard_cases_gnc_count_is_the_eigenvalue_count(seed):
    """12 seeded cases per seed (24 in all), open-loop DC-loop poles 0.01-0.5 1/s from the
    axis on either side, closed loop stable or unstable by 0.002-0.05 1/s: the GNC's
    closed-loop RHP count equals the state space's, and for the unstable ones (P = 0 or 2)
    the oscillation it reports is the eigenvalue's pair (alpha-beta f_1 +- Im s / 2 pi)
    within 1e-5 Hz, its growth within 1e-5 1/s (the zero of det(I + L) next to the pole,
    located on the model: the same system as the state space, Pade order 4 in both)."""
    cases = _hard_cases(3, seed)
    assert len(cases) >= 10
    classes = set()
    for sy, mode in cases:
        ol = np.linalg.eigvals(device_model(sy.case).a)
        ol_mode = ol[np.argmin(np.abs(ol - mode))]
        lam = np.linalg.eigvals(closed_loop_model(sy.case).a)
        n_ss = int((lam.real > 0).sum())
        g = generalized_nyquist(sy.device, sy.grid)
        classes.add((ol_mode.real > 0, mode.real > 0))
        assert g.open_loop_rhp_poles == int((ol.real > 0).sum())
        assert g.closed_loop_rhp_poles == n_ss, (sy.case.gsc, mode, ol_mode, g.encirclements)
        assert len(g.near_axis_poles_ab) >= 2
        f_ab = sy.device.f1_hz + np.array([-1, 1]) * mode.imag / (2 * np.pi)
        if n_ss:
            assert np.allclose(g.oscillation_hz, f_ab, rtol=0, atol=1e-5), (g.oscillation_hz, f_ab)
            assert np.allclose(g.growth_per_s, mode.real, rtol=0, atol=1e-5)
        else:
            assert g.oscillation_hz == ()
    # the dangerous pairs are there: RHP pole + stable mode, LHP pole + unstable mode
    assert {(True, False), (False, True)} <= classes


def test_the_bound_on_poles_per_call_is_reported():
    """A rational device with 40 poles 0.1-0.12 1/s from the axis (20 pairs, 10 Hz apart)
    and a real pole at -50 1/s that makes Y ~ 1/s at high frequency: the GNC lays grids
    around MAX_NEAR_AXIS_POLES of them (the closest first) and counts the rest in
    ``near_axis_poles_left_out``; its count is the argument principle's on the dq axis
    (:func:`dfiglab.stability.poles.rhp_zero_count`, an independent contour)."""
    from dfiglab.devices.fitting import FittedDevice
    from dfiglab.grids.grid import thevenin_grid
    from dfiglab.stability.nyquist import MAX_NEAR_AXIS_POLES
    from dfiglab.stability.poles import rhp_zero_count
    near = [complex(-0.1 - 1e-3 * k, 2 * np.pi * 10.0 * k) for k in range(1, 21)]
    poles = np.array([*near, complex(-50.0, 0.0)])
    residues = np.concatenate([np.full((20, 2, 2), 1e-3, complex), [5.0 * np.eye(2)]])
    fit = FittedDevice(poles, residues, np.zeros((2, 2)), 50.0, 0.0, (1.0, 200.0))
    grid = thevenin_grid(PAPER_CASE)
    g = generalized_nyquist(fit, grid)
    assert len(g.near_axis_poles_ab) == MAX_NEAR_AXIS_POLES
    assert g.near_axis_poles_left_out == 40 - MAX_NEAR_AXIS_POLES
    assert max(abs(p.real) for p in g.near_axis_poles_ab) <= 0.1 + 1e-3 * 16 + 1e-12
    assert g.closed_loop_rhp_poles == rhp_zero_count(fit, grid)


def test_modes_far_from_near_axis_poles_keep_the_crossings_estimates(monkeypatch):
    """The paper case with R_s at K_pPLL 2.57: its near-axis pole is the stator flux's (alpha-
    beta 0.22 / 99.78 Hz), its two unstable modes lie tens of Hz away and each makes its
    clockwise crossing, so the zeros are not located on the model (that search costs ~20 ms
    a call): the verdict and the modes are the crossings', within 0.1 Hz of the
    eigenvalues."""
    import dfiglab.stability.nyquist as nyq

    sy = build_system(with_overrides(PAPER_CASE, {"pll.kp_pu": 2.57,
                                                  "model.include_stator_resistance": True}))

    def refuse(*args):
        raise AssertionError("the near-axis zeros were located")

    monkeypatch.setattr(nyq, "_near_axis_modes", refuse)
    g = generalized_nyquist(sy.device, sy.grid)
    assert not g.stable and g.closed_loop_rhp_poles == 2 and len(g.oscillation_hz) == 2
    assert len(g.near_axis_poles_ab) == 2
    assert all(abs(f - p.imag / (2 * np.pi)) > nyq.BESIDE_POLE_HZ
               for f in g.oscillation_hz for p in g.near_axis_poles_ab)
    lam = np.linalg.eigvals(closed_loop_model(sy.case).a)
    rhp = lam[lam.real > 0]
    f_ab = np.sort(sy.device.f1_hz + rhp.imag / (2 * np.pi))
    assert np.allclose(np.sort(g.oscillation_hz), f_ab, atol=0.1)   # the crossings' 0.1 Hz
