"""Closed-loop poles of the DFIG-grid system by root finding in the complex s-plane.

The characteristic function is the return difference in the dq frame,
``F(s) = det(I + Y_dq(s) Z_g,dq(s))`` with Y_dq of eq. (8) of [1]_ (reshaping included when
selected) and the *exact* delay exp(-s tau): no Pade approximation. Its zeros are the
closed-loop poles. This is independent of the generalized Nyquist criterion (eq. (15)):
the GNC winds along the imaginary axis, this finds the zeros themselves, so the number of
right-half-plane zeros found here must equal the GNC's closed-loop count.

Method: |F| on a grid of the region of interest (vectorised), its local minima as seeds,
Newton's method on all seeds at once (derivative by a complex central difference),
deduplication. Roots come in conjugate pairs (real dq system); both are reported.

Not seen by F: a mode cancelled between Y and Z_g. With R_s neglected and a purely
inductive grid the stator-flux mode at dq s = +-j w1 (undamped, the "DC offset" of the
stator flux) is such a hidden mode (docs/conventions.md).

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dfiglab import mat2
from dfiglab.admittance import admittance_full_s
from dfiglab.grid import grid_impedance_s
from dfiglab.operating import OperatingPoint, operating_point
from dfiglab.params import Case

__all__ = ["Pole", "PoleSearch", "characteristic", "closed_loop_poles"]


@dataclass(frozen=True)
class Pole:
    """A closed-loop pole s = real_per_s + j 2 pi f_hz (dq frame)."""

    real_per_s: float
    f_hz: float            # dq-frame frequency (signed)
    f1_hz: float

    @property
    def s(self) -> complex:
        return complex(self.real_per_s, 2 * np.pi * self.f_hz)

    @property
    def damping_ratio(self) -> float:
        return float(-self.real_per_s / abs(self.s)) if abs(self.s) > 0 else 1.0

    @property
    def alphabeta_hz(self) -> float:
        """Stationary-frame frequency of this pole: f_dq + f_1 (eq. (9) shift)."""
        return self.f_hz + self.f1_hz

    def as_dict(self) -> dict:
        return {"real_per_s": self.real_per_s, "f_hz": self.f_hz,
                "alphabeta_hz": self.alphabeta_hz, "damping_ratio": self.damping_ratio}


@dataclass(frozen=True)
class PoleSearch:
    """All roots found in the search region, sorted by real part (least damped first)."""

    poles: tuple[Pole, ...]
    sigma_range: tuple[float, float]
    f_max_hz: float

    @property
    def rhp_count(self) -> int:
        return sum(1 for p in self.poles if p.real_per_s > 0)

    def least_damped(self, n: int = 6) -> list[Pole]:
        return list(self.poles[:n])


def characteristic(case: Case, s: np.ndarray, op: OperatingPoint | None = None,
                   reshaping: str | None = None) -> np.ndarray:
    """F(s) = det(I + Y_dq(s) Z_g,dq(s)) at complex dq frequencies s [rad/s]."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    op = operating_point(case) if op is None else op
    y = admittance_full_s(case, s, op, reshaping)
    return mat2.det(np.eye(2) + mat2.mul(y, grid_impedance_s(case, s)))


def _safe_characteristic(case, s, op, reshaping):
    # keep clear of the removable singularity at s = +-j w1 (R_s neglected)
    w1 = case.omega1
    s = np.where(np.abs(s - 1j * w1) < 1e-6, s + 1e-5, s)
    s = np.where(np.abs(s + 1j * w1) < 1e-6, s + 1e-5, s)
    return characteristic(case, s, op, reshaping)


def closed_loop_poles(case: Case, op: OperatingPoint | None = None,
                      reshaping: str | None = None, sigma_range: tuple[float, float] = (-300.0, 300.0),
                      f_max_hz: float = 2000.0, n_sigma: int = 41, n_freq: int = 801,
                      newton_iterations: int = 40) -> PoleSearch:
    """Closed-loop poles in Re s in ``sigma_range`` [1/s], |Im s| <= 2 pi f_max [rad/s].

    Seeds are the local minima of |F| on an ``n_sigma`` x ``n_freq`` grid of the upper
    half region; Newton converges them; conjugates are added. A root is accepted when
    |F| has dropped below 1e-8 of its local scale and the step below 1e-9 |s|.
    """
    op = operating_point(case) if op is None else op
    sig = np.linspace(*sigma_range, n_sigma)
    om = np.linspace(0.0, 2 * np.pi * f_max_hz, n_freq)
    grid = sig[:, None] + 1j * om[None, :]
    mag = np.abs(_safe_characteristic(case, grid.ravel(), op, reshaping)).reshape(grid.shape)
    mag = np.where(np.isfinite(mag), mag, np.inf)
    pad = np.pad(mag, 1, constant_values=np.inf)
    core = pad[1:-1, 1:-1]
    is_min = np.ones_like(core, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                is_min &= core <= pad[1 + di:pad.shape[0] - 1 + di, 1 + dj:pad.shape[1] - 1 + dj]
    seeds = grid[is_min]
    scale = np.median(mag[np.isfinite(mag)])
    z = seeds.copy()
    ok = np.zeros(z.shape, bool)
    for _ in range(newton_iterations):
        h = 1e-6 * (1.0 + np.abs(z))
        f0 = _safe_characteristic(case, z, op, reshaping)
        df = (_safe_characteristic(case, z + h, op, reshaping)
              - _safe_characteristic(case, z - h, op, reshaping)) / (2 * h)
        step = np.where(np.abs(df) > 0, f0 / np.where(df == 0, 1, df), 0)
        # damp wild steps: never jump more than a grid cell-ish distance at once
        limit = 0.25 * (sig[1] - sig[0] + om[1] - om[0]) + 0.1 * np.abs(z)
        big = np.abs(step) > limit
        with np.errstate(invalid="ignore", divide="ignore"):
            step = np.where(big, step / np.abs(step) * limit, step)
        z = z - step
        ok = (np.abs(step) < 1e-9 * (1 + np.abs(z))) & (np.abs(f0) < 1e-8 * scale)
        if np.all(ok | ~np.isfinite(z)):
            break
    f_end = np.abs(_safe_characteristic(case, z, op, reshaping))
    good = np.isfinite(z) & (f_end < 1e-7 * scale)
    roots: list[complex] = []
    for r in z[good]:
        r = complex(r.real, abs(r.imag))
        if not (sigma_range[0] - 1 <= r.real <= sigma_range[1] + 1
                and r.imag <= 2 * np.pi * f_max_hz * 1.01):
            continue
        if all(abs(r - q) > 1e-5 * (1 + abs(q)) for q in roots):
            roots.append(r)
    full: list[complex] = []
    for r in roots:
        full.append(r)
        if abs(r.imag) > 1e-6 * (1 + abs(r)):
            full.append(r.conjugate())
    full.sort(key=lambda r: (-r.real, -r.imag))
    f1 = case.machine.f1_hz
    poles = tuple(Pole(float(r.real), float(r.imag / (2 * np.pi)), f1) for r in full)
    return PoleSearch(poles, sigma_range, f_max_hz)
