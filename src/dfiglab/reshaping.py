"""Impedance-reshaping branch G_z (eqs. (11)-(14) of [1]_), vectorised over dq frequency.

The branch takes the control-frame stator voltage v_s^ctrl = (I - G_PLL^v) v_s and adds
G_z v_s^ctrl to the measured rotor current before the PI (Figs. 4-5), so the PI sees
``i_ref - (i_r^ctrl + G_z v_s^ctrl)``. In the admittance this replaces G_PLL^i by
``G_PLL^i - G_z (I - G_PLL^v)`` (docs/reshaping.md). Only the q column of G_z is non-zero.

Steady-state currents are replaced by references (I_rdref, I_rqref), which the controller
computes from P_ref, Q_ref and the operating point, so they equal I_rd0, I_rq0 here.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import numpy as np

from dfiglab.constants import RESHAPING_MODES

__all__ = ["g_hpf", "gz_q_column", "gz_dq", "compensation_dq"]


def g_hpf(case, s: np.ndarray) -> np.ndarray:
    """Second-order HPF of eq. (13): A s^2 / (s^2 + (w_HPF/Q) s + w_HPF^2)."""
    r = case.reshaping
    w = 2 * np.pi * r.hpf_cutoff_hz
    return r.hpf_gain * s**2 / (s**2 + (w / r.hpf_q) * s + w**2)


def _q_column_kernel(case, s: np.ndarray, mode: str) -> np.ndarray:
    """Scalar k(s) with G_z = [[0, -I_rqref k], [0, I_rdref k]].

    ideal (eq. (11)): (K_p s + K_i)/s^2
    gz1   (eq. (12)): G_HPF (K_p s + K_i)/s^2 = A (K_p s + K_i)/(s^2 + w s/Q + w^2)
          (simplified analytically: no pole at s = 0)
    gz2   (eq. (14)): K_p/(s + w_HPF)
    """
    kp, ki = case.pll_gains
    r = case.reshaping
    w = 2 * np.pi * r.hpf_cutoff_hz
    if mode == "ideal":
        return (kp * s + ki) / s**2
    if mode == "gz1":
        return r.hpf_gain * (kp * s + ki) / (s**2 + (w / r.hpf_q) * s + w**2)
    if mode == "gz2":
        return kp / (s + w)
    raise ValueError(f"reshaping: {mode!r} is not one of {RESHAPING_MODES[1:]}")


def gz_q_column(case, op, s: np.ndarray, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """(G_z^12, G_z^22) of Fig. 5 for ``mode`` in ideal|gz1|gz2."""
    k = _q_column_kernel(case, s, mode)
    return -op.i_rq0 * k, op.i_rd0 * k


def gz_dq(case, op, s: np.ndarray, mode: str) -> np.ndarray:
    """G_z as an (n, 2, 2) dq stack (eqs. (11), (12) or (14))."""
    g12, g22 = gz_q_column(case, op, s, mode)
    out = np.zeros(np.shape(s) + (2, 2), dtype=complex)
    out[..., 0, 1] = g12
    out[..., 1, 1] = g22
    return out


def compensation_dq(case, op, s: np.ndarray, mode: str) -> np.ndarray:
    """G_z (I - G_PLL^v): what the branch subtracts from G_PLL^i (docs/reshaping.md).

    With V_sq0 = 0, (I - G_PLL^v) = [[1, 0], [0, 1 - V_sd0 H_pll]] and
    1 - V_sd0 H_pll = s^2/(s^2 + V_sd0 (K_p s + K_i)). For the ideal G_z the s^2 cancels
    analytically and the product is exactly G_PLL^i (eq. (11)).
    """
    kp, ki = case.pll_gains
    if ki == 0.0:
        # the common s cancels: no 0/0 at s = 0 (dq), i.e. at exactly f_1 in alpha-beta
        pll_den = s + op.v_sd0 * kp
        ideal, s2_over_den = kp / pll_den, s / pll_den
    else:
        pll_den = s**2 + op.v_sd0 * (kp * s + ki)
        ideal, s2_over_den = (kp * s + ki) / pll_den, s**2 / pll_den
    if mode == "ideal":
        factor = ideal
    else:
        factor = _q_column_kernel(case, s, mode) * s2_over_den
    # G_z has only a q column, so the (1,2) entry of I - G^v meets its zero d column:
    # G_z (I - G^v) = [[0, g12 (1 - G^v_22)], [0, g22 (1 - G^v_22)]].
    out = np.zeros(np.shape(s) + (2, 2), dtype=complex)
    out[..., 0, 1] = -op.i_rq0 * factor
    out[..., 1, 1] = op.i_rd0 * factor
    return out
