"""Numba kernel of the network EMT: many turbines, the network's branches, capacitors and
sources in one fixed-step RK4 (docs/networks.md, "Time domain").

Method. All quantities are complex vectors x = x_d + j x_q in the common frame rotating at
omega_1 (the frame of the load flow: the sources' EMFs at their angles), p.u. on the system
base with time in seconds. The states are

* per turbine: its stator and rotor fluxes, PLL and controller states (the single-turbine
  slots of :mod:`dfiglab.emt.layout`, with no grid inside: ``P_LG = P_RG = P_CINV = 0``);
* per branch (line, transformer, source, filter): its inductor current i_b and the voltage
  v_c of its series capacitor;
* per bus with shunt capacitance (pi cables, banks): its voltage.

Every inductive element (a branch, or a turbine's stator seen through its transient
inductance) obeys ``di_j/dt = g_j u_j + h_j`` with u_j the voltage across it (``v_a / t -
v_b`` for a branch, the bus voltage for a turbine), g_j = 1/L_b or ``scale c11`` and h_j
everything else (resistance, capacitor voltage, EMF, rotation, the rotor's flux change).
The voltage of a bus without capacitance is algebraic: Kirchhoff's current law there,
differentiated, ``sum_j a_nj di_j/dt = 0``, is the nodal equation ``M v_A = -sum_j a_nj (h_j +
g_j u_j^known)`` with the constant matrix ``M = A_A G A_A^T`` (a conductance matrix of the
inverse inductances). M changes only with the topology (a breaker, a trip): it is factorised
once per topology (Cholesky in a minimum-degree order, no fill on a radial farm), so one
right-hand side costs O(number of elements). RK4 keeps the linear invariant (every stage
satisfies the current law), so the currents stay consistent to round-off.

A one-turbine network is, on that invariant, a linear change of variables of the
single-turbine plant of :mod:`dfiglab.emt.kernels` (psi_t = psi_s + l_g i_s); RK4 commutes
with linear maps, so both give the same waveforms to round-off.

The control step per turbine is that of the single-turbine kernel (the same order of
operations): measurement at t_k, PLL frame, reshaping branch, Tustin PI, the delay through
:func:`~dfiglab.emt.gsc_steps.hold_through_delay`, the PLL's sample step. The PLL types are
dispatched per turbine by a slot number (``TI_PLL``); the slots ``PLL_RHS_k`` /
``PLL_SAMPLE_k`` are rebound per set of PLL types by :func:`network_kernels_for` (numba
compiles each set once and caches it on disk).
"""

from __future__ import annotations

import hashlib
import math
import types as _pytypes
from dataclasses import dataclass

import numpy as np

from dfiglab.emt.gsc_steps import hold_through_delay, machine_currents
from dfiglab.emt.jit import jit
from dfiglab.emt.kernels import pll_frame_gains
from dfiglab.emt.layout import (
    C_F1,
    C_F2,
    C_VA_D,
    C_VA_Q,
    C_XI_D,
    C_XI_Q,
    P_A1,
    P_A2,
    P_B0,
    P_B1,
    P_B2,
    P_BOUND,
    P_C11,
    P_C12,
    P_FLUXBOUND,
    P_G12,
    P_G22,
    P_IRD_REF,
    P_IRQ_REF,
    P_ITRIP,
    P_KI_I,
    P_KP_I,
    P_NDELAY,
    P_PLL0,
    P_RR,
    P_RS,
    P_SBOUND,
    P_VBOUND,
    P_VLIM,
    P_WBOUND,
    P_WSL,
    Q_CTRL,
    Q_F_PLL,
    Q_IR,
    Q_IS,
    Q_PSI_R,
    Q_PSI_T,
    Q_S,
    Q_VS,
    R_DW,
    R_G12,
    R_G22,
    R_IRD,
    R_IRQ,
    R_ISD,
    R_ISQ,
    R_THETA,
    R_THETA_SL,
    R_VRD,
    R_VRQ,
    R_VSD,
    R_VSQ,
    R_VSQ_CTRL,
    ST_BOUND,
    ST_NONFINITE,
    ST_OK,
    ST_TRIP,
    Y_PSI_RD,
    Y_PSI_RQ,
    Y_PSI_TD,
    Y_PSI_TQ,
    Y_THETA,
    Y_THETA_SL,
    Y_VC_D,
    Y_VC_Q,
    Y_XPLL,
    Y_XPLL2,
    Y_XPLL3,
)
from dfiglab.emt.network.layout import (
    BF_CLOSED,
    BF_COEF_A,
    BF_ELAST,
    BF_G,
    BF_R,
    BI_A,
    BI_B,
    BI_SRC,
    BUS_CINV,
    EK_BUS,
    EK_TURBINE,
    TI_BUS,
    TI_ON,
    TI_PLL,
)
from dfiglab.emt.pll_steps import no_sample_update, srf_continuous_rhs, wrap_angle

