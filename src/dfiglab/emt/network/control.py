"""The per-sample part of the network EMT: every turbine's rotor-side controller (the
single-turbine kernel's control step), the divergence checks, the sample loop, and the
specialisation of the templates of :mod:`dfiglab.emt.network.kernel` and this module per set
of PLL types (docs/networks.md, "Time domain")."""

from __future__ import annotations

import hashlib
import math
import sys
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
from dfiglab.emt.gsc_steps import gsc_control, gsc_frame, hold_through_delay, machine_currents
from dfiglab.emt.jit import inline_copy, jit
from dfiglab.emt.layout import (
    C_EA_D,
    C_EA_Q,
    P_DEC,
    P_DRIVE,
    P_GSC_OWN,
    P_ITRIP,
    P_OUTER,
    P_PLL0,
    P_PLLG0,
    Q_VS,
    R_DW,
    R_ISD,
    R_ISQ,
    R_VSD,
    R_VSQ,
    ST_BOUND,
    ST_NONFINITE,
    ST_OK,
    ST_TRIP,
    Y_THETA,
    Y_THETA_G,
    Y_THETA_SL,
    Y_XG1,
    Y_XG2,
    Y_XG3,
    Y_XPLL,
    Y_XPLL2,
    Y_XPLL3,
)
from dfiglab.emt.machine_steps import rotor_flux_rhs, stator_flux_rhs
from dfiglab.emt.network import kernel as plant
from dfiglab.emt.network.kernel import _network_rhs, _pll_sample, _rk4, solve_factored
from dfiglab.emt.network.layout import EK_BUS, EK_TURBINE, TI_BUS, TI_GSC, TI_ON, TI_PLL, TI_PLL_G
from dfiglab.emt.outer_steps import (
    outer_measurements,
    outer_references,
    tustin_lowpass,
    tustin_pi,
)
from dfiglab.emt.pll_steps import wrap_angle
from dfiglab.emt.records import record_row
from dfiglab.emt.rsc_steps import pi_constants, pll_frame_gains, rsc_control
from dfiglab.emt.splice import SpliceError, splice_calls

__all__ = ["NetworkKernels", "network_kernels_for"]


def _rsc_sample(p, y, ctrl, buf, vsd, vsq, slot, ts, rec, m, gsc, slot_g):
    """The rotor-side controller of one turbine at t_k, the single-turbine kernel's: the
    currents, the trip, :func:`dfiglab.emt.rsc_steps.rsc_control` (PLL frame, reshaping
    branch, the references of the outer loops and the drive train, the current PI and the
    decoupling feed-forward, per the row's ``P_OUTER``, ``P_DRIVE``, ``P_DEC``; the delayed
    hold); with the grid-side converter (``gsc``) its controller
    (:func:`~dfiglab.emt.gsc_steps.gsc_control`, the frame angle of t_k); then the PLL's
    sample step and the GSC's own PLL's (slot ``slot_g``). ``rec[m]`` <- the record row
    (:func:`dfiglab.emt.records.record_row`). Returns (ST_OK or ST_TRIP, the own PLL's
    omega - omega_1 [rad/s], 0 without one)."""
    isd, isq, ird, irq = machine_currents(p, y, False)
    if ird * ird + irq * irq > p[P_ITRIP] * p[P_ITRIP]:
        return ST_TRIP, 0.0
    drive = p[P_DRIVE] != 0.0
    kp_tustin, ndelay = pi_constants(p, ts)
    th, vq_c, g12, g22 = rsc_control(p, y, ctrl, buf, vsd, vsq, isd, isq, ird, irq, ts,
                                     kp_tustin, ndelay, p[P_OUTER] != 0.0, drive,
                                     p[P_DEC] != 0.0)
    vqg_c = 0.0
    if gsc:
        vqg_c = gsc_control(p, y, ctrl, buf, vsd, vsq, th)[1]
    dw, y[Y_THETA], y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3] = _pll_sample(
        slot, th, y[Y_XPLL], y[Y_XPLL2], y[Y_XPLL3], vq_c, vsd, vsq, p, P_PLL0, ts)
    dwg = 0.0
    if gsc and p[P_GSC_OWN] != 0.0:
        dwg, y[Y_THETA_G], y[Y_XG1], y[Y_XG2], y[Y_XG3] = _pll_sample(
            slot_g, y[Y_THETA_G], y[Y_XG1], y[Y_XG2], y[Y_XG3], vqg_c, vsd, vsq, p, P_PLLG0,
            ts)
    record_row(rec, m, p, y, ctrl, vsd, vsq, isd, isq, ird, irq, th, dw, vq_c, g12, g22,
               gsc, ctrl[C_EA_D] if gsc else 0.0, ctrl[C_EA_Q] if gsc else 0.0, drive)
    return ST_OK, dwg


