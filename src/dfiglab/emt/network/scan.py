"""Frequency scan of a network at a source's bus by injection in the network EMT: the
admittance of everything the source feeds (the rest of the network, turbines included) in
the sequence frame of :mod:`dfiglab.network.nodal` (docs/networks.md, "Time domain").

Per dq frequency f (> 0), two runs inject a small tone into the source's EMF, one at the
stationary frequency f_1 + f and one at f_1 - f; in each, the bus voltage v and the current
the source delivers into the network i (= minus its branch current) are fitted over a window
of whole periods as x(t) = A e^{j 2 pi f t} + B e^{-j 2 pi f t} + slow terms in the common
frame (:func:`_fit`).
The sequence vectors are [A, conj(B)] (the channels of nodal.py: stationary f_1 + f and the
conjugate of f_1 - f), and the 2 x 2 admittance is Y = [i_1 i_2] [v_1 v_2]^-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dfiglab.params import ParameterError

__all__ = ["NetworkScan", "scan_at_source", "rest_admittance", "MAX_SCAN_FREQUENCIES"]

MAX_SCAN_FREQUENCIES = 200


@dataclass(frozen=True)
class NetworkScan:
    """Scanned sequence-frame admittance ``y`` (n, 2, 2) [p.u. system base] at dq
    frequencies ``f_hz`` (n,) [Hz] at ``bus``, into the network from source ``source``."""

    f_hz: np.ndarray
    y: np.ndarray
    bus: str
    source: str


def _fit(t: np.ndarray, x: np.ndarray, f: float, f1: float, slow_order: int = 2
         ) -> tuple[complex, complex]:
    """(A, B) of x = A e^{j w t} + B e^{-j w t} + slow terms, by least squares: a
    polynomial of degree ``slow_order`` in t at 0 Hz (the operating point and its slow drift)
    and at -f_1 (the stator flux's decaying "DC offset" of the stationary frame, which the
    injection's start excites; as :func:`dfiglab.scan._phasors_ls`)."""
    w = 2 * np.pi * f
    tau = (t - t.mean()) / (t[-1] - t[0])
    rot = np.exp(-2j * np.pi * f1 * t)
    slow = [tau ** k for k in range(slow_order + 1)]
    m = np.column_stack([np.exp(1j * w * t), np.exp(-1j * w * t)] + slow
                        + [rot * p for p in slow])
    c = np.linalg.lstsq(m, x, rcond=None)[0]
    return complex(c[0]), complex(c[1])


def _scan_run(nsys, options, source_index: int, amplitude_pu: float, settle_s: float,
              periods: int, task: tuple) -> tuple:
    """One injection run of a scan: ``task`` = (point k, dq f [Hz], which 0/1: the tone at
    f_1 + f or f_1 - f) -> (k, which, [A_v, conj B_v], [A_i, conj B_i]). A module-level
    function of picklable arguments, so that any executor can run it."""
    from dfiglab.emt.network.simulate import Channels, simulate_network
    k, fk, which = task
    pu = nsys.pu
    j = pu.source_emf[source_index][0]
    br = pu.branches[j]
    bus = pu.bus_names[br.a]
    f1 = pu.f1_hz
    t0 = 0.01
    dur = t0 + settle_s + max(0.1, periods / fk)
    f_stat = f1 + fk if which == 0 else f1 - fk
    r = simulate_network(nsys, dur, options=options,
                         channels=Channels((), (bus,), (f"source.{br.name}",)),
                         injection=((source_index, f_stat, amplitude_pu, t0),))
    if r.diverged:
        raise ParameterError(f"scan at {fk:g} Hz: the run diverged ({r.message}); the scan "
                             "needs a stable network")
    m = r.t_s >= t0 + settle_s
    t = r.t_s[m]
    v = r.buses.column(f"{bus}.v_d")[m] + 1j * r.buses.column(f"{bus}.v_q")[m]
    i = -(r.branches.column(f"source.{br.name}.i_d")[m]
          + 1j * r.branches.column(f"source.{br.name}.i_q")[m])
    av, bv = _fit(t, v, fk, f1)
    ai, bi = _fit(t, i, fk, f1)
    return k, which, [av, np.conj(bv)], [ai, np.conj(bi)]


def scan_at_source(nsys, source: str, f_hz, amplitude_pu: float = 0.01,
                   settle_s: float = 0.3, periods: int = 10, options=None,
                   executor=None) -> NetworkScan:
    """Scan the network at the bus of ``source`` (a source of the network file).

    Parameters
    ----------
    nsys : NetworkSystem (R_s kept).
    source : name of the source whose EMF carries the tones; the scan is at its bus.
    f_hz : dq frequencies [Hz], each > 0 and != f_1 (n <= :data:`MAX_SCAN_FREQUENCIES`).
    amplitude_pu : tone amplitude [p.u.] (small signal).
    settle_s : time from the tone's start to the window [s].
    periods : whole periods of f in the fit window (at least 0.1 s).
    executor : an executor of :mod:`dfiglab.executors`, not yet entered (default: serial,
        in this process); the 2 n runs are independent tasks (the same results on any
        executor). The scan enters and closes it.
    """
    from dfiglab.executors import SerialExecutor
    pu = nsys.pu
    names = [pu.branches[j].name for j, _ in pu.source_emf]
    if source not in names:
        raise ParameterError(f"--source: {source!r} is not a source (sources: "
                             f"{', '.join(names)})")
    s_idx = names.index(source)
    f = np.atleast_1d(np.asarray(f_hz, float))
    f1 = pu.f1_hz
    if f.size > MAX_SCAN_FREQUENCIES or not np.all(np.isfinite(f)) or np.any(f <= 0) \
            or np.any(np.isclose(f, f1)):
        raise ParameterError(f"f_hz: 1 to {MAX_SCAN_FREQUENCIES} finite dq frequencies > 0 "
                             f"and != f_1 = {f1:g} Hz")
    tasks = [(k, float(fk), which) for k, fk in enumerate(f) for which in (0, 1)]
    cols: dict[tuple[int, int], tuple] = {}
    ex = SerialExecutor() if executor is None else executor
    with ex:                           # as dfiglab.scan.frequency_scan: the scan owns it
        for out in ex.map_unordered(_scan_run, tasks, nsys, options, s_idx,
                                    float(amplitude_pu), float(settle_s), int(periods)):
            if out.error is not None:
                raise ParameterError(f"scan run {out.task}: {out.error}")
            k, which, vc, ic = out.result
            cols[(k, which)] = (vc, ic)
    y = np.empty((f.size, 2, 2), complex)
    for k in range(f.size):
        v = np.array([cols[(k, 0)][0], cols[(k, 1)][0]]).T
        i = np.array([cols[(k, 0)][1], cols[(k, 1)][1]]).T
        y[k] = i @ np.linalg.inv(v)
    j = pu.source_emf[s_idx][0]
    return NetworkScan(f, y, pu.bus_names[pu.branches[j].a], source)


def rest_admittance(nsys, source: str, f_hz) -> np.ndarray:
    """The nodal model of what :func:`scan_at_source` measures: the (n, 2, 2)
    sequence-frame admittance at the source's bus of the network without that source (the
    nodal admittance of :mod:`dfiglab.network.nodal` with the source's branch removed,
    Kron-reduced onto the bus), at dq frequencies ``f_hz`` [Hz]."""
    pu = nsys.pu
    s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, float))
    y = nsys.nodal_admittance_seq(s)
    j = next(j for j, _ in pu.source_emf if pu.branches[j].name == source)
    br = pu.branches[j]
    k, w1 = br.a, pu.omega1
    for ch, p in enumerate((s + 1j * w1, s - 1j * w1)):
        y[:, 2 * k + ch, 2 * k + ch] -= 1.0 / br.impedance(p)
    idx = [2 * k, 2 * k + 1]
    rest = [m for m in range(y.shape[1]) if m not in idx]
    a = y[:, idx][:, :, idx]
    if not rest:
        return a
    b, c, d = y[:, idx][:, :, rest], y[:, rest][:, :, rest], y[:, rest][:, :, idx]
    return a - b @ np.linalg.solve(c, d)