__all__ = ["NetworkKernels", "network_kernels_for", "solve_factored"]

# --- the PLL slots (rebound per set of PLL types by network_kernels_for) -------------------
PLL_RHS_0 = PLL_RHS_1 = PLL_RHS_2 = srf_continuous_rhs
PLL_SAMPLE_0 = PLL_SAMPLE_1 = PLL_SAMPLE_2 = no_sample_update


@jit()
def solve_factored(ptr, idx, val, diag, b):
    """Solve (L L^T) x = b in place for the two columns of ``b`` (n, 2): L lower
    triangular, its strictly lower part by rows (``ptr``, ``idx``, ``val``), its diagonal
    ``diag``. O(nnz(L))."""
    n = diag.shape[0]
    for i in range(n):
        sd, sq = b[i, 0], b[i, 1]
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            sd -= val[k] * b[j, 0]
            sq -= val[k] * b[j, 1]
        b[i, 0] = sd / diag[i]
        b[i, 1] = sq / diag[i]
    for i in range(n - 1, -1, -1):
        b[i, 0] /= diag[i]
        b[i, 1] /= diag[i]
        for k in range(ptr[i], ptr[i + 1]):
            j = idx[k]
            b[j, 0] -= val[k] * b[i, 0]
            b[j, 1] -= val[k] * b[i, 1]


# --- templates (specialised per set of PLL types) -------------------------------------------
def _pll_rhs(slot, th, x1, x2, x3, vsd, vsq, p, q):
    """The continuous PLL step of PLL slot ``slot`` (parameters ``p[q : q + 6]``)."""
    if slot == 0:
        return PLL_RHS_0(th, x1, x2, x3, vsd, vsq, p[q], p[q + 1], p[q + 2], p[q + 3],
                         p[q + 4], p[q + 5])
    if slot == 1:
        return PLL_RHS_1(th, x1, x2, x3, vsd, vsq, p[q], p[q + 1], p[q + 2], p[q + 3],
                         p[q + 4], p[q + 5])
    return PLL_RHS_2(th, x1, x2, x3, vsd, vsq, p[q], p[q + 1], p[q + 2], p[q + 3],
                     p[q + 4], p[q + 5])


def _pll_sample(slot, th, x1, x2, x3, vq_c, vsd, vsq, p, q, ts):
    """The sample step of PLL slot ``slot``."""
    if slot == 0:
        return PLL_SAMPLE_0(th, x1, x2, x3, vq_c, vsd, vsq, p[q], p[q + 1], p[q + 2],
                            p[q + 3], p[q + 4], p[q + 5], ts)
    if slot == 1:
        return PLL_SAMPLE_1(th, x1, x2, x3, vq_c, vsd, vsq, p[q], p[q + 1], p[q + 2],
                            p[q + 3], p[q + 4], p[q + 5], ts)
    return PLL_SAMPLE_2(th, x1, x2, x3, vq_c, vsd, vsq, p[q], p[q + 1], p[q + 2],
                        p[q + 3], p[q + 4], p[q + 5], ts)


