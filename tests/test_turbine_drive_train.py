"""The two-mass drive train and the rotor speed as a state (``[drive_train]``, docs/turbine.md).

Checked against independent methods, not against the code's own output:
* the closed form of eq. (D6) against a direct solve of the whole small-signal circuit per
  frequency (machine impedance of eqs. (1)-(2) with the slip term of the speed, current PI
  of eq. (5), outer loops of eq. (T1), two-mass shaft and torque control as written in
  docs/turbine.md; the torque and slip linearisations by finite differences of the
  nonlinear expressions);
* the state-space block assembly (dfiglab.modal.statespace) against the admittance (Pade delay);
* closed-loop eigenvalues against zeros of det(I + Y Z_g), and the GNC counts against the
  number of RHP eigenvalues, on seeded random cases incl. strongly unstable ones;
* the torsional mode against the two-mass formula on a stiff grid.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.core.pade import pade_delay
from dfiglab.devices.device import DFIGDevice
from dfiglab.devices.dfig import delay, pll_matrices
from dfiglab.devices.drive_train import DriveTrainDFIGDevice, drive_train_admittance_s
from dfiglab.devices.operating import case_grid_equivalent
from dfiglab.devices.outer_loops import OuterLoopDFIGDevice, measurement_matrices
from dfiglab.devices.reshaping import compensation_dq
from dfiglab.devices.system import build_system, require
from dfiglab.grids.elements import UnsupportedElementError
from dfiglab.modal.statespace import closed_loop_model, device_model
from dfiglab.params import ParameterError
from dfiglab.stability.nyquist import generalized_nyquist

BASE = {"drive_train.enabled": True, "grid.x_over_r": 10.0, "converter.delay_model": "pade"}
CONTROLS = ("mppt", "speed_pi", "fixed")


def _random_cases(n: int, seed: int, compensation: float = 0.5, decoupling_only: bool = False):
    """Seeded random cases with an operating point: shaft data, torque control, outer
    loops on/off (Q or voltage control), SCR, X/R, speed, power, PLL gain, series compensation (0 or
    up to ``compensation``), reshaping."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        ov = {**BASE,
              "drive_train.h_turbine_s": float(rng.uniform(2.0, 6.0)),
              "drive_train.h_generator_s": float(rng.uniform(0.3, 1.2)),
              "drive_train.k_shaft_pu": float(rng.uniform(0.3, 3.0)),
              "drive_train.d_shaft_pu": float(rng.uniform(0.0, 3.0)),
              "drive_train.d_turbine_pu": float(rng.uniform(0.05, 1.0)),
              "drive_train.d_generator_pu": float(rng.uniform(0.0, 0.05)),
              "drive_train.torque_control": CONTROLS[len(out) % 3],    # every pair in 6
              "drive_train.speed_kp": float(rng.uniform(0.5, 10.0)),
              "drive_train.speed_ki": float(rng.choice([0.0, rng.uniform(0.1, 5.0)])),
              "outer.enabled": bool(len(out) % 2),
              "outer.q_control": str(rng.choice(["reactive_power", "voltage"])),
              "machine.rotor_frequency_hz": float(rng.uniform(38.0, 62.0)),
              "grid.scr": float(rng.uniform(2.2, 5)), "grid.x_over_r": float(rng.uniform(3, 30)),
              "operating.p_ref_pu": float(rng.uniform(-1, -0.3)),
              "pll.kp_pu": float(rng.uniform(0.5, 3.0)),
              "grid.series_compensation": float(rng.choice([0.0, rng.uniform(0.005,
                                                                             compensation)])),
              "reshaping.mode": str(rng.choice(["none", "gz1"])),
              "current_control.decoupling": str(rng.choice(["none", "feed_forward"]))}
        if decoupling_only:        # the feed-forward without the drive train
            ov.update({"drive_train.enabled": False, "current_control.decoupling": "feed_forward"})
        try:
            out.append(build_system(with_overrides(PAPER_CASE, ov)))
        except Exception:           # no operating point at this draw: draw again
            continue
    return out


