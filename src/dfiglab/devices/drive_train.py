"""The two-mass drive train and the rotor speed as a state (case section ``[drive_train]``).

The paper's model (eqs. (1)-(8) of [1]_) holds the rotor speed fixed. With
``drive_train.enabled`` the generator speed w_g is a state (docs/turbine.md, eqs.
(D1)-(D6)), small-signal, dq, motor convention:

* the slip follows the speed: the machine of eqs. (1)-(2) sees v_r + e_w with
  e_w = w_b J psi_r0 dw_g (eq. (D1));
* the electrical torque dT_e = t_s di_s + t_r di_r (eq. (D2)) drives the two-mass shaft,
  dw_g = G_m(s) dT_e (eq. (D3));
* the converter sets the torque from the speed, dT_ref = G_T(s) dw_g (MPPT curve through
  the operating point, speed PI or fixed; eq. (D4)): through the d-axis rotor current
  reference, or, with ``outer.enabled``, as the P loop's reference.

The electrical device (the paper's, or with the outer loops of :mod:`dfiglab.devices.outer_loops`)
is written as its response to (v_s, e_w, T_ref) (eq. (D5)); closing the scalar mechanical
loop is a rank-one update of its admittance (eq. (D6))::

    Y = H_v,s + h_w,s t H_v / (G_m^-1 - t h_w)

The same device carries the rotor-side decoupling feed-forward
(``current_control.decoupling``, :mod:`dfiglab.devices.decoupling`, eq. (F2): W and P of the current
loop replaced; eq. (F2'): F_v reads the sample v_s(t_k^-), behind the grid inductance
``grid_inductance_pu_s`` of :class:`DriveTrainDFIGDevice`), with or without the drive train
and the outer loops.

Not modelled here (refused by name): the sampled PLL (its measurement feedthrough), the
grid-side converter together with the drive train, and the discrete model (``methods`` of
:class:`DriveTrainDFIGDevice`; the simulator and the scan have the drive train,
emt/drive_steps.py, and the decoupling, emt/decoupling_steps.py).

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dfiglab.core import mat2
from dfiglab.core.winding import refine_path, turns_to_count, winding_angle
from dfiglab.devices.decoupling import (
    decoupled,
    feed_forward_matrices,
    sample_feedthrough,
    sample_inductance,
)
from dfiglab.devices.dfig import (
    delay,
    machine_blocks,
    open_loop_rhp_poles,
    pll_matrices,
    rhp_zeros_by_winding,
    rotor_impedance_s,
    symmetric_axis_hz,
)
from dfiglab.devices.operating import OperatingPoint
from dfiglab.devices.pll import pll_model
from dfiglab.devices.reshaping import compensation_dq
from dfiglab.grids.pcc import CaseModel
from dfiglab.params import Case, ParameterError

__all__ = ["DRIVE_TRAIN_STATE_GROUP", "torque_rows", "rotor_flux0", "electrical_torque0",
           "speed0", "mechanical_inverse_s", "torque_control_s", "torsional_frequency_hz",
           "electrical_response_s", "drive_train_admittance_s", "drive_train_open_loop_rhp_poles",
           "DriveTrainDFIGDevice", "drive_train_block_matrices", "mppt_operating_overrides"]

DRIVE_TRAIN_STATE_GROUP = "drive_train"
"""Participation group of the drive train's states (speeds, twist, speed integrator)."""

J = np.array([[0.0, -1.0], [1.0, 0.0]])
I2 = np.eye(2)


def _check(case: Case) -> None:
    if not (case.drive_train.enabled or decoupled(case)):
        raise ParameterError("drive_train.enabled: false; the drive-train model needs true "
                             "(or current_control.decoupling)")
    if not case.model.include_stator_resistance:
        raise ParameterError("model.include_stator_resistance: the drive train and the RSC "
                             "decoupling are modelled with R_s kept; allowed: true")
    probe = np.array([1j])
    if pll_model(case).measurement_feedthrough(case, probe, delay(case, probe), 0.0) is not None:
        key = ("drive_train.enabled" if case.drive_train.enabled else
               "current_control.decoupling")
        raise ParameterError(f"pll.discretization: {case.pll.discretization!r} cannot be "
                             f"combined with {key} (its measurement feedthrough is not "
                             "modelled with the drive train or the decoupling); allowed: a "
                             "PLL type that reads v_s itself")