def _known_voltages(xn, bus_f, bus_alg, ob_v, v, rhs):
    """v <- the capacitive buses' state voltages (0 at the algebraic ones); rhs <- 0."""
    for n in range(bus_f.shape[0]):
        if bus_alg[n] < 0:
            v[n, 0] = xn[ob_v + 2 * n]
            v[n, 1] = xn[ob_v + 2 * n + 1]
        else:
            v[n, 0] = 0.0
            v[n, 1] = 0.0
    rhs[:, :] = 0.0


def _across(br_i, br_f, j, v):
    """Voltage across branch j, v_a / t - v_b (ground: 0)."""
    a, b = br_i[j, BI_A], br_i[j, BI_B]
    c = br_f[j, BF_COEF_A]
    ud, uq = c * v[a, 0], c * v[a, 1]
    if b >= 0:
        ud -= v[b, 0]
        uq -= v[b, 1]
    return ud, uq


def _branch_h(xn, br_i, br_f, emf, j, nb, w1):
    """h_j of branch j: (-R i - v_c - E) / L - j w1 i."""
    g = br_f[j, BF_G]
    idd, iq = xn[2 * j], xn[2 * j + 1]
    ed = xn[2 * (nb + j)]
    eq = xn[2 * (nb + j) + 1]
    s = br_i[j, BI_SRC]
    if s >= 0:
        ed += emf[s, 0]
        eq += emf[s, 1]
    r = br_f[j, BF_R]
    return g * (-r * idd - ed) + w1 * iq, g * (-r * iq - eq) - w1 * idd


def _turbine_h(p, y, vr_d, vr_q, scale, w1, dy):
    """h of a turbine's stator current (system base) and its rotor-flux derivative (into
    ``dy``): d(scale i_s)/dt = scale c11 v + h, h = scale (c11 (-R_s i_s - j w1 psi_s) +
    c12 dpsi_r/dt)."""
    isd, isq, ird, irq = machine_currents(p, y, False)
    wsl = p[P_WSL]
    dy[Y_PSI_RD] = vr_d - p[P_RR] * ird + wsl * y[Y_PSI_RQ]
    dy[Y_PSI_RQ] = vr_q - p[P_RR] * irq - wsl * y[Y_PSI_RD]
    c11, c12 = p[P_C11], p[P_C12]
    hd = c11 * (-p[P_RS] * isd + w1 * y[Y_PSI_TQ]) + c12 * dy[Y_PSI_RD]
    hq = c11 * (-p[P_RS] * isq - w1 * y[Y_PSI_TD]) + c12 * dy[Y_PSI_RQ]
    return scale * hd, scale * hq, isd, isq


