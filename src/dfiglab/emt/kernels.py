"""Numba kernels of the time-domain simulator (plain ``@njit`` functions over arrays).

No objects, no I/O, no Python in the time loop. The layout of the arrays (state ``y``,
controller state ``ctrl``, parameters ``p``, record columns) is fixed by the integer
constants below; :mod:`dfiglab.emt.model` packs and unpacks them by name.

Plant (eqs. (1)-(2) of [1]_, large signal) in a frame rotating at the fixed omega_1
(angle omega_1 t from the alpha axis), complex vectors x = x_d + j x_q, motor convention,
p.u. with time in seconds::

    d psi_t/dt = v_g - v_c - (R_s + R_g) i_s - j w1 psi_t   psi_t = psi_s + l_g i_s
    d psi_r/dt = v_r - R_r i_r - j w_sl psi_r
    d v_c/dt = i_s / C - j w1 v_c                          (series capacitor, 1/C = P_CINV)
    [psi_t; psi_r] = [[l_s + l_g, l_m], [l_m, l_r]] [i_s; i_r]
    v_s = v_g - v_c - R_g i_s - l_g (d/dt + j w1) i_s     (PCC voltage, no algebraic loop)

Without a capacitor (P_CINV = 0) v_c stays 0 and the plant is the R-L one bit for bit.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import hashlib
import math
import types as _pytypes
from dataclasses import dataclass

import numpy as np

from dfiglab.emt.decoupling_steps import feed_forward
from dfiglab.emt.divergence import bound_after_step, bound_at_sample, stop
from dfiglab.emt.drive_steps import (
    drive_train_rhs,
    electrical_torque,
    slip_with_speed,
    torque_reference,
)
from dfiglab.emt.gsc_steps import (
    gsc_control,
    gsc_frame,
    gsc_grid_rhs,
    gsc_node_rhs,
    hold_through_delay,
    machine_currents,
)
from dfiglab.emt.jit import JIT_FLAGS, jit
from dfiglab.emt.layout import *  # noqa: F403  (the layout constants, re-exported)
from dfiglab.emt.layout import (
    C_EA_D,
    C_EA_Q,
    C_VA_D,
    C_VA_Q,
    P_C11,
    P_C12,
    P_CINV,
    P_DEC,
    P_DRIVE,
    P_GSC,
    P_GSC_OWN,
    P_ITRIP,
    P_LG,
    P_NSUB,
    P_OUTER,
    P_PLL0,
    P_PLLG0,
    P_RG,
    P_RR,
    P_RS,
    P_T_INJ,
    P_TS,
    P_VGD,
    P_VGQ,
    P_W1,
    P_WSL,
    ST_BOUND,
    ST_OK,
    ST_TRIP,
    Y_PSI_RD,
    Y_PSI_RQ,
    Y_PSI_TD,
    Y_PSI_TQ,
    Y_THETA,
    Y_THETA_G,
    Y_THETA_SL,
    Y_VC_D,
    Y_VC_Q,
    Y_XG1,
    Y_XG2,
    Y_XG3,
    Y_XPLL,
    Y_XPLL2,
    Y_XPLL3,
)
from dfiglab.emt.outer_steps import (
    outer_measurements,
    outer_references,
    tustin_lowpass,
    tustin_pi,
)
from dfiglab.emt.pll_steps import wrap_angle
from dfiglab.emt.records import record_row, stationary_row
from dfiglab.emt.rsc_steps import pi_constants, pll_frame_gains, rsc_control
from dfiglab.emt.splice import splice_calls

__all__ = ["JIT_FLAGS", "grid_source", "plant_rhs", "run_samples",
           "Kernels", "KINDS", "kernels_for", "row_kinds", "pll_frame_gains"]


@jit()
def grid_source(t, p, tone_f, tone_a):
    """Grid source v_g in the w1 frame: V_g e^{j phi_g} (precomputed as P_VGD, P_VGQ) plus,
    for t >= t_inj, the tones sum_k a_k e^{j (2 pi f_k - w1) t} (f_k signed, stationary
    frame)."""
    vd = p[P_VGD]
    vq = p[P_VGQ]
    if t >= p[P_T_INJ]:
        for k in range(tone_f.shape[0]):
            ang = (2.0 * math.pi * tone_f[k] - p[P_W1]) * t
            c, s = math.cos(ang), math.sin(ang)
            vd += tone_a[k, 0] * c - tone_a[k, 1] * s
            vq += tone_a[k, 0] * s + tone_a[k, 1] * c
    return vd, vq


def _unbound(*args):
    raise RuntimeError("a kernel template ran unspecialised: build it with kernels_for")


bound_pll_rhs = bound_pll_sample = bound_plant_rhs = bound_rk4_interval = _unbound
"""The templates' per-kernel callees (the PLL type's continuous and sample steps, and the
specialised plant and RK4 of the same kernel): placeholders here, rebound in each kernel's
namespace by :func:`kernels_for` (numba freezes them as globals, so it inlines them). Their
own names: the public :func:`plant_rhs` and :func:`run_samples` have other signatures."""


def _plant_rhs(t, y, vr_d, vr_q, p, tone_f, tone_a, dy, ef_d, ef_q):
    """Right-hand side dy/dt of the plant and of the PLL's continuous states (the PLL
    type's ``pll_rhs``, :mod:`dfiglab.emt.pll_steps`; template, see :func:`kernels_for`).
    With the GSC (``P_GSC`` = 1) also the filter current, the DC voltage and an own PLL, the
    PCC voltage from the node equation (:mod:`dfiglab.emt.gsc_steps`; ``ef_d, ef_q`` the
    held GSC voltage, unused without it).

    Returns the PCC voltage (v_sd, v_sq) in the w1 frame at (t, y) as a by-product.
    """
    gsc = GSC_ON          # compile-time constant of the specialised kernel
    drive = DRIVE_ON      # the same for the drive train
    c11, c12 = p[P_C11], p[P_C12]
    isd, isq, ird, irq = machine_currents(p, y, gsc)
    vgd, vgq = grid_source(t, p, tone_f, tone_a)
    w1, wsl = p[P_W1], p[P_WSL]
    if drive:
        # the slip follows the generator speed (eq. (D1)); the shaft (eq. (D3))
        wsl = slip_with_speed(p, y)
        drive_train_rhs(p, y, dy, isd, isq, ird, irq)
    rt = p[P_RS] + p[P_RG]
    # series capacitor of the line (0 without compensation)
    vgd -= y[Y_VC_D]
    vgq -= y[Y_VC_Q]
    igd = igq = 0.0
    if gsc:
        # the grid (and the capacitor) carry i_s + i_f
        igd, igq = gsc_grid_rhs(p, y, dy, vgd, vgq, isd, isq)
    else:
        dy[Y_VC_D] = p[P_CINV] * isd + w1 * y[Y_VC_Q]
        dy[Y_VC_Q] = p[P_CINV] * isq - w1 * y[Y_VC_D]
        # eq. (1), stator side in series with the grid: total flux behind the source
        dy[Y_PSI_TD] = vgd - rt * isd + w1 * y[Y_PSI_TQ]
        dy[Y_PSI_TQ] = vgq - rt * isq - w1 * y[Y_PSI_TD]
    # eq. (1), rotor side in the w1 frame (slip w_sl = w1 - w_r)
    dy[Y_PSI_RD] = vr_d - p[P_RR] * ird + wsl * y[Y_PSI_RQ]
    dy[Y_PSI_RQ] = vr_q - p[P_RR] * irq - wsl * y[Y_PSI_RD]
    if gsc:
        vsd, vsq = gsc_node_rhs(p, y, dy, vgd, vgq, igd, igq, ird, irq, vr_d, vr_q,
                                ef_d, ef_q)
    else:
        disd = c11 * dy[Y_PSI_TD] + c12 * dy[Y_PSI_RD]
        disq = c11 * dy[Y_PSI_TQ] + c12 * dy[Y_PSI_RQ]
        lg, rg = p[P_LG], p[P_RG]
        vsd = vgd - rg * isd - lg * (disd - w1 * isq)
        vsq = vgq - rg * isq - lg * (disq + w1 * isd)
    q = P_PLL0
    (dy[Y_THETA], dy[Y_XPLL], dy[Y_XPLL2], dy[Y_XPLL3]) = bound_pll_rhs(
        y[Y_THETA], y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3], vsd, vsq,
        p[q], p[q + 1], p[q + 2], p[q + 3], p[q + 4], p[q + 5])
    dy[Y_THETA_SL] = wsl
    if gsc:
        if p[P_GSC_OWN] != 0.0:
            g = P_PLLG0
            (dy[Y_THETA_G], dy[Y_XG1], dy[Y_XG2], dy[Y_XG3]) = bound_pll_rhs(
                y[Y_THETA_G], y[Y_XG1], y[Y_XG2], y[Y_XG3], vsd, vsq,
                p[g], p[g + 1], p[g + 2], p[g + 3], p[g + 4], p[g + 5])
        else:
            dy[Y_THETA_G] = dy[Y_XG1] = dy[Y_XG2] = dy[Y_XG3] = 0.0
    return vsd, vsq


def _rk4_interval(t0, h_total, nsub, y, vr_d, vr_q, p, tone_f, tone_a, k1, k2, k3, k4, tmp,
                  ef_d, ef_q):
    """Fixed-step RK4 over [t0, t0 + h_total] in ``nsub`` substeps, v_r (and the GSC's
    e_f) held constant."""
    h = h_total / nsub
    n = y.shape[0]
    for m in range(nsub):
        t = t0 + m * h
        bound_plant_rhs(t, y, vr_d, vr_q, p, tone_f, tone_a, k1, ef_d, ef_q)
        for i in range(n):
            tmp[i] = y[i] + 0.5 * h * k1[i]
        bound_plant_rhs(t + 0.5 * h, tmp, vr_d, vr_q, p, tone_f, tone_a, k2, ef_d, ef_q)
        for i in range(n):
            tmp[i] = y[i] + 0.5 * h * k2[i]
        bound_plant_rhs(t + 0.5 * h, tmp, vr_d, vr_q, p, tone_f, tone_a, k3, ef_d, ef_q)
        for i in range(n):
            tmp[i] = y[i] + h * k3[i]
        bound_plant_rhs(t + h, tmp, vr_d, vr_q, p, tone_f, tone_a, k4, ef_d, ef_q)
        for i in range(n):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def _run_samples(y, ctrl, buf, p, tone_f, tone_a, k_start, n_samples, dec, out,
                 rec_k0, rec_k1, rec, info):
    """Advance the plant and the digital rotor-side controller by ``n_samples`` samples.

    At each sample t_k = k T_s: measure i_r(t_k) and the PCC voltage v_s(t_k^-) (left
    limit, with the converter voltage of the previous interval); PLL angle theta_k (and
    frame amplitude, :func:`pll_frame_gains`);
    reshaping branch (eqs. (12)-(14), Tustin); Tustin current PI in the PLL frame, plus
    with ``current_control.decoupling`` (``P_DEC`` = 1) the feed-forward of eq. (F1) from
    the same samples (:func:`dfiglab.emt.decoupling_steps.feed_forward`); the new
    voltage, frozen in the PLL frame of t_k, is applied n_delay samples later for one
    sample (integer computation delay + zero-order hold); the PLL's
    sample step (``pll_sample``: frequency at t_k, discrete update); then RK4 over one
    sample with the PLL's continuous part ``pll_rhs`` (:mod:`dfiglab.emt.pll_steps`).
    With the grid-side converter (``P_GSC`` = 1; docs/gsc.md) its controller runs at the
    same t_k after the RSC's (:func:`dfiglab.emt.gsc_steps.gsc_control`, frame angle of
    t_k), its own PLL (``P_GSC_OWN``) takes its sample step after the RSC's, and the plant
    adds i_f, v_dc and the own PLL's states (``y`` then has ``N_Y_GSC`` entries, ``ctrl``
    ``N_CTRL_GSC``, ``buf`` 4 columns, ``out`` ``N_REC_GSC`` columns and ``rec`` 6, the
    last two i_f alpha, beta).

    Divergence (checked at every sample): any plant, PLL or controller state not finite;
    |v_s|, |S| = |v_s| |i_s|, |omega_pll - omega_1| at t_k, and |i_s|, |i_r|, |psi_t|,
    |psi_r| (times omega_b) at t_{k+1} beyond their bounds (``P_VBOUND``, ``P_SBOUND``,
    ``P_WBOUND``, ``P_BOUND``, ``P_FLUXBOUND``); with the GSC also its own PLL's frequency,
    |i_f| (``P_IFBOUND``) and v_dc outside (1/``P_VDCBOUND``, ``P_VDCBOUND``).

    ``out[k // dec]`` receives the record row when ``k % dec == 0``; ``rec[k - rec_k0]``
    receives (v_s alpha, v_s beta, i_s alpha, i_s beta) for ``rec_k0 <= k < rec_k1``.
    ``info`` (4,) <- (status, samples whose records are kept, what failed: a state index or
    a ``Q_*`` code, the sample k of the failure). Returns the status (0 = ok).
    """
    ts = p[P_TS]
    nsub = int(p[P_NSUB])
    n_y = y.shape[0]
    # zeros: the slots a kernel does not integrate (the GSC's, with the drive train but
    # no GSC) have derivative 0
    k1 = np.zeros(n_y)
    k2 = np.zeros(n_y)
    k3 = np.zeros(n_y)
    k4 = np.zeros(n_y)
    tmp = np.zeros(n_y)
    kp_tustin, ndelay = pi_constants(p, ts)
    gsc = GSC_ON          # compile-time constant of the specialised kernel
    outer = OUTER_ON      # the same for the outer loops and the drive train
    drive = DRIVE_ON
    decouple = DECOUPLING_ON
    gsc_own = gsc and p[P_GSC_OWN] != 0.0
    ef_d = ctrl[C_EA_D] if gsc else 0.0
    ef_q = ctrl[C_EA_Q] if gsc else 0.0
    dwg = 0.0
    vqg_c = 0.0
    for i in range(n_samples):
        k = k_start + i
        t = k * ts
        # --- measurements at t_k (PCC voltage: left limit, previous converter voltages)
        vsd, vsq = bound_plant_rhs(t, y, ctrl[C_VA_D], ctrl[C_VA_Q], p, tone_f, tone_a, k1,
                             ef_d, ef_q)
        isd, isq, ird, irq = machine_currents(p, y, gsc)
        if ird * ird + irq * irq > p[P_ITRIP] * p[P_ITRIP]:
            return stop(info, ST_TRIP, k, -1, k)
        # --- the rotor-side controller at t_k (emt/rsc_steps.py): PLL frame, reshaping
        # branch, the references (outer loops, drive train), the current PI (and the
        # decoupling feed-forward), the delayed voltage
        th, vq_c, g12, g22 = rsc_control(p, y, ctrl, buf, vsd, vsq, isd, isq, ird, irq, ts,
                                         kp_tustin, ndelay, outer, drive, decouple)
        # --- grid-side converter: its controller at t_k (frame angle of t_k), new e_f
        if gsc:
            vqg_c = gsc_control(p, y, ctrl, buf, vsd, vsq, th)[1]
            ef_d = ctrl[C_EA_D]
            ef_q = ctrl[C_EA_Q]
        # --- PLL sample step: omega_pll - omega_1 at t_k [rad/s], discrete update
        q = P_PLL0
        dw, y[Y_THETA], y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3] = bound_pll_sample(
            th, y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3], vq_c, vsd, vsq,
            p[q], p[q + 1], p[q + 2], p[q + 3], p[q + 4], p[q + 5], ts)
        if gsc_own:
            g = P_PLLG0
            dwg, y[Y_THETA_G], y[Y_XG1], y[Y_XG2], y[Y_XG3] = bound_pll_sample(
                y[Y_THETA_G], y[Y_XG1], y[Y_XG2], y[Y_XG3], vqg_c, vsd, vsq,
                p[g], p[g + 1], p[g + 2], p[g + 3], p[g + 4], p[g + 5], ts)
        # --- records
        if k % dec == 0:
            record_row(out, k // dec, p, y, ctrl, vsd, vsq, isd, isq, ird, irq, th, dw, vq_c,
                       g12, g22, gsc, ef_d, ef_q, drive)
        if rec_k0 <= k < rec_k1:
            stationary_row(rec, k - rec_k0, p, t, y, vsd, vsq, isd, isq, gsc)
        # --- divergence at t_k: PCC voltage, apparent power, PLL frequency, controller
        what = bound_at_sample(p, ctrl, vsd, vsq, isd, isq, dw, dwg, gsc_own)
        if what >= 0:
            return stop(info, ST_BOUND, k + 1, what, k)
        # --- plant (and continuous PLL states) over [t_k, t_k + T_s]
        bound_rk4_interval(t, ts, nsub, y, ctrl[C_VA_D], ctrl[C_VA_Q], p, tone_f, tone_a,
                     k1, k2, k3, k4, tmp, ef_d, ef_q)
        y[Y_THETA] = wrap_angle(y[Y_THETA])
        y[Y_THETA_SL] = wrap_angle(y[Y_THETA_SL])
        if gsc_own:
            y[Y_THETA_G] = wrap_angle(y[Y_THETA_G])
        # --- divergence at t_{k+1}: every state finite, currents and fluxes bounded
        status, what = bound_after_step(p, y, gsc)
        if status != ST_OK:
            return stop(info, status, k + 1, what, k + 1)
    info[0] = ST_OK
    info[1] = k_start + n_samples
    info[2] = -1
    info[3] = -1
    return ST_OK


# --- one specialised, disk-cached kernel per PLL type -------------------------------------------
@dataclass(frozen=True)
class Kernels:
    """The time-loop functions of one PLL type (its step functions called directly, so
    numba inlines them; cached on disk per type)."""

    plant_rhs: object
    rk4_interval: object
    run_samples: object


_KERNELS: dict[tuple, Kernels] = {}

GSC_ON = False
"""Whether the specialised kernel holds the grid-side converter (rebound per kernel by
:func:`kernels_for`; numba freezes it as a compile-time constant, so the kernel without the
GSC carries none of its code)."""

OUTER_ON = False
"""Whether the specialised kernel holds the outer loops (``p[P_OUTER]`` = 1), as GSC_ON."""

DRIVE_ON = False
"""Whether the specialised kernel holds the drive train (``p[P_DRIVE]`` = 1), as GSC_ON."""

DECOUPLING_ON = False
"""Whether the specialised kernel holds the decoupling feed-forward (``p[P_DEC]`` = 1,
:mod:`dfiglab.emt.decoupling_steps`), as GSC_ON."""

_GSC_STEPS = (machine_currents, gsc_frame, gsc_grid_rhs, gsc_node_rhs, gsc_control,
              hold_through_delay, outer_measurements, tustin_lowpass, tustin_pi,
              outer_references, slip_with_speed, electrical_torque, drive_train_rhs,
              torque_reference, feed_forward, bound_at_sample, bound_after_step, stop,
              record_row, stationary_row, pll_frame_gains, pi_constants, rsc_control)
"""The step functions of :mod:`dfiglab.emt.gsc_steps` (GSC and the shared delay buffer),
:mod:`dfiglab.emt.outer_steps`, :mod:`dfiglab.emt.drive_steps`,
:mod:`dfiglab.emt.decoupling_steps`,
:mod:`dfiglab.emt.divergence` and :mod:`dfiglab.emt.records` in the loop: part of the cache
fingerprint, numba does not see changes in callees."""


def _fingerprint(*fns) -> str:
    """Stable id of the step functions' code (a changed step gets a new cache entry)."""
    h = hashlib.sha1()
    for fn in fns:
        py = getattr(fn, "py_func", fn)
        code = py.__code__
        h.update(f"{py.__module__}.{py.__qualname__}".encode())
        h.update(code.co_code)
        h.update(repr(code.co_consts).encode())
        h.update(repr(code.co_names).encode())
    return h.hexdigest()[:12]


def _specialise(template, namespace: dict, tag: str):
    fn = _pytypes.FunctionType(template.__code__, namespace, template.__name__[1:],
                               template.__defaults__)
    fn.__qualname__ = f"{template.__name__[1:]}__{tag}"
    fn.__doc__ = template.__doc__
    fn.__module__ = __name__
    return jit()(fn)


KINDS = ("dfig", "gsc", "outer", "drive", "decoupling")
"""The EMT device list's kinds (:attr:`dfiglab.emt.devices.EmtLayout.kinds`): the DFIG's
stator path, the grid-side converter in parallel (a ``ParallelDevice`` member), and the
DFIG's own blocks (outer loops, drive train, decoupling feed-forward). A kernel is
specialised per tuple of kinds."""

_KIND_FLAGS = {"gsc": ("GSC_ON", "g"), "outer": ("OUTER_ON", "o"), "drive": ("DRIVE_ON", "m"),
               "decoupling": ("DECOUPLING_ON", "f")}
"""Each kind's compile-time constant of the templates and its letter in the kernel's name."""


def row_kinds(p) -> tuple[str, ...]:
    """The device list a packed parameter row holds (its ``P_GSC``, ``P_OUTER``,
    ``P_DRIVE``, ``P_DEC`` slots, packed from the case's :class:`~dfiglab.emt.devices.
    EmtLayout`), in the order of :data:`KINDS`."""
    return (("dfig",) + (("gsc",) if p[P_GSC] != 0.0 else ())
            + (("outer",) if p[P_OUTER] != 0.0 else ())
            + (("drive",) if p[P_DRIVE] != 0.0 else ())
            + (("decoupling",) if p[P_DEC] != 0.0 else ()))


def kernels_for(pll_rhs, pll_sample, kinds: tuple[str, ...] = ("dfig",)) -> Kernels:
    """The kernels with ``pll_rhs`` / ``pll_sample`` (:mod:`dfiglab.emt.pll_steps`) in the
    time loop for the device list ``kinds`` (:data:`KINDS`; ``"dfig"`` always): the
    templates ``_plant_rhs``, ``_rk4_interval``, ``_run_samples`` rebound to a namespace
    holding the two steps (module globals, not closures, so numba inlines them and caches
    each type on disk under its own name; built once per process and device list) and one
    compile-time constant per kind (``GSC_ON``: the grid-side converter, ``p[P_GSC]`` = 1;
    ``OUTER_ON``, ``DRIVE_ON``, ``DECOUPLING_ON``: the outer loops, the drive train, the
    feed-forward of eq. (F1)), so the kernel without a kind carries none of its code (the
    stator-only loop as fast as before).

    Raises
    ------
    ValueError : a kind not in :data:`KINDS`, or no ``"dfig"``.
    """
    key = (pll_rhs, pll_sample, kinds)
    if key in _KERNELS:                  # the time loop's wrapper calls this per chunk
        return _KERNELS[key]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown or "dfig" not in kinds:
        raise ValueError(f"kernels_for: device kinds {tuple(kinds)!r}; allowed a tuple of "
                         f"{', '.join(KINDS)} with 'dfig'")
    kinds = tuple(k for k in KINDS if k in kinds)
    key = (pll_rhs, pll_sample, kinds)
    if key not in _KERNELS:
        # the GSC steps too: numba's disk cache does not follow the functions a kernel
        # calls, so a changed step must change the cached kernel's name
        tag = _fingerprint(pll_rhs, pll_sample, *_GSC_STEPS)
        ns = dict(globals())
        for kind, (flag, letter) in _KIND_FLAGS.items():
            ns[flag] = kind in kinds
            tag += letter if kind in kinds else ""
        ns["bound_pll_rhs"], ns["bound_pll_sample"] = pll_rhs, pll_sample
        ns["bound_plant_rhs"] = _specialise(_plant_rhs, ns, tag)
        ns["bound_rk4_interval"] = _specialise(_rk4_interval, ns, tag)
        # the rotor-side controller's source pasted into the loop (docs/simulator.md:
        # as a call it cost +5.7 % of the Fig. 9 loop, inlined by numba +2.7-3.2 %)
        ns["run_samples"] = _specialise(
            splice_calls(_run_samples, {"pi_constants": pi_constants,
                                        "rsc_control": rsc_control}, ns), ns, tag)
        _KERNELS[key] = Kernels(ns["bound_plant_rhs"], ns["bound_rk4_interval"],
                                ns["run_samples"])
    return _KERNELS[key]


def run_samples(y, ctrl, buf, p, tone_f, tone_a, k_start, n_samples, dec, out, rec_k0,
                rec_k1, rec, info, pll_rhs, pll_sample):
    """Advance the plant and controller by ``n_samples`` samples with the given PLL steps
    (see ``_run_samples``; ``info`` has 4 entries). Returns the status (0 = ok)."""
    return kernels_for(pll_rhs, pll_sample, row_kinds(p)).run_samples(
        y, ctrl, buf, p, tone_f, tone_a, k_start, n_samples, dec, out, rec_k0, rec_k1, rec,
        info)


def plant_rhs(t, y, vr_d, vr_q, p, tone_f, tone_a, dy, pll_rhs, ef=(0.0, 0.0)):
    """dy/dt of the plant with the PLL type's continuous step ``pll_rhs`` (for tests and
    benchmarks; ``ef`` the held GSC voltage (d, q) with the GSC; returns the PCC voltage
    (v_sd, v_sq) in the omega_1 frame)."""
    from dfiglab.emt.pll_steps import no_sample_update
    # the plant is the same with or without the sample-time blocks (outer loops,
    # decoupling): the kernel of the row's continuous devices
    kinds = tuple(k for k in row_kinds(p) if k not in ("outer", "decoupling"))
    return kernels_for(pll_rhs, no_sample_update, kinds).plant_rhs(
        t, y, vr_d, vr_q, p, tone_f, tone_a, dy, float(ef[0]), float(ef[1]))
