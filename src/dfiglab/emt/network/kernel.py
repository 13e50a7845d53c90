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
``PLL_SAMPLE_k`` take the steps of one set of PLL types (pasted in) in
:func:`dfiglab.emt.network.control.network_kernels_for` (numba compiles each set once and
caches it on disk); the control step and the sample loop are in that module.
"""

from __future__ import annotations

import math

from dfiglab.emt.drive_steps import drive_train_rhs, slip_with_speed
from dfiglab.emt.gsc_steps import machine_currents
from dfiglab.emt.jit import jit
from dfiglab.emt.layout import (
    C_EA_D,
    C_EA_Q,
    C_VA_D,
    C_VA_Q,
    P_C11,
    P_C12,
    P_DRIVE,
    P_GSC_OWN,
    P_HC2,
    P_LF,
    P_PLL0,
    P_PLLG0,
    P_RF,
    P_RS,
    P_WSL,
    Y_IF_D,
    Y_IF_Q,
    Y_PSI_RD,
    Y_PSI_RQ,
    Y_PSI_TD,
    Y_PSI_TQ,
    Y_THETA,
    Y_THETA_G,
    Y_THETA_SL,
    Y_VC_D,
    Y_VC_Q,
    Y_VDC,
    Y_XG1,
    Y_XG2,
    Y_XG3,
    Y_XPLL,
    Y_XPLL2,
    Y_XPLL3,
)
from dfiglab.emt.machine_steps import rotor_flux_rhs, stator_flux_rhs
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
    TI_BUS,
    TI_GSC,
    TI_ON,
    TI_PLL,
    TI_PLL_G,
)
from dfiglab.emt.pll_steps import no_sample_update, srf_continuous_rhs

__all__ = ["solve_factored", "TEMPLATES"]

TEMPLATES = ("_pll_rhs", "_pll_sample", "_slip", "_known_voltages", "_across", "_source_emf",
             "_branch_h",
             "_turbine_h", "_network_derivatives", "_filter_h", "_gsc_derivatives",
             "_turbine_derivatives", "_network_rhs",
             "_stage", "_accumulate", "_rk4")
"""The plant's templates: plain functions that :func:`dfiglab.emt.network.control.
network_kernels_for` pastes into the sample loop (and into ``_network_rhs`` compiled alone)
per set of PLL types, the ``PLL_*_k`` slots' steps pasted in their place
(:func:`dfiglab.emt.splice.splice_calls`)."""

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


def _source_emf(t, tones, emf, s, w1):
    """EMF of source s in the common frame at time t: its phasor plus the injected tones
    (rows of ``tones``: source, f [Hz, signed, stationary frame], a_re, a_im, t_start [s]),
    sum a e^{j (2 pi f - w1) t} for t >= t_start (as the single turbine's grid source)."""
    ed, eq = emf[s, 0], emf[s, 1]
    for k in range(tones.shape[0]):
        if int(tones[k, 0]) == s and t >= tones[k, 4]:
            ang = (2.0 * math.pi * tones[k, 1] - w1) * t
            c, si = math.cos(ang), math.sin(ang)
            ed += tones[k, 2] * c - tones[k, 3] * si
            eq += tones[k, 2] * si + tones[k, 3] * c
    return ed, eq


def _branch_h(t, tones, xn, br_i, br_f, emf, j, nb, w1):
    """h_j of branch j: (-R i - v_c - E) / L - j w1 i."""
    g = br_f[j, BF_G]
    idd, iq = xn[2 * j], xn[2 * j + 1]
    ed = xn[2 * (nb + j)]
    eq = xn[2 * (nb + j) + 1]
    s = br_i[j, BI_SRC]
    if s >= 0:
        sd, sq = _source_emf(t, tones, emf, s, w1)
        ed += sd
        eq += sq
    r = br_f[j, BF_R]
    return g * (-r * idd - ed) + w1 * iq, g * (-r * iq - eq) - w1 * idd


def _slip(p, y):
    """The turbine's slip frequency w_sl [rad/s]: the parameter, or with the drive train
    (``p[P_DRIVE]`` = 1) the one that follows the generator speed (eq. (D1))."""
    if p[P_DRIVE] != 0.0:
        return slip_with_speed(p, y)
    return p[P_WSL]


def _turbine_h(p, y, vr_d, vr_q, scale, w1, dy):
    """h of a turbine's stator current (system base) and its rotor-flux derivative (into
    ``dy``): d(scale i_s)/dt = scale c11 v + h, h = scale (c11 (-R_s i_s - j w1 psi_s) +
    c12 dpsi_r/dt); with the drive train also the speeds' and the shaft twist's derivatives
    (:func:`dfiglab.emt.drive_steps.drive_train_rhs`, eq. (D3), as the single-turbine
    plant)."""
    isd, isq, ird, irq = machine_currents(p, y, False)
    wsl = _slip(p, y)
    if p[P_DRIVE] != 0.0:
        drive_train_rhs(p, y, dy, isd, isq, ird, irq)
    rotor_flux_rhs(p, y, dy, vr_d, vr_q, ird, irq, wsl)
    c11, c12 = p[P_C11], p[P_C12]
    hd = c11 * (-p[P_RS] * isd + w1 * y[Y_PSI_TQ]) + c12 * dy[Y_PSI_RD]
    hq = c11 * (-p[P_RS] * isq - w1 * y[Y_PSI_TD]) + c12 * dy[Y_PSI_RQ]
    return scale * hd, scale * hq, isd, isq


def _network_rhs(t, tones, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg, fac_ptr,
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
        hd, hq = _branch_h(t, tones, xn, br_i, br_f, emf, j, nb, w1)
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
            if tb_i[m, TI_GSC] != 0:              # the GSC's filter: a second inductor
                fd, fq = _filter_h(P[m], Y[m], CTRL[m], w1)
                gf = tb_scale[m] / P[m, P_LF]
                rhs[k, 0] -= tb_scale[m] * fd + gf * v[n, 0]
                rhs[k, 1] -= tb_scale[m] * fq + gf * v[n, 1]
    solve_factored(fac_ptr, fac_idx, fac_val, fac_diag, rhs)
    for n in range(nbus):
        if bus_alg[n] >= 0:
            v[n, 0] = rhs[bus_alg[n], 0]
            v[n, 1] = rhs[bus_alg[n], 1]
    _network_derivatives(xn, br_i, br_f, bus_f, bus_alg, tb_i, tb_scale, Y, P, w1, dxn, v, w)
    _turbine_derivatives(Y, CTRL, P, tb_i, w1, dY, v)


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
        if tb_i[m, TI_GSC] != 0:
            isd += Y[m, Y_IF_D]
            isq += Y[m, Y_IF_Q]
        dxn[ob_v + 2 * n] -= tb_scale[m] * isd
        dxn[ob_v + 2 * n + 1] -= tb_scale[m] * isq
    for n in range(bus_f.shape[0]):
        if bus_alg[n] < 0:
            ci = bus_f[n, BUS_CINV]
            o = ob_v + 2 * n
            dd = ci * dxn[o] + w1 * xn[o + 1]
            dxn[o + 1] = ci * dxn[o + 1] - w1 * xn[o]
            dxn[o] = dd


def _filter_h(p, y, ctrl, w1):
    """h of the GSC's filter current (turbine base): (-e_f - R_f i_f) / l_f - j w1 i_f, e_f
    the held GSC voltage (docs/gsc.md, "Time domain")."""
    lf = p[P_LF]
    ifd, ifq = y[Y_IF_D], y[Y_IF_Q]
    return ((-ctrl[C_EA_D] - p[P_RF] * ifd) / lf + w1 * ifq,
            (-ctrl[C_EA_Q] - p[P_RF] * ifq) / lf - w1 * ifd)


def _gsc_derivatives(p, y, ctrl, slot_g, w1, dy, vsd, vsq):
    """Filter current, DC link 2 H_c v_dc dv_dc/dt = e_f . i_f - v_r . i_r and the GSC's
    own PLL (as :func:`dfiglab.emt.gsc_steps.gsc_node_rhs` and the single-turbine plant)."""
    fd, fq = _filter_h(p, y, ctrl, w1)
    dy[Y_IF_D] = vsd / p[P_LF] + fd
    dy[Y_IF_Q] = vsq / p[P_LF] + fq
    _, _, ird, irq = machine_currents(p, y, False)
    p_g = ctrl[C_EA_D] * y[Y_IF_D] + ctrl[C_EA_Q] * y[Y_IF_Q]
    p_r = ctrl[C_VA_D] * ird + ctrl[C_VA_Q] * irq
    dy[Y_VDC] = (p_g - p_r) / (p[P_HC2] * y[Y_VDC])
    if p[P_GSC_OWN] != 0.0:
        (dy[Y_THETA_G], dy[Y_XG1], dy[Y_XG2], dy[Y_XG3]) = _pll_rhs(
            slot_g, y[Y_THETA_G], y[Y_XG1], y[Y_XG2], y[Y_XG3], vsd, vsq, p, P_PLLG0)
    else:
        dy[Y_THETA_G] = dy[Y_XG1] = dy[Y_XG2] = dy[Y_XG3] = 0.0


def _turbine_derivatives(Y, CTRL, P, tb_i, w1, dY, v):
    """Stator flux (eq. (1), the bus voltage at its terminal), PLL, slip angle (the rotor
    flux and the drive train in :func:`_turbine_h`)."""
    for m in range(tb_i.shape[0]):
        dy = dY[m]
        if tb_i[m, TI_ON] == 0:
            dy[:] = 0.0
            continue
        p, y = P[m], Y[m]
        n = tb_i[m, TI_BUS]
        vsd, vsq = v[n, 0], v[n, 1]
        isd, isq, _, _ = machine_currents(p, y, False)
        stator_flux_rhs(y, dy, vsd, vsq, p[P_RS], isd, isq, w1)
        (dy[Y_THETA], dy[Y_XPLL], dy[Y_XPLL2], dy[Y_XPLL3]) = _pll_rhs(
            tb_i[m, TI_PLL], y[Y_THETA], y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3], vsd, vsq, p,
            P_PLL0)
        dy[Y_THETA_SL] = _slip(p, y)
        dy[Y_VC_D] = dy[Y_VC_Q] = 0.0           # no grid inside a network turbine
        if tb_i[m, TI_GSC] != 0:
            _gsc_derivatives(p, y, CTRL[m], tb_i[m, TI_PLL_G], w1, dy, vsd, vsq)


def _rk4(t0, tones, ts, nsub, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg, fac_ptr,
         fac_idx, fac_val, fac_diag, w1, kn, kY, tmpn, tmpY, accn, accY, v, w, rhs):
    """Fixed-step RK4 over one sample [t0, t0 + ts] in ``nsub`` substeps (rotor voltages
    held)."""
    h = ts / nsub
    for sub in range(nsub):
        t = t0 + sub * h
        for stage in range(4):
            ti = t if stage == 0 else (t + h if stage == 3 else t + 0.5 * h)
            if stage == 0:
                _network_rhs(ti, tones, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f,
                             bus_alg, fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, v, w,
                             rhs)
            else:
                _network_rhs(ti, tones, tmpn, tmpY, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f,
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
