"""Decoupling feed-forward of the rotor-side current controller (``current_control.decoupling``).

The paper's controller (eq. (5) of [1]_) is a PI on the rotor current error alone. Industrial
rotor-side controllers add the terms the PI would otherwise have to reject (docs/turbine.md,
eq. (F1)), computed from the measured rotor current and stator voltage in the PLL frame::

    v_rot = PI(e) + F_i i_r^c + F_v v_s^c,
    F_i = w_sl sigma l_r J          (cross-coupling j w_sl sigma L_r i_r),
    F_v = (L_m / L_s)(w_sl / w_1) I (stator-flux EMF j w_sl (L_m/L_s) psi_s, psi_s ~ v_s/(j w_1)),

with i_r^c = i_r - G^i v_s and v_s^c = (I - G^v) v_s the measurements rotated by the PLL
angle (eq. (6)); the output rotation is that of eq. (6) with the total V_r0. Small signal
(eq. (F2)): the current loop becomes G_c = G_i I - F_i and the PCC voltage gains the path
F_v (I - G^v), so with C = I - G_i^-1 F_i::

    W_c = (G_i^-1 I + G_d C Y_rr - G_i^-1 F F_v)^-1,
    P_c = C (G^i - Y_rs) + G_i^-1 (G^m + F_v (I - G^v))
    Y = Y_ss + G_d Y_sr W_c P_c      (eq. (8) with W, P replaced; eq. (F2'))

The term ``- G_i^-1 F F_v`` is the sample the controller's F_v reads (eq. (F2'),
docs/turbine.md): v_s(t_k^-), the left limit of a PCC voltage that steps with every hold
update of the converter voltage, ``v_s(t_k^-) = v_s + F u`` (u the controller output in the
system frame, v_r = G_d u) with the sampled PLL's ``F = D (e^{-(n_delay + 1/2) s T_s} - G_d)``
(:meth:`dfiglab.devices.pll.SampledSrfPll.measurement_feedthrough`, :func:`sample_feedthrough`),
whatever the PLL type; F(0) = 0, so the steady state is unchanged.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import numpy as np

from dfiglab.core.pade import pade_delay, pade_statespace
from dfiglab.devices.operating import case_grid_equivalent
from dfiglab.devices.pll import SampledSrfPll, pcc_jump_gain
from dfiglab.params import Case

__all__ = ["feed_forward_matrices", "decoupled", "sample_feedthrough", "sample_inductance",
           "sample_block_matrices"]

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def decoupled(case: Case) -> bool:
    """True when the case's current controller has the feed-forward terms."""
    return case.current_control.decoupling != "none"


def feed_forward_matrices(case: Case) -> tuple[np.ndarray, np.ndarray]:
    """(F_i, F_v) of eq. (F1), each (2, 2) [p.u. rotor voltage per p.u. current / voltage];
    zeros with ``current_control.decoupling = "none"``."""
    if not decoupled(case):
        return np.zeros((2, 2)), np.zeros((2, 2))
    m, wb = case.machine, case.bases.omega_rad_s
    wsl = 2 * np.pi * m.slip_frequency_hz
    f_i = wsl * m.sigma * (m.l_r_pu / wb) * J
    f_v = (m.l_m_pu / m.l_s_pu) * (wsl / case.omega1) * np.eye(2)
    return f_i, f_v


def sample_inductance(case: Case, l_g: float | None) -> float:
    """l_g [p.u. s] behind the sample of eq. (F2'): the grid element's series inductance
    (without a series capacitor, whose voltage does not jump); None: the case's Thevenin line."""
    return case_grid_equivalent(case).inductance_pu_s if l_g is None else l_g


def sample_feedthrough(case: Case, s: np.ndarray, gd: np.ndarray, l_g: float) -> np.ndarray:
    """F (n,) of eq. (F2'): the sample v_s(t_k^-) = v_s + F u that F_v multiplies.

    The sampled PLL's measurement feedthrough ``D (e^{-(n_delay + 1/2) s T_s} - G_d)``
    (:meth:`dfiglab.devices.pll.SampledSrfPll.measurement_feedthrough`; D of
    :func:`dfiglab.devices.pll.pcc_jump_gain`). With ``converter.delay_model = "pade"`` the
    held voltage is G_d times the Pade approximation of the half sample,
    ``F = D G_d (P_{T_s/2} - 1)``, the form the state space realises
    (:func:`sample_block_matrices`); with the exact delay both forms are the same.

    Parameters
    ----------
    case : Case
    s : ndarray, shape (n,)
        Complex dq frequencies [rad/s].
    gd : ndarray, shape (n,)
        The converter delay G_d at ``s`` (:func:`dfiglab.devices.dfig.delay`).
    l_g : float
        The grid element's series inductance [p.u. s] (without a series capacitor).

    Returns
    -------
    ndarray, shape (n,)
        [p.u. PCC voltage per p.u. controller output]; 0 at s = 0.
    """
    s = np.asarray(s, dtype=complex)
    cv = case.converter
    if cv.delay_model != "pade":
        return SampledSrfPll().measurement_feedthrough(case, s, gd, l_g)
    return pcc_jump_gain(case, l_g) * gd * (pade_delay(s, 0.5 * cv.sample_time_s,
                                                       cv.pade_order) - 1.0)


def sample_block_matrices(case: Case, l_g: float):
    """(A, B, C, D) of eq. (F2')'s sample in the state space: inputs (v_s, v_r^conv) (the
    PCC voltage and the converter's delayed output G_d u, d and q), output the sample
    v_s(t_k^-) = v_s + D (P_{T_s/2} v_r^conv - v_r^conv); states the order-n Pade of the
    half sample per axis (``converter.pade_order``; :func:`sample_feedthrough`)."""
    n = case.converter.pade_order
    a1, b1, c1, d1 = pade_statespace(0.5 * case.converter.sample_time_s, n)
    gain = pcc_jump_gain(case, l_g)
    i2 = np.eye(2)
    a, b2 = np.kron(i2, a1), np.kron(i2, b1)
    b = np.hstack([np.zeros((2 * n, 2)), b2])
    c = gain * np.kron(i2, c1)
    d = np.hstack([i2, gain * (d1 - 1.0) * i2])
    return a, b, c, d
