"""Stability of the DFIG-grid interconnection: generalized Nyquist criterion (eq. (15) of [1]_)
and the equivalent SISO impedances with their intersection frequencies and phase
differences (eq. (16)).

Closed loop (motor convention): ``v_s = v_g - Z_g i_s`` and ``i_s = Y v_s`` give
``(I + Y Z_g) i_s = Y v_g``; the return difference is det(I + L) with the loop gain
``L = Y_ab Z_g,ab`` (eq. (15)). Its eigen-loci are drawn; the encirclement count is taken
from the winding of det(I + L) = prod(1 + lambda_k), which is the same number and needs no
eigenvalue sorting. The contour is the imaginary axis from -f_max to +f_max, indented to
the right around the alpha-beta frequencies 0 and 2 f_1 where the neglected R_s leaves
poles on the axis, and closed at infinity, where L tends to a constant.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from dfiglab import mat2
from dfiglab.admittance import admittance_full_s
from dfiglab.frames import dq_to_sequence
from dfiglab.grid import grid_impedance_s
from dfiglab.operating import OperatingPoint, operating_point
from dfiglab.params import Case
from dfiglab.response import FrequencyResponse

__all__ = [
    "GNCResult", "Intersection", "EquivalentSISO", "Assessment",
    "loop_gain_alphabeta", "generalized_nyquist", "equivalent_siso", "intersections",
    "assess", "default_axis_hz", "wrap_phase_deg", "track_eigenvalues",
]

F_MAX_HZ = 20e3
"""Upper end of the Nyquist axis: well past the delay's 1/(2 pi tau) and the 5 kHz
Nyquist rate of T_s, where the loop gain has settled to its high-frequency constant."""
INDENT_HZ = 1e-3
"""Radius of the indentations around the axis poles [Hz]."""


def wrap_phase_deg(x):
    """Wrap phase differences to [-90, 270) deg, so that 180.9 stays 180.9 (not -179.1)."""
    return (np.asarray(x) + 90.0) % 360.0 - 90.0


def default_axis_hz(f_min_hz: float = 0.05, f_max_hz: float = F_MAX_HZ,
                    points_per_decade: int = 30, f1_hz: float = 50.0) -> np.ndarray:
    """Symmetric log-spaced axis -f_max..-f_min, f_min..f_max [Hz] plus a dense band of
    +-3 Hz around f_1 (dq s = 0, where the PI integrator and the 1 Hz reshaping HPF put
    narrow features). The GNC refines it further where the loci turn fast."""
    n = max(2, int(round(points_per_decade * math.log10(f_max_hz / f_min_hz))) + 1)
    pos = np.geomspace(f_min_hz, f_max_hz, n)
    band = np.linspace(f1_hz - 3.0, f1_hz + 3.0, 31)
    return np.union1d(np.concatenate([-pos[::-1], pos]), band)


def _loop_dq_to_ab(case: Case, op: OperatingPoint, s_ab: np.ndarray, reshaping) -> np.ndarray:
    """L_ab = Y_ab Z_g,ab at alpha-beta complex frequencies s_ab [rad/s]."""
    s_dq = s_ab - 1j * case.omega1
    y = admittance_full_s(case, s_dq, op, reshaping)
    # T (Y Z) T^-1 = (T Y T^-1)(T Z T^-1): one frame transform of the product
    return dq_to_sequence(mat2.mul(y, grid_impedance_s(case, s_dq)))


def loop_gain_alphabeta(case: Case, f_hz, op: OperatingPoint | None = None,
                        reshaping: str | None = None) -> FrequencyResponse:
    """L = Y_ab^dfrc Z_g,ab of eq. (15) at stationary-frame frequencies [Hz]."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    op = operating_point(case) if op is None else op
    values = _loop_dq_to_ab(case, op, 2j * np.pi * f, reshaping)
    return FrequencyResponse(f, values, "alphabeta", "loop_gain", "Y Z_g")