def _network_rhs(xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg, fac_ptr,
                 fac_idx, fac_val, fac_diag, w1, dxn, dY, v, w, rhs):
    """dxn/dt, dY/dt of the network and its turbines; ``v`` (n_bus, 2) <- the bus voltages
    (the algebraic ones from the factorised nodal equation). ``w`` (n_branch, 2) and
    ``rhs`` (n_algebraic, 2) are scratch."""
    nb = br_i.shape[0]
    nbus = bus_f.shape[0]
    ob_v = 4 * nb
    _known_voltages(xn, bus_f, bus_alg, ob_v, v, rhs)
    # h of every closed branch, and its part of the nodal right-hand side
    for j in range(nb):
        if br_f[j, BF_CLOSED] == 0.0:
            continue
        hd, hq = _branch_h(xn, br_i, br_f, emf, j, nb, w1)
        w[j, 0], w[j, 1] = hd, hq
        ud, uq = _across(br_i, br_f, j, v)
        g = br_f[j, BF_G]
        a, b = br_i[j, BI_A], br_i[j, BI_B]
        ka = bus_alg[a]
        if ka >= 0:
            c = br_f[j, BF_COEF_A]
            rhs[ka, 0] -= c * (hd + g * ud)
            rhs[ka, 1] -= c * (hq + g * uq)
        if b >= 0 and bus_alg[b] >= 0:
            rhs[bus_alg[b], 0] += hd + g * ud
            rhs[bus_alg[b], 1] += hq + g * uq
    # the turbines' stator currents (h kept in dY's stator slots until v is known)
    for m in range(tb_i.shape[0]):
        if tb_i[m, TI_ON] == 0:
            continue
        hd, hq, isd, isq = _turbine_h(P[m], Y[m], CTRL[m, C_VA_D], CTRL[m, C_VA_Q],
                                      tb_scale[m], w1, dY[m])
        n = tb_i[m, TI_BUS]
        k = bus_alg[n]
        if k >= 0:
            g = tb_scale[m] * P[m, P_C11]
            rhs[k, 0] -= hd + g * v[n, 0]
            rhs[k, 1] -= hq + g * v[n, 1]
    solve_factored(fac_ptr, fac_idx, fac_val, fac_diag, rhs)
    for n in range(nbus):
        if bus_alg[n] >= 0:
            v[n, 0] = rhs[bus_alg[n], 0]
            v[n, 1] = rhs[bus_alg[n], 1]
    _network_derivatives(xn, br_i, br_f, bus_f, bus_alg, tb_i, tb_scale, Y, P, w1, dxn, v, w)
    _turbine_derivatives(Y, P, tb_i, w1, dY, v)


def _network_derivatives(xn, br_i, br_f, bus_f, bus_alg, tb_i, tb_scale, Y, P, w1, dxn, v, w):
    """Branch currents, series-capacitor and capacitive-bus voltages (v known)."""
    nb = br_i.shape[0]
    ob_v = 4 * nb
    for n in range(bus_f.shape[0]):
        dxn[ob_v + 2 * n] = 0.0
        dxn[ob_v + 2 * n + 1] = 0.0
    for j in range(nb):
        o, oc = 2 * j, 2 * (nb + j)
        if br_f[j, BF_CLOSED] == 0.0:
            dxn[o] = dxn[o + 1] = dxn[oc] = dxn[oc + 1] = 0.0
            continue
        ud, uq = _across(br_i, br_f, j, v)
        g = br_f[j, BF_G]
        dxn[o] = w[j, 0] + g * ud
        dxn[o + 1] = w[j, 1] + g * uq
        el = br_f[j, BF_ELAST]
        dxn[oc] = el * xn[o] + w1 * xn[oc + 1]
        dxn[oc + 1] = el * xn[o + 1] - w1 * xn[oc]
        a, b = br_i[j, BI_A], br_i[j, BI_B]       # injections into capacitive buses
        if bus_alg[a] < 0:
            c = br_f[j, BF_COEF_A]
            dxn[ob_v + 2 * a] -= c * xn[o]
            dxn[ob_v + 2 * a + 1] -= c * xn[o + 1]
        if b >= 0 and bus_alg[b] < 0:
            dxn[ob_v + 2 * b] += xn[o]
            dxn[ob_v + 2 * b + 1] += xn[o + 1]
    for m in range(tb_i.shape[0]):
        n = tb_i[m, TI_BUS]
        if tb_i[m, TI_ON] == 0 or bus_alg[n] >= 0:
            continue
        isd, isq, _, _ = machine_currents(P[m], Y[m], False)
        dxn[ob_v + 2 * n] -= tb_scale[m] * isd
        dxn[ob_v + 2 * n + 1] -= tb_scale[m] * isq
    for n in range(bus_f.shape[0]):
        if bus_alg[n] < 0:
            ci = bus_f[n, BUS_CINV]
            o = ob_v + 2 * n
            dd = ci * dxn[o] + w1 * xn[o + 1]
            dxn[o + 1] = ci * dxn[o + 1] - w1 * xn[o]
            dxn[o] = dd