def _linearised_torque_and_slip(case, op):
    """Independent linearisation by central differences of the nonlinear expressions:
    T_e(i_s, i_r) = w_b Im(conj(psi_s) i_s) with psi_s = l_s i_s + l_m i_r, and the rotor
    EMF term j (w_1 - w_b w) psi_r with respect to w (psi_r = l_m i_s + l_r i_r)."""
    m, wb = case.machine, case.bases.omega_rad_s
    l_s, l_r, l_m = m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb
    x0 = np.array([op.i_sd0, op.i_sq0, op.i_rd0, op.i_rq0])

    def torque(x):
        i_s, i_r = complex(x[0], x[1]), complex(x[2], x[3])
        return wb * (np.conj(l_s * i_s + l_m * i_r) * i_s).imag

    h = 1e-6
    t = np.array([(torque(x0 + h * e) - torque(x0 - h * e)) / (2 * h) for e in np.eye(4)])
    psi_r = complex(l_m * op.i_sd0 + l_r * op.i_rd0, l_m * op.i_sq0 + l_r * op.i_rq0)
    w0 = m.rotor_frequency_hz / m.f1_hz

    def emf(w):
        return 1j * (case.omega1 - wb * w) * psi_r

    de = (emf(w0 + h) - emf(w0 - h)) / (2 * h)
    return t, np.array([de.real, de.imag]), torque(x0)


def _direct_admittance(case, op, s):
    """Y by solving the whole small-signal circuit at each s: unknowns (i_s, i_r, v_r,
    i_ref, x, w_g, w_t, theta), x the filtered outer measurement; two right-hand sides."""
    m = case.machine
    d = case.drive_train
    mech = d.enabled
    wb, w1 = case.bases.omega_rad_s, case.omega1
    wsl = 2 * np.pi * m.slip_frequency_hz
    l_s, l_r, l_m = m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb
    jm = np.array([[0.0, -1.0], [1.0, 0.0]])
    eye = np.eye(2)
    z = np.zeros((2, 2))
    z1 = np.zeros((2, 1))
    kp, ki = case.current_pi_gains
    o = case.outer
    t_row, de_dw, t0 = _linearised_torque_and_slip(case, op)
    w0 = m.rotor_frequency_hz / m.f1_hz
    if o.enabled:
        m_v, m_i = measurement_matrices(case, op)
    g_v, g_i, gm = pll_matrices(case, op, s)
    gpi = g_i
    if case.reshaping.mode != "none":
        gpi = gpi - compensation_dq(case, op, s, case.reshaping.mode)
    gd = delay(case, s)
    # feed-forward of the RSC (current_control.decoupling): j w_sl sigma L_r i_r^c and
    # j w_sl (L_m/L_s) v_s^c / (j w_1), measured in the PLL frame
    # (eq. (F2')): F_v reads v_s(t_k^-) = v_s + jump, the jump D (held - applied) of the PCC
    # voltage behind l_g with the converter voltage held half a sample longer than G_d has it
    f_i, f_v = np.zeros((2, 2)), np.zeros((2, 2))
    jump = np.zeros(s.shape, complex)
    if case.current_control.decoupling == "feed_forward":
        f_i = wsl * m.sigma * l_r * jm
        f_v = (m.l_m_pu / m.l_s_pu) * (wsl / w1) * eye
        l_g = case_grid_equivalent(case).inductance_pu_s
        d_jump = l_g * l_m / ((l_s + l_g) * l_r - l_m**2)
        cv = case.converter
        half = (pade_delay(s, 0.5 * cv.sample_time_s, cv.pade_order)
                if cv.delay_model == "pade" else np.exp(-0.5 * cv.sample_time_s * s))
        jump = d_jump * (half - 1.0)        # per v_r = G_d u: D (G_d e^{-s T_s/2} - G_d) u
    ys = []
    for k, sk in enumerate(s):
        gt = {"mppt": 2 * t0 / w0, "speed_pi": -(d.speed_kp + d.speed_ki / sk),
              "fixed": 0.0}[d.torque_control] if mech else 0.0
        d1, d2 = sk * eye + w1 * jm, sk * eye + wsl * jm
        gi = kp + ki / sk
        a = np.zeros((13, 13), complex)
        rhs = np.zeros((13, 2), complex)
        # eq. (1): v_s = (R_s + l_s D1) i_s + l_m D1 i_r
        a[0:2, 0:4] = np.hstack([m.r_s_pu * eye + l_s * d1, l_m * d1])
        rhs[0:2] = eye
        # eq. (2) with the slip of the speed: 0 = l_m D2 i_s + (R_r + l_r D2) i_r - v_r + de/dw w
        a[2:4] = np.hstack([l_m * d2, m.r_r_pu * eye + l_r * d2, -eye, z, z,
                            (de_dw if mech else np.zeros(2))[:, None], z1, z1])
        # eq. (5): v_r = G_d [G_i (i_ref + G^i v_s - i_r) + G^m v_s
        #                     + F_i (i_r - G^i v_s) + F_v ((I - G^v) v_s + jump)]
        a[4:6, 0:10] = np.hstack([z, gd[k] * (gi * eye - f_i), eye - gd[k] * jump[k] * f_v,
                                  -gd[k] * gi * eye, z])
        rhs[4:6] = gd[k] * (gi * gpi[k] + gm[k] - f_i @ g_i[k] + f_v @ (eye - g_v[k]))
        if o.enabled:
            # eq. (T1): x = F (M_v v_s + M_i i_s); i_ref = K (x - [T_ref, 0]), T_ref = G_T w_g
            f = 1.0 / (1.0 + sk / (2 * np.pi * o.filter_hz))
            kd = np.diag([o.p_kp + o.p_ki / sk, o.q_kp + o.q_ki / sk])
            a[6:8, 0:10] = np.hstack([-f * m_i, z, z, z, eye])
            rhs[6:8] = f * m_v
            a[8:10, 0:10] = np.hstack([z, z, z, eye, -kd])
            a[8:10, 10] = kd[:, 0] * gt
        else:
            # i_ref = [-L_s / (L_m V_sd0), 0] T_ref; no outer states (x = 0)
            a[6:8, 8:10] = eye
            a[8:10, 6:8] = eye
            a[8, 10] = l_s / (l_m * op.v_sd0) * gt
        if not mech:                   # speed fixed: w_g = w_t = theta = 0
            a[10:13, 10:13] = np.eye(3)
            ys.append(np.linalg.solve(a, rhs)[0:2])
            continue
        # eq. (D3): two-mass shaft
        a[10, 0:4] = -t_row
        a[10, 10:13] = [2 * d.h_generator_s * sk + d.d_shaft_pu + d.d_generator_pu,
                        -d.d_shaft_pu, -d.k_shaft_pu]
        a[11, 10:13] = [-d.d_shaft_pu, 2 * d.h_turbine_s * sk + d.d_shaft_pu + d.d_turbine_pu,
                        d.k_shaft_pu]
        a[12, 10:13] = [wb, -wb, sk]
        ys.append(np.linalg.solve(a, rhs)[0:2])
    return np.array(ys)


