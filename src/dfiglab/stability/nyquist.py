"""Generalized Nyquist criterion for a device on a grid at the PCC (eq. (15) of [1]_).

Closed loop (motor convention): ``v_s = v_g - Z_g i_s`` and ``i_s = Y v_s`` give
``(I + Y Z_g) i_s = Y v_g``; the return difference is det(I + L) with the loop gain
``L = Y_ab Z_g,ab`` (eq. (15)). Its eigen-loci are drawn; the encirclement count is taken
from the winding of det(I + L) = prod(1 + lambda_k), which is the same number and needs no
eigenvalue sorting. The contour is the imaginary axis from -f_max to +f_max, indented to
the right around the alpha-beta frequencies where the device or the grid has poles on the
axis (0 and 2 f_1 for the DFIG with R_s neglected), and closed at infinity, where L tends
to a constant.

Open-loop poles near the axis (not on it) turn det(I + L) by pi within |Re p| / 2 pi Hz; a
closed-loop zero on the other side of the axis next to one turns it by pi the same way, and
a seed step that holds both sees 2 pi, aliased to 0, so no refinement starts there. The
sides that know their poles give them (``near_axis_poles_ab``, :func:`near_axis_poles`),
and a local grid is laid around each before the refinement (:func:`local_pole_grid_hz`):
spacing |Re p| / (2 pi LOCAL_STEPS_PER_WIDTH) Hz at the pole, growing by LOCAL_GROWTH per
point until it meets the seed's. The pole's turn is then resolved and a zero nearby turns a
step by at most pi, which the refinement sees (docs/conventions.md, "Stability readings").

Real-axis crossings of the eigen-loci left of -1 are located on the model itself (a
bracketed root of Im lambda, not read off the sampled axis), each with its direction:
clockwise crossings make the encirclements, and those of an unstable system are its
oscillation frequencies (the paper's reading of Fig. 6).

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from dfiglab.core import mat2
from dfiglab.core.display import ResultDisplay
from dfiglab.core.errors import AnalysisError
from dfiglab.core.frames import dq_to_sequence
from dfiglab.core.response import FrequencyResponse
from dfiglab.core.roots import bracketed_roots, near_axis_zeros
from dfiglab.core.winding import insert_points, split_steps, turns_to_count, winding_angle
from dfiglab.grids.pcc import near_axis_poles_ab as pcc_near_axis_poles

__all__ = ["GNCResult", "Crossing", "loop_gain_alphabeta", "generalized_nyquist",
           "default_axis_hz", "track_eigenvalues", "F_MAX_HZ", "INDENT_HZ", "check_same_f1",
           "open_loop_poles", "near_axis_poles", "local_pole_grid_hz", "NEAR_AXIS_RE_PER_S",
           "MAX_NEAR_AXIS_POLES", "MAX_POINTS_PER_POLE"]

F_MAX_HZ = 20e3
"""Upper end of the Nyquist axis: well past the delay's 1/(2 pi tau) and the 5 kHz
Nyquist rate of T_s, where the loop gain has settled to its high-frequency constant."""
INDENT_HZ = 1e-3
"""Radius of the indentations around the axis poles [Hz]."""
NEAR_POLE_HZ = 0.1
"""Crossings closer than this to an axis pole belong to the pole's arc (the locus runs to
infinity there), not to an oscillation mode."""
POLE_ARC_HZ = 5.0
POLE_ARC_GAIN = 20.0
"""A crossing within POLE_ARC_HZ of an axis pole where |lambda| > POLE_ARC_GAIN is on that
pole's arc too (a series capacitor makes the loop gain hundreds to thousands there): the
encirclement is real, but its frequency is the pole's, not the mode's."""
NEAR_AXIS_RE_PER_S = 10.0
"""Open-loop poles with 0 < |Re p| <= this [1/s] get a local grid (their turn spans about
1.6 Hz or less; wider ones the seed grid and the turn refinement resolve)."""
MAX_NEAR_AXIS_POLES = 32
"""Bound on the poles given a local grid per call (the closest to the axis first)."""
MAX_POINTS_PER_POLE = 240
"""Bound on the points of one pole's local grid (both sides)."""
LOCAL_STEPS_PER_WIDTH = 8.0
"""Points per |Re p| / 2 pi Hz at the pole (the pole's turn then takes >= 8 steps)."""
LOCAL_GROWTH = 1.5
"""Ratio of neighbouring steps of a local grid."""
MIN_LOCAL_STEP_HZ = 1e-6
"""Smallest step of a local grid [Hz] (the refinement's smallest, too): a pole closer than
2 pi LOCAL_STEPS_PER_WIDTH MIN_LOCAL_STEP_HZ ~ 5e-5 1/s to the axis is resolved no better."""
BESIDE_POLE_HZ = 1.0
"""A mode a crossing names within this distance [Hz] of a near-axis open-loop pole is
located on the model (:func:`_near_axis_modes`) in place of the crossing's estimate."""


