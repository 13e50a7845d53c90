"""Divergence checks of the simulator's time loop (:mod:`dfiglab.emt.kernels`), plain
numba functions: what went beyond its bound at the sample t_k and after the RK4 step to
t_{k+1} (the ``Q_*`` codes of :mod:`dfiglab.emt.layout`; docs/simulator.md "Failure
handling and limits")."""

from __future__ import annotations

import math

from dfiglab.emt.gsc_steps import machine_currents
from dfiglab.emt.jit import jit
from dfiglab.emt.layout import (
    P_BOUND,
    P_FLUXBOUND,
    P_IFBOUND,
    P_SBOUND,
    P_VBOUND,
    P_VDCBOUND,
    P_WBOUND,
    Q_CTRL,
    Q_F_PLL,
    Q_F_PLL_GSC,
    Q_IF,
    Q_IR,
    Q_IS,
    Q_PSI_R,
    Q_PSI_T,
    Q_S,
    Q_VDC,
    Q_VS,
    ST_BOUND,
    ST_NONFINITE,
    ST_OK,
    Y_IF_D,
    Y_IF_Q,
    Y_PSI_RD,
    Y_PSI_RQ,
    Y_PSI_TD,
    Y_PSI_TQ,
    Y_VDC,
)

__all__ = ["bound_at_sample", "bound_after_step", "stop"]


@jit()
def stop(info, status, kept, what, k):
    """Fill ``info`` (status, samples whose records are kept, what failed, sample k of the
    failure) and return ``status``."""
    info[0] = status
    info[1] = kept
    info[2] = what
    info[3] = k
    return status


@jit()
def bound_at_sample(p, ctrl, vsd, vsq, isd, isq, dw, dwg, gsc_own):
    """At t_k: the ``Q_*`` code of the first of |v_s|, |v_s| |i_s|, the PLL frequency
    ``dw`` (and the GSC's own ``dwg``) and the controller states that is beyond its bound
    or not finite, else -1."""
    v2 = vsd * vsd + vsq * vsq
    if not (math.isfinite(vsd) and math.isfinite(vsq)) or v2 > p[P_VBOUND] * p[P_VBOUND]:
        return Q_VS
    if v2 * (isd * isd + isq * isq) > p[P_SBOUND] * p[P_SBOUND]:
        return Q_S
    if not math.isfinite(dw) or abs(dw) > p[P_WBOUND]:
        return Q_F_PLL
    if gsc_own and (not math.isfinite(dwg) or abs(dwg) > p[P_WBOUND]):
        return Q_F_PLL_GSC
    what = -1
    for m in range(ctrl.shape[0]):
        if not math.isfinite(ctrl[m]):
            what = Q_CTRL
    return what


@jit()
def bound_after_step(p, y, gsc):
    """At t_{k+1}: (ST_NONFINITE, state index) for the first state not finite, (ST_BOUND,
    ``Q_*``) for |i_s|, |i_r|, |psi_t|, |psi_r| (and with the GSC |i_f|, v_dc) beyond its
    bound, else (ST_OK, -1)."""
    for m in range(y.shape[0]):
        if not math.isfinite(y[m]):
            return ST_NONFINITE, m
    bound = p[P_BOUND]
    isd, isq, ird, irq = machine_currents(p, y, gsc)
    fb = p[P_FLUXBOUND]
    what = -1
    if isd * isd + isq * isq > bound * bound:
        what = Q_IS
    elif ird * ird + irq * irq > bound * bound:
        what = Q_IR
    elif y[Y_PSI_TD] * y[Y_PSI_TD] + y[Y_PSI_TQ] * y[Y_PSI_TQ] > fb * fb:
        what = Q_PSI_T
    elif y[Y_PSI_RD] * y[Y_PSI_RD] + y[Y_PSI_RQ] * y[Y_PSI_RQ] > fb * fb:
        what = Q_PSI_R
    elif gsc:
        if y[Y_IF_D] * y[Y_IF_D] + y[Y_IF_Q] * y[Y_IF_Q] > p[P_IFBOUND] * p[P_IFBOUND]:
            what = Q_IF
        elif not (p[P_VDCBOUND] * y[Y_VDC] > 1.0 and y[Y_VDC] < p[P_VDCBOUND]):
            what = Q_VDC
    return (ST_BOUND, what) if what >= 0 else (ST_OK, -1)