def test_decoupling_feed_forward_alone_on_random_cases():
    """``current_control.decoupling = "feed_forward"`` without the drive train: eq. (F2)
    against the direct circuit solve, the state space against the admittance, and the GNC
    and open-loop counts against the eigenvalues."""
    f = np.array([-700.0, -49.0, -7.0, 0.3, 2.8, 51.0, 1500.0])
    s = 2j * np.pi * f + 0.7
    for sy in _random_cases(5, seed=8, decoupling_only=True):
        assert "RSC decoupling" in sy.device.name and not sy.case.drive_train.enabled
        y = sy.device.admittance_s(s)
        y_direct = _direct_admittance(sy.case, sy.operating_point, s)
        np.testing.assert_allclose(y, y_direct, rtol=1e-9, atol=1e-9 * np.abs(y_direct).max())
        lm = device_model(sy.case, sy.operating_point).select(("i_s_d", "i_s_q"),
                                                               ("v_s_d", "v_s_q"))
        np.testing.assert_allclose(lm.transfer_s(s), y, rtol=1e-9, atol=1e-12 * np.abs(y).max())
        ev = np.linalg.eigvals(closed_loop_model(sy.case, sy.operating_point, sy.grid).a)
        ev_dev = np.linalg.eigvals(device_model(sy.case, sy.operating_point).a)
        assert sy.device.open_loop_rhp_poles() == np.sum(ev_dev.real > 1e-6)
        assert generalized_nyquist(sy.device, sy.grid).closed_loop_rhp_poles == \
            np.sum(ev.real > 1e-6)
    # and the feed-forward changes the admittance (not a term that cancels)
    c = with_overrides(PAPER_CASE, {"grid.x_over_r": 10.0, "current_control.decoupling":
                                    "feed_forward"})
    a, b = build_system(c), build_system(with_overrides(c, {"current_control.decoupling": "none"}))
    ya, yb = a.device.admittance_s(s), b.device.admittance_s(s)
    assert np.abs(ya - yb).max() > 1e-3 * np.abs(yb).max()