def _turbine_derivatives(Y, P, tb_i, w1, dY, v):
    """Stator flux (eq. (1), the bus voltage at its terminal), PLL, slip angle."""
    for m in range(tb_i.shape[0]):
        dy = dY[m]
        if tb_i[m, TI_ON] == 0:
            dy[:] = 0.0
            continue
        p, y = P[m], Y[m]
        n = tb_i[m, TI_BUS]
        vsd, vsq = v[n, 0], v[n, 1]
        isd, isq, _, _ = machine_currents(p, y, False)
        dy[Y_PSI_TD] = vsd - p[P_RS] * isd + w1 * y[Y_PSI_TQ]
        dy[Y_PSI_TQ] = vsq - p[P_RS] * isq - w1 * y[Y_PSI_TD]
        (dy[Y_THETA], dy[Y_XPLL], dy[Y_XPLL2], dy[Y_XPLL3]) = _pll_rhs(
            tb_i[m, TI_PLL], y[Y_THETA], y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3], vsd, vsq, p,
            P_PLL0)
        dy[Y_THETA_SL] = p[P_WSL]
        dy[Y_VC_D] = dy[Y_VC_Q] = 0.0           # no grid inside a network turbine


def _rk4(ts, nsub, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg, fac_ptr,
         fac_idx, fac_val, fac_diag, w1, kn, kY, tmpn, tmpY, accn, accY, v, w, rhs):
    """Fixed-step RK4 over one sample in ``nsub`` substeps (rotor voltages held)."""
    h = ts / nsub
    for _ in range(nsub):
        for stage in range(4):
            if stage == 0:
                _network_rhs(xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f,
                             bus_alg, fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, v, w,
                             rhs)
            else:
                _network_rhs(tmpn, tmpY, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f,
                             bus_alg, fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, v, w,
                             rhs)
            _accumulate(stage, kn, kY, accn, accY)
            if stage < 3:
                _stage(xn, Y, h if stage == 2 else 0.5 * h, kn, kY, tmpn, tmpY)
        _stage(xn, Y, h / 6.0, accn, accY, xn, Y)


def _stage(xn, Y, c, kn, kY, outn, outY):
    """out <- x + c k (network and turbine states; ``out`` may be ``x``)."""
    for i in range(xn.shape[0]):
        outn[i] = xn[i] + c * kn[i]
    for m in range(Y.shape[0]):
        for i in range(Y.shape[1]):
            outY[m, i] = Y[m, i] + c * kY[m, i]


def _accumulate(stage, kn, kY, accn, accY):
    """acc <- k1 + 2 k2 + 2 k3 + k4, stage by stage."""
    wgt = 1.0 if stage == 0 or stage == 3 else 2.0
    first = stage == 0
    for i in range(kn.shape[0]):
        accn[i] = wgt * kn[i] + (0.0 if first else accn[i])
    for m in range(kY.shape[0]):
        for i in range(kY.shape[1]):
            accY[m, i] = wgt * kY[m, i] + (0.0 if first else accY[m, i])