def default_axis_hz(f_min_hz: float = 0.05, f_max_hz: float = F_MAX_HZ,
                    points_per_decade: int = 30, f1_hz: float = 50.0) -> np.ndarray:
    """Symmetric log-spaced axis -f_max..-f_min, f_min..f_max [Hz] plus a dense band of
    +-3 Hz around f_1 (dq s = 0, where the PI integrator and the 1 Hz reshaping HPF put
    narrow features). The GNC refines it further where the loci turn fast."""
    n = max(2, int(round(points_per_decade * math.log10(f_max_hz / f_min_hz))) + 1)
    pos = np.geomspace(f_min_hz, f_max_hz, n)
    band = np.linspace(f1_hz - 3.0, f1_hz + 3.0, 31)
    return np.union1d(np.concatenate([-pos[::-1], pos]), band)


def check_same_f1(device, grid) -> float:
    """f_1 [Hz] shared by the device and the grid (their dq frames must agree)."""
    if not math.isclose(device.f1_hz, grid.f1_hz, rel_tol=1e-12):
        raise ValueError(f"device f_1 = {device.f1_hz} Hz and grid f_1 = {grid.f1_hz} Hz differ")
    return float(device.f1_hz)


def _loop_ab(device, grid, s_ab: np.ndarray) -> np.ndarray:
    """L_ab = Y_ab Z_g,ab at alpha-beta complex frequencies s_ab [rad/s]."""
    s_dq = s_ab - 2j * np.pi * device.f1_hz
    # T (Y Z) T^-1 = (T Y T^-1)(T Z T^-1): one frame transform of the product
    return dq_to_sequence(mat2.mul(device.admittance_s(s_dq), grid.impedance_s(s_dq)))


def loop_gain_alphabeta(device, grid, f_hz) -> FrequencyResponse:
    """L = Y_ab Z_g,ab of eq. (15) at stationary-frame frequencies [Hz].

    Parameters
    ----------
    device, grid : the two sides of the PCC (:mod:`dfiglab.devices.device`, :mod:`dfiglab.grids.grid`).
    f_hz : (n,) alpha-beta frequencies [Hz], strictly increasing.

    Returns
    -------
    FrequencyResponse, frame "alphabeta", quantity "loop_gain", values (n, 2, 2).
    """
    check_same_f1(device, grid)
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    return FrequencyResponse(f, _loop_ab(device, grid, 2j * np.pi * f), "alphabeta",
                             "loop_gain", "Y Z_g")