def test_off_by_default_and_bit_for_bit():
    assert PAPER_CASE.drive_train.enabled is False
    assert PAPER_CASE.current_control.decoupling == "none"
    # shaft data changed but disabled: the paper's device and state space, to the bit
    c = with_overrides(PAPER_CASE, {"drive_train.k_shaft_pu": 3.0, "drive_train.h_turbine_s": 2.0,
                                    "drive_train.torque_control": "speed_pi"})
    a, b = build_system(PAPER_CASE), build_system(c)
    assert isinstance(b.device, DFIGDevice) and b.case.model == PAPER_CASE.model
    s = 2j * np.pi * np.linspace(-300, 300, 61) + 0.3
    assert np.array_equal(a.device.admittance_s(s), b.device.admittance_s(s))
    pade = {"converter.delay_model": "pade"}
    ma, mb = (closed_loop_model(with_overrides(x, pade)) for x in (PAPER_CASE, c))
    assert np.array_equal(ma.a, mb.a) and ma.states == mb.states
    assert "drive_train" not in mb.groups
    # with the outer loops on and the drive train off: the outer-loop device, unchanged
    oc = {"outer.enabled": True, "grid.x_over_r": 10.0, **pade}
    mo1 = closed_loop_model(with_overrides(PAPER_CASE, oc))
    mo2 = closed_loop_model(with_overrides(c, oc))
    assert np.array_equal(mo1.a, mo2.a) and mo1.states == mo2.states
    assert isinstance(build_system(with_overrides(c, oc)).device, OuterLoopDFIGDevice)


def test_closed_form_equals_direct_circuit_solve_on_random_cases():
    f = np.array([-700.0, -120.0, -49.0, -7.0, -2.7, -0.7, 0.3, 1.5, 2.8, 9.0, 51.0, 1500.0])
    s = 2j * np.pi * f + 0.7           # slightly off the axis: analytic continuation too
    seen = set()
    for sy in _random_cases(8, seed=21):
        seen.add((sy.case.drive_train.torque_control, sy.case.outer.enabled))
        y = drive_train_admittance_s(sy.case, s, sy.operating_point)
        y_direct = _direct_admittance(sy.case, sy.operating_point, s)
        # 1e-9: the finite-difference linearisation of the torque is exact to ~1e-10 (a
        # quadratic form: central differences have no truncation error, only rounding)
        np.testing.assert_allclose(y, y_direct, rtol=1e-9, atol=1e-9 * np.abs(y_direct).max())
    assert len(seen) == 6              # every torque control with and without outer loops


def test_torque_at_the_operating_point_is_the_air_gap_power_and_follows_mppt():
    """T_0 of eq. (D2) against the stator power balance P_s = R_s |I_s|^2 + w_1 Im(psi_s* i_s)
    (steady state v_s = R_s i_s + j w_1 psi_s, w_b = w_1: 1 p.u. torque = 1 p.u. air-gap
    power), along the MPPT curve T = -k_opt w^2 of mppt_operating_overrides (the stator
    carries the torque at synchronous speed: T_0 = P_s - R_s |I_s|^2 = -k_opt w^2 - losses)."""
    from dfiglab.devices.drive_train import electrical_torque0, mppt_operating_overrides
    k_opt = 1.0 / 1.44
    for w in (0.8, 1.0, 1.2):
        c = with_overrides(PAPER_CASE, {**BASE, **mppt_operating_overrides(PAPER_CASE, w, k_opt)})
        op = build_system(c).operating_point
        i2 = op.i_sd0**2 + op.i_sq0**2
        t0 = electrical_torque0(c, op)
        assert abs(op.stator_power_pu.real - (c.machine.r_s_pu * i2 + t0)) < 1e-9
        assert abs(op.stator_power_pu.real + k_opt * w**2) < 1e-9
        assert abs(c.machine.rotor_frequency_hz - w * c.machine.f1_hz) < 1e-12
    with pytest.raises(ParameterError, match="speed_pu"):
        mppt_operating_overrides(PAPER_CASE, -1.0, k_opt)


