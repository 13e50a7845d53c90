"""Steady-state operating point of the DFIG on a Thevenin grid (inputs of eqs. (6)-(7), (11)-(12) in [1]_).

Frame: stator-voltage oriented dq (V_sq0 = 0, q leads d), complex vector x = x_d + j x_q.
Signs: motor convention, stator current positive into the machine, so P_ref = -1 p.u.
is rated generation. Per unit with S = v i^* (amplitude-invariant bases, S_b = 3/2 V_b I_b).

Grid equation (motor convention): ``v_g = v_s + Z_g i_s``, |v_g| = ``grid.voltage_pu``.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from dfiglab.params import Case

__all__ = ["OperatingPoint", "NoOperatingPointError", "operating_point", "max_transfer_scr"]


class NoOperatingPointError(ValueError):
    """No steady state exists for the requested power on this grid (beyond the nose of the
    P-V curve)."""


@dataclass(frozen=True)
class OperatingPoint:
    """Steady-state dq values [p.u.] in the stator-voltage-oriented frame (V_sq0 = 0).

    ``grid_angle_rad`` is the angle of the grid source relative to the stator voltage.
    """

    v_sd0: float
    v_sq0: float
    i_sd0: float
    i_sq0: float
    i_rd0: float
    i_rq0: float
    v_rd0: float
    v_rq0: float
    psi_sd0: float
    psi_sq0: float
    grid_angle_rad: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)

    @property
    def stator_power_pu(self) -> complex:
        """P + jQ = v_s i_s^* [p.u.], motor convention."""
        return complex(self.v_sd0, self.v_sq0) * complex(self.i_sd0, self.i_sq0).conjugate()


def _stator_voltage_magnitude(p: float, q: float, z_g: complex, v_g: float,
                              scr: float) -> float:
    """Solve |V + Z_g (P - jQ)/V| = V_g for the real stator voltage V (high-voltage root).

    Multiplying by V: |V^2 + a + j b| = V V_g with a + jb = Z_g (P - jQ), a quadratic in
    u = V^2: u^2 + (2a - V_g^2) u + a^2 + b^2 = 0.
    """
    ab = z_g * complex(p, -q)
    a, b = ab.real, ab.imag
    disc = (2 * a - v_g**2) ** 2 - 4 * (a**2 + b**2)
    # The nose itself (e.g. SCR = 2 at rated power, disc = 0 exactly) is a valid,
    # if marginal, steady state: accept round-off below it.
    if disc < -1e-12 * max(1.0, v_g**4):
        # in the case's SCR (of the line: with a series capacitor |Z_g| = |Z_line| |..| too)
        limit = max_transfer_scr(p, q, z_g, v_g) * abs(z_g) * scr
        raise NoOperatingPointError(
            f"no steady state: P = {p:g} p.u., Q = {q:g} p.u. cannot be transferred through "
            f"|Z_g| = {abs(z_g):.4g} p.u. (SCR {scr:g}) from |V_g| = {v_g:g} p.u.; "
            f"the limit for this power and X/R is SCR >= {limit:.4g}")
    u = 0.5 * ((v_g**2 - 2 * a) + math.sqrt(max(disc, 0.0)))
    if u <= 0:
        raise NoOperatingPointError(f"no steady state with positive stator voltage "
                                    f"(P = {p:g}, Q = {q:g}, SCR {scr:g})")
    return math.sqrt(u)


def max_transfer_scr(p: float, q: float, z_g: complex, v_g: float) -> float:
    """Smallest SCR (same X/R as ``z_g``) at which the power (P, Q) still has a steady state.

    With Z_g = k e^{j phi} (k = 1/SCR) and c = e^{j phi} (P - jQ), the quadratic's
    discriminant v_g^4 - 4 k Re(c) v_g^2 - 4 k^2 Im(c)^2 must be >= 0; its positive root
    in k is the largest admissible grid impedance.
    """
    unit = z_g / abs(z_g)  # |Z_g| = 1/SCR scale out
    c = unit * complex(p, -q)
    # disc(k) = v^4 - 4 k Re(c) v^2 - 4 k^2 Im(c)^2 >= 0 with k = 1/SCR
    ai, ar = c.imag, c.real
    if abs(ai) < 1e-15:
        if ar <= 0:
            return 0.0
        k_max = v_g**2 / (4 * ar)
    else:
        k_max = (-4 * ar * v_g**2 + math.sqrt(16 * ar**2 * v_g**4 + 16 * ai**2 * v_g**4)) / (8 * ai**2)
    return 1.0 / k_max if k_max > 0 else math.inf


def operating_point(case: Case, z_grid_pu: complex | None = None) -> OperatingPoint:
    """Steady state for ``case.operating`` (P_ref, Q_ref) behind the grid.

    ``z_grid_pu``: Z_g(f_1) [p.u.] when the grid is not the case's Thevenin grid (a
    tabulated one, :func:`dfiglab.grid.impedance_at_f1`); default
    ``case.grid.impedance_pu`` (R_g + j X_L (1 - k) with a series capacitor).

    Stator: ``v_s = R_s i_s + j psi_s`` (p.u. reactances at f_1, R_s only when
    ``case.model.include_stator_resistance``); rotor: ``v_r = R_r i_r + j s_l psi_r``
    with slip ``s_l = omega_sl/omega_1``; fluxes from eq. (2). Steady state of eq. (1).

    Raises
    ------
    NoOperatingPointError
        When the grid cannot carry the power; the message gives the SCR limit
        (rated power, pure-L grid, |V_g| = 1: SCR >= 2).
    """
    m = case.machine
    p, q = case.operating.p_ref_pu, case.operating.q_ref_pu
    z_g = case.grid.impedance_pu if z_grid_pu is None else complex(z_grid_pu)
    v = _stator_voltage_magnitude(p, q, z_g, case.grid.voltage_pu, case.grid.scr)
    i_s = complex(p, -q) / v          # S = v i* with v real
    v_g = v + z_g * i_s
    r_s = m.r_s_pu if case.model.include_stator_resistance else 0.0
    # stator: v = R_s i_s + j psi_s (flux in p.u. of the base flux V_b/omega_b)
    psi_s = (v - r_s * i_s) / 1j
    i_r = (psi_s - m.l_s_pu * i_s) / m.l_m_pu
    psi_r = m.l_m_pu * i_s + m.l_r_pu * i_r
    slip = m.slip_frequency_hz / m.f1_hz
    v_r = m.r_r_pu * i_r + 1j * slip * psi_r
    return OperatingPoint(
        v_sd0=v, v_sq0=0.0, i_sd0=i_s.real, i_sq0=i_s.imag, i_rd0=i_r.real, i_rq0=i_r.imag,
        v_rd0=v_r.real, v_rq0=v_r.imag, psi_sd0=psi_s.real, psi_sq0=psi_s.imag,
        grid_angle_rad=math.atan2(v_g.imag, v_g.real))
