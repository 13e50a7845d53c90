"""Grids at the point of common coupling: anything with an impedance there.

The counterpart of :mod:`dfiglab.device` at the PCC seam. Today: the Thevenin R-L grid of
Fig. 1 in [1]_, Z_g = R_g + s L_g, in dq and alpha-beta. A grid gives its dq impedance at
complex dq frequencies ``s`` [rad/s] as an (n, 2, 2) stack (:class:`Grid`).

|Z_g(j omega_1)| = 1/SCR p.u. with angle atan(X/R); ``x_over_r = inf`` is purely inductive.
In the alpha-beta modified-sequence frame Z_g is diagonal:
``diag(R_g + s L_g, R_g + (s - 2 j omega_1) L_g)`` (the Z_g(s - 2 j w1) of eq. (16)).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from dfiglab.frames import dq_to_sequence
from dfiglab.params import Case
from dfiglab.response import FrequencyResponse

__all__ = ["Grid", "TheveninGrid", "thevenin_grid", "grid_rl", "grid_impedance_s",
           "grid_impedance_dq", "grid_impedance_alphabeta", "impedance"]


@runtime_checkable
class Grid(Protocol):
    """What the stability functions need of a grid at the PCC."""

    @property
    def f1_hz(self) -> float:
        """Fundamental frequency of the dq frame [Hz]."""

    @property
    def analytic(self) -> bool:
        """True when :meth:`impedance_s` accepts any complex s."""

    @property
    def frequency_range_ab_hz(self) -> tuple[float, float] | None:
        """Alpha-beta range [Hz] where the impedance is known (None: unbounded)."""

    def impedance_s(self, s_dq: np.ndarray) -> np.ndarray:
        """(n, 2, 2) dq impedance [p.u.] at complex dq frequencies (n,) [rad/s]."""

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        """Alpha-beta frequencies [Hz] of poles on the imaginary axis."""

    def open_loop_rhp_poles(self) -> int | None:
        """RHP poles of the impedance (0 for a passive grid)."""

    def describe(self) -> dict:
        """Grid options that a summary must state."""


@dataclass(frozen=True)
class TheveninGrid:
    """Thevenin R-L grid: Z_g,dq(s) = R_g I + L_g (s I + omega_1 J).

    Parameters
    ----------
    r_pu : R_g [p.u.].
    l_pu_s : L_g [p.u. s] (= X_g / omega_b).
    f1_hz : fundamental frequency [Hz].
    """

    r_pu: float
    l_pu_s: float
    f1_hz: float = 50.0

    analytic = property(lambda self: True)
    frequency_range_ab_hz = property(lambda self: None)

    def impedance_s(self, s_dq: np.ndarray) -> np.ndarray:
        s = np.atleast_1d(np.asarray(s_dq, dtype=complex))
        w1 = 2 * np.pi * self.f1_hz
        out = np.zeros(s.shape + (2, 2), dtype=complex)
        out[..., 0, 0] = self.r_pu + s * self.l_pu_s
        out[..., 1, 1] = self.r_pu + s * self.l_pu_s
        out[..., 0, 1] = -w1 * self.l_pu_s
        out[..., 1, 0] = w1 * self.l_pu_s
        return out

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        return ()

    def open_loop_rhp_poles(self) -> int:
        return 0

    def describe(self) -> dict:
        return {"grid": "thevenin_rl", "r_pu": self.r_pu, "x_pu": 2 * np.pi * self.f1_hz
                * self.l_pu_s}


def thevenin_grid(case: Case) -> TheveninGrid:
    """The case's grid (``grid.scr``, ``grid.x_over_r``) as a :class:`TheveninGrid`."""
    r, l_g = grid_rl(case)
    return TheveninGrid(r, l_g, case.machine.f1_hz)


def impedance(grid, f_hz, frame: str = "alphabeta") -> FrequencyResponse:
    """The grid impedance on a Hz axis in ``frame`` (as :func:`dfiglab.device.admittance`)."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    if frame == "dq":
        return FrequencyResponse(f, grid.impedance_s(2j * np.pi * f), "dq", "impedance", "grid")
    if frame == "alphabeta":
        z = dq_to_sequence(grid.impedance_s(2j * np.pi * (f - grid.f1_hz)))
        return FrequencyResponse(f, z, "alphabeta", "impedance", "grid")
    raise ValueError(f"frame: {frame!r} is not 'dq' or 'alphabeta'")


def grid_rl(case: Case) -> tuple[float, float]:
    """(R_g [p.u.], l_g [p.u. s]) from SCR and X/R."""
    z = case.grid.impedance_pu
    return z.real, z.imag / case.bases.omega_rad_s


def grid_impedance_s(case: Case, s: np.ndarray) -> np.ndarray:
    """Z_g,dq(s) = R_g I + L_g (s I + omega_1 J), (n, 2, 2) at dq complex frequencies s."""
    return thevenin_grid(case).impedance_s(s)


def grid_impedance_dq(case: Case, f_hz) -> FrequencyResponse:
    """Z_g in the dq frame at dq frequencies [Hz]."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    return FrequencyResponse(f, grid_impedance_s(case, 2j * np.pi * f), "dq", "impedance",
                             "grid")


def grid_impedance_alphabeta(case: Case, f_hz) -> FrequencyResponse:
    """Z_g in the alpha-beta modified-sequence frame (eq. (9) applied to Z_g,dq)."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    z = dq_to_sequence(grid_impedance_s(case, 2j * np.pi * (f - case.machine.f1_hz)))
    return FrequencyResponse(f, z, "alphabeta", "impedance", "grid")