def test_the_drive_train_matters_below_a_few_hz():
    """Near the torsional mode the speed changes the admittance (not a term that cancels)."""
    sy = build_system(with_overrides(PAPER_CASE, BASE))
    fixed = build_system(with_overrides(sy.case, {"drive_train.enabled": False}))
    s = 2j * np.pi * np.array([2.7, 50.0 - 2.7, 300.0])
    y, y0 = sy.device.admittance_s(s), fixed.device.admittance_s(s)
    rel = np.abs(y - y0).max(axis=(1, 2)) / np.abs(y0).max(axis=(1, 2))
    assert rel[0] > 1e-2 and rel[1] > 1e-2 and rel[2] < rel[0]


def test_state_space_transfer_equals_admittance():
    s = 2j * np.pi * np.array([-400.0, -50.0, -3.0, 0.0, 0.4, 2.7, 5.0, 49.0, 51.0, 900.0]) + 0.2
    for sy in _random_cases(5, seed=11):
        lm = device_model(sy.case, sy.operating_point).select(("i_s_d", "i_s_q"),
                                                               ("v_s_d", "v_s_q"))
        y = sy.device.admittance_s(s)
        np.testing.assert_allclose(lm.transfer_s(s), y, rtol=1e-9, atol=1e-12 * np.abs(y).max())
        n_dt = 3 + (sy.case.drive_train.torque_control == "speed_pi"
                    and sy.case.drive_train.speed_ki > 0)
        assert sum(g == "drive_train" for g in lm.groups) == n_dt


def _det(sy, s):
    s = np.atleast_1d(s)
    return np.linalg.det(np.eye(2) + sy.device.admittance_s(s) @ sy.grid.impedance_s(s))


def test_eigenvalues_are_zeros_of_the_return_difference_and_gnc_counts_them():
    n_unstable = n_strong = 0
    for sy in _random_cases(8, seed=3):
        ev = np.linalg.eigvals(closed_loop_model(sy.case, sy.operating_point, sy.grid).a)
        rhp = ev[ev.real > 1e-6]
        n_unstable += rhp.size > 0
        n_strong += bool(rhp.size and rhp.real.max() > 5.0)
        ev_dev = np.linalg.eigvals(device_model(sy.case, sy.operating_point).a)
        # the GNC's P (electrical count + mechanical winding) = the device's RHP eigenvalues
        assert sy.device.open_loop_rhp_poles() == np.sum(ev_dev.real > 1e-6)
        gnc = generalized_nyquist(sy.device, sy.grid)
        assert gnc.closed_loop_rhp_poles == rhp.size, (sy.case.drive_train, sy.case.grid)
        for lam in ev[(np.abs(ev.imag) < 2 * np.pi * 400) & (ev.real > -60)]:
            # Newton on det(I + Y Z_g) from the eigenvalue: it stays there (1e-6 relative).
            # A slow shaft mode that the terminals barely see (fixed torque) is also a pole of
            # Y within 1e-4 of it: det is multiplied by (s - p) for such device poles p, so
            # that Newton sees the zero and not the pole next to it
            near = ev_dev[np.abs(ev_dev - lam) < 0.05 * max(1.0, abs(lam))]

            def fn(x, near=near, sy=sy):
                return _det(sy, x)[0] * np.prod(x - near)

            z, h = lam, 1e-6 * max(1.0, abs(lam))
            for _ in range(6):
                z = z - fn(z) * 2 * h / (fn(z + h) - fn(z - h))
            assert abs(z - lam) < 1e-6 * max(1.0, abs(lam)), (lam, z)
    assert n_unstable >= 2 and n_strong >= 1   # unstable and strongly unstable draws


def _torsional(sy):
    """(the closed-loop eigenvalue with the largest drive-train participation, Im > 0; all
    eigenvalues)."""
    lm = closed_loop_model(sy.case, sy.operating_point, sy.grid)
    w, v = np.linalg.eig(lm.a)
    dt = np.array([g == "drive_train" for g in lm.groups])
    part = np.abs(v[dt]).sum(axis=0) / np.abs(v).sum(axis=0)
    k = np.argmax(np.where(w.imag > 0, part, -1.0))
    return w[k], w