def _eig2(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both eigenvalues of each 2x2 matrix: tr/2 +- sqrt(tr^2/4 - det) (principal root)."""
    tr = m[:, 0, 0] + m[:, 1, 1]
    det = m[:, 0, 0] * m[:, 1, 1] - m[:, 0, 1] * m[:, 1, 0]
    return tr / 2, np.sqrt(tr**2 / 4 - det)


def track_eigenvalues(m: np.ndarray) -> np.ndarray:
    """(n, 2) eigenvalues of an (n, 2, 2) stack, ordered as continuous branches.

    The two branches are tr/2 +- r with r = sqrt(tr^2/4 - det); the principal square root
    jumps sign across its branch cut, so the sign is re-chosen at each step to keep r
    continuous (a cumulative product of signs, vectorised).
    """
    half_tr, r = _eig2(m)
    if r.size > 1:
        flips = np.where(np.real(r[1:] * np.conj(r[:-1])) < 0, -1.0, 1.0)
        r = r * np.concatenate([[1.0], np.cumprod(flips)])
    return np.stack([half_tr + r, half_tr - r], axis=1)


@dataclass(frozen=True)
class Crossing:
    """An eigen-locus crossing the negative real axis left of -1.

    ``f_hz``: alpha-beta frequency [Hz] (signed); ``real``: where it crosses;
    ``clockwise``: True when Im(lambda) goes from - to + as f increases (the direction that
    adds a clockwise encirclement of -1); ``near_axis_pole``: within :data:`NEAR_POLE_HZ`
    of a pole on the axis, or within :data:`POLE_ARC_HZ` of it with |lambda| above
    :data:`POLE_ARC_GAIN` (part of that pole's arc, not a mode).
    """

    f_hz: float
    real: float
    locus: int
    clockwise: bool
    near_axis_pole: bool
    mode_hz: float = float("nan")
    mode_growth_per_s: float = float("nan")

    def as_dict(self) -> dict:
        return {"f_hz": self.f_hz, "real": self.real, "locus": self.locus,
                "clockwise": self.clockwise, "near_axis_pole": self.near_axis_pole,
                "mode_hz": self.mode_hz, "mode_growth_per_s": self.mode_growth_per_s}


@dataclass(frozen=True, repr=False)
class GNCResult(ResultDisplay):
    """Generalized Nyquist result (eq. (15)).

    ``encirclements``: net clockwise encirclements of (-1, j0) by the eigen-loci;
    ``open_loop_rhp_poles``: RHP poles of L (device + grid; assumed 0 when the device
    cannot say, see ``open_loop_known``);
    ``closed_loop_rhp_poles`` = encirclements + open_loop_rhp_poles;
    ``crossings``: every real-axis crossing left of -1, located on the model;
    ``oscillation_hz``: of an unstable system, the alpha-beta frequencies [Hz] (sorted) its
    oscillation shows, one per clockwise crossing away from the axis poles: the mode that
    crossing points to (:attr:`Crossing.mode_hz`; the raw crossing frequency is
    ``crossings[k].f_hz``, about 0.2 Re s Hz away), and the RHP zeros of det(I + L) within
    :data:`NEAR_AXIS_RE_PER_S` of the axis located on the model when there are near-axis
    open-loop poles (an unstable mode beside one need not encircle); empty when stable;
    ``growth_per_s``: the estimated growth rate [1/s] of each of those modes;
    ``closest_hz``/``closest_distance``: where each locus comes nearest to -1;
    ``axis_hz``: the range of the contour along the axis;
    ``near_axis_poles_ab``: the open-loop poles [1/s] (alpha-beta) given a local grid;
    ``near_axis_poles_left_out``: those beyond :data:`MAX_NEAR_AXIS_POLES` (farthest from
    the axis), left to the seed grid and the refinement.
    """

    _display_rows = "crossings"

    encirclements: int
    open_loop_rhp_poles: int
    stable: bool
    oscillation_hz: tuple[float, ...]
    closest_hz: tuple[float, ...]
    closest_distance: tuple[float, ...]
    f_hz: np.ndarray = field(repr=False)
    eigenloci: np.ndarray = field(repr=False)
    winding_residual_rad: float = 0.0
    crossings: tuple[Crossing, ...] = ()
    growth_per_s: tuple[float, ...] = ()
    open_loop_known: bool = True
    axis_hz: tuple[float, float] = (-F_MAX_HZ, F_MAX_HZ)
    near_axis_poles_ab: tuple[complex, ...] = ()
    near_axis_poles_left_out: int = 0

    @property
    def closed_loop_rhp_poles(self) -> int:
        return self.encirclements + self.open_loop_rhp_poles


def _axis_points(f0: np.ndarray, poles) -> tuple[np.ndarray, np.ndarray]:
    """Axis frequencies with gaps of +-INDENT_HZ at the poles, and a segment id per point
    (a new segment starts after each gap)."""
    poles = sorted(poles)
    ends = [p + d for p in poles for d in (-INDENT_HZ, INDENT_HZ)]
    f = np.unique(np.concatenate([f0, ends]))
    keep = np.ones(f.size, bool)
    for p in poles:
        keep &= np.abs(f - p) >= INDENT_HZ * (1 - 1e-9)
    f = f[keep]
    seg = np.searchsorted(poles, f) if poles else np.zeros(f.size, int)
    return f, seg


def _refine(f: np.ndarray, seg: np.ndarray, values_fn, tol_rad: float, max_passes: int,
            loop: np.ndarray, min_df: float = 1e-6):
    """Insert points where det(I+L) or a tracked 1 + lambda turns by more than ``tol_rad``
    between neighbours (as many as the turn needs, all in one model evaluation per pass)."""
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
        mid, owner = split_steps(f, k, np.ceil(2.0 * turn[k] / tol_rad).astype(int))
        f, seg, loop = insert_points(f, seg, loop, mid, seg[k][owner], values_fn(mid))
    return f, seg, loop


def _crossings(f, seg, eig, values_fn, poles) -> list[Crossing]:
    """Real-axis crossings left of -1, bracketed on the refined axis and solved on the model.

    A bracket is a step inside one segment (never across an indentation gap) where
    Im(lambda_b) changes sign. The root of Im(lambda) is found by a safeguarded Newton
    iteration on the model; at each trial frequency the eigenvalue of the branch is the one
    closer to the straight line between the bracket's end values (the steps are short in
    angle after refinement, so this follows the branch).
    """
    same = seg[1:] == seg[:-1]
    idx, branch = [], []
    for b in range(eig.shape[1]):   # two branches
        im = eig[:, b].imag
        k = np.nonzero((np.sign(im[1:]) != np.sign(im[:-1])) & same)[0]
        idx.append(k)
        branch.append(np.full(k.size, b))
    k = np.concatenate(idx)
    if k.size == 0:
        return []
    b = np.concatenate(branch)
    la, lb = eig[k, b], eig[k + 1, b]
    # after refinement a step turns 1 + lambda by at most tol_rad, so the chord's crossing
    # is within a few per cent of |1 + lambda| of the true one: solve only the brackets that
    # can be left of -1 (most real-axis crossings are far right of it)
    t_lin = la.imag / (la.imag - lb.imag)
    re_lin = la.real + t_lin * (lb.real - la.real)
    keep = (re_lin + 1.0) < 0.05 * np.abs(re_lin + 1.0)
    k, b, la, lb = k[keep], b[keep], la[keep], lb[keep]
    if k.size == 0:
        return []
    fa, fb = f[k], f[k + 1]

    def branch_at(x, ia):
        t = (x - fa[ia]) / (fb[ia] - fa[ia])
        ref = la[ia] + t * (lb[ia] - la[ia])
        half_tr, r = _eig2(values_fn(x))
        e1, e2 = half_tr + r, half_tr - r
        return np.where(np.abs(e1 - ref) <= np.abs(e2 - ref), e1, e2)

    n = k.size

    def im_fn(x):
        ia = np.resize(np.arange(n), x.size)
        return branch_at(x, ia).imag

    root = bracketed_roots(im_fn, fa, fb, la.imag, lb.imag, xtol=1e-10, max_iter=20)
    lam = branch_at(root, np.arange(n))
    # d lambda / d f on the axis by a central difference on the same branch
    h = 1e-4 * np.maximum(1.0, np.abs(root))
    dlam = (branch_at(root + h, np.arange(n)) - branch_at(root - h, np.arange(n))) / (2 * h)
    with np.errstate(all="ignore"):
        ds = (-1.0 - lam) / (dlam / (2j * np.pi))        # s - j w_c [rad/s]
    out = []
    for i in range(n):
        if not (np.isfinite(lam[i]) and lam[i].real < -1.0):
            continue
        d_pole = min((abs(root[i] - p) for p in poles), default=np.inf)
        near = d_pole < NEAR_POLE_HZ or (d_pole < POLE_ARC_HZ and abs(lam[i]) > POLE_ARC_GAIN)
        ok = np.isfinite(ds[i])
        out.append(Crossing(float(root[i]), float(lam[i].real), int(b[i]),
                            bool(lb[i].imag > la[i].imag), near,
                            float(root[i] + ds[i].imag / (2 * np.pi)) if ok else float("nan"),
                            float(ds[i].real) if ok else float("nan")))
    return sorted(out, key=lambda c: c.f_hz)


def _axis_range(device, grid) -> tuple[float, float]:
    lo, hi = -F_MAX_HZ, F_MAX_HZ
    for side in (device, grid):
        r = side.frequency_range_ab_hz
        if r is not None:
            lo, hi = max(lo, r[0]), min(hi, r[1])
    if not lo < hi:
        raise AnalysisError("the device and the grid data share no frequency range")
    return lo, hi


def open_loop_poles(device, grid) -> tuple[int, bool]:
    """(RHP poles of L = Y Z_g, known): device + grid; unknown counts are taken as 0."""
    counts = [device.open_loop_rhp_poles(), grid.open_loop_rhp_poles()]
    return sum(c or 0 for c in counts), all(c is not None for c in counts)


def near_axis_poles(device, grid, lo_hz: float = -F_MAX_HZ, hi_hz: float = F_MAX_HZ,
                    max_re_per_s: float = NEAR_AXIS_RE_PER_S) -> tuple[complex, ...]:
    """Open-loop poles of L [1/s] (alpha-beta frame) with 0 < |Re p| <= ``max_re_per_s`` and
    alpha-beta frequency in (lo_hz, hi_hz): what the device and the grid give through their
    optional ``near_axis_poles_ab(max_re_per_s)`` (:func:`dfiglab.grids.pcc.near_axis_poles_ab`:
    a side without it, or that returns None, as tabulated data, adds none), sorted by |Re p|."""
    out = {*pcc_near_axis_poles(device, max_re_per_s), *pcc_near_axis_poles(grid, max_re_per_s)}
    keep = [p for p in out if 0.0 < abs(p.real) <= max_re_per_s
            and lo_hz < p.imag / (2 * np.pi) < hi_hz]
    return tuple(sorted(keep, key=lambda p: (abs(p.real), p.imag)))


def local_pole_grid_hz(f_seed: np.ndarray, poles: tuple[complex, ...]) -> np.ndarray:
    """Axis points [Hz] around each near-axis pole p (alpha-beta [1/s]): at f_p = Im p / 2 pi
    and f_p +- the partial sums of steps h_0 LOCAL_GROWTH^k, h_0 = |Re p| / (2 pi
    LOCAL_STEPS_PER_WIDTH) (at least MIN_LOCAL_STEP_HZ), up to the step that reaches the
    seed's spacing at f_p (at most MAX_POINTS_PER_POLE points per pole)."""
    f_seed = np.asarray(f_seed, float)
    n_side = MAX_POINTS_PER_POLE // 2
    out = [np.empty(0)]
    for p in poles:
        f_p = p.imag / (2 * np.pi)
        i = int(np.clip(np.searchsorted(f_seed, f_p), 1, f_seed.size - 1))
        gap = float(f_seed[i] - f_seed[i - 1])
        h0 = max(abs(p.real) / (2 * np.pi * LOCAL_STEPS_PER_WIDTH), MIN_LOCAL_STEP_HZ)
        steps = h0 * LOCAL_GROWTH ** np.arange(n_side)
        steps = steps[: max(1, int(np.searchsorted(steps, 0.5 * gap)))]
        d = np.cumsum(steps)
        out.append(np.concatenate([[f_p], f_p - d, f_p + d]))
    return np.unique(np.concatenate(out))


def _near_axis_modes(device, grid, f: np.ndarray, det: np.ndarray) -> list[tuple[float, float]]:
    """(alpha-beta frequency [Hz], growth [1/s]) of the closed-loop RHP zeros of det(I + L)
    within NEAR_AXIS_RE_PER_S of the axis, located on the model from the refined axis
    (:func:`dfiglab.core.roots.near_axis_zeros`): beside a near-axis open-loop pole an
    unstable mode need not make an encirclement (P = Z), so no crossing names it. Analytic
    sides only (Newton leaves the axis); a point where the model is singular ends it."""
    if not (device.analytic and grid.analytic):
        return []

    def fun(s):
        return mat2.det(np.eye(2) + _loop_ab(device, grid, s))

    try:
        zeros = near_axis_zeros(fun, f, det, NEAR_AXIS_RE_PER_S)
    except (ValueError, np.linalg.LinAlgError):
        return []
    return [(z.imag / (2 * np.pi), z.real) for z in zeros if z.real > 0]


def generalized_nyquist(device, grid, f_hz: np.ndarray | None = None,
                        tol_rad: float = 0.25, max_passes: int = 8) -> GNCResult:
    """Generalized Nyquist criterion for det(I + Y_ab Z_g,ab) (eq. (15) of [1]_).

    Parameters
    ----------
    device, grid : the two sides of the PCC.
    f_hz : initial alpha-beta axis [Hz] (default :func:`default_axis_hz`, clipped to the
        range the device and grid data cover); refined until no step turns det(I + L) or a
        tracked 1 + lambda by more than ``tol_rad`` [rad] (at most ``max_passes`` passes),
        after a local grid is laid around each open-loop pole near the axis
        (:func:`near_axis_poles`, :func:`local_pole_grid_hz`).

    Returns
    -------
    GNCResult. The encirclements are the winding of det(I + L) along the indented axis and
    the arc at infinity (where L is taken as constant; for tabulated data the contour is
    closed at the ends of the data, see ``axis_hz``).

    Raises
    ------
    AnalysisError : when det(I + L) is not finite on the contour or its winding is not
        resolved (the count would not be trustworthy).
    """
    f1 = check_same_f1(device, grid)
    lo, hi = _axis_range(device, grid)
    f0 = default_axis_hz(f1_hz=f1) if f_hz is None else np.asarray(f_hz, dtype=float)
    f0 = np.unique(np.concatenate([f0[(f0 >= lo) & (f0 <= hi)], [lo, hi]]))
    poles = sorted(set(device.axis_poles_ab_hz()) | set(grid.axis_poles_ab_hz()))
    poles = [p for p in poles if lo < p < hi]
    near = near_axis_poles(device, grid, lo, hi)
    if near:
        f0 = np.union1d(f0, local_pole_grid_hz(f0, near[:MAX_NEAR_AXIS_POLES]))
        f0 = f0[(f0 >= lo) & (f0 <= hi)]

    def values(x):
        return _loop_ab(device, grid, 2j * np.pi * x)

    f, seg = _axis_points(f0, poles)
    # indentations to the right of each axis pole, evaluated with the initial axis
    phi = np.linspace(-np.pi / 2, np.pi / 2, 33)
    s_ind = (2j * np.pi * np.asarray(poles, float)[:, None]
             + 2 * np.pi * INDENT_HZ * np.exp(1j * phi)[None, :]).ravel()
    n_axis = f.size
    if poles and not all(side.analytic or getattr(side, "evaluates_near_axis", False)
                         for side in (device, grid)):   # a table + capacitor (grid_table)
        raise AnalysisError("poles on the axis need an analytic device and grid to indent")
    first = _loop_ab(device, grid, np.concatenate([2j * np.pi * f, s_ind]))
    f, seg, loop = _refine(f, seg, values, tol_rad, max_passes, first[:n_axis])
    det = mat2.det(np.eye(2) + loop)
    if not np.all(np.isfinite(det)):
        bad = f[~np.isfinite(det)]
        raise AnalysisError(f"det(I + Y Z_g) is not finite at {bad[0]:+.6g} Hz on the Nyquist "
                            "contour: a pole on the axis that the model does not declare")
    total = winding_angle(det, seg)
    if poles:
        d = mat2.det(np.eye(2) + first[n_axis:]).reshape(len(poles), -1)
        total += float(np.sum(np.angle(d[:, 1:] / d[:, :-1])))
    total += float(np.angle(det[0] / det[-1]))   # arc at infinity: L -> constant
    ccw, residual = turns_to_count(total)
    n_cw = -ccw                                   # clockwise encirclements of the origin
    if residual > 0.5:
        raise AnalysisError(f"GNC winding not resolved (residual {residual:.2f} rad): the "
                            "loop gain passes too close to -1 or the axis is too coarse")
    eig = track_eigenvalues(loop)
    cross = _crossings(f, seg, eig, values, poles)
    p_ol, known = open_loop_poles(device, grid)
    unstable = (n_cw + p_ol) != 0
    modes = [(c.mode_hz, c.mode_growth_per_s) for c in cross if c.clockwise
             and not c.near_axis_pole and np.isfinite(c.mode_hz)] if unstable else []
    beside = any(abs(m[0] - p.imag / (2 * np.pi)) < BESIDE_POLE_HZ for m in modes for p in near)
    if unstable and near and (len(modes) < n_cw + p_ol or beside):
        # fewer crossings than RHP zeros (beside a near-axis pole a mode need not encircle),
        # or a crossing's estimate beside such a pole: the located zeros replace the
        # crossings' estimates of the same modes (elsewhere not run: ~20 ms of model calls)
        located = _near_axis_modes(device, grid, f, det)
        modes = located + [m for m in modes if all(   # within the mode's width: the same
            abs(m[0] - q[0]) > max(NEAR_POLE_HZ, q[1] / (2 * np.pi)) for q in located)]
    modes.sort()
    dist = np.abs(eig + 1.0)
    k = np.argmin(dist, axis=0)
    return GNCResult(
        encirclements=n_cw, open_loop_rhp_poles=p_ol, stable=not unstable,
        oscillation_hz=tuple(float(m[0]) for m in modes),
        growth_per_s=tuple(float(m[1]) for m in modes), closest_hz=tuple(float(f[i]) for i in k),
        closest_distance=tuple(float(dist[i, j]) for j, i in enumerate(k)),
        f_hz=f, eigenloci=eig, winding_residual_rad=residual, crossings=tuple(cross),
        open_loop_known=known, axis_hz=(float(f[0]), float(f[-1])),
        near_axis_poles_ab=near[:MAX_NEAR_AXIS_POLES],
        near_axis_poles_left_out=max(0, len(near) - MAX_NEAR_AXIS_POLES))