def _eig2(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both eigenvalues of each 2x2 matrix: tr/2 +- sqrt(tr^2/4 - det) (principal root)."""
    tr = m[:, 0, 0] + m[:, 1, 1]
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    root = np.sqrt(tr**2 / 4 - det)
    return tr / 2, root


def track_eigenvalues(m: np.ndarray) -> np.ndarray:
    """(n, 2) eigenvalues of an (n, 2, 2) stack, ordered as continuous branches.

    The two branches are tr/2 +- r with r = sqrt(tr^2/4 - det); the principal square root
    jumps sign across its branch cut, so the sign is re-chosen at each step to keep r
    continuous (a cumulative product of signs, vectorised).
    """
    half_tr, r = _eig2(m)
    if r.size > 1:
        flips = np.where(np.real(r[1:] * np.conj(r[:-1])) < 0, -1.0, 1.0)
        sign = np.concatenate([[1.0], np.cumprod(flips)])
        r = r * sign
    return np.stack([half_tr + r, half_tr - r], axis=1)


@dataclass(frozen=True)
class GNCResult:
    """Generalized Nyquist result (eq. (15)).

    ``encirclements``: net clockwise encirclements of (-1, j0) by the eigen-loci;
    ``open_loop_rhp_poles``: RHP poles of L (checked from the current loop);
    ``closed_loop_rhp_poles`` = encirclements + open_loop_rhp_poles;
    ``oscillation_hz``: signed alpha-beta frequencies where a locus crosses the negative
    real axis left of -1 (the crossings that make the encirclements);
    ``closest_hz``/``closest_distance``: where a locus comes nearest to -1.
    """

    encirclements: int
    open_loop_rhp_poles: int
    stable: bool
    oscillation_hz: tuple[float, ...]
    closest_hz: tuple[float, ...]
    closest_distance: tuple[float, ...]
    f_hz: np.ndarray = field(repr=False)
    eigenloci: np.ndarray = field(repr=False)
    winding_residual_rad: float = 0.0

    @property
    def closed_loop_rhp_poles(self) -> int:
        return self.encirclements + self.open_loop_rhp_poles


def _axis_poles_ab(case: Case) -> list[float]:
    """Alpha-beta frequencies where L may have poles on the axis (R_s neglected)."""
    if case.model.include_stator_resistance:
        return []
    return [0.0, 2.0 * case.machine.f1_hz]


def _axis_points(f0: np.ndarray, poles: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Axis frequencies with gaps of +-INDENT_HZ at the poles, and a segment id per point
    (a new segment starts after each gap)."""
    ends = [p + d for p in poles for d in (-INDENT_HZ, INDENT_HZ)]
    f = np.unique(np.concatenate([f0, [0.0], ends]))
    keep = np.ones(f.size, bool)
    for p in poles:
        keep &= np.abs(f - p) >= INDENT_HZ * (1 - 1e-9)
    f = f[keep]
    seg = np.searchsorted(np.sort(poles), f) if poles else np.zeros(f.size, int)
    return f, seg


def _refine(f: np.ndarray, seg: np.ndarray, values_fn, tol_rad: float, max_passes: int,
            min_df: float = 1e-6, loop: np.ndarray | None = None):
    """Insert points where det(I+L) or a tracked 1 + lambda turns by more than ``tol_rad``
    between neighbours (as many as the turn needs, all in one model evaluation per pass).
    ``loop`` may hold the values at ``f`` already."""
    loop = values_fn(f) if loop is None else loop
    for _ in range(max_passes):
        ret = 1.0 + track_eigenvalues(loop)
        det = ret[:, 0] * ret[:, 1]
        turn = np.abs(np.angle(det[1:] / det[:-1]))
        turn = np.maximum(turn, np.abs(np.angle(ret[1:] / ret[:-1])).max(axis=1))
        # a step that changes |det| a lot may hide a locus sweeping past -1
        turn = np.maximum(turn, np.abs(np.log(np.abs(det[1:] / det[:-1]))))
        bad = (turn > tol_rad) & (np.diff(f) > min_df) & (seg[1:] == seg[:-1])
        if not np.any(bad):
            break
        k = np.nonzero(bad)[0]
        # twice the points the turn asks for: most intervals then settle in one pass
        n_new = np.minimum(np.ceil(2.0 * turn[k] / tol_rad).astype(int), 32)
        # n_new - 1 equally spaced points inside each bad interval, built without a loop
        reps = n_new - 1
        owner = np.repeat(np.arange(k.size), reps)
        rank = np.arange(owner.size) - np.repeat(np.cumsum(reps) - reps, reps) + 1
        mid = f[k][owner] + (f[k + 1] - f[k])[owner] * rank / n_new[owner]
        mseg = seg[k][owner]
        order = np.argsort(np.concatenate([f, mid]), kind="stable")
        f = np.concatenate([f, mid])[order]
        seg = np.concatenate([seg, mseg])[order]
        loop = np.concatenate([loop, values_fn(mid)])[order]
    return f, seg, loop


def generalized_nyquist(case: Case, op: OperatingPoint | None = None,
                        reshaping: str | None = None, f_hz: np.ndarray | None = None,
                        tol_rad: float = 0.25, max_passes: int = 8) -> GNCResult:
    """Generalized Nyquist criterion for det(lambda I - Y_ab Z_g) (eq. (15) of [1]_).

    The axis ``f_hz`` (default :func:`default_axis_hz`) is refined until no step turns
    det(I + L) or a tracked 1 + lambda by more than ``tol_rad``; the encirclements are the
    winding of det(I + L) along the indented axis and the arc at infinity.
    """
    op = operating_point(case) if op is None else op
    f0 = default_axis_hz() if f_hz is None else np.asarray(f_hz, dtype=float)
    poles = _axis_poles_ab(case)

    def values(f):
        return _loop_dq_to_ab(case, op, 2j * np.pi * f, reshaping)

    f, seg = _axis_points(f0, poles)
    # indentations to the right of each axis pole, evaluated with the initial axis
    phi = np.linspace(-np.pi / 2, np.pi / 2, 33)
    s_ind = (2j * np.pi * np.asarray(poles, float)[:, None]
             + 2 * np.pi * INDENT_HZ * np.exp(1j * phi)[None, :]).ravel()
    first = _loop_dq_to_ab(case, op, np.concatenate([2j * np.pi * f, s_ind]), reshaping)
    f, seg, loop = _refine(f, seg, values, tol_rad, max_passes, loop=first[:f.size])
    det = mat2.det(np.eye(2) + loop)
    step = np.angle(det[1:] / det[:-1])
    total = float(np.sum(step[seg[1:] == seg[:-1]]))
    if poles:
        d = mat2.det(np.eye(2) + first[-s_ind.size:]).reshape(len(poles), -1)
        total += float(np.sum(np.angle(d[:, 1:] / d[:, :-1])))
    total += float(np.angle(det[0] / det[-1]))   # arc at infinity: L -> constant
    turns = -total / (2 * np.pi)                  # clockwise encirclements of the origin
    n_cw = int(round(turns))
    eig = track_eigenvalues(loop)
    osc = _critical_crossings(f, eig)
    dist = np.abs(eig + 1.0)
    k = np.argmin(dist, axis=0)
    p_ol = open_loop_rhp_poles(case)
    return GNCResult(
        encirclements=n_cw, open_loop_rhp_poles=p_ol, stable=(n_cw + p_ol) == 0,
        oscillation_hz=tuple(osc), closest_hz=tuple(float(f[i]) for i in k),
        closest_distance=tuple(float(dist[i, j]) for j, i in enumerate(k)),
        f_hz=f, eigenloci=eig, winding_residual_rad=float(abs(turns - n_cw) * 2 * np.pi))


def _critical_crossings(f: np.ndarray, eig: np.ndarray) -> list[float]:
    """Frequencies where a locus crosses the real axis left of -1 (linear interpolation)."""
    out = []
    for b in range(eig.shape[1]):
        im, re = eig[:, b].imag, eig[:, b].real
        idx = np.nonzero((np.sign(im[1:]) != np.sign(im[:-1])) & (np.diff(f) < 5.0))[0]
        for i in idx:
            t = im[i] / (im[i] - im[i + 1])
            if re[i] + t * (re[i + 1] - re[i]) < -1.0:
                out.append(float(f[i] + t * (f[i + 1] - f[i])))
    return sorted(out)


def open_loop_rhp_poles(case: Case) -> int:
    """RHP poles of the loop gain L = Y Z_g: those of the rotor-current loop.

    The PLL (positive gains, V_sd0 > 0), the reshaping filters (poles at -w_HPF) and the
    machine with R_r > 0 are stable by construction; the current loop is checked by the
    winding of det(G_i^{-1} I + G_d Y_rr) along the dq axis (same RHP zeros as
    det(I + G_d G_i Y_rr), no pole at the PI integrator, and stable open-loop poles).

    Not covered: with ``pll.discretization = "sampled"`` the admittance also holds the
    measurement-feedthrough loop W' = (G_i^-1 I + G_d Y_rr - F P)^-1 (docs/conventions.md);
    its stability is checked for the paper's cases by
    tests/test_pll_discretization.py::test_sampled_measurement_loop_is_stable, not here.
    """
    # only these sections enter the current loop; bounded cache: a sweep over machine
    # parameters must not grow memory with the number of points
    return _current_loop_rhp_zeros(case.machine, case.converter, case.current_control,
                                   case.model)


@functools.lru_cache(maxsize=256)
def _current_loop_rhp_zeros(machine, converter, current_control, model) -> int:
    """RHP zeros of det(G_i^{-1} I + G_d Y_rr) by its winding along the dq axis."""
    from dfiglab.admittance import _current_pi_inverse, delay, machine_blocks

    case = Case(machine=machine, converter=converter, current_control=current_control,
                model=model)

    def fn(f):
        s = 2j * np.pi * f
        _, _, _, y_rr = machine_blocks(case, s)
        return (_current_pi_inverse(case, s)[:, None, None] * np.eye(2)
                + delay(case, s)[:, None, None] * y_rr)

    f = np.unique(np.concatenate([default_axis_hz(points_per_decade=40), [0.0]]))
    f = f[np.abs(np.abs(f) - case.machine.f1_hz) > INDENT_HZ] if not \
        case.model.include_stator_resistance else f
    d = mat2.det(fn(f))
    for _ in range(12):
        turn = np.abs(np.angle(d[1:] / d[:-1]))
        bad = turn > 0.3
        if not np.any(bad):
            break
        mid = 0.5 * (f[:-1][bad] + f[1:][bad])
        f = np.concatenate([f, mid])
        order = np.argsort(f)
        f = f[order]
        d = np.concatenate([d, mat2.det(fn(mid))])[order]
    total = float(np.sum(np.angle(d[1:] / d[:-1]))) + float(np.angle(d[0] / d[-1]))
    return max(0, int(round(-total / (2 * np.pi))))


# --- equivalent SISO impedances (eq. (16)) -------------------------------------------------
@dataclass(frozen=True)
class Intersection:
    """|Z_eq| = |Z_geq| at ``f_hz`` (signed: negative for the negative sequence), with the
    phase difference arg(Z_geq) - arg(Z_eq) wrapped to [-90, 270) deg."""

    sequence: str
    f_hz: float
    phase_difference_deg: float

    @property
    def oscillation(self) -> bool:
        """The paper's reading: phase difference above 180 deg means an oscillation."""
        return self.phase_difference_deg > 180.0

    def as_dict(self) -> dict:
        return {"sequence": self.sequence, "f_hz": self.f_hz,
                "phase_difference_deg": self.phase_difference_deg,
                "oscillation": self.oscillation}


@dataclass(frozen=True)
class EquivalentSISO:
    """Equivalent SISO impedances on alpha-beta frequencies ``f_hz`` [Hz] (eq. (16)).

    positive: Z_peq = Z11 - Z21 Z12/(Z22 + Z_g22), Z_pgeq = Z_g11;
    negative: Z_neq = Z22 - Z12 Z21/(Z11 + Z_g11), Z_ngeq = Z_g22, the latter pair
    describing the physical component at 2 f_1 - f.
    """

    f_hz: np.ndarray
    z_peq: np.ndarray
    z_pgeq: np.ndarray
    z_neq: np.ndarray
    z_ngeq: np.ndarray
    z11: np.ndarray
    coupling: np.ndarray  # |Z12 Z21|


def _siso_terms(case: Case, op: OperatingPoint, f: np.ndarray, reshaping,
                grid_22: str = "shifted"):
    s_dq = 2j * np.pi * (f - case.machine.f1_hz)
    y = dq_to_sequence(admittance_full_s(case, s_dq, op, reshaping))
    zg = dq_to_sequence(grid_impedance_s(case, s_dq))
    if grid_22 == "unshifted":
        # hypothesis test only (docs/reproduction.md): Z_g22 = Z_g(s), not Z_g(s - 2 j w1)
        zg = zg.copy()
        zg[:, 1, 1] = zg[:, 0, 0]
    elif grid_22 != "shifted":
        raise ValueError(f"grid_22: {grid_22!r} is not 'shifted' or 'unshifted'")
    z = mat2.inv(y)
    z11, z12, z21, z22 = z[:, 0, 0], z[:, 0, 1], z[:, 1, 0], z[:, 1, 1]
    zg11, zg22 = zg[:, 0, 0], zg[:, 1, 1]
    z_peq = z11 - z21 * z12 / (z22 + zg22)
    z_neq = z22 - z12 * z21 / (z11 + zg11)
    return z_peq, zg11, z_neq, zg22, z11, np.abs(z12 * z21)


def equivalent_siso(case: Case, f_hz, op: OperatingPoint | None = None,
                    reshaping: str | None = None, grid_22: str = "shifted") -> EquivalentSISO:
    """Equivalent SISO impedances of eq. (16) (and the negative-sequence counterpart).

    ``grid_22="unshifted"`` uses Z_g22 = Z_g(s) instead of the modified-sequence
    Z_g(s - 2 j w1); it exists only to test a hypothesis about the paper's numbers.
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    op = operating_point(case) if op is None else op
    return EquivalentSISO(f, *_siso_terms(case, op, f, reshaping, grid_22))


def _bracketed_roots(fun, a: np.ndarray, b: np.ndarray, ga: np.ndarray, gb: np.ndarray,
                     xtol: float = 1e-12, max_iter: int = 40) -> np.ndarray:
    """Roots of ``fun`` in every bracket [a, b] at once: safeguarded Newton, vectorised.

    Each iteration evaluates ``fun`` once on all brackets together at x and x + h (the
    derivative by a forward difference), keeps the bracket that holds the sign change, and
    falls back to bisection when the Newton step would leave it. No Python loop over
    frequency points; converges in 3-4 iterations from a regula-falsi start.
    """
    a, b, ga, gb = (np.array(v, dtype=float) for v in (a, b, ga, gb))
    x = (a * gb - b * ga) / (gb - ga)
    n = x.size
    for _ in range(max_iter):
        h = 1e-7 * np.maximum(1.0, np.abs(x))
        g2 = fun(np.concatenate([x, x + h]))
        gx, dg = g2[:n], (g2[n:] - g2[:n]) / h
        left = np.sign(gx) == np.sign(ga)
        a, ga = np.where(left, x, a), np.where(left, gx, ga)
        b, gb = np.where(left, b, x), np.where(left, gb, gx)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - gx / dg
        inside = np.isfinite(newton) & (newton > a) & (newton < b)
        x_new = np.where(inside, newton, 0.5 * (a + b))
        # Newton converges quadratically: once a Newton step is below sqrt(xtol), the
        # next correction would be below xtol, so the updated x is accepted as is
        done = inside & (np.abs(x_new - x) < math.sqrt(xtol) * np.maximum(1.0, np.abs(x)))
        x = x_new
        if np.all(done | (gx == 0)):
            break
    return x


def intersections(case: Case, op: OperatingPoint | None = None, reshaping: str | None = None,
                  f_min_hz: float = 1.0, f_max_hz: float = 5000.0,
                  points_per_decade: int = 50, grid_22: str = "shifted") -> list[Intersection]:
    """All frequencies where |Z_eq| = |Z_geq| for both sequences (eq. (16)), by bracketing.

    Positive sequence on f in [f_min, f_max]; negative sequence at physical frequencies
    -f_max..-f_min, i.e. Z_neq at alpha-beta f' = 2 f_1 - f. Sign changes of
    ln|Z_eq| - ln|Z_geq| on a log grid bracket each root, which is then refined to
    1e-7 relative by regula falsi on the model itself (not read off the grid).
    """
    op = operating_point(case) if op is None else op
    f1 = case.machine.f1_hz
    n = int(points_per_decade * math.log10(f_max_hz / f_min_hz)) + 1
    grid = np.geomspace(f_min_hz, f_max_hz, n)
    # the HPF and PI corners put narrow features within a few Hz of f_1: sample densely
    band = np.linspace(f1 - 3.0, f1 + 3.0, 61)
    grid = np.union1d(grid, band[(band >= f_min_hz) & (band <= f_max_hz)])
    grid = grid[np.abs(grid - 2 * f1) > 1e-6]
    # both sequences on one alpha-beta axis: positive at f, negative at f' = 2 f1 + |f_phys|
    f_ab = np.concatenate([grid, 2 * f1 + grid])
    seq_neg = np.concatenate([np.zeros(grid.size, bool), np.ones(grid.size, bool)])

    def terms(x, neg):
        z_p, zg_p, z_n, zg_n, _, _ = _siso_terms(case, op, x, reshaping, grid_22)
        return np.where(neg, z_n, z_p), np.where(neg, zg_n, zg_p)

    zeq, zg = terms(f_ab, seq_neg)
    g = np.log(np.abs(zeq)) - np.log(np.abs(zg))
    same_seq = seq_neg[1:] == seq_neg[:-1]
    change = (np.sign(g[1:]) != np.sign(g[:-1])) & same_seq
    # a sign change across a pole of Z_eq (both ends far from equality) is not a crossing
    change &= ~((np.abs(g[1:]) > 2.0) & (np.abs(g[:-1]) > 2.0))
    idx = np.nonzero(change)[0]
    if idx.size == 0:
        return []
    neg = seq_neg[idx]

    def gfun(x):
        a, b = terms(x, np.resize(neg, x.size))
        return np.log(np.abs(a)) - np.log(np.abs(b))

    x = _bracketed_roots(gfun, f_ab[idx], f_ab[idx + 1], g[idx], g[idx + 1])
    a, b = terms(x, neg)
    pd = wrap_phase_deg(np.degrees(np.angle(b) - np.angle(a)))
    out = [Intersection("negative" if n_ else "positive", float(2 * f1 - xx if n_ else xx),
                        float(p)) for xx, n_, p in zip(x, neg, pd)]
    return sorted(out, key=lambda it: (it.sequence != "positive", abs(it.f_hz)))


@dataclass(frozen=True)
class Assessment:
    """One operating point assessed: operating point, GNC and eq. (16) intersections."""

    case: Case
    reshaping: str
    operating_point: OperatingPoint
    gnc: GNCResult
    intersections: list[Intersection]

    @property
    def stable(self) -> bool:
        return self.gnc.stable

    def principal(self, sequence: str = "positive") -> Intersection | None:
        """The intersection the paper reads (Figs. 7-8, Table II): of ``sequence``, the one
        with the largest phase difference among those above f_1 in the alpha-beta frame
        (the paper studies the range above 50 Hz; below it the HPF and PI corners make
        narrow extra crossings whose phase reading is not a margin)."""
        f1 = self.case.machine.f1_hz

        def above_f1(it: Intersection) -> bool:
            # negative sequence at physical f_n sits at alpha-beta 2 f_1 - f_n
            f_ab = it.f_hz if it.sequence == "positive" else 2 * f1 - it.f_hz
            return f_ab > f1

        cands = [it for it in self.intersections if it.sequence == sequence and above_f1(it)]
        return max(cands, key=lambda it: it.phase_difference_deg) if cands else None

    @property
    def margin_deg(self) -> float:
        """Phase-margin-like 180 deg - phase difference of the principal positive-sequence
        intersection (NaN when |Z_peq| never meets |Z_g| above f_1)."""
        it = self.principal("positive")
        return float("nan") if it is None else 180.0 - it.phase_difference_deg

    @property
    def siso_stable(self) -> bool:
        """The eq. (16) verdict: no principal intersection of either sequence above 180 deg."""
        return not any(it is not None and it.oscillation
                       for it in (self.principal("positive"), self.principal("negative")))


def assess(case: Case, reshaping: str | None = None) -> Assessment:
    """Operating point + GNC + equivalent-SISO intersections for one case."""
    mode = case.reshaping.mode if reshaping is None else reshaping
    op = operating_point(case)
    gnc = generalized_nyquist(case, op, mode)
    return Assessment(case, mode, op, gnc, intersections(case, op, mode))
