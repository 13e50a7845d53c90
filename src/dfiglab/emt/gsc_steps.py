"""EMT kernel steps of the grid-side converter (GSC, ``gsc.enabled``; docs/gsc.md).

Plain numba functions that the time loop of :mod:`dfiglab.emt.kernels` calls, every one
gated by ``p[P_GSC]`` (0 = off: the kernels then never call them, and the stator-only plant
runs exactly as before). Plant in the omega_1 frame, complex vectors, motor convention,
p.u. with time in seconds (docs/gsc.md, "Time domain")::

    psi_t = psi_s + l_g (i_s + i_f)                  (the state; i_s, i_r from psi_t - l_g i_f)
    d i_f/dt = (v_s - e_f - R_f i_f) / l_f - j w1 i_f            (L filter, l_f = L_f/omega_b)
    2 H_c v_dc d v_dc/dt = p_g - p_r,  p_g = e_f . i_f,  p_r = v_r . i_r          (DC link)
    v_s (1 + b) = A + b (e_f + R_f i_f + j w1 l_f i_f),  b = l_g (1 - c11 l_g) / l_f

``A = v_g - v_c - R_g i_g - l_g (c11 psi_t' + c12 psi_r' + j w1 i_g)`` with the grid current
``i_g = i_s + i_f`` and the flux derivatives psi' (which do not depend on v_s): the grid
equation ``v_s = v_g - v_c - R_g i_g - l_g (d/dt + j w1) i_g`` with
``d i_g/dt = c11 psi_t' + c12 psi_r' + (1 - c11 l_g) d i_f/dt`` and the filter equation for
``d i_f/dt``, solved for v_s (no algebraic loop). With ``b = 0``, ``i_f = 0`` this is the
stator-only formula of :mod:`dfiglab.emt.kernels`.
"""

from __future__ import annotations

import math

from dfiglab.emt.jit import jit
from dfiglab.emt.layout import (
    C_EA_D,
    C_EA_Q,
    C_XAC,
    C_XDC,
    C_XF_D,
    C_XF_Q,
    P_AC_ON,
    P_C11,
    P_C12,
    P_C22,
    P_CINV,
    P_GSC_OWN,
    P_HC2,
    P_IFQ_REF,
    P_KI_AC,
    P_KI_DC,
    P_KI_F,
    P_KP_AC,
    P_KP_DC,
    P_KP_F,
    P_LF,
    P_LG,
    P_NDELAY_F,
    P_PLL_LOGAMP,
    P_RF,
    P_RG,
    P_RS,
    P_TS,
    P_VAC_REF,
    P_W1,
    Y_IF_D,
    Y_IF_Q,
    Y_PSI_RD,
    Y_PSI_RQ,
    Y_PSI_TD,
    Y_PSI_TQ,
    Y_THETA_G,
    Y_VC_D,
    Y_VC_Q,
    Y_VDC,
    Y_XG2,
    Y_XPLL2,
)

__all__ = ["machine_currents", "gsc_frame", "gsc_grid_rhs", "gsc_node_rhs", "gsc_control"]


@jit()
def hold_through_delay(ctrl, c_d, c_q, buf, col, n, new_d, new_q):
    """The converter delay of n whole samples: ``ctrl[c_d], ctrl[c_q]`` (the voltage held
    over the next sample) <- the oldest entry of buffer columns ``col, col + 1``, which
    shift by one and take the new voltage (n = 0: the new voltage at once). Shared by the
    RSC (columns 0-1) and the GSC (columns 2-3)."""
    if n == 0:
        ctrl[c_d] = new_d
        ctrl[c_q] = new_q
        return
    ctrl[c_d] = buf[0, col]
    ctrl[c_q] = buf[0, col + 1]
    for m in range(n - 1):
        buf[m, col] = buf[m + 1, col]
        buf[m, col + 1] = buf[m + 1, col + 1]
    buf[n - 1, col] = new_d
    buf[n - 1, col + 1] = new_q