def _inductances(case: Case) -> tuple[float, float, float]:
    m, wb = case.machine, case.bases.omega_rad_s
    return m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb


def torque_rows(case: Case, op: OperatingPoint) -> tuple[np.ndarray, np.ndarray]:
    """(t_s, t_r) of eq. (D2), each (2,): dT_e = t_s di_s + t_r di_r [p.u. torque per p.u.
    current], from T_e = w_b l_m (i_rd i_sq - i_rq i_sd)."""
    _, _, l_m = _inductances(case)
    g = case.bases.omega_rad_s * l_m
    return g * np.array([-op.i_rq0, op.i_rd0]), g * np.array([op.i_sq0, -op.i_sd0])


def electrical_torque0(case: Case, op: OperatingPoint) -> float:
    """T_0 = w_b l_m (I_rd0 I_sq0 - I_rq0 I_sd0) [p.u.] (eq. (D2)), < 0 generating."""
    _, _, l_m = _inductances(case)
    return case.bases.omega_rad_s * l_m * (op.i_rd0 * op.i_sq0 - op.i_rq0 * op.i_sd0)


def rotor_flux0(case: Case, op: OperatingPoint) -> np.ndarray:
    """psi_r0 = l_m I_s0 + l_r I_r0 (2,) [p.u. s] (eq. (D1))."""
    _, l_r, l_m = _inductances(case)
    return np.array([l_m * op.i_sd0 + l_r * op.i_rd0, l_m * op.i_sq0 + l_r * op.i_rq0])


def speed0(case: Case) -> float:
    """w_0 = f_r / f_1: the generator speed at the operating point [p.u.]."""
    return case.machine.rotor_frequency_hz / case.machine.f1_hz


def mechanical_inverse_s(case: Case, s: np.ndarray) -> np.ndarray:
    """G_m^-1 (n,) of eq. (D3) [p.u. torque per p.u. speed], dT_e = G_m^-1 dw_g, written with
    k(s) s = D_sh s + K w_b so that it is regular at s = 0 (value D_g + D_t)."""
    d = case.drive_train
    s = np.asarray(s, dtype=complex)
    ks = d.d_shaft_pu * s + d.k_shaft_pu * case.bases.omega_rad_s
    turbine = 2 * d.h_turbine_s * s + d.d_turbine_pu
    return (2 * d.h_generator_s * s + d.d_generator_pu
            + ks * turbine / (2 * d.h_turbine_s * s**2 + d.d_turbine_pu * s + ks))


def _speed_integrator(case: Case) -> bool:
    d = case.drive_train
    return d.torque_control == "speed_pi" and d.speed_ki > 0.0


def torque_control_s(case: Case, op: OperatingPoint, s: np.ndarray) -> np.ndarray:
    """sigma(s) G_T(s) (n,) of eq. (D4), dT_ref = G_T dw_g [p.u. torque per p.u. speed], with
    sigma = s / (s + 1) for a speed PI with an integrator (finite at s = 0), else 1."""
    d = case.drive_train
    s = np.asarray(s, dtype=complex)
    if d.torque_control == "mppt":
        return np.full(s.shape, 2.0 * electrical_torque0(case, op) / speed0(case), dtype=complex)
    if d.torque_control == "speed_pi":
        if d.speed_ki > 0.0:
            return -(d.speed_kp * s + d.speed_ki) / (s + 1.0)
        return np.full(s.shape, -d.speed_kp, dtype=complex)
    return np.zeros(s.shape, dtype=complex)