@pytest.mark.parametrize("control", CONTROLS)
def test_torsional_mode_on_a_stiff_grid_is_the_two_mass_mode(control):
    """SCR 50 (stiff grid): the torsional mode's frequency is the two-mass formula's
    f = sqrt(K w_b (H_t + H_g) / (2 H_t H_g)) / (2 pi) within 1 %: the current loop
    (~600 Hz) holds the torque at its reference, which enters the shaft as a damping
    (MPPT 2 T_0 / w_0, speed PI) that moves the frequency by (zeta^2)/2 < 1e-3 at the
    damping found here, and the slip EMF's small torque stiffness. The mechanical-only
    model with T_e = T_ref (a 3 x 3 eigenproblem written here) agrees within 0.2 %."""
    c = with_overrides(PAPER_CASE, {**BASE, "grid.scr": 50.0,
                                    "drive_train.torque_control": control,
                                    "drive_train.d_turbine_pu": 0.1})
    sy = build_system(c)
    lam, _ = _torsional(sy)
    d, wb = c.drive_train, c.bases.omega_rad_s
    f_formula = np.sqrt(d.k_shaft_pu * wb * (d.h_turbine_s + d.h_generator_s)
                        / (2 * d.h_turbine_s * d.h_generator_s)) / (2 * np.pi)
    assert abs(lam.imag / (2 * np.pi) - f_formula) < 0.01 * f_formula
    t0 = sy.operating_point.stator_power_pu.real       # T_0 ~ P_s (R_s losses aside)
    w0 = c.machine.rotor_frequency_hz / c.machine.f1_hz
    gt = {"mppt": 2 * t0 / w0, "speed_pi": -d.speed_kp, "fixed": 0.0}[control]
    # states (w_g, w_t, theta); speed PI's integrator is slow (K_i 0.6 1/s) and left out
    a = np.array([[(gt - d.d_shaft_pu - d.d_generator_pu) / (2 * d.h_generator_s),
                   d.d_shaft_pu / (2 * d.h_generator_s), d.k_shaft_pu / (2 * d.h_generator_s)],
                  [d.d_shaft_pu / (2 * d.h_turbine_s),
                   -(d.d_shaft_pu + d.d_turbine_pu) / (2 * d.h_turbine_s),
                   -d.k_shaft_pu / (2 * d.h_turbine_s)],
                  [-wb, wb, 0.0]])
    mech = np.linalg.eigvals(a)
    mech = mech[np.argmax(mech.imag)]
    assert abs(lam.imag - mech.imag) < 0.002 * mech.imag
    assert abs(lam.real - mech.real) < 0.1 * abs(mech.real) + 0.02


def test_torsional_mode_interacts_with_series_compensation_only_weakly():
    """The torsional mode stays within 2 % of its stiff-grid frequency from k = 0 to the
    edge of the sub-synchronous instability (the electrical mode is a network resonance;
    the shaft sees its torque at |f_1 - f_e|, docs/turbine.md section 4c)."""
    fs = []
    for k in (0.0, 0.001):
        sy = build_system(with_overrides(PAPER_CASE, {**BASE, "grid.series_compensation": k}))
        fs.append(_torsional(sy)[0].imag / (2 * np.pi))
    assert abs(fs[1] - fs[0]) < 0.02 * fs[0]


def test_reshaping_leaves_the_torsional_mode_within_one_per_cent():
    """docs/turbine.md section 4d: G_z1 / G_z2 act on the PLL's effect on the current
    reference (100-300 Hz); the shaft mode at 2.7 Hz keeps its frequency within 1 % and
    stays damped with every reshaping mode, with and without the outer loops."""
    for outer in (False, True):
        f = {}
        for mode in ("none", "gz1", "gz2"):
            sy = build_system(with_overrides(PAPER_CASE, {**BASE, "outer.enabled": outer,
                                                          "reshaping.mode": mode}))
            lam = _torsional(sy)[0]
            assert lam.real < 0
            f[mode] = lam.imag
        assert max(abs(f[m] - f["none"]) for m in f) < 0.01 * f["none"]


