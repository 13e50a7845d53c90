"""The PCC-voltage sample of the RSC decoupling's F_v path (eq. (F2'), docs/turbine.md).

The controller's F_v reads v_s(t_k^-), the left limit of a PCC voltage that steps with every
hold update of the converter voltage: v_s(t_k^-) = v_s + F u with the sampled PLL's
measurement feedthrough F = D (e^{-(n_delay + 1/2) s T_s} - G_d)
(:func:`dfiglab.devices.decoupling.sample_feedthrough`). Checked against independent methods,
not against the code's own output:
* D against the instantaneous rotor-voltage-to-PCC-voltage feedthrough of the state-space
  plant (:func:`dfiglab.modal.statespace.plant_block`, an independent assembly of eqs. (1)-(2)
  behind the grid);
* the term vanishes at s = 0 (the steady state and Y(0) are unchanged, to the bit), and the
  Pade form of the state space tends to the exact one as the order grows;
* the closed form against a direct solve of the whole circuit per frequency with the jump
  written into the controller row (hypothesis: slip, current PI, grid, frequency, delay);
* the device built with a grid inductance other than the case's: state space vs admittance;
* the GNC's and the open-loop counts against the eigenvalues of the state space on seeded
  random decoupling cases, strongly unstable ones included.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.devices.decoupling import sample_feedthrough
from dfiglab.devices.dfig import delay
from dfiglab.devices.drive_train import DriveTrainDFIGDevice
from dfiglab.devices.operating import NoOperatingPointError
from dfiglab.devices.pll import pcc_jump_gain
from dfiglab.devices.system import build_system
from dfiglab.grids.elements import SeriesBranch
from dfiglab.modal.statespace import closed_loop_model, device_model, plant_block
from dfiglab.params import ParameterError
from dfiglab.stability.nyquist import generalized_nyquist
from tests.test_turbine_drive_train import _direct_admittance

FF = {"current_control.decoupling": "feed_forward", "grid.x_over_r": 10.0}


def test_jump_gain_is_the_plants_instantaneous_rotor_to_pcc_voltage_feedthrough():
    """D = l_g l_m / ((l_s + l_g) l_r - l_m^2) equals the D-matrix entry v_r -> v_s of the
    state-space plant behind a series R-L line (the step of v_s per step of v_r), 1e-12,
    for seeded random machines and lines."""
    rng = np.random.default_rng(3)
    for _ in range(6):
        c = with_overrides(PAPER_CASE, {"machine.l_m_pu": float(rng.uniform(2.0, 5.0)),
                                        "machine.l_ls_pu": float(rng.uniform(0.05, 0.2)),
                                        "machine.l_lr_pu": float(rng.uniform(0.05, 0.2))})
        l_g = float(rng.uniform(1e-4, 3e-3))
        branch = SeriesBranch(r_pu=float(rng.uniform(0.0, 0.05)), l_pu_s=l_g,
                              c_inv_pu_per_s=0.0, source_voltage_pu=1.0)
        blk = plant_block(c, True, grid=branch)
        vs = [blk.outputs.index(n) for n in ("v_s_d", "v_s_q")]
        vr = [blk.inputs.index(n) for n in ("v_r_d", "v_r_q")]
        np.testing.assert_allclose(blk.d[np.ix_(vs, vr)], pcc_jump_gain(c, l_g) * np.eye(2),
                                   rtol=1e-12, atol=1e-15)


def test_the_sample_term_vanishes_at_dc_and_the_steady_state_is_unchanged():
    """F(0) = 0 exactly, so Y(0) with the sample equals Y(0) without it (l_g = 0: D = 0) to
    the bit, with the drive train and the outer loops too; at dq 46 Hz (the sub-synchronous
    mode of a series-compensated line) it moves Y by > 5e-4 of its largest element (the
    comparison can fail; it grows with f: about s T_s / 2 D f_v)."""
    for extra in ({}, {"drive_train.enabled": True, "outer.enabled": True}):
        sy = build_system(with_overrides(PAPER_CASE, {**FF, **extra}))
        c, op = sy.case, sy.operating_point
        s0 = np.array([0j])
        assert sample_feedthrough(c, s0, delay(c, s0), 1e-3)[0] == 0.0
        with_sample = DriveTrainDFIGDevice(c, op, sy.device.grid_inductance_pu_s)
        without = DriveTrainDFIGDevice(c, op, 0.0)
        assert np.array_equal(with_sample.admittance_s(s0), without.admittance_s(s0))
        s46 = np.array([2j * np.pi * 46.0])
        moved = np.abs(with_sample.admittance_s(s46) - without.admittance_s(s46)).max()
        assert moved > 5e-4 * np.abs(without.admittance_s(s46)).max()


def test_pade_form_tends_to_the_exact_sample():
    """F with the Pade delay (G_d and the half sample), D G_d (P_{T_s/2} - 1), against the
    exact D (e^{-(n + 1/2) s T_s} - e^{-n s T_s}): the error falls with the order, below
    1e-8 of max |F| at order 6 up to 2 kHz (measured 3e-2, 1e-5, 6e-10 at orders 2, 4, 6)."""
    s = 2j * np.pi * np.array([-2000.0, -300.0, -20.0, 5.0, 80.0, 2000.0])
    exact = with_overrides(PAPER_CASE, FF)
    f_exact = sample_feedthrough(exact, s, delay(exact, s), 1e-3)
    errs = []
    for order in (2, 4, 6):
        pade = with_overrides(exact, {"converter.delay_model": "pade",
                                      "converter.pade_order": order})
        errs.append(np.abs(sample_feedthrough(pade, s, delay(pade, s), 1e-3) - f_exact).max())
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-8 * np.abs(f_exact).max(), errs


def test_device_with_another_grid_inductance_state_space_equals_admittance():
    """A turbine device built with a grid inductance other than its case's (a network's
    element): the state space (its sample block behind that l_g) against the admittance of
    eq. (F2'), 1e-9."""
    sy = build_system(with_overrides(PAPER_CASE, {**FF, "converter.delay_model": "pade"}))
    dev = DriveTrainDFIGDevice(sy.case, sy.operating_point, 3.0 * sy.device.grid_inductance_pu_s)
    s = 2j * np.pi * np.array([-700.0, -49.0, -7.0, 0.3, 2.8, 51.0, 1500.0]) + 0.7
    y = dev.admittance_s(s)
    lm = device_model(sy.case, sy.operating_point, device=dev).select(("i_s_d", "i_s_q"),
                                                                     ("v_s_d", "v_s_q"))
    np.testing.assert_allclose(lm.transfer_s(s), y, rtol=1e-9, atol=1e-12 * np.abs(y).max())
    assert np.abs(y - sy.device.admittance_s(s)).max() > 1e-4 * np.abs(y).max()


def _random_decoupling_cases(n: int, seed: int):
    """Seeded random cases with the feed-forward (Pade delay): slip either side, slow to fast
    current PI, PLL gain, SCR, X/R, series compensation up to 0.6, reshaping, outer loops."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        kp = float(rng.uniform(3.0, 30.0))
        ov = {**FF, "converter.delay_model": "pade",
              "machine.rotor_frequency_hz": 50.0 - float(rng.uniform(4.0, 15.0))
              * float(rng.choice([-1.0, 1.0])),
              "current_control.kp_printed": kp,
              "current_control.ki_printed": kp * float(rng.uniform(30.0, 150.0)),
              "pll.kp_pu": float(rng.uniform(0.5, 5.0)),
              "grid.scr": float(rng.uniform(1.8, 5.0)),
              "grid.x_over_r": float(rng.uniform(3.0, 30.0)),
              "grid.series_compensation": float(rng.choice([0.0, rng.uniform(0.01, 0.6)])),
              "reshaping.mode": str(rng.choice(["none", "gz1"])),
              "outer.enabled": bool(rng.random() < 0.3)}
        try:
            out.append(build_system(with_overrides(PAPER_CASE, ov)))
        except Exception:            # no operating point at this draw: draw again
            continue
    return out


def test_gnc_and_open_loop_counts_equal_the_eigenvalue_counts_on_random_cases():
    """On seeded random decoupling cases (stable and strongly unstable): the GNC's closed-
    loop RHP count equals the number of RHP eigenvalues of the state space, and the device's
    open-loop count that of the device model; the draw holds unstable cases (Re s > 10 1/s)."""
    worst = []
    for sy in _random_decoupling_cases(8, seed=5):
        ev = np.linalg.eigvals(closed_loop_model(sy.case, sy.operating_point, sy.grid).a)
        ev_dev = np.linalg.eigvals(device_model(sy.case, sy.operating_point).a)
        assert sy.device.open_loop_rhp_poles() == np.sum(ev_dev.real > 1e-6)
        gnc = generalized_nyquist(sy.device, sy.grid)
        assert gnc.closed_loop_rhp_poles == np.sum(ev.real > 1e-6), (sy.case, ev.real.max())
        worst.append(ev.real.max())
    assert max(worst) > 10.0 and min(worst) < 0.0, worst


@pytest.mark.parametrize("pll", ["continuous", "symmetrical"])
def test_the_sample_applies_with_either_pll_type_that_the_decoupling_has(pll):
    """The kernel's F_v reads v_s(t_k^-) whatever the PLL: the admittance of eq. (F2')
    differs from the one with the sample removed (l_g = 0) for both PLL types the feed-forward
    is modelled with."""
    sy = build_system(with_overrides(PAPER_CASE, {**FF, "pll.discretization": pll}))
    s = 2j * np.pi * np.array([-46.0, 300.0])
    y = sy.device.admittance_s(s)
    y0 = DriveTrainDFIGDevice(sy.case, sy.operating_point, 0.0).admittance_s(s)
    assert np.abs(y - y0).max() > 5e-4 * np.abs(y).max()


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(f_r=st.floats(35.0, 65.0), kp=st.floats(2.0, 40.0), scr=st.floats(1.5, 20.0),
       x_over_r=st.floats(2.0, 50.0), delay_samples=st.sampled_from([0.5, 1.5, 2.5]),
       f_hz=st.floats(-3000.0, 3000.0), sigma=st.floats(-5.0, 5.0),
       pade=st.booleans())
def test_eq_f2_prime_equals_the_direct_circuit_solve(f_r, kp, scr, x_over_r, delay_samples,
                                                     f_hz, sigma, pade):
    """Y of eq. (F2') against the direct solve of the small-signal circuit at one s (the
    feed-forward and the sample's jump written into the controller row,
    tests/test_turbine_drive_train.py), anywhere near the axis, exact or Pade delay: 1e-9."""
    ov = {**FF, "machine.rotor_frequency_hz": f_r, "current_control.kp_printed": kp,
          "current_control.ki_printed": 100.0 * kp, "grid.scr": scr, "grid.x_over_r": x_over_r,
          "converter.delay_samples": delay_samples,
          "converter.delay_model": "pade" if pade else "exact"}
    try:
        sy = build_system(with_overrides(PAPER_CASE, ov))
    except (ParameterError, NoOperatingPointError):
        assume(False)                 # no operating point at this draw
    s = np.array([2j * np.pi * f_hz + sigma])
    assume(abs(s[0]) > 1e-6)          # the direct solve writes the PI as K_p + K_i / s
    y = sy.device.admittance_s(s)
    y_direct = _direct_admittance(sy.case, sy.operating_point, s)
    np.testing.assert_allclose(y, y_direct, rtol=1e-9, atol=1e-9 * np.abs(y_direct).max())