def _fail(info, status, k_kept, what, k, kind, element):
    """:func:`dfiglab.emt.divergence.stop`, and the failed element's kind and index."""
    stop(info, status, k_kept, what, k)
    info[4], info[5] = kind, element
    return status


def _run_samples(tones, xn, Y, CTRL, BUF, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg,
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
    dwg = np.zeros(nt)
    for i in range(n_samples):
        k = k_start + i
        _network_rhs(k * ts, tones, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg,
                     fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, v, w, rhs)
        for m in range(nt):
            if tb_i[m, TI_ON] == 0:
                rec[m, :] = 0.0                # a tripped turbine records zeros
                continue
            p = P[m]
            n = tb_i[m, TI_BUS]
            st, dwg[m] = _rsc_sample(p, Y[m], CTRL[m], BUF[m], v[n, 0], v[n, 1],
                                     tb_i[m, TI_PLL], ts, rec, m, tb_i[m, TI_GSC] != 0,
                                     tb_i[m, TI_PLL_G])
            if st != ST_OK:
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
                what = bound_at_sample(P[m], CTRL[m], rec[m, R_VSD], rec[m, R_VSQ],
                                       rec[m, R_ISD], rec[m, R_ISQ], rec[m, R_DW], dwg[m],
                                       True)
                if what >= 0:
                    return _fail(info, ST_BOUND, k + 1, what, k, EK_TURBINE, m)
        for n in range(nbus):
            v2 = v[n, 0] * v[n, 0] + v[n, 1] * v[n, 1]
            if not math.isfinite(v2) or v2 > v_bound * v_bound:
                return _fail(info, ST_BOUND, k + 1, Q_VS, k, EK_BUS, n)
        _rk4(k * ts, tones, ts, nsub, xn, Y, CTRL, P, tb_i, tb_scale, br_i, br_f, emf, bus_f, bus_alg,
             fac_ptr, fac_idx, fac_val, fac_diag, w1, kn, kY, tmpn, tmpY, accn, accY, v, w,
             rhs)
        for m in range(nt):
            if tb_i[m, TI_ON] == 0:
                continue
            Y[m, Y_THETA] = wrap_angle(Y[m, Y_THETA])
            Y[m, Y_THETA_SL] = wrap_angle(Y[m, Y_THETA_SL])
            gsc = tb_i[m, TI_GSC] != 0
            if gsc:
                Y[m, Y_THETA_G] = wrap_angle(Y[m, Y_THETA_G])
            st, what = bound_after_step(P[m], Y[m], gsc)
            if st != ST_OK:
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
_TEMPLATES = ("_rsc_sample", "_fail", "_run_samples")
"""The templates of this module (with :data:`dfiglab.emt.network.kernel.TEMPLATES`):
``_run_samples`` is compiled with the others pasted in, per set of PLL types."""


_INLINED = (machine_currents, wrap_angle, solve_factored, pi_constants, rsc_control,
            gsc_control, slip_with_speed, drive_train_rhs, rotor_flux_rhs, stator_flux_rhs,
            record_row, bound_at_sample, stop)
"""The step functions of other modules the templates call, pasted into the sample loop
(:func:`dfiglab.emt.splice.splice_calls`)."""

_IR_INLINED = (bound_after_step,)
"""The steps :func:`~dfiglab.emt.splice.splice_calls` cannot paste (a return inside a loop,
its result assigned): inlined by numba (:func:`~dfiglab.emt.jit.inline_copy`)."""

_CALLED = (gsc_frame, hold_through_delay, pll_frame_gains, torque_reference, outer_references,
           feed_forward, electrical_torque, outer_measurements, tustin_lowpass, tustin_pi)
"""The steps those call in turn (compiled on their own): in the cache fingerprint only."""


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


def _pll_names(steps) -> dict:
    return {name: fn for k, (rhs, sample) in enumerate(steps)
            for name, fn in ((f"PLL_RHS_{k}", rhs), (f"PLL_SAMPLE_{k}", sample))}


def _templates() -> dict:
    gp = vars(plant)
    out = {name: gp[name] for name in plant.TEMPLATES}
    out.update({name: globals()[name] for name in _TEMPLATES})
    return out


def _spliced(name: str, steps, ns: dict):
    """The plain function: the template ``name`` with the other templates, the steps of
    :data:`_INLINED` and the PLL steps ``steps`` (one pair per slot) pasted in
    (:func:`~dfiglab.emt.splice.splice_calls`, globals ``ns``); a PLL type whose steps cannot
    be pasted is inlined by numba instead."""
    templates = _templates()
    callees = {n: t for n, t in templates.items() if n != "_run_samples"}
    callees.update({fn.__name__: fn for fn in _INLINED})
    plls = _pll_names(steps)
    try:
        return splice_calls(templates[name], {**callees, **plls}, ns, strict=False)
    except SpliceError:
        for slot, step in plls.items():
            ns[slot] = inline_copy(step)
        return splice_calls(templates[name], callees, ns, strict=False, rebound=tuple(plls))


def _build(name: str, steps, ns: dict, tag: str):
    fn = _spliced(name, steps, ns)
    fn.__qualname__ = f"network{name}__{tag}"
    fn.__module__ = __name__
    return jit()(fn)


def network_kernels_for(steps: tuple) -> NetworkKernels:
    """The network kernels with the PLL steps ``steps`` = ((rhs, sample), ...) in the slots
    0, 1, 2 (at most :data:`~dfiglab.emt.network.layout.N_PLL_SLOTS`; unused slots repeat
    the last pair). Built once per process and tuple: the sample loop and the right-hand
    side alone (for tests and benchmarks), each with the templates and steps it calls
    pasted in at the source level (a call between separately compiled functions with
    array arguments costs ~70 ns; numba's IR inlining of the dozens per right-hand side
    made the loop 1.4-2.5x slower, docs/networks.md "Speed"); cached on disk under a name that
    changes with the code of every step it calls and of the splice."""
    from dfiglab.emt.network.layout import N_PLL_SLOTS
    steps = tuple(steps)
    if not 1 <= len(steps) <= N_PLL_SLOTS:
        raise ValueError(f"network kernel: {len(steps)} PLL types, 1 to {N_PLL_SLOTS} allowed")
    steps = steps + (steps[-1],) * (N_PLL_SLOTS - len(steps))
    if steps not in _KERNELS:
        templates = _templates()
        splicer = sys.modules[splice_calls.__module__]
        machinery = [f for f in vars(splicer).values() if isinstance(f, _pytypes.FunctionType)
                     and f.__module__ == splicer.__name__]
        tag = _fingerprint([f for pair in steps for f in pair] + list(_INLINED)
                           + list(_IR_INLINED) + list(_CALLED) + list(templates.values())
                           + [splice_calls] + machinery)
        ns = {**vars(plant), **globals()}
        for fn in _IR_INLINED:
            ns[fn.__name__] = inline_copy(fn)
        run = _build("_run_samples", steps, ns, tag)
        rhs_alone = _build("_network_rhs", steps, ns, tag)
        _KERNELS[steps] = NetworkKernels(rhs_alone, run)
    return _KERNELS[steps]