@jit()
def machine_currents(p, y, gsc):
    """(i_sd, i_sq, i_rd, i_rq) in the w1 frame from the fluxes: [i_s; i_r] = C [psi_t -
    l_g i_f; psi_r] (C = [[c11, c12], [c12, c22]]); ``gsc`` false (the kernel without the
    GSC): the stator-only expressions exactly."""
    c11, c12, c22 = p[P_C11], p[P_C12], p[P_C22]
    ptd = y[Y_PSI_TD]
    ptq = y[Y_PSI_TQ]
    if gsc:
        ptd = ptd - p[P_LG] * y[Y_IF_D]
        ptq = ptq - p[P_LG] * y[Y_IF_Q]
    return (c11 * ptd + c12 * y[Y_PSI_RD], c11 * ptq + c12 * y[Y_PSI_RQ],
            c12 * ptd + c22 * y[Y_PSI_RD], c12 * ptq + c22 * y[Y_PSI_RQ])


@jit()
def gsc_frame(p, y, th_rsc):
    """The GSC's control frame: (angle [rad], forward amplitude, back amplitude).

    The angle is the RSC's PLL angle ``th_rsc`` (``gsc.pll = shared``) or the GSC's own PLL
    angle (``own``). A quantity enters the frame as ``forward e^{-j theta} x``, a controller
    output returns as ``back e^{+j theta} u``: (e^{-rho}, e^{+rho}) for a PLL type with a
    log-amplitude estimate rho in its second filter state (``P_PLL_LOGAMP``, the
    symmetrical PLL; the RSC's ``Y_XPLL2`` or the own PLL's ``Y_XG2``), exactly (1.0, 1.0)
    for the SRF-PLLs (as :func:`dfiglab.emt.kernels.pll_frame_gains` for the RSC)."""
    own = p[P_GSC_OWN] != 0.0
    th = y[Y_THETA_G] if own else th_rsc
    if p[P_PLL_LOGAMP] == 0.0:
        return th, 1.0, 1.0
    rho = y[Y_XG2] if own else y[Y_XPLL2]
    return th, math.exp(-rho), math.exp(rho)


@jit()
def gsc_grid_rhs(p, y, dy, vgd, vgq, isd, isq):
    """Series capacitor and total-flux derivatives with the grid current i_s + i_f
    (``vgd, vgq`` the source minus the capacitor voltage). Returns the grid current."""
    w1 = p[P_W1]
    igd = isd + y[Y_IF_D]
    igq = isq + y[Y_IF_Q]
    dy[Y_VC_D] = p[P_CINV] * igd + w1 * y[Y_VC_Q]
    dy[Y_VC_Q] = p[P_CINV] * igq - w1 * y[Y_VC_D]
    dy[Y_PSI_TD] = vgd - p[P_RS] * isd - p[P_RG] * igd + w1 * y[Y_PSI_TQ]
    dy[Y_PSI_TQ] = vgq - p[P_RS] * isq - p[P_RG] * igq - w1 * y[Y_PSI_TD]
    return igd, igq


