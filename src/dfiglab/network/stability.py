"""Frequency-domain stability of a network: the multi-bus generalized Nyquist criterion,
closed-loop poles as zeros of the return difference, bus and turbine participation, and the
two-port (PCC) view at any turbine bus.

* GNC (eq. (15) of [1]_ for 2M x 2M): clockwise encirclements of the origin by
  ``F = det(I + Y_dev Z_net)`` along the alpha-beta axis -f_max..f_max (indented to the right
  around every declared axis pole, closed at infinity where F -> constant; local grids
  around the turbines' near-axis poles, :func:`dfiglab.stability.nyquist.local_pole_grid_hz`), refined with
  :func:`dfiglab.core.winding.refine_path` until no step turns F by more than 0.25 rad, then every
  step verified at its midpoint (a loop hidden between two samples is refined); closed-loop
  RHP poles = encirclements + the open-loop RHP poles of every device (each device once:
  an aggregate of N machines is one device) + those of the passive network (none).
* Closed-loop poles: the zeros of F located by :func:`dfiglab.stability.poles.closed_loop_poles`
  (argument-principle count on the dq axis, then Newton from the minima of |F|), the same
  search as for one turbine, through a 2 x 2 adapter whose determinant is F.
* Participation at a mode s0 (a zero of F): the eigenvalue of the nodal admittance
  Y_nodal(s0) (2N x 2N, sequence frame) nearest zero, with right and left eigenvectors r, l
  (l^T r = 1); bus participation |r_k l_k| summed over bus k's two channels, turbine
  participation |l_k^T Y_t(s0) r_k| (the share of the critical nodal eigenvalue carried by
  turbine t's admittance), each normalised to sum 1.

When the network is one turbine on one source (the network of a case) :func:`assess_network`
also returns :func:`dfiglab.stability.assess` of that case (``single``): the single-turbine
results, bit for bit.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dfiglab.core.errors import AnalysisError
from dfiglab.core.frames import sequence_to_dq
from dfiglab.core.winding import refine_path, turns_to_count, winding_angle
from dfiglab.grids.pcc import near_axis_poles_ab
from dfiglab.network.elements import Network
from dfiglab.network.nodal import NetworkSystem, build_network_system
from dfiglab.stability.nyquist import (
    F_MAX_HZ,
    INDENT_HZ,
    MAX_NEAR_AXIS_POLES,
    NEAR_AXIS_RE_PER_S,
    default_axis_hz,
    local_pole_grid_hz,
)

__all__ = ["NetworkGNC", "network_gnc", "network_poles", "ModeParticipation", "participation",
           "NetworkAssessment", "assess_network", "bus_view", "single_case"]


@dataclass(frozen=True)
class NetworkGNC:
    """Multi-bus GNC result: ``encirclements`` (clockwise, of the origin by F),
    ``open_loop_rhp_poles`` (devices + passive network), verdict and the contour."""

    encirclements: int
    open_loop_rhp_poles: int
    stable: bool
    winding_residual_rad: float
    axis_poles_ab_hz: tuple[float, ...]
    f_hz: np.ndarray = field(repr=False)
    det: np.ndarray = field(repr=False)

    @property
    def closed_loop_rhp_poles(self) -> int:
        return self.encirclements + self.open_loop_rhp_poles

    def as_dict(self) -> dict:
        return {"encirclements": self.encirclements,
                "open_loop_rhp_poles": self.open_loop_rhp_poles,
                "closed_loop_rhp_poles": self.closed_loop_rhp_poles, "stable": self.stable,
                "winding_residual_rad": self.winding_residual_rad,
                "axis_poles_ab_hz": list(self.axis_poles_ab_hz), "axis_points": int(self.f_hz.size)}


LIGHT_DAMPING = 0.2
"""Passive poles with a damping ratio below this get a dense axis band (F turns fast there)."""


def resonance_points_ab_hz(nsys: NetworkSystem, per_band: int = 21) -> np.ndarray:
    """Alpha-beta frequencies [Hz] densely around the lightly damped passive poles p (both
    channels: Im p / 2 pi and 2 f_1 + Im p / 2 pi, and the conjugates), +-5 |Re p| wide, so
    that a narrow resonance (a cable, a series capacitor) cannot fall between two samples."""
    p = nsys.passive_poles_per_s
    p = p[(np.abs(p.imag) > 0) & (-p.real < LIGHT_DAMPING * np.abs(p))
          & (np.abs(p.real) > 0)]
    if p.size == 0:
        return np.zeros(0)
    f1 = nsys.f1_hz
    width = 5 * np.abs(p.real) / (2 * np.pi)
    offsets = np.linspace(-1.0, 1.0, per_band)
    centres = np.concatenate([p.imag, -p.imag]) / (2 * np.pi)
    centres = np.concatenate([centres, centres + 2 * f1])
    widths = np.tile(width, 4)
    pts = (centres[:, None] + widths[:, None] * offsets[None, :]).ravel()
    return pts[np.abs(pts) < F_MAX_HZ]


VERIFY_PASSES = 6
"""Bound on the midpoint verification passes of the network GNC contour."""


def _verified(f, det, seg, fn, tol_rad: float, max_passes: int):
    """Check every step of the refined contour at its midpoint: where F at the midpoint is
    off the short arc between the ends (a loop of F hidden between two samples, which no
    end-point test sees) or turns by more than ``tol_rad`` from either end, keep the
    midpoint and refine again (at most :data:`VERIFY_PASSES` passes)."""
    from dfiglab.core.winding import insert_points
    for _ in range(VERIFY_PASSES):
        same = np.nonzero((seg[1:] == seg[:-1]) & (np.diff(f) > 2e-7))[0]
        mid = 0.5 * (f[same] + f[same + 1])
        fm = fn(mid)
        a1 = np.angle(fm / det[same])
        a2 = np.angle(det[same + 1] / fm)
        whole = np.angle(det[same + 1] / det[same])
        bad = (np.abs(a1 + a2 - whole) > 1e-6) | (np.abs(a1) > tol_rad) | (np.abs(a2) > tol_rad)
        bad |= ~np.isfinite(fm)
        if not np.any(bad):
            break
        f, seg, det = insert_points(f, seg, det, mid[bad], seg[same][bad], fm[bad])
        f, det, seg = refine_path(f, det, fn, tol_rad=tol_rad, max_passes=max_passes,
                                  min_dt=1e-7, segment=seg)
    return f, det, seg


def nodal_singular_ab_hz(nsys: NetworkSystem) -> tuple[float, ...]:
    """Alpha-beta frequencies [Hz] where a lossless series branch (r = 0) has an infinite
    admittance: an L branch at ab 0, an L-C branch at +-1/sqrt(LC), in both channels (+ 2 f_1).
    F = det(I + Y_dev Z_net) is finite there (Z_net has a zero, not a pole) but its nodal
    evaluation is not, so the contour steps round them as round an axis pole: a half-circle
    of INDENT_HZ about a point where F is analytic and non-zero adds no winding."""
    f1, out = nsys.f1_hz, set()
    for b in nsys.pu.branches:
        if b.r != 0.0 or b.l <= 0.0:
            continue
        f = math.sqrt(b.elastance / b.l) / (2 * math.pi) if b.elastance else 0.0
        out.update(round(x, 9) for x in (f, -f, f + 2 * f1, -f + 2 * f1))
    return tuple(sorted(out))


def network_gnc(nsys: NetworkSystem, tol_rad: float = 0.25, max_passes: int = 12) -> NetworkGNC:
    """The generalized Nyquist criterion of a network (module docstring).

    Raises
    ------
    AnalysisError : F not finite on the contour or its winding not resolved.
    """
    f1 = nsys.f1_hz
    declared = [p for p in nsys.axis_poles_ab_hz() if -F_MAX_HZ < p < F_MAX_HZ]
    poles = sorted(set(declared) | {f for f in nodal_singular_ab_hz(nsys)
                                    if -F_MAX_HZ < f < F_MAX_HZ})
    lo, hi = nsys.band_ab_hz or (-F_MAX_HZ, F_MAX_HZ)     # measured devices: their data band
    f0 = default_axis_hz(f1_hz=f1)
    if nsys.band_ab_hz:
        poles = [p for p in poles if lo + INDENT_HZ < p < hi - INDENT_HZ]
        f0 = np.union1d(f0[(f0 > lo) & (f0 < hi)], [lo, hi])
    ends = [p + d for p in poles for d in (-INDENT_HZ, INDENT_HZ)]
    f = np.unique(np.concatenate([f0, ends]))
    keep = np.ones(f.size, bool)
    for p in poles:
        keep &= np.abs(f - p) >= INDENT_HZ * (1 - 1e-9)
    f = np.union1d(f[keep], resonance_points_ab_hz(nsys))
    near = sorted({p for t in nsys.turbines for p in near_axis_poles_ab(t.device, NEAR_AXIS_RE_PER_S)
                   if 0.0 < abs(p.real)}, key=lambda p: (abs(p.real), p.imag))
    if near:     # the turbines' own poles near the axis (dfiglab.stability.nyquist)
        f = np.union1d(f, local_pole_grid_hz(f, tuple(near[:MAX_NEAR_AXIS_POLES])))
    f = f[(f >= lo) & (f <= hi)]
    for p in poles:
        f = f[np.abs(f - p) >= INDENT_HZ * (1 - 1e-9)]
    seg = np.searchsorted(poles, f) if poles else np.zeros(f.size, int)

    def fn(x):
        return nsys.characteristic(2j * np.pi * (np.asarray(x) - f1))

    with np.errstate(all="ignore"):
        f, det, seg = refine_path(f, fn(f), fn, tol_rad=tol_rad, max_passes=max_passes,
                                  min_dt=1e-7, segment=seg)
        f, det, seg = _verified(f, det, seg, fn, tol_rad, max_passes)
    if not np.all(np.isfinite(det)):
        raise AnalysisError(f"det(I + Y Z_net) is not finite at {f[~np.isfinite(det)][0]:+.6g} "
                            "Hz on the Nyquist contour: an undeclared pole on the axis")
    total = winding_angle(det, seg)
    phi = np.linspace(-np.pi / 2, np.pi / 2, 65)
    for p in poles:
        s_ab = 2j * np.pi * p + 2 * np.pi * INDENT_HZ * np.exp(1j * phi)
        arc = nsys.characteristic(s_ab - 2j * np.pi * f1)
        total += winding_angle(arc)
    total += float(np.angle(det[0] / det[-1]))
    ccw, residual = turns_to_count(total)
    if residual > 0.5:
        raise AnalysisError(f"network GNC: winding not resolved (residual {residual:.2f} rad)")
    p_ol = nsys.open_loop_rhp_poles()
    p_ol = 0 if p_ol is None else p_ol
    return NetworkGNC(-ccw, p_ol, (-ccw + p_ol) == 0, residual, tuple(declared), f, det)


@dataclass(frozen=True, eq=False)
class _ScalarDevice:
    """2 x 2 adapter for :mod:`dfiglab.stability.poles`: Y = diag(F - 1, 0) against Z = I, so that
    det(I + Y Z) = F (the network's return difference)."""

    nsys: NetworkSystem

    f1_hz = property(lambda self: self.nsys.f1_hz)
    analytic = property(lambda self: self.nsys.analytic)
    frequency_range_ab_hz = property(lambda self: None)

    def admittance_s(self, s_dq):
        s = np.atleast_1d(np.asarray(s_dq, complex))
        out = np.zeros((s.size, 2, 2), complex)
        out[:, 0, 0] = self.nsys.characteristic(s) - 1.0
        return out

    def axis_poles_ab_hz(self):
        return self.nsys.axis_poles_ab_hz()

    def open_loop_rhp_poles(self):
        return self.nsys.open_loop_rhp_poles()

    def describe(self):
        return self.nsys.describe()


@dataclass(frozen=True)
class _IdentityGrid:
    f1_hz: float
    analytic = property(lambda self: True)
    frequency_range_ab_hz = property(lambda self: None)

    def impedance_s(self, s_dq):
        s = np.atleast_1d(np.asarray(s_dq, complex))
        return np.broadcast_to(np.eye(2, dtype=complex), (s.size, 2, 2)).copy()

    def axis_poles_ab_hz(self):
        return ()

    def open_loop_rhp_poles(self):
        return 0

    def describe(self):
        return {}


def network_poles(nsys: NetworkSystem, expected: int | None = None, max_rounds: int = 4,
                  sigma_range: tuple[float, float] = (-300.0, 400.0), seeds=None):
    """Closed-loop poles of the network: zeros of F located by
    :func:`dfiglab.stability.poles.closed_loop_poles`, in a region (|f| <= 2 kHz first) that grows
    x2.5 in frequency (bounded: ``max_rounds``, up to F_MAX_HZ) until the RHP zeros
    located are as many as ``expected`` (default: the network GNC's count, which samples the
    resonances densely). ``rhp_expected`` is that count, ``complete`` whether it was met;
    ``sigma_range``: the initial region of Re s [1/s], as for one turbine.

    ``seeds``: the state space's eigenvalues (a
    :class:`~dfiglab.network.sparse_modes.LeastDamped`: every eigenvalue of its strip),
    as the single-turbine path uses them: each (and its conjugate) is polished by Newton
    steps on the exact-delay F (:func:`_seeded`, bounded); when the RHP zeros so found are
    as many as ``expected`` they are the result (region: the strip searched), else the
    search above runs as without seeds."""
    from dataclasses import replace

    from dfiglab.stability.poles import closed_loop_poles
    if expected is None:
        expected = network_gnc(nsys).closed_loop_rhp_poles
    if seeds is not None:
        from dfiglab.devices.dfig import SingularFrequencyError
        try:
            ps = _seeded(nsys, seeds)
        except SingularFrequencyError:            # a seed on a model singularity
            ps = None
        if ps is not None and ps.rhp_count == expected:
            return replace(ps, rhp_expected=expected, complete=True)
    f_max = 2000.0
    ps = None
    for _ in range(max_rounds):
        n_freq = int(min(8001, 801 * max(1.0, f_max / 2000.0)))
        ps = closed_loop_poles(_ScalarDevice(nsys), _IdentityGrid(nsys.f1_hz),
                               sigma_range=sigma_range, f_max_hz=f_max, n_freq=n_freq)
        if ps.rhp_count >= expected or f_max >= F_MAX_HZ:
            break
        f_max = min(2.5 * f_max, F_MAX_HZ)
    ps = replace(ps, poles=_polished(nsys, ps.poles))
    return replace(ps, rhp_expected=expected, complete=ps.rhp_count == expected)


SEED_ITERATIONS = 40
"""Bound on the Newton steps from a state-space eigenvalue (linear convergence at a
multiple zero: alike turbines in symmetric positions)."""


def _seeded(nsys: NetworkSystem, ld):
    """Zeros of the exact-delay F reached by Newton from every eigenvalue of the strip of
    ``ld`` and its conjugate (vectorised over the seeds still moving; a step larger than
    1e-3 |s| or not finite drops the seed, which then belongs to no zero of F: a mode F
    cannot show, or a Pade pole). A zero reached from k seeds is k poles (a multiple zero)."""
    from dfiglab.stability.poles import Pole, PoleSearch
    z = np.asarray(ld.strip, complex)
    z = np.concatenate([z, np.conj(z[np.abs(z.imag) > 0])])
    f1 = nsys.f1_hz
    for f_ab in nsys.axis_poles_ab_hz():          # F has a pole there, not a zero
        p = 2j * np.pi * (f_ab - f1)
        z = z[np.abs(z - p) > 1e-6 * (1 + abs(p))]
    alive = np.ones(z.size, bool)
    done = np.zeros(z.size, bool)
    for _ in range(SEED_ITERATIONS):
        act = np.nonzero(alive & ~done)[0]
        if act.size == 0:
            break
        x = z[act]
        h = 1e-7 * (1.0 + np.abs(x))
        with np.errstate(all="ignore"):
            f0 = nsys.characteristic(x)
            df = (nsys.characteristic(x + h) - nsys.characteristic(x - h)) / (2 * h)
            step = f0 / df
        bad = ~np.isfinite(step) | (np.abs(step) > 1e-3 * (1 + np.abs(x)))
        alive[act[bad]] = False
        step = np.where(bad, 0, step)
        z[act] = x - step
        done[act[~bad & (np.abs(step) <= 1e-12 * (1 + np.abs(x)))]] = True
    z = z[done]
    poles = [Pole(float(x.real), float(x.imag / (2 * np.pi)), f1) for x in z]
    poles.sort(key=lambda p: (p.damping_ratio, -p.real_per_s, -p.f_hz))
    lo, hi, f_max = ld.covered
    return PoleSearch(tuple(poles), (float(lo), float(hi)), float(f_max))


def _polished(nsys: NetworkSystem, poles, iterations: int = 12) -> tuple:
    """Newton steps on F at every located zero until the step is below 1e-13 |s| (the
    search accepts |F| < 1e-7 x its median, loose where det F is large); vectorised."""
    from dfiglab.stability.poles import Pole
    if not poles:
        return tuple(poles)
    z = np.array([p.s for p in poles])
    for _ in range(iterations):
        h = 1e-7 * (1.0 + np.abs(z))
        with np.errstate(all="ignore"):
            f0 = nsys.characteristic(z)
            df = (nsys.characteristic(z + h) - nsys.characteristic(z - h)) / (2 * h)
            step = np.where(np.abs(df) > 0, f0 / np.where(df == 0, 1, df), 0)
        step = np.where(np.isfinite(step) & (np.abs(step) < 1e-3 * (1 + np.abs(z))), step, 0)
        z = z - step
        if np.all(np.abs(step) <= 1e-13 * (1 + np.abs(z))):
            break
    f1 = nsys.f1_hz
    out = [Pole(float(x.real), float(x.imag / (2 * np.pi)), f1) for x in z]
    out.sort(key=lambda p: (p.damping_ratio, -p.real_per_s, -p.f_hz))
    return tuple(out)


@dataclass(frozen=True)
class ModeParticipation:
    """Bus and turbine participation of one mode s0 [1/s] (dq frame)."""

    s: complex
    f1_hz: float
    nodal_eigenvalue: complex
    buses: dict[str, float]
    turbines: dict[str, float]

    def as_dict(self) -> dict:
        return {"real_per_s": self.s.real, "f_hz": self.s.imag / (2 * math.pi),
                "alphabeta_hz": self.s.imag / (2 * math.pi) + self.f1_hz,
                "nodal_eigenvalue_abs": abs(self.nodal_eigenvalue),
                "bus_participation": self.buses, "turbine_participation": self.turbines}


def participation(nsys: NetworkSystem, s0: complex) -> ModeParticipation:
    """Bus and turbine participation of the mode at s0 (module docstring)."""
    from scipy.linalg import eig
    y = nsys.nodal_admittance_seq(np.array([s0]))[0]
    lam, vl, vr = eig(y, left=True, right=True)
    k = int(np.argmin(np.abs(lam)))
    r, lft = vr[:, k], np.conj(vl[:, k])            # l^T y = lam l^T
    lft = lft / (lft @ r)
    names = nsys.pu.bus_names
    pb = np.abs(r[0::2] * lft[0::2] + r[1::2] * lft[1::2])
    buses = {names[i]: float(v) for i, v in enumerate(pb / (pb.sum() or 1.0))}
    pt = []
    for tm in nsys.turbines:
        sl = slice(2 * tm.bus, 2 * tm.bus + 2)
        yt = tm.admittance_seq(np.array([s0]))[0]
        pt.append(abs(lft[sl] @ yt @ r[sl]))
    tot = sum(pt) or 1.0
    turbines = {tm.turbine.name: float(v / tot) for tm, v in zip(nsys.turbines, pt, strict=True)}
    order = dict(sorted(buses.items(), key=lambda kv: -kv[1]))
    return ModeParticipation(complex(s0), nsys.f1_hz, complex(lam[k]), order,
                             dict(sorted(turbines.items(), key=lambda kv: -kv[1])))


@dataclass(frozen=True, eq=False)
class BusDevice:
    """The turbines at one bus as a PCC device in the common dq frame (system base)."""

    nsys: NetworkSystem
    bus: int

    @property
    def parts(self):
        return [t for t in self.nsys.turbines if t.bus == self.bus]

    f1_hz = property(lambda self: self.nsys.f1_hz)
    analytic = property(lambda self: all(t.device.analytic for t in self.parts))

    @property
    def frequency_range_ab_hz(self):
        rs = [t.device.frequency_range_ab_hz for t in self.parts if t.device.frequency_range_ab_hz]
        return None if not rs else (max(r[0] for r in rs), min(r[1] for r in rs))

    def admittance_s(self, s_dq):
        s = np.atleast_1d(np.asarray(s_dq, complex))
        return sequence_to_dq(sum(t.admittance_seq(s) for t in self.parts))

    def axis_poles_ab_hz(self):
        return tuple(sorted({f for t in self.parts for f in t.device.axis_poles_ab_hz()}))

    def near_axis_poles_ab(self, max_re_per_s):
        return tuple(p for t in self.parts for p in near_axis_poles_ab(t.device, max_re_per_s))

    def open_loop_rhp_poles(self):
        c = [t.device.open_loop_rhp_poles() for t in self.parts]
        return None if any(x is None for x in c) else sum(c)

    def describe(self):
        return {"device": "network_bus", "bus": self.nsys.pu.bus_names[self.bus],
                "turbines": [t.turbine.name for t in self.parts]}


@dataclass(frozen=True, eq=False)
class BusGrid:
    """The rest of the network seen from one turbine bus (other turbines included): the
    bus's 2 x 2 block of the inverse of the nodal admittance without this bus's turbines.
    Its open-loop RHP poles are known (0) only when this bus holds every turbine."""

    nsys: NetworkSystem
    bus: int

    f1_hz = property(lambda self: self.nsys.f1_hz)
    analytic = property(lambda self: self.nsys.analytic)
    frequency_range_ab_hz = property(lambda self: None)

    @property
    def alone(self) -> bool:
        return self.nsys.device_buses == (self.bus,)

    def impedance_s(self, s_dq):
        s = np.atleast_1d(np.asarray(s_dq, complex))
        if self.alone:
            return sequence_to_dq(self.nsys.network_impedance_seq(s))
        y = self.nsys.nodal_admittance_seq(s)
        k = 2 * self.bus
        for t in self.nsys.turbines:
            if t.bus == self.bus:
                y[:, k:k + 2, k:k + 2] -= t.admittance_seq(s)
        rhs = np.zeros((y.shape[1], 2))
        rhs[k, 0] = rhs[k + 1, 1] = 1.0
        z = np.linalg.solve(y, np.broadcast_to(rhs, (s.size,) + rhs.shape))[:, k:k + 2]
        return sequence_to_dq(z)

    def axis_poles_ab_hz(self):
        return self.nsys.axis_poles_ab_hz() if self.alone else ()

    def open_loop_rhp_poles(self):
        return 0 if self.alone else None

    def describe(self):
        return {"grid": "network", "seen_from_bus": self.nsys.pu.bus_names[self.bus]}


def bus_view(nsys: NetworkSystem, bus: str) -> tuple[BusDevice, BusGrid]:
    """(device, grid) at a turbine bus: the equivalent SISO view (eq. (16),
    :func:`dfiglab.stability.siso.intersections`) and, when the bus holds every turbine, the
    one-PCC GNC (:func:`dfiglab.stability.nyquist.generalized_nyquist`) of the network."""
    names = nsys.pu.bus_names
    if bus not in names:
        raise AnalysisError(f"--bus: {bus!r} is not a bus of the network")
    k = names.index(bus)
    if k not in nsys.device_buses:
        raise AnalysisError(f"--bus: bus {bus!r} has no turbine in service (the SISO view "
                            "needs a device there)")
    return BusDevice(nsys, k), BusGrid(nsys, k)


def single_case(net: Network):
    """The case of a one-turbine network (one bus, one source there, one turbine, nothing
    else, system base = the turbine's rating), with the source as its grid; else None."""
    from dfiglab.params import with_overrides
    act = net.active_turbines
    if (len(net.buses) != 1 or len(net.sources) != 1 or len(act) != 1 or act[0].count != 1
            or net.lines or net.transformers or net.shunts or net.filters or net.devices):
        return None
    t, src = act[0], net.sources[0]
    if net.s_base_mva != t.s_rated_mva:
        return None
    return with_overrides(t.case, {"grid.scr": src.s_sc_mva / net.s_base_mva,
                                   "grid.x_over_r": src.x_over_r,
                                   "grid.voltage_pu": src.voltage_pu,
                                   "grid.series_compensation": src.series_compensation})


@dataclass(frozen=True, eq=False)
class NetworkAssessment:
    """A network assessed: system, GNC, closed-loop poles (optional) and the participation
    of each RHP pole and of the least-damped ones; ``single``: the one-turbine
    :class:`~dfiglab.stability.Assessment` when the network is the network of a case."""

    system: NetworkSystem
    gnc: NetworkGNC
    poles: object | None
    modes: tuple[ModeParticipation, ...]
    single: object | None = None
    state_space: object | None = None
    state_space_reason: str | None = None

    @property
    def stable(self) -> bool:
        return self.gnc.stable


def assess_network(net: Network, poles: bool = True, n_modes: int = 4,
                   updates: dict | None = None, state_space: bool = False) -> NetworkAssessment:
    """Load flow + GNC (+ closed-loop poles and participation of the RHP and ``n_modes``
    least-damped poles) of a network; with ``state_space`` also the least-damped modes of
    its state space (:func:`dfiglab.network.sparse_modes.least_damped_modes`, or the reason
    it has none), which seed the pole search (:func:`network_poles`)."""
    nsys = build_network_system(net, updates)
    gnc = network_gnc(nsys)
    ld, reason = (_state_space(nsys) if state_space else (None, None))
    ps = network_poles(nsys, gnc.closed_loop_rhp_poles, seeds=ld) \
        if poles and nsys.analytic else None
    modes = ()
    if ps is not None:
        chosen = [p for p in ps.poles if p.real_per_s > 0 and p.f_hz >= 0]
        target = len(chosen) + n_modes
        for p in ps.poles:
            if len(chosen) >= target:
                break
            if p.f_hz >= 0 and p not in chosen:
                chosen.append(p)
        modes = tuple(participation(nsys, p.s) for p in chosen)
    case = single_case(net)
    single = None
    if case is not None and updates is None:
        from dfiglab.stability import assess
        single = assess(case, poles=poles)
    return NetworkAssessment(nsys, gnc, ps, modes, single, ld, reason)


def _state_space(nsys: NetworkSystem):
    """(least-damped modes, None), or (None, why the network has no state space)."""
    from dfiglab.network.sparse_modes import least_damped_modes
    from dfiglab.network.statespace import network_model
    from dfiglab.params import ParameterError
    try:
        model = network_model(nsys)
    except ParameterError as exc:
        return None, str(exc)
    try:
        return least_damped_modes(model), None
    except AnalysisError as exc:
        return None, str(exc)