def _rsc_sample(p, y, ctrl, buf, vsd, vsq, slot, ts, rec):
    """The rotor-side controller of one turbine at t_k (as the single-turbine kernel):
    currents, trip, PLL frame, reshaping branch (eqs. (12)-(14)), Tustin current PI with
    the optional voltage limit, the delayed hold, then the PLL's sample step. ``rec``
    (N_REC,) <- the record row. Returns ST_OK or ST_TRIP."""
    isd, isq, ird, irq = machine_currents(p, y, False)
    if ird * ird + irq * irq > p[P_ITRIP] * p[P_ITRIP]:
        return ST_TRIP
    kpi, kii = p[P_KP_I], p[P_KI_I]
    kp_tustin = kpi + 0.5 * kii * ts
    th = y[Y_THETA]
    co, si = math.cos(th), math.sin(th)
    amp_f, amp_b = pll_frame_gains(p, y)
    cf, sf = amp_f * co, amp_f * si
    vq_c = -sf * vsd + cf * vsq
    ird_c = cf * ird + sf * irq
    irq_c = -sf * ird + cf * irq
    g = p[P_B0] * vq_c + ctrl[C_F1]
    ctrl[C_F1] = p[P_B1] * vq_c - p[P_A1] * g + ctrl[C_F2]
    ctrl[C_F2] = p[P_B2] * vq_c - p[P_A2] * g
    g12 = p[P_G12] * g
    g22 = p[P_G22] * g
    ed = p[P_IRD_REF] - (ird_c + g12)
    eq = p[P_IRQ_REF] - (irq_c + g22)
    ud = kp_tustin * ed + ctrl[C_XI_D]
    uq = kp_tustin * eq + ctrl[C_XI_Q]
    umag = math.sqrt(ud * ud + uq * uq)
    if umag > p[P_VLIM]:
        ud *= p[P_VLIM] / umag
        uq *= p[P_VLIM] / umag
    else:
        ctrl[C_XI_D] += kii * ts * ed
        ctrl[C_XI_Q] += kii * ts * eq
    hold_through_delay(ctrl, C_VA_D, C_VA_Q, buf, 0, int(p[P_NDELAY]),
                       amp_b * (co * ud - si * uq), amp_b * (si * ud + co * uq))
    dw, y[Y_THETA], y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3] = _pll_sample(
        slot, th, y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3], vq_c, vsd, vsq, p, P_PLL0, ts)
    rec[R_VSD], rec[R_VSQ], rec[R_ISD], rec[R_ISQ] = vsd, vsq, isd, isq
    rec[R_IRD], rec[R_IRQ], rec[R_THETA], rec[R_DW] = ird, irq, th, dw
    rec[R_THETA_SL], rec[R_VRD], rec[R_VRQ] = y[Y_THETA_SL], ctrl[C_VA_D], ctrl[C_VA_Q]
    rec[R_VSQ_CTRL], rec[R_G12], rec[R_G22] = vq_c, g12, g22
    return ST_OK


def _bounds_at_sample(p, ctrl, rec):
    """Divergence of one turbine at t_k: |v_s|, |S|, PLL frequency, controller finite
    (-1: none, else the Q_* code)."""
    vsd, vsq = rec[R_VSD], rec[R_VSQ]
    v2 = vsd * vsd + vsq * vsq
    i2 = rec[R_ISD] * rec[R_ISD] + rec[R_ISQ] * rec[R_ISQ]
    dw = rec[R_DW]
    if not (math.isfinite(vsd) and math.isfinite(vsq)) or v2 > p[P_VBOUND] * p[P_VBOUND]:
        return Q_VS
    if v2 * i2 > p[P_SBOUND] * p[P_SBOUND]:
        return Q_S
    if not math.isfinite(dw) or abs(dw) > p[P_WBOUND]:
        return Q_F_PLL
    for m in range(ctrl.shape[0]):
        if not math.isfinite(ctrl[m]):
            return Q_CTRL
    return -1


def _bounds_after_step(p, y):
    """Divergence of one turbine at t_{k+1}: a state not finite (its index), |i_s|, |i_r|,
    the fluxes (Q_* code); -1: none."""
    for m in range(y.shape[0]):
        if not math.isfinite(y[m]):
            return m
    isd, isq, ird, irq = machine_currents(p, y, False)
    bound, fb = p[P_BOUND], p[P_FLUXBOUND]
    if isd * isd + isq * isq > bound * bound:
        return Q_IS
    if ird * ird + irq * irq > bound * bound:
        return Q_IR
    if y[Y_PSI_TD] * y[Y_PSI_TD] + y[Y_PSI_TQ] * y[Y_PSI_TQ] > fb * fb:
        return Q_PSI_T
    if y[Y_PSI_RD] * y[Y_PSI_RD] + y[Y_PSI_RQ] * y[Y_PSI_RQ] > fb * fb:
        return Q_PSI_R
    return -1