@jit()
def gsc_node_rhs(p, y, dy, vgd, vgq, igd, igq, ird, irq, vr_d, vr_q, ef_d, ef_q):
    """PCC voltage from the node equation, filter-current and DC-voltage derivatives.

    ``dy`` must hold the flux derivatives; (vgd, vgq) the source minus the capacitor
    voltage, (igd, igq) the grid current, (vr_d, vr_q) and (ef_d, ef_q) the held converter
    voltages. Returns (v_sd, v_sq) in the w1 frame."""
    w1, lg, lf, rf = p[P_W1], p[P_LG], p[P_LF], p[P_RF]
    c11, c12 = p[P_C11], p[P_C12]
    ifd, ifq = y[Y_IF_D], y[Y_IF_Q]
    # A: the grid equation with d i_g/dt minus its filter part (1 - c11 l_g) d i_f/dt
    dd = c11 * dy[Y_PSI_TD] + c12 * dy[Y_PSI_RD]
    dq = c11 * dy[Y_PSI_TQ] + c12 * dy[Y_PSI_RQ]
    ad = vgd - p[P_RG] * igd - lg * (dd - w1 * igq)
    aq = vgq - p[P_RG] * igq - lg * (dq + w1 * igd)
    b = lg * (1.0 - c11 * lg) / lf
    vsd = (ad + b * (ef_d + rf * ifd - w1 * lf * ifq)) / (1.0 + b)
    vsq = (aq + b * (ef_q + rf * ifq + w1 * lf * ifd)) / (1.0 + b)
    dy[Y_IF_D] = (vsd - ef_d - rf * ifd) / lf + w1 * ifq
    dy[Y_IF_Q] = (vsq - ef_q - rf * ifq) / lf - w1 * ifd
    p_g = ef_d * ifd + ef_q * ifq
    p_r = vr_d * ird + vr_q * irq
    dy[Y_VDC] = (p_g - p_r) / (p[P_HC2] * y[Y_VDC])
    return vsd, vsq


@jit()
def gsc_control(p, y, ctrl, buf, vsd, vsq, th_rsc):
    """The GSC's controller at a sample t_k (docs/gsc.md): measure i_f(t_k), v_dc(t_k) and
    v_s(t_k^-) in its frame; DC-voltage PI (Tustin) i_ref,d = G_dc (1 - v_dc); q reference
    constant (reactive_power) or i_ref,q = G_ac (V_ref - v_d^c) (ac_voltage); current PI
    (Tustin, no decoupling) on i_f^c - i_ref (i_f flows into the GSC); the new voltage
    rotated back with the angle of t_k and applied ``P_NDELAY_F`` samples later (buffer
    columns 2-3). Updates ``ctrl`` and ``buf``; returns (v_d^c, v_q^c) in the GSC frame
    (v_q^c drives an own PLL's sample step)."""
    ts = p[P_TS]
    th, amp_f, amp_b = gsc_frame(p, y, th_rsc)
    co, si = math.cos(th), math.sin(th)
    cf, sf = amp_f * co, amp_f * si
    ifd_c = cf * y[Y_IF_D] + sf * y[Y_IF_Q]
    ifq_c = -sf * y[Y_IF_D] + cf * y[Y_IF_Q]
    vd_c = cf * vsd + sf * vsq
    vq_c = -sf * vsd + cf * vsq
    # DC-voltage PI
    e_dc = 1.0 - y[Y_VDC]
    i_ref_d = (p[P_KP_DC] + 0.5 * p[P_KI_DC] * ts) * e_dc + ctrl[C_XDC]
    ctrl[C_XDC] += p[P_KI_DC] * ts * e_dc
    # q-axis reference
    if p[P_AC_ON] != 0.0:
        e_ac = p[P_VAC_REF] - vd_c
        i_ref_q = (p[P_KP_AC] + 0.5 * p[P_KI_AC] * ts) * e_ac + ctrl[C_XAC]
        ctrl[C_XAC] += p[P_KI_AC] * ts * e_ac
    else:
        i_ref_q = p[P_IFQ_REF]
    # current PI on i_f^c - i_ref
    kpt = p[P_KP_F] + 0.5 * p[P_KI_F] * ts
    ed = ifd_c - i_ref_d
    eq = ifq_c - i_ref_q
    ud = kpt * ed + ctrl[C_XF_D]
    uq = kpt * eq + ctrl[C_XF_Q]
    ctrl[C_XF_D] += p[P_KI_F] * ts * ed
    ctrl[C_XF_Q] += p[P_KI_F] * ts * eq
    # back to the w1 frame with the angle frozen at t_k, through the delay buffer
    hold_through_delay(ctrl, C_EA_D, C_EA_Q, buf, 2, int(p[P_NDELAY_F]),
                       amp_b * (co * ud - si * uq), amp_b * (si * ud + co * uq))
    return vd_c, vq_c