def torsional_frequency_hz(case: Case) -> float:
    """f_tors = sqrt(K w_b (H_t + H_g) / (2 H_t H_g)) / (2 pi) [Hz]: the undamped two-mass
    mode with the electrical torque held (eq. (D3), dT_e = 0)."""
    d = case.drive_train
    return float(np.sqrt(d.k_shaft_pu * case.bases.omega_rad_s * (d.h_turbine_s + d.h_generator_s)
                         / (2 * d.h_turbine_s * d.h_generator_s)) / (2 * np.pi))


def mppt_operating_overrides(case: Case, speed_pu: float, k_opt_pu: float) -> dict:
    """The case keys of a point on the MPPT curve T = -k_opt w^2 (eq. (D4)) at generator
    speed ``speed_pu`` [p.u.]: rotor frequency w f_1 and stator power P_s = T (the stator
    carries the torque at synchronous speed; the rotor the slip share, R_s losses aside).
    Along the curve the wind speed is proportional to w (the optimal tip-speed ratio)."""
    if not (0.0 < speed_pu < 3.0 and k_opt_pu > 0.0):
        raise ParameterError(f"speed_pu, k_opt_pu: {speed_pu!r}, {k_opt_pu!r}; allowed "
                             "0 < speed_pu < 3, k_opt_pu > 0")
    return {"machine.rotor_frequency_hz": speed_pu * case.machine.f1_hz,
            "operating.p_ref_pu": -k_opt_pu * speed_pu**2}


def _current_reference_gain(case: Case, op: OperatingPoint) -> np.ndarray:
    """c (2,) of eq. (D4): d-axis rotor current reference per torque reference,
    -L_s / (L_m V_sd0) (T_e ~ -(L_m/L_s) V_sd i_rd)."""
    m = case.machine
    return np.array([-m.l_s_pu / (m.l_m_pu * op.v_sd0), 0.0])


def _current_loop(case: Case, s: np.ndarray, op: OperatingPoint, l_g: float | None = None):
    """Machine blocks, G_d, G_i^-1, W and P of eq. (8) (each (n, 2, 2) or (n, 1, 1)): with
    ``current_control.decoupling`` the W_c and P_c of eq. (F2') (:mod:`dfiglab.devices.decoupling`;
    ``l_g`` [p.u. s] the grid inductance behind the sample v_s(t_k^-), None: the case's) and
    in the G_i^-1 slot G_i^-1 (1 - f_v F), the factor of the rotor EMF path (F_v = f_v I)."""
    y_ss, y_sr, y_rs, y_rr = machine_blocks(case, s)
    gd = delay(case, s)[:, None, None]
    kp, ki = case.current_pi_gains
    gi_inv = (s / (kp * s + ki) if ki > 0.0 else np.full(s.shape, 1.0 / kp))[:, None, None]
    g_v, g_i, gm = pll_matrices(case, op, s)
    gpi = g_i
    if case.reshaping.mode != "none":
        gpi = gpi - compensation_dq(case, op, s, case.reshaping.mode)
    if not decoupled(case):
        w = mat2.inv(gi_inv * I2 + gd * y_rr)
        return y_ss, y_sr, y_rs, y_rr, gd, gi_inv, w, gpi + gi_inv * gm - y_rs
    f_i, f_v = feed_forward_matrices(case)
    c = I2 - gi_inv * f_i[None]                                           # eq. (F2)
    f_s = sample_feedthrough(case, s, gd[:, 0, 0], sample_inductance(case, l_g))
    w = mat2.inv(gi_inv * I2 + gd * mat2.mul(c, y_rr)                     # eq. (F2')
                 - (gi_inv * f_s[:, None, None]) * f_v[None])
    p = (gpi - gi_inv * mat2.mul(f_i[None], g_i) - mat2.mul(c, y_rs)
         + gi_inv * (gm + mat2.mul(f_v[None], I2 - g_v)))
    return y_ss, y_sr, y_rs, y_rr, gd, gi_inv * (1.0 - f_v[0, 0] * f_s)[:, None, None], w, p