def _fail(info, status, k_kept, what, k, kind, element):
    info[0], info[1], info[2], info[3], info[4], info[5] = (status, k_kept, what, k, kind,
                                                            element)
    return status


def _run_samples(xn, Y, CTRL, BUF, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg,
                 fac_ptr, fac_idx, fac_val, fac_diag, w1, ts, nsub, v_bound, k_start,
                 n_samples, dec, rec_t, rec_b, rec_br, out_t, out_b, out_br, info):
    """Advance the network and every turbine's controller by ``n_samples`` samples.

    At each t_k: the bus voltages from the nodal equation (left limit, rotor voltages of
    the previous interval); every in-service turbine's controller (:func:`_rsc_sample`);
    records every ``dec``-th sample (turbines ``rec_t``: the single-turbine R_* columns;
    buses ``rec_b``: v_d, v_q; branches ``rec_br``: i_d, i_q); divergence at t_k (each
    turbine's bounds, every bus |v| <= ``v_bound``); then RK4 over [t_k, t_k + T_s] and
    divergence at t_{k+1} (every state finite, each turbine's current and flux bounds).
    ``info`` (N_INFO,) as :mod:`dfiglab.emt.network.layout`. Returns the status."""
    nt = tb_i.shape[0]
    nbus = bus_f.shape[0]
    nb = br_i.shape[0]
    nx = xn.shape[0]
    kn = np.zeros(nx)
    tmpn = np.zeros(nx)
    accn = np.zeros(nx)
    kY = np.zeros(Y.shape)
    tmpY = np.zeros(Y.shape)
    accY = np.zeros(Y.shape)
    v = np.zeros((nbus, 2))
    w = np.zeros((nb, 2))
    rhs = np.zeros((fac_diag.shape[0], 2))
    rec = np.zeros((nt, out_t.shape[2]))
    slot_of = np.full(nt, -1)
    for s in range(rec_t.shape[0]):
        slot_of[rec_t[s]] = s
    for i in range(n_samples):
        k = k_start + i
        _network_rhs(xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg,
                     fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, v, w, rhs)
        for m in range(nt):
            if tb_i[m, TI_ON] == 0:
                continue
            p = P[m]
            n = tb_i[m, TI_BUS]
            if _rsc_sample(p, Y[m], CTRL[m], BUF[m], v[n, 0], v[n, 1], tb_i[m, TI_PLL], ts,
                           rec[m]) != ST_OK:
                return _fail(info, ST_TRIP, k, -1, k, EK_TURBINE, m)
        if k % dec == 0:
            r = k // dec
            for s in range(rec_t.shape[0]):
                out_t[r, s, :] = rec[rec_t[s]]
            for s in range(rec_b.shape[0]):
                out_b[r, s, 0] = v[rec_b[s], 0]
                out_b[r, s, 1] = v[rec_b[s], 1]
            for s in range(rec_br.shape[0]):
                out_br[r, s, 0] = xn[2 * rec_br[s]]
                out_br[r, s, 1] = xn[2 * rec_br[s] + 1]
        for m in range(nt):
            if tb_i[m, TI_ON] != 0:
                what = _bounds_at_sample(P[m], CTRL[m], rec[m])
                if what >= 0:
                    return _fail(info, ST_BOUND, k + 1, what, k, EK_TURBINE, m)
        for n in range(nbus):
            v2 = v[n, 0] * v[n, 0] + v[n, 1] * v[n, 1]
            if not math.isfinite(v2) or v2 > v_bound * v_bound:
                return _fail(info, ST_BOUND, k + 1, Q_VS, k, EK_BUS, n)
        _rk4(ts, nsub, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg,
             fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, tmpn, tmpY, accn, accY, v, w,
             rhs)
        for m in range(nt):
            if tb_i[m, TI_ON] == 0:
                continue
            Y[m, Y_THETA] = wrap_angle(Y[m, Y_THETA])
            Y[m, Y_THETA_SL] = wrap_angle(Y[m, Y_THETA_SL])
            what = _bounds_after_step(P[m], Y[m])
            if what >= 0:
                st = ST_NONFINITE if what < 100 else ST_BOUND
                return _fail(info, st, k + 1, what, k + 1, EK_TURBINE, m)
        for j in range(nx):
            if not math.isfinite(xn[j]):
                return _fail(info, ST_NONFINITE, k + 1, j, k + 1, EK_BUS, -1)
    return _fail(info, ST_OK, k_start + n_samples, -1, -1, -1, -1)


