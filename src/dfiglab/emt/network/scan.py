"""Frequency scan of a network at a source's bus by injection in the network EMT: the
admittance of everything the source feeds (the rest of the network, turbines included) in
the sequence frame of :mod:`dfiglab.network.nodal` (docs/networks.md, "Time domain").

Per dq frequency f (> 0), two runs inject a small tone into the source's EMF, one at the
stationary frequency f_1 + f and one at f_1 - f; in each, the bus voltage v and the current
the source delivers into the network i (= minus its branch current) are fitted over a window
of whole periods as x(t) = A e^{j 2 pi f t} + B e^{-j 2 pi f t} + slow terms in the common
frame (:func:`fit_tones`).
The sequence vectors are [A, conj(B)] (the channels of nodal.py: stationary f_1 + f and the
conjugate of f_1 - f), and the 2 x 2 admittance is Y = [i_1 i_2] [v_1 v_2]^-1.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dfiglab.params import ParameterError

__all__ = ["NetworkScan", "scan_at_source", "rest_admittance", "plan_tone_groups",
           "fit_tones", "fit_lines", "fit_window_s", "injection_run", "MAX_SCAN_FREQUENCIES"]

MAX_SCAN_FREQUENCIES = 200


@dataclass(frozen=True)
class NetworkScan:
    """Scanned sequence-frame admittance ``y`` (n, 2, 2) [p.u. system base] at dq
    frequencies ``f_hz`` (n,) [Hz] at ``bus``, into the network from source ``source``."""

    f_hz: np.ndarray
    y: np.ndarray
    bus: str
    source: str


def fit_tones(t: np.ndarray, x: np.ndarray, f, f1: float, slow_order: int = 2) -> np.ndarray:
    """(n, 2) amplitudes (A_k, B_k) of x = sum_k A_k e^{j w_k t} + B_k e^{-j w_k t} + slow
    terms, by least squares over the tones ``f`` [Hz]: a polynomial of degree
    ``slow_order`` in t at 0 Hz (the operating point and its slow drift) and at -f_1 (the
    stator flux's decaying "DC offset" of the stationary frame, which the injection's start
    excites; as :func:`dfiglab.emt.scan._phasors_ls`)."""
    w = 2 * np.pi * np.atleast_1d(np.asarray(f, float))
    tau = (t - t.mean()) / (t[-1] - t[0])
    rot = np.exp(-2j * np.pi * f1 * t)
    slow = [tau ** k for k in range(slow_order + 1)]
    cols = [e for wk in w for e in (np.exp(1j * wk * t), np.exp(-1j * wk * t))]
    m = np.column_stack(cols + slow + [rot * p for p in slow])
    c = np.linalg.lstsq(m, x, rcond=None)[0]
    return c[:2 * w.size].reshape(w.size, 2)


def fit_window_s(group, periods: int) -> float:
    """Fit window of a group of tones [s]: ``periods`` periods of its lowest frequency, at
    least 0.1 s, and 4 / (the closest spacing of its lines) so that the least squares
    separates them."""
    lines = _lines(group)
    gap = min((abs(a - b) for i, a in enumerate(lines) for b in lines[i + 1:]), default=np.inf)
    return float(max(0.1, periods / min(group), 4.0 / gap if np.isfinite(gap) else 0.0))


def _lines(group) -> list[float]:
    """The common-frame frequencies a group measures: +f_k and -f_k per tone [Hz]."""
    return [x for fk in group for x in (fk, -fk)]


def plan_tone_groups(f_hz, f1_hz: float, tones_per_run: int, resolution_hz: float = 2.0
                     ) -> list[tuple[float, ...]]:
    """Frequencies grouped for multi-tone runs (at most ``tones_per_run`` per run), greedily
    in rising order, so that in a group no measured line (+-f_k in the common frame) lies
    within ``resolution_hz`` of another line, of the slow terms (0 and -f_1, the operating
    point and the stator's offset) or of a second-order product of the group's lines
    (+-f_i +- f_j, the mirrors of the non-linearity)."""
    groups: list[list[float]] = []
    for fk in sorted(float(x) for x in f_hz):
        for g in groups:
            if len(g) < tones_per_run and _compatible(g + [fk], f1_hz, resolution_hz):
                g.append(fk)
                break
        else:
            groups.append([fk])
    return [tuple(g) for g in groups]


def _compatible(group, f1: float, res: float) -> bool:
    """No line of ``group`` within ``res`` of another, of 0 or -f_1, or of a second-order
    product +-f_i +- f_j."""
    lines = _lines(group)
    products = [a + b for i, a in enumerate(lines) for b in lines[i:]]
    forbidden = [0.0, -f1] + [q for q in products if abs(q) > 1e-9]
    for i, a in enumerate(lines):
        if any(abs(a - b) < res for b in lines[i + 1:]) or any(abs(a - q) < res
                                                                for q in forbidden):
            return False
    return True


def injection_run(nsys, options, channels, group, which: int, source_index: int,
                  amplitude_pu: float, settle_s: float, periods: int):
    """Simulate one injection run: the tones of ``group`` (dq frequencies [Hz]) at f_1 + f
    (``which`` 0) or f_1 - f (1) from the source ``source_index`` with ``amplitude_pu``,
    from t0 = 0.01 s, for the settle time and the fit window (:func:`fit_window_s`), writing
    ``channels``. Returns (the run, its fit window's time [s], the mask of that window).

    Raises
    ------
    ParameterError : the run diverged (a scan needs a stable network).
    """
    from dfiglab.emt.network.simulate import simulate_network
    f1 = nsys.pu.f1_hz
    t0 = 0.01
    dur = t0 + settle_s + fit_window_s(group, periods)
    tones = tuple((source_index, f1 + fk if which == 0 else f1 - fk, amplitude_pu, t0)
                  for fk in group)
    r = simulate_network(nsys, dur, options=options, channels=channels, injection=tones)
    if r.diverged:
        raise ParameterError(f"scan at {group} Hz: the run diverged ({r.message}); the scan "
                             "needs a stable network")
    m = r.t_s >= t0 + settle_s
    return r, r.t_s[m], m


def fit_lines(t: np.ndarray, x: np.ndarray, group, f1: float) -> np.ndarray:
    """(n, 2) [A_k, conj B_k] of :func:`fit_tones` (the second column conjugated, as the
    admittance's columns take it)."""
    c = fit_tones(t, x, group, f1)
    c[:, 1] = np.conj(c[:, 1])
    return c


def _scan_run(nsys, options, source_index: int, amplitude_pu: float, settle_s: float,
              periods: int, task: tuple) -> tuple:
    """One injection run of a scan: ``task`` = (group g, its dq frequencies [Hz], which
    0/1: the tones at f_1 + f or at f_1 - f) -> (g, which, (n, 2) [A_v, conj B_v],
    (n, 2) [A_i, conj B_i]). A module-level function of picklable arguments, so that any
    executor can run it."""
    from dfiglab.emt.network.simulate import Channels
    g, group, which = task
    pu = nsys.pu
    br = pu.branches[pu.source_emf[source_index][0]]
    bus = pu.bus_names[br.a]
    r, t, m = injection_run(nsys, options, Channels((), (bus,), (f"source.{br.name}",)),
                            group, which, source_index, amplitude_pu, settle_s, periods)
    v = r.buses.column(f"{bus}.v_d")[m] + 1j * r.buses.column(f"{bus}.v_q")[m]
    i = -(r.branches.column(f"source.{br.name}.i_d")[m]
          + 1j * r.branches.column(f"source.{br.name}.i_q")[m])
    return g, which, fit_lines(t, v, group, pu.f1_hz), fit_lines(t, i, group, pu.f1_hz)


def scan_at_source(nsys, source: str, f_hz, amplitude_pu: float = 0.01,
                   settle_s: float = 0.3, periods: int = 10, options=None,
                   executor=None, tones_per_run: int = 1) -> NetworkScan:
    """Scan the network at the bus of ``source`` (a source of the network file).

    Parameters
    ----------
    nsys : NetworkSystem (R_s kept).
    source : name of the source whose EMF carries the tones; the scan is at its bus.
    f_hz : dq frequencies [Hz], each > 0 and != f_1 (n <= :data:`MAX_SCAN_FREQUENCIES`).
    amplitude_pu : tone amplitude [p.u.] (small signal), per tone.
    settle_s : time from the tones' start to the window [s].
    periods : whole periods of the lowest frequency of a run in its fit window (and at
        least 0.1 s and 4 / the closest spacing of its lines).
    executor : an executor of :mod:`dfiglab.core.executors`, not yet entered (default: serial,
        in this process); the runs are independent tasks (the same results on any
        executor). The scan enters and closes it.
    tones_per_run : frequencies per pair of runs (multi-tone), grouped by
        :func:`plan_tone_groups` so that no line meets another, a mirror or a product.
    """
    from dfiglab.core.executors import SerialExecutor
    pu = nsys.pu
    names = [pu.branches[j].name for j, _ in pu.source_emf]
    if source not in names:
        raise ParameterError(f"--source: {source!r} is not a source (sources: "
                             f"{', '.join(names)})")
    s_idx = names.index(source)
    f = np.atleast_1d(np.asarray(f_hz, float))
    f1 = pu.f1_hz
    if f.size > MAX_SCAN_FREQUENCIES or not np.all(np.isfinite(f)) or np.any(f <= 0) \
            or np.any(np.isclose(f, f1)) or np.unique(f).size != f.size:
        raise ParameterError(f"f_hz: 1 to {MAX_SCAN_FREQUENCIES} distinct finite dq "
                             f"frequencies > 0 and != f_1 = {f1:g} Hz")
    if isinstance(tones_per_run, bool) or not isinstance(tones_per_run, int) \
            or not 1 <= tones_per_run <= 32:
        raise ParameterError(f"--tones-per-run: expected an integer in [1, 32], got "
                             f"{tones_per_run!r}")
    groups = plan_tone_groups(f, f1, tones_per_run)
    tasks = [(g, grp, which) for g, grp in enumerate(groups) for which in (0, 1)]
    cols: dict[tuple[int, int], tuple] = {}
    ex = SerialExecutor() if executor is None else executor
    with ex:                           # as dfiglab.emt.scan.frequency_scan: the scan owns it
        for out in ex.map_unordered(_scan_run, tasks, nsys, options, s_idx,
                                    float(amplitude_pu), float(settle_s), int(periods)):
            if out.error is not None:
                raise ParameterError(f"scan run {out.task}: {out.error}")
            g, which, cv, ci = out.result
            cols[(g, which)] = (cv, ci)
    y_of: dict[float, np.ndarray] = {}
    for g, grp in enumerate(groups):
        for n, fk in enumerate(grp):
            v = np.array([cols[(g, 0)][0][n], cols[(g, 1)][0][n]]).T
            i = np.array([cols[(g, 0)][1][n], cols[(g, 1)][1][n]]).T
            y_of[fk] = i @ np.linalg.inv(v)
    y = np.array([y_of[float(fk)] for fk in f])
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