def electrical_response_s(case: Case, s: np.ndarray, op: OperatingPoint, l_g: float | None = None
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(H_v, h_e, h_r) of eq. (D5) at complex dq ``s`` (n,) [rad/s]: the stator and rotor
    currents [i_s; i_r] per PCC voltage (n, 4, 2), per rotor EMF injection e_w (n, 4, 2)
    and per torque reference (n, 4, 1), of the paper's device or, with ``outer.enabled``,
    with the outer loops (eq. (T3)); ``l_g`` as for :func:`drive_train_admittance_s`."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    y_ss, y_sr, y_rs, y_rr, gd, gi_inv, w, p = _current_loop(case, s, op, l_g)
    b, b_r = gd * mat2.mul(y_sr, w), gd * mat2.mul(y_rr, w)            # per i_ref
    y0, y_r0 = y_ss + mat2.mul(b, p), y_rs + mat2.mul(b_r, p)           # per v_s
    # per e_w: Y_sr (I - G_d W C Y_rr) = G_i^-1 (1 - f_v F) Y_sr W (eq. (F2'); e_w does not jump)
    e, e_r = gi_inv * mat2.mul(y_sr, w), gi_inv * mat2.mul(y_rr, w)
    if case.outer.enabled:
        from dfiglab.devices.outer_loops import measurement_matrices, outer_gain_s
        big_s, k = outer_gain_s(case, s)
        m_v, m_i = measurement_matrices(case, op)
        n_inv = mat2.inv(big_s - mat2.mul(k, mat2.mul(m_i[None], b)))
        q_v = mat2.mul(n_inv, mat2.mul(k, m_v[None] + mat2.mul(m_i[None], y0)))
        q_e = mat2.mul(n_inv, mat2.mul(k, mat2.mul(m_i[None], e)))
        o = case.outer
        k_ref = (o.p_kp * s + o.p_ki) if o.p_ki > 0.0 else np.full(s.shape, o.p_kp, complex)
        q_r = -n_inv[:, :, 0:1] * k_ref[:, None, None]                  # K'' [1; 0] r
    else:
        q_v = np.zeros_like(y0)
        q_e = np.zeros_like(y0)
        q_r = np.broadcast_to(_current_reference_gain(case, op)[None, :, None],
                              (s.size, 2, 1)).astype(complex)
    h_v = np.concatenate([y0 + mat2.mul(b, q_v), y_r0 + mat2.mul(b_r, q_v)], axis=1)
    h_e = np.concatenate([e + mat2.mul(b, q_e), e_r + mat2.mul(b_r, q_e)], axis=1)
    h_r = np.concatenate([b @ q_r, b_r @ q_r], axis=1)
    return h_v, h_e, h_r


def _loop_terms(case: Case, s: np.ndarray, op: OperatingPoint, l_g: float | None = None):
    """H_v (n, 4, 2), sigma h_w (n, 4) and the scaled return difference
    sigma (G_m^-1 - t h_w) (n,) of eq. (D6) (sigma of :func:`torque_control_s`)."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    h_v, h_e, h_r = electrical_response_s(case, s, op, l_g)
    e_w = case.bases.omega_rad_s * (J @ rotor_flux0(case, op))                # (2,)
    sigma = s / (s + 1.0) if _speed_integrator(case) else np.ones(s.shape, complex)
    h_w = sigma[:, None] * (h_e @ e_w) + h_r[:, :, 0] * torque_control_s(case, op, s)[:, None]
    t_s, t_r = torque_rows(case, op)
    t = np.concatenate([t_s, t_r])
    return h_v, h_w, sigma * mechanical_inverse_s(case, s) - h_w @ t, t


def drive_train_admittance_s(case: Case, s: np.ndarray, op: OperatingPoint,
                             l_g: float | None = None) -> np.ndarray:
    """Y_dq (n, 2, 2) [p.u.] of the DFIG with the drive train (and the outer loops when
    ``outer.enabled``), eq. (D6), at complex dq ``s`` (n,) [rad/s].

    Parameters
    ----------
    case : Case
        ``drive_train.enabled`` true (R_s kept); reshaping and PLL type as for eq. (8).
    s : ndarray, shape (n,)
        Complex dq frequencies [rad/s].
    op : OperatingPoint
    l_g : float, optional
        The grid element's series inductance [p.u. s] behind the decoupling's sample
        v_s(t_k^-) (eq. (F2')); default the case's Thevenin line.

    Returns
    -------
    ndarray, shape (n, 2, 2)
    """
    _check(case)
    if not case.drive_train.enabled:        # the decoupled current loop alone (eq. (F2'))
        return electrical_response_s(case, s, op, l_g)[0][:, 0:2]
    h_v, h_w, d, t = _loop_terms(case, s, op, l_g)
    gain = (t @ h_v) / d[:, None]                                           # (n, 2)
    return h_v[:, 0:2] + h_w[:, 0:2, None] * gain[:, None, :]


def _electrical_rhp_poles(case: Case, op: OperatingPoint, l_g: float | None = None) -> int:
    if not decoupled(case):
        if case.outer.enabled:
            from dfiglab.devices.outer_loops import outer_open_loop_rhp_poles
            return outer_open_loop_rhp_poles(case, op)
        return open_loop_rhp_poles(case, op=op)
    return _decoupled_rhp_poles(case, op, l_g)


def _decoupled_rhp_poles(case: Case, op: OperatingPoint, l_g: float | None = None) -> int:
    """RHP poles of the decoupled electrical device: RHP zeros of det(W_c^-1), counted on
    det(G_i^-1 (1 - f_v F) Z_rr + G_d C) / q (eq. (F2'), F_v = f_v I; q = det Z_rr at
    R_r + 0.01, no RHP zeros or poles), plus, with the outer loops, the net winding of
    det(S - K' M_i B_c) / (s + 1)^m as for eq. (T3)."""
    f1 = case.machine.f1_hz
    r_ref = case.machine.r_r_pu + 0.01
    l_jump = sample_inductance(case, l_g)

    def current(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        kp, ki = case.current_pi_gains
        gi_inv = (s / (kp * s + ki) if ki > 0.0 else np.full(s.shape, 1.0 / kp))[:, None, None]
        f_i, f_v = feed_forward_matrices(case)
        z_rr = rotor_impedance_s(case, s)
        gd = delay(case, s)
        sample = (1.0 - f_v[0, 0] * sample_feedthrough(case, s, gd, l_jump))[:, None, None]
        h = mat2.det(gi_inv * sample * z_rr + gd[:, None, None] * (I2 - gi_inv * f_i[None]))
        return h / mat2.det(rotor_impedance_s(case, s, r_ref))

    n = rhp_zeros_by_winding(current, symmetric_axis_hz(20e3, f1, False))
    if not case.outer.enabled:
        return n
    from dfiglab.devices.outer_loops import measurement_matrices, outer_gain_s
    m_v, m_i = measurement_matrices(case, op)
    o = case.outer
    n_int = int(o.p_ki > 0) + int(o.q_ki > 0)
    v_int = int(o.q_control == "voltage" and o.q_ki > 0)

    def outer(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        if v_int:
            s = np.where(s == 0.0, 1e-9j, s)
        _, y_sr, _, _, gd, _, w, _ = _current_loop(case, s, op, l_g)
        big_s, k = outer_gain_s(case, s)
        d = mat2.det(big_s - mat2.mul(k, mat2.mul(m_i[None], gd * mat2.mul(y_sr, w))))
        return d / ((s + 1.0) ** (n_int - v_int) * s**v_int)

    dense = np.concatenate([f0 + np.linspace(-3.0, 3.0, 3001) for f0 in (-f1, f1)])
    f = np.unique(np.concatenate([symmetric_axis_hz(20e3, f1, False),
                                  np.linspace(-300.0, 300.0, 3001), dense]))
    f, d, _ = refine_path(f, outer(f), outer, tol_rad=0.3, max_passes=14)
    count, _ = turns_to_count(winding_angle(d) + float(np.angle(d[0] / d[-1])))
    return max(0, n - count)


def drive_train_open_loop_rhp_poles(case: Case, op: OperatingPoint, l_g: float | None = None
                                    ) -> int:
    """RHP poles of Y of eq. (D6): the electrical device's (current loop, outer loops) plus
    the net RHP zeros of the mechanical return difference sigma (G_m^-1 - t h_w) / (s + 1) by
    its winding along the dq axis (its RHP poles are the electrical device's and cancel
    in the sum); ``l_g`` as for :func:`drive_train_admittance_s`."""
    _check(case)
    n_el = _electrical_rhp_poles(case, op, l_g)
    if not case.drive_train.enabled:
        return n_el
    v_int = int(case.outer.enabled and case.outer.q_control == "voltage" and case.outer.q_ki > 0)

    def fn(f):
        s = 2j * np.pi * np.asarray(f, dtype=float)
        if v_int:                  # the device's axis pole at dq 0 (|v_s| held): just off it
            s = np.where(s == 0.0, 1e-9j, s)
        return _loop_terms(case, s, op, l_g)[2] / (s + 1.0)

    f1 = case.machine.f1_hz
    dense = np.concatenate([f0 + np.linspace(-3.0, 3.0, 3001) for f0 in (-f1, f1)])
    f = np.unique(np.concatenate([symmetric_axis_hz(20e3, f1, False),
                                  np.linspace(-300.0, 300.0, 3001),
                                  np.linspace(-12.0, 12.0, 4001), dense]))
    f, d, _ = refine_path(f, fn(f), fn, tol_rad=0.3, max_passes=14)
    count, _ = turns_to_count(winding_angle(d) + float(np.angle(d[0] / d[-1])))
    return max(0, n_el - count)


@dataclass(frozen=True, eq=False)
class DriveTrainDFIGDevice(CaseModel):
    """The DFIG stator path with the two-mass drive train and the rotor speed as a state
    (eq. (D6)), with or without the outer loops; the state-space model covers it
    (docs/turbine.md).

    Parameters
    ----------
    case : the case (``drive_train.enabled`` true).
    op : its operating point.
    grid_inductance_pu_s : the series inductance [p.u. s] of the grid element it is
        connected to (behind the decoupling's sample v_s(t_k^-), eq. (F2')); None: the
        case's Thevenin line.
    """

    case: Case
    op: OperatingPoint
    grid_inductance_pu_s: float | None = None

    @property
    def methods(self) -> frozenset:
        """The state space, the simulator and the scan (emt/drive_steps.py and, for the
        decoupling feed-forward, emt/decoupling_steps.py)."""
        return frozenset({"state space", "simulate"})

    @property
    def name(self) -> str:
        parts = (["the drive train"] if self.case.drive_train.enabled else []) + \
            (["RSC decoupling"] if decoupled(self.case) else [])
        return "DFIG stator path with " + " and ".join(parts)

    def __post_init__(self) -> None:
        _check(self.case)

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        return drive_train_admittance_s(self.case, s_dq, self.op, self.grid_inductance_pu_s)

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        """Alpha-beta f_1 (dq 0) with an integrating voltage loop, else none (R_s kept)."""
        o = self.case.outer
        v_int = o.enabled and o.q_control == "voltage" and o.q_ki > 0.0
        return (self.f1_hz,) if v_int else ()

    def open_loop_rhp_poles(self) -> int:
        return drive_train_open_loop_rhp_poles(self.case, self.op, self.grid_inductance_pu_s)

    def describe(self) -> dict:
        c, d = self.case, self.case.drive_train
        out = {"device": "dfig_stator_path_drive_train", "reshaping": c.reshaping.mode,
               "pll_discretization": c.pll.discretization,
               "delay_samples": c.converter.delay_samples,
               "delay_model": c.converter.delay_model,
               "include_stator_resistance": c.model.include_stator_resistance,
               "outer_loops": c.outer.enabled, "decoupling": c.current_control.decoupling,
               "drive_train": d.enabled}
        if not d.enabled:
            return out
        out.update({"torque_control": d.torque_control,
                    "h_turbine_s": d.h_turbine_s, "h_generator_s": d.h_generator_s,
                    "k_shaft_pu": d.k_shaft_pu, "d_shaft_pu": d.d_shaft_pu,
                    "torsional_frequency_hz": torsional_frequency_hz(c),
                    "speed0_pu": speed0(c), "torque0_pu": electrical_torque0(c, self.op)})
        if d.torque_control == "mppt":
            out["k_opt_pu"] = abs(out["torque0_pu"]) / speed0(c) ** 2
        return out


def drive_train_block_matrices(case: Case, op: OperatingPoint):
    """(A, B, C, D, states, inputs, outputs) of the drive train as a state-space block:
    inputs (v_rc_d, v_rc_q, i_s_d, i_s_q, i_r_d, i_r_q) (v_rc: the converter's rotor
    voltage), outputs (v_r_d, v_r_q, t_ref) and, without the outer loops, (i_ref_d, i_ref_q);
    states dw_g, dw_t, dtheta (eq. (D3)) and, for a speed PI with K_i > 0, its integrator
    (dT_ref = -K_p dw_g + z, z' = -K_i dw_g, eq. (D4)); v_r = v_rc + e_w (eq. (D1))."""
    d = case.drive_train
    wb = case.bases.omega_rad_s
    t_s, t_r = torque_rows(case, op)
    integ = _speed_integrator(case)
    n = 3 + int(integ)
    a = np.zeros((n, n))
    b = np.zeros((n, 6))
    # generator: 2 H_g w_g' = T_e + K theta + D_sh (w_t - w_g) - D_g w_g
    a[0] = np.array([-(d.d_shaft_pu + d.d_generator_pu), d.d_shaft_pu, d.k_shaft_pu]
                    + [0.0] * (n - 3)) / (2 * d.h_generator_s)
    b[0, 2:6] = np.concatenate([t_s, t_r]) / (2 * d.h_generator_s)
    # turbine: 2 H_t w_t' = -K theta - D_sh (w_t - w_g) - D_t w_t
    a[1, 0:3] = np.array([d.d_shaft_pu, -(d.d_shaft_pu + d.d_turbine_pu), -d.k_shaft_pu]
                         ) / (2 * d.h_turbine_s)
    a[2, 0:2] = [-wb, wb]
    c_t = np.zeros(n)                         # T_ref row
    if d.torque_control == "mppt":
        c_t[0] = 2.0 * electrical_torque0(case, op) / speed0(case)
    elif d.torque_control == "speed_pi":
        c_t[0] = -d.speed_kp
        if integ:
            a[3, 0] = -d.speed_ki
            c_t[3] = 1.0
    e_w = wb * (J @ rotor_flux0(case, op))
    c = np.zeros((3, n))
    c[0:2, 0] = e_w
    c[2] = c_t
    dd = np.zeros((3, 6))
    dd[0:2, 0:2] = I2
    outputs = ("v_r_d", "v_r_q", "t_ref")
    if not case.outer.enabled:
        c = np.vstack([c, np.outer(_current_reference_gain(case, op), c_t)])
        dd = np.vstack([dd, np.zeros((2, 6))])
        outputs += ("i_ref_d", "i_ref_q")
    states = ("dt_w_g", "dt_w_t", "dt_theta") + (("dt_z_speed",) if integ else ())
    inputs = ("v_rc_d", "v_rc_q", "i_s_d", "i_s_q", "i_r_d", "i_r_q")
    return a, b, c, dd, states, inputs, outputs