# --- one specialised, disk-cached kernel per set of PLL types ----------------------------------
@dataclass(frozen=True)
class NetworkKernels:
    """The network time loop for one tuple of PLL step pairs (slot k: ``steps[k]``)."""

    network_rhs: object
    run_samples: object


_KERNELS: dict[tuple, NetworkKernels] = {}
_TEMPLATES = ("_pll_rhs", "_pll_sample", "_known_voltages", "_across", "_branch_h",
              "_turbine_h", "_network_derivatives", "_turbine_derivatives", "_network_rhs",
              "_stage", "_accumulate", "_rk4", "_rsc_sample", "_bounds_at_sample",
              "_bounds_after_step", "_fail", "_run_samples")
"""Every template, compiled in this order into the namespace of one set of PLL types."""


def _fingerprint(fns) -> str:
    h = hashlib.sha1()
    for fn in fns:
        py = getattr(fn, "py_func", fn)
        code = py.__code__
        h.update(f"{py.__module__}.{py.__qualname__}".encode())
        h.update(code.co_code)
        h.update(repr(code.co_consts).encode())
        h.update(repr(code.co_names).encode())
    return h.hexdigest()[:12]


def network_kernels_for(steps: tuple) -> NetworkKernels:
    """The network kernels with the PLL steps ``steps`` = ((rhs, sample), ...) in the slots
    0, 1, 2 (at most :data:`~dfiglab.emt.network.layout.N_PLL_SLOTS`; unused slots repeat
    the last pair). Built once per process and tuple; cached on disk under a name that
    changes with the code of every step it calls."""
    from dfiglab.emt.network.layout import N_PLL_SLOTS
    steps = tuple(steps)
    if not 1 <= len(steps) <= N_PLL_SLOTS:
        raise ValueError(f"network kernel: {len(steps)} PLL types, 1 to {N_PLL_SLOTS} allowed")
    steps = steps + (steps[-1],) * (N_PLL_SLOTS - len(steps))
    if steps not in _KERNELS:
        g = globals()
        callees = [f for pair in steps for f in pair] + [
            machine_currents, hold_through_delay, pll_frame_gains, wrap_angle, solve_factored]
        tag = _fingerprint(callees + [g[name] for name in _TEMPLATES])
        ns = dict(g)
        for k, (rhs, sample) in enumerate(steps):
            ns[f"PLL_RHS_{k}"], ns[f"PLL_SAMPLE_{k}"] = rhs, sample
        for name in _TEMPLATES:
            tmpl = g[name]
            fn = _pytypes.FunctionType(tmpl.__code__, ns, tmpl.__name__, tmpl.__defaults__)
            fn.__qualname__ = f"network{name}__{tag}"
            fn.__doc__ = tmpl.__doc__
            fn.__module__ = __name__
            ns[name] = jit()(fn)
        _KERNELS[steps] = NetworkKernels(ns["_network_rhs"], ns["_run_samples"])
    return _KERNELS[steps]
