"""EMT kernel steps of the two-mass drive train with the rotor speed as a state
(``drive_train.enabled``; docs/turbine.md eqs. (D1)-(D4), docs/simulator.md "Drive train").

Plain numba functions that the kernels of :mod:`dfiglab.emt.kernels` call only when they
are specialised with the drive train (``p[P_DRIVE]`` = 1): without it the slip stays the
parameter ``P_WSL`` and the kernel carries none of this code.

Continuous, inside the RK4 plant, in deviations from the operating point (the wind's
torque T_m is held: the deviation form is the large-signal two-mass model exactly, only
T_e is nonlinear)::

    w_sl = w_sl0 - w_b dw_g                                  (eq. (D1): slip follows speed)
    T_e  = w_b l_m (i_rd i_sq - i_rq i_sd)                    (eq. (D2), < 0 generating)
    dT_sh = K dtheta + D_sh (dw_t - dw_g)
    2 H_g dw_g' = (T_e - T_e0) + dT_sh - D_g dw_g             (eq. (D3))
    2 H_t dw_t' = -dT_sh - D_t dw_t,     dtheta' = w_b (dw_t - dw_g)

Discrete, at the control sample t_k, the torque reference from the sampled speed (eq.
(D4)): the MPPT curve T_0 (w_g / w_0)^2, a speed PI -(K_pw + K_iw/s) dw_g (Tustin, as the
current PI), or fixed; it sets the d-axis rotor current reference through
c = -L_s / (L_m V_sd0), or, with the outer loops, is the P loop's reference.
"""

from __future__ import annotations

from dfiglab.emt.jit import jit
from dfiglab.emt.layout import (
    C_ZW,
    P_DT_DG,
    P_DT_DSH,
    P_DT_DT,
    P_DT_HG2,
    P_DT_HT2,
    P_DT_K,
    P_DT_KIW,
    P_DT_KPW,
    P_DT_LM,
    P_DT_MODE,
    P_DT_TE0,
    P_DT_W0,
    P_DT_WB,
    P_TS,
    P_WSL,
    Y_DWG,
    Y_DWT,
    Y_TWIST,
)

__all__ = ["DT_FIXED", "DT_MPPT", "DT_SPEED_PI", "slip_with_speed", "electrical_torque",
           "drive_train_rhs", "torque_reference"]

DT_FIXED, DT_MPPT, DT_SPEED_PI = 0.0, 1.0, 2.0
"""Values of ``p[P_DT_MODE]``: ``drive_train.torque_control`` fixed, mppt, speed_pi."""


@jit()
def slip_with_speed(p, y):
    """w_sl = w_sl0 - w_b dw_g [rad/s] (eq. (D1))."""
    return p[P_WSL] - p[P_DT_WB] * y[Y_DWG]


@jit()
def electrical_torque(p, isd, isq, ird, irq):
    """T_e = w_b l_m (i_rd i_sq - i_rq i_sd) [p.u.] (eq. (D2)), any one frame."""
    return p[P_DT_LM] * (ird * isq - irq * isd)


@jit()
def drive_train_rhs(p, y, dy, isd, isq, ird, irq):
    """dy/dt of the speed deviations and the shaft twist (eq. (D3))."""
    dwg, dwt = y[Y_DWG], y[Y_DWT]
    dtsh = p[P_DT_K] * y[Y_TWIST] + p[P_DT_DSH] * (dwt - dwg)
    te = electrical_torque(p, isd, isq, ird, irq)
    dy[Y_DWG] = (te - p[P_DT_TE0] + dtsh - p[P_DT_DG] * dwg) / p[P_DT_HG2]
    dy[Y_DWT] = (-dtsh - p[P_DT_DT] * dwt) / p[P_DT_HT2]
    dy[Y_TWIST] = p[P_DT_WB] * (dwt - dwg)


@jit()
def torque_reference(p, ctrl, dwg):
    """dT_ref [p.u.] at t_k from the sampled speed deviation ``dwg`` (eq. (D4)): MPPT
    T_0 ((w_0 + dw)^2 / w_0^2 - 1), speed PI -(K_pw + K_iw/s) dw (Tustin, integrator
    ``ctrl[C_ZW]``), or 0 (fixed)."""
    mode = p[P_DT_MODE]
    if mode == DT_MPPT:
        r = 1.0 + dwg / p[P_DT_W0]
        return p[P_DT_TE0] * (r * r - 1.0)
    if mode == DT_SPEED_PI:
        ts, ki = p[P_TS], p[P_DT_KIW]
        u = (p[P_DT_KPW] + 0.5 * ki * ts) * dwg + ctrl[C_ZW]
        ctrl[C_ZW] += ki * ts * dwg
        return -u
    return 0.0