def test_refusals_name_the_field():
    with pytest.raises(ParameterError, match="pll.discretization"):
        DriveTrainDFIGDevice(with_overrides(PAPER_CASE, {**BASE, "pll.discretization": "sampled"}),
                             build_system(PAPER_CASE).operating_point)
    with pytest.raises(ParameterError, match="gsc.enabled"):
        build_system(with_overrides(PAPER_CASE, {**BASE, "gsc.enabled": True}))
    with pytest.raises(ParameterError, match="machine.r_s_pu"):
        with_overrides(PAPER_CASE, {"drive_train.enabled": True, "machine.r_s_pu": 0.0})
    with pytest.raises(ParameterError, match="drive_train.torque_control"):
        with_overrides(PAPER_CASE, {"drive_train.torque_control": "pitch"})
    with pytest.raises(ParameterError, match="drive_train.h_turbine_s"):
        with_overrides(PAPER_CASE, {"drive_train.h_turbine_s": -1.0})
    from dfiglab.batched.inputs import state_space_refusal
    assert state_space_refusal(with_overrides(PAPER_CASE, BASE)).startswith("drive_train.enabled")
    ff = {"current_control.decoupling": "feed_forward"}
    assert state_space_refusal(with_overrides(PAPER_CASE, ff)).startswith(
        "current_control.decoupling")
    with pytest.raises(ParameterError, match="current_control.decoupling"):
        build_system(with_overrides(PAPER_CASE, {**ff, "gsc.enabled": True, "grid.x_over_r": 10.0}))
    with pytest.raises(ParameterError, match="current_control.decoupling"):
        with_overrides(PAPER_CASE, {"current_control.decoupling": "pi_only"})
    with pytest.raises(UnsupportedElementError, match="RSC decoupling"):
        require(build_system(with_overrides(PAPER_CASE, ff)), "discrete model")
    require(build_system(with_overrides(PAPER_CASE, ff)), "simulate")   # emt/decoupling_steps.py
    sy = build_system(with_overrides(PAPER_CASE, BASE))
    assert sy.case.model.include_stator_resistance
    with pytest.raises(UnsupportedElementError, match="drive train"):
        require(sy, "discrete model")
    require(sy, "state space")
    require(sy, "simulate")            # tests/test_turbine_emt_drive_train.py


def test_subsynchronous_results_say_the_drive_train_is_included():
    from dfiglab.modal.modes import model_scope
    from dfiglab.verdicts.verdict import headline
    line = {"grid.series_compensation": 0.05, "grid.x_over_r": 10.0}
    d = headline(with_overrides(PAPER_CASE, {**line, **BASE})).as_dict()
    assert d["verdict"] == "UNSTABLE" and "drive train" in d["model_scope_note"]
    sc = model_scope(with_overrides(PAPER_CASE, BASE))
    assert sc["drive_train"] is True and "state" in sc["rotor_speed"]


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(h_t=st.floats(0.1, 20.0), h_g=st.floats(0.05, 5.0), k=st.floats(0.01, 100.0),
       d_sh=st.one_of(st.just(0.0), st.floats(1e-3, 50.0)), control=st.sampled_from(CONTROLS),
       outer=st.booleans(), f_hz=st.floats(-3000.0, 3000.0), sigma=st.floats(0.05, 50.0))
def test_property_closed_form_equals_direct_solve(h_t, h_g, k, d_sh, control, outer, f_hz,
                                                  sigma):
    """Any shaft data, torque control, outer loops on or off and s off the axis: eq. (D6)
    equals the direct solve of the circuit, and is finite."""
    case = with_overrides(PAPER_CASE, {**BASE, "drive_train.h_turbine_s": h_t,
                                       "drive_train.h_generator_s": h_g,
                                       "drive_train.k_shaft_pu": k, "drive_train.d_shaft_pu": d_sh,
                                       "drive_train.torque_control": control,
                                       "outer.enabled": outer})
    sy = build_system(case)
    s = np.array([2j * np.pi * f_hz + sigma])
    y = drive_train_admittance_s(sy.case, s, sy.operating_point)
    assert np.all(np.isfinite(y))
    y_direct = _direct_admittance(sy.case, sy.operating_point, s)
    np.testing.assert_allclose(y, y_direct, rtol=1e-7, atol=1e-9 * np.abs(y_direct).max())
