"""Record rows of the simulator's time loop (:mod:`dfiglab.emt.kernels`), plain numba
functions: the decimated row ``out[r]`` (w1 frame, columns ``R_*`` of
:mod:`dfiglab.emt.layout`) and the full-rate stationary-frame row ``rec[j]`` (v_s, i_s
and, with the GSC, i_f as alpha, beta pairs) at the sample t_k."""

from __future__ import annotations

import math

from dfiglab.emt.jit import jit
from dfiglab.emt.layout import (
    C_VA_D,
    C_VA_Q,
    P_DT_W0,
    P_W1,
    R_DW,
    R_EFD,
    R_EFQ,
    R_G12,
    R_G22,
    R_IFD,
    R_IFQ,
    R_IRD,
    R_IRQ,
    R_ISD,
    R_ISQ,
    R_THETA,
    R_THETA_SL,
    R_VDC,
    R_VRD,
    R_VRQ,
    R_VSD,
    R_VSQ,
    R_VSQ_CTRL,
    R_WG,
    R_WT,
    Y_DWG,
    Y_DWT,
    Y_IF_D,
    Y_IF_Q,
    Y_THETA_SL,
    Y_VDC,
)

__all__ = ["record_row", "stationary_row"]


@jit()
def record_row(out, r, p, y, ctrl, vsd, vsq, isd, isq, ird, irq, th, dw, vq_c, g12, g22,
               gsc, ef_d, ef_q, drive):
    """``out[r]`` <- the measurements and controller values of t_k (with the GSC its
    current, DC voltage and applied voltage; with the drive train the two speeds)."""
    out[r, R_VSD] = vsd
    out[r, R_VSQ] = vsq
    out[r, R_ISD] = isd
    out[r, R_ISQ] = isq
    out[r, R_IRD] = ird
    out[r, R_IRQ] = irq
    out[r, R_THETA] = th
    out[r, R_DW] = dw
    out[r, R_THETA_SL] = y[Y_THETA_SL]
    out[r, R_VRD] = ctrl[C_VA_D]
    out[r, R_VRQ] = ctrl[C_VA_Q]
    out[r, R_VSQ_CTRL] = vq_c
    out[r, R_G12] = g12
    out[r, R_G22] = g22
    if gsc:
        out[r, R_IFD] = y[Y_IF_D]
        out[r, R_IFQ] = y[Y_IF_Q]
        out[r, R_VDC] = y[Y_VDC]
        out[r, R_EFD] = ef_d
        out[r, R_EFQ] = ef_q
    if drive:
        out[r, R_WG] = p[P_DT_W0] + y[Y_DWG]
        out[r, R_WT] = p[P_DT_W0] + y[Y_DWT]


@jit()
def stationary_row(rec, j, p, t, y, vsd, vsq, isd, isq, gsc):
    """``rec[j]`` <- v_s, i_s (and i_f with the GSC) of t_k in the stationary frame."""
    wt = p[P_W1] * t
    cw, sw = math.cos(wt), math.sin(wt)
    rec[j, 0] = cw * vsd - sw * vsq
    rec[j, 1] = sw * vsd + cw * vsq
    rec[j, 2] = cw * isd - sw * isq
    rec[j, 3] = sw * isd + cw * isq
    if gsc:
        rec[j, 4] = cw * y[Y_IF_D] - sw * y[Y_IF_Q]
        rec[j, 5] = sw * y[Y_IF_D] + cw * y[Y_IF_Q]
