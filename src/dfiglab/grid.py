"""Grid impedance Z_g = R_g + s L_g (Thevenin grid of Fig. 1 in [1]_) in dq and alpha-beta.

|Z_g(j omega_1)| = 1/SCR p.u. with angle atan(X/R); ``x_over_r = inf`` is purely inductive.
In the alpha-beta modified-sequence frame Z_g is diagonal:
``diag(R_g + s L_g, R_g + (s - 2 j omega_1) L_g)`` (the Z_g(s - 2 j w1) of eq. (16)).
"""

from __future__ import annotations

import numpy as np

from dfiglab.frames import dq_to_sequence
from dfiglab.params import Case
from dfiglab.response import FrequencyResponse

__all__ = ["grid_rl", "grid_impedance_s", "grid_impedance_dq", "grid_impedance_alphabeta"]


def grid_rl(case: Case) -> tuple[float, float]:
    """(R_g [p.u.], l_g [p.u. s]) from SCR and X/R."""
    z = case.grid.impedance_pu
    return z.real, z.imag / case.bases.omega_rad_s


def grid_impedance_s(case: Case, s: np.ndarray) -> np.ndarray:
    """Z_g,dq(s) = R_g I + L_g (s I + omega_1 J), (n, 2, 2) at dq complex frequencies s."""
    r, l_g = grid_rl(case)
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    out = np.zeros(s.shape + (2, 2), dtype=complex)
    out[..., 0, 0] = r + s * l_g
    out[..., 1, 1] = r + s * l_g
    out[..., 0, 1] = -case.omega1 * l_g
    out[..., 1, 0] = case.omega1 * l_g
    return out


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
