"""MIMO dq admittance of DFIG + rotor-side converter with PLL (eqs. (1)-(10) of [1]_).

All functions are vectorised over frequency: ``s`` is an (n,) complex array [rad/s] in the
*dq* frame and every matrix is an (n, 2, 2) stack. The public functions take frequency in
Hz and return :class:`~dfiglab.response.FrequencyResponse` objects.

Units: voltages and currents in p.u., time in seconds, so an inductance enters as
``l = L_pu / omega_b`` [p.u. s] (see docs/conventions.md).

Structure (Fig. 2 of [1]_), all small-signal, dq, motor convention::

    i_r = Y_rs v_s + Y_rr v_r                       (machine, eqs. (1)-(4))
    i_s = Y_ss v_s + Y_sr v_r
    v_r = G_d [ G_i (G_PLL^i_eff v_s - i_r) + G_PLL^m v_s ]   (eq. (5), delay G_d)

with ``G_PLL^i_eff = G_PLL^i - G_z (I - G_PLL^v)`` when a reshaping branch G_z feeds the
PI input (Figs. 4-5, docs/reshaping.md). Solving gives eq. (8):
``Y = Y_SISO + Y_i + Y_m``.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dfiglab import mat2
from dfiglab.constants import ADMITTANCE_PARTS
from dfiglab.frames import dq_to_sequence
from dfiglab.grid import grid_rl
from dfiglab.operating import OperatingPoint, operating_point
from dfiglab.params import Case
from dfiglab.reshaping import compensation_dq, gz_dq
from dfiglab.response import FrequencyResponse

__all__ = [
    "AdmittanceParts",
    "g1_dq", "g2_dq", "gp_dq", "current_pi", "delay", "h_pll", "pll_matrices",
    "pll_input_feedthrough", "hold_gain",
    "machine_blocks", "admittance_parts_s", "admittance_full_s", "admittance_dq", "admittance_alphabeta",
    "admittance_parts_alphabeta", "SingularFrequencyError",
]

J = np.array([[0.0, -1.0], [1.0, 0.0]])
"""Rotation by +90 deg in dq (multiplication of x_d + j x_q by j)."""
I2 = np.eye(2)


class SingularFrequencyError(ValueError):
    """A requested frequency sits exactly on a pole of the model."""


def _mat(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Stack [[a, b], [-b, a]] (the dq form of a symmetric element, eq. (4))."""
    out = np.empty(a.shape + (2, 2), dtype=complex)
    out[..., 0, 0] = a
    out[..., 0, 1] = b
    out[..., 1, 0] = -b
    out[..., 1, 1] = a
    return out


def _scalar(x: np.ndarray) -> np.ndarray:
    """A scalar transfer function as an (n, 1, 1) array that broadcasts over 2x2 stacks."""
    return np.asarray(x)[..., None, None]


def _inductances(case: Case) -> tuple[float, float, float]:
    """(l_s, l_r, l_m) [p.u. s] = L_pu / omega_b."""
    m, wb = case.machine, case.bases.omega_rad_s
    return m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb


def g1_dq(case: Case, s: np.ndarray) -> np.ndarray:
    """G_1dq of eq. (4): stator flux per stator voltage, 1/(s + j omega_1) in dq form."""
    w1 = case.omega1
    den = s**2 + w1**2
    return _mat(s / den, w1 / den)


def g2_dq(case: Case, s: np.ndarray) -> np.ndarray:
    """G_2dq of eq. (4): (L_m/L_s) [[s, -w_sl], [w_sl, s]]."""
    m = case.machine
    wsl = 2 * np.pi * m.slip_frequency_hz
    return (m.l_m_pu / m.l_s_pu) * _mat(s, -wsl * np.ones_like(s))


def gp_dq(case: Case, s: np.ndarray) -> np.ndarray:
    """G_pdq of eq. (4): rotor current per rotor EMF, 1/(R_r + (s + j w_sl) sigma L_r)."""
    m = case.machine
    _, l_r, _ = _inductances(case)
    wsl = 2 * np.pi * m.slip_frequency_hz
    a = m.r_r_pu + s * l_r * m.sigma
    b = wsl * l_r * m.sigma
    den = a**2 + b**2
    return _mat(a / den, b / den)


def machine_blocks(case: Case, s: np.ndarray) -> tuple[np.ndarray, ...]:
    """(Y_ss, Y_sr, Y_rs, Y_rr): [i_s; i_r] = [[Y_ss, Y_sr], [Y_rs, Y_rr]] [v_s; v_r].

    Without R_s (the paper's model, eq. (3)): ``Y_ss = G1/L_s + (L_m/L_s) G1 G2 Gp``
    (eq. (3)), ``Y_sr = -(L_m/L_s) Gp``, ``Y_rs = -Gp G2 G1``, ``Y_rr = Gp``.
    With ``case.model.include_stator_resistance`` the 4x4 impedance of eqs. (1)-(2) is
    inverted numerically at each frequency instead.
    """
    m = case.machine
    l_s, l_r, l_m = _inductances(case)
    if not case.model.include_stator_resistance:
        g1, g2, gp = g1_dq(case, s), g2_dq(case, s), gp_dq(case, s)
        g12 = mat2.mul(g1, g2)
        # G1, G2, Gp are all of the symmetric form [[a, b], [-b, a]] and commute:
        # Gp G2 G1 = G1 G2 Gp, one product serves Y_ss and Y_rs
        g12p = mat2.mul(g12, gp)
        y_ss = g1 / l_s + (l_m / l_s) * g12p
        return y_ss, -(l_m / l_s) * gp, -g12p, gp
    wsl = 2 * np.pi * m.slip_frequency_hz
    d1 = _scalar(s) * I2 + case.omega1 * J
    d2 = _scalar(s) * I2 + wsl * J
    z = np.empty(s.shape + (4, 4), dtype=complex)
    z[..., :2, :2] = m.r_s_pu * I2 + l_s * d1
    z[..., :2, 2:] = l_m * d1
    z[..., 2:, :2] = l_m * d2
    z[..., 2:, 2:] = m.r_r_pu * I2 + l_r * d2
    y = np.linalg.inv(z)
    return y[..., :2, :2], y[..., :2, 2:], y[..., 2:, :2], y[..., 2:, 2:]


def current_pi(case: Case, s: np.ndarray) -> np.ndarray:
    """G_i = K_p + K_i/s, scalar (same PI on both axes), stator-referred p.u."""
    kp, ki = case.current_pi_gains
    return kp + ki / s


def _current_pi_inverse(case: Case, s: np.ndarray) -> np.ndarray:
    """1/G_i = s/(K_p s + K_i): finite at s = 0, where the PI integrator sits."""
    kp, ki = case.current_pi_gains
    if ki == 0.0:
        # pure P: s/(K_p s) = 1/K_p exactly (no 0/0 at s = 0)
        return np.full(np.shape(s), 1.0 / kp, dtype=complex)
    return s / (kp * s + ki)


def delay(case: Case, s: np.ndarray) -> np.ndarray:
    """G_d = exp(-delay_samples T_s s): computation delay + PWM hold (docs/conventions.md).

    With ``converter.hold_model = "sampled"`` (opt-in) G_d is multiplied by
    ``x / sinh(x)``, ``x = s T_s / 2``: the folding of the hold's images back into the
    synchronously sampled rotor and stator currents, exact for an inductive plant
    (``sum_k ZOH(s + j k w_s)/(s + j k w_s) = T_s/(e^{s T_s} - 1)``; docs/scan.md).
    """
    gd = np.exp(-case.converter.delay_s * s)
    if case.converter.hold_model == "sampled":
        x = 0.5 * case.converter.sample_time_s * np.asarray(s, dtype=complex)
        small = np.abs(x) < 1e-8
        gd = gd * np.where(small, 1.0, x / np.where(small, 1.0, np.sinh(x)))
    return gd


def _pll_sampled_terms(case: Case, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z - 1, N(z)) of the forward-Euler PLL, z = e^{s T_s}: the PI + integrator from
    v_sq^ctrl to the angle is ``C(z) = N(z) / (z - 1)^2``,
    ``N(z) = T_s (K_p (z - 1) + T_s K_i)``."""
    kp, ki = case.pll_gains
    ts = case.converter.sample_time_s
    zm1 = np.expm1(ts * np.asarray(s, dtype=complex))
    return zm1, ts * (kp * zm1 + ts * ki)


def h_pll(case: Case, op: OperatingPoint, s: np.ndarray) -> np.ndarray:
    """H_pll of eq. (7): (K_p s + K_i)/(s^2 + K_p V_sd0 s + K_i V_sd0) [rad per p.u. V].

    With ``pll.discretization = "sampled"`` (opt-in) the digital SRF-PLL of the simulator
    (``theta_{k+1} = theta_k + T_s (K_p e_k + x_k)``, ``x_{k+1} = x_k + T_s K_i e_k``,
    ``e_k = v_sq,k - V_sd0 theta_k``) at z = e^{s T_s}::

        H_pll(z) = T_s (K_p (z-1) + T_s K_i) / ((z-1)^2 + V_sd0 T_s (K_p (z-1) + T_s K_i))

    (valid for |f_dq| < f_s/2; tends to eq. (7) as T_s -> 0 since z - 1 -> s T_s). It maps
    the *measured* v_sq samples to the angle used at the same sample instant.
    """
    kp, ki = case.pll_gains
    if case.pll.discretization == "sampled":
        zm1, num = _pll_sampled_terms(case, s)
        return num / (zm1**2 + op.v_sd0 * num)
    if ki == 0.0:
        # K_p s/(s^2 + V_sd0 K_p s) = K_p/(s + V_sd0 K_p): the s cancels (no 0/0 at s = 0)
        return kp / (s + op.v_sd0 * kp)
    return (kp * s + ki) / (s**2 + op.v_sd0 * (kp * s + ki))


def pll_input_feedthrough(case: Case, s: np.ndarray) -> np.ndarray:
    """F(s) of the sampled PLL's measurement: ``v_s,meas = v_s + F u`` (u: controller output
    in the system frame, v_r = G_d u); zero for ``pll.discretization = "continuous"``.

    The digital PLL reads the PCC voltage at the left limit v_s(t_k^-). Behind the grid
    inductance v_s jumps with the held converter voltage: its direct part is ``D v_r`` with
    ``D = l_g l_m / ((l_s + l_g) l_r - l_m^2)`` (the kernel's ``-l_g c12``), and at t_k^- the
    held value is u_{k-n-1} (delay_samples = n + 1/2), i.e. ``e^{-(n + 1) s T_s} u``, while
    the averaged model has ``G_d u``. So ``F = D (e^{-(delay_samples + 1/2) s T_s} - G_d)``,
    which tends to 0 as T_s -> 0 (docs/conventions.md, "PLL discretisation").
    """
    s = np.asarray(s, dtype=complex)
    if case.pll.discretization != "sampled":
        return np.zeros_like(s)
    l_s, l_r, l_m = _inductances(case)
    _, l_g = grid_rl(case)
    d = l_g * l_m / ((l_s + l_g) * l_r - l_m**2)
    held = np.exp(-(case.converter.delay_samples + 0.5) * case.converter.sample_time_s * s)
    return d * (held - delay(case, s))


def _compensation_sampled(case: Case, op: OperatingPoint, s: np.ndarray,
                          mode: str) -> np.ndarray:
    """G_z (I - G_PLL^v) with the sampled PLL's ``1 - V_sd0 H_pll(z) = (z-1)^2/den(z)``
    (G_z itself is the continuous kernel of eqs. (11)-(14), as with the default)."""
    zm1, num = _pll_sampled_terms(case, s)
    den = zm1**2 + op.v_sd0 * num
    if mode == "ideal":
        # (K_p s + K_i)/s^2 (z-1)^2 = (K_p s + K_i) ((z-1)/s)^2, regular at s = 0
        kp, ki = case.pll_gains
        s0 = s == 0
        ratio = np.where(s0, case.converter.sample_time_s, zm1 / np.where(s0, 1.0, s))
        factor = (kp * s + ki) * ratio**2 / den
        out = np.zeros(np.shape(s) + (2, 2), dtype=complex)
        out[..., 0, 1] = -op.i_rq0 * factor
        out[..., 1, 1] = op.i_rd0 * factor
        return out
    return gz_dq(case, op, s, mode) * _scalar(zm1**2 / den)


def hold_gain(case: Case, s: np.ndarray) -> np.ndarray:
    """sinh(x)/x, x = s T_s/2: the zero-order hold's fundamental-frequency gain
    ``(1 - e^{-s T_s})/(s T_s)`` without its half-sample lag e^{-x} (which G_d holds).
    Real on the axis, ``sin(w T_s/2)/(w T_s/2)``, zeros at k f_s, entire (no poles)."""
    x = 0.5 * case.converter.sample_time_s * np.asarray(s, dtype=complex)
    small = np.abs(x) < 1e-8
    return np.where(small, 1.0, np.sinh(x) / np.where(small, 1.0, x))


def pll_matrices(case: Case, op: OperatingPoint, s: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(G_PLL^v, G_PLL^i, G_PLL^m) of eq. (6): non-zero only in the q column.

    Timing: in the simulator's controller the angle that rotates the PLL's own input, the
    measured rotor current and the new converter voltage is the same theta_k of the sample
    instant t_k, and the converter delay G_d acts after the rotation (as in eq. (8)), so
    all three use the same H_pll, no extra delay for any of them.

    With ``pll.discretization = "sampled"`` H_pll(z) is periodic in f (period f_s). G^v
    stays H_pll(z) (the PLL's own loop, sample to sample); G^i and G^m, whose angle reaches
    the plant only through the hold, carry the hold's gain :func:`hold_gain` as well, whose
    zeros at k f_s cancel H_pll's aliases there as the hold does (without it the GNC
    counts spurious encirclements above 10 kHz). Below 100 Hz it differs from 1 by
    < 2e-4. They act on the measured voltage (see :func:`pll_input_feedthrough`).
    """
    h = h_pll(case, op, s)

    def col(x0: float, y0: float, g: np.ndarray) -> np.ndarray:
        out = np.zeros(s.shape + (2, 2), dtype=complex)
        out[..., 0, 1] = -x0 * g
        out[..., 1, 1] = y0 * g
        return out

    h_plant = h * hold_gain(case, s) if case.pll.discretization == "sampled" else h
    return (col(op.v_sq0, op.v_sd0, h), col(op.i_rq0, op.i_rd0, h_plant),
            col(op.v_rq0, op.v_rd0, h_plant))


@dataclass(frozen=True)
class AdmittanceParts:
    """The three parts of eq. (8), each an (n, 2, 2) dq stack at the same s."""

    siso: np.ndarray
    i: np.ndarray
    m: np.ndarray

    @property
    def full(self) -> np.ndarray:
        """Y_dq^dfrc = Y_SISO + Y_i + Y_m (eq. (8))."""
        return self.siso + self.i + self.m

    def combination(self, part: str) -> np.ndarray:
        """"full", "siso_i" (Y_SISO + Y_i), "siso_m" (Y_SISO + Y_m) or "siso"."""
        table = {"full": lambda: self.full, "siso_i": lambda: self.siso + self.i,
                 "siso_m": lambda: self.siso + self.m, "siso": lambda: self.siso}
        if part not in table:
            raise ValueError(f"part: {part!r} is not one of {ADMITTANCE_PARTS}")
        return table[part]()


def _check_singular(case: Case, s: np.ndarray) -> None:
    if case.model.include_stator_resistance:
        return
    w1 = case.omega1
    if np.any(np.abs(np.abs(s) - w1) < 1e-9) and np.any(
            (np.abs(s - 1j * w1) < 1e-9) | (np.abs(s + 1j * w1) < 1e-9)):
        raise SingularFrequencyError(
            "the model has poles at dq +-f_1 (alpha-beta 0 and 2 f_1) when R_s is "
            "neglected; do not evaluate exactly there")


def _loop_terms(case: Case, s: np.ndarray, op: OperatingPoint | None, reshaping: str | None):
    """Shared pieces of eq. (8): Y_ss, Y_rs, G_d Y_sr W, G_i^-1, G_PLL^i_eff, G_PLL^m."""
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    _check_singular(case, s)
    op = operating_point(case) if op is None else op
    mode = case.reshaping.mode if reshaping is None else reshaping
    y_ss, y_sr, y_rs, y_rr = machine_blocks(case, s)
    gd = _scalar(delay(case, s))
    gi_inv = _scalar(_current_pi_inverse(case, s))
    w = mat2.inv(gi_inv * I2 + gd * y_rr)
    _, gpi, gm = pll_matrices(case, op, s)
    if case.pll.discretization != "sampled":
        if mode != "none":
            gpi = gpi - compensation_dq(case, op, s, mode)
        return y_ss, y_rs, gd * mat2.mul(y_sr, w), gi_inv, gpi, gm
    if mode != "none":
        gpi = gpi - _compensation_sampled(case, op, s, mode)
    # sampled PLL: the PLL (and reshaping) input is v_meas = v_s + F u, u = W'(P - Y_rs) v_s
    # with P = G_PLL^i_eff + G_i^-1 G_PLL^m and W' = (G_i^-1 I + G_d Y_rr - F P)^-1; so
    # v_meas = M v_s, M = I + F W'(P - Y_rs), and the PLL matrices act on M v_s. W (and
    # hence Y_SISO) stays PLL-free; Y_SISO + Y_i + Y_m is the closed form with W'.
    f = _scalar(pll_input_feedthrough(case, s))
    p = gpi + gi_inv * gm
    w_meas = mat2.inv(gi_inv * I2 + gd * y_rr - f * p)
    m = I2 + f * mat2.mul(w_meas, p - y_rs)
    return y_ss, y_rs, gd * mat2.mul(y_sr, w), gi_inv, mat2.mul(gpi, m), mat2.mul(gm, m)


def admittance_full_s(case: Case, s: np.ndarray, op: OperatingPoint | None = None,
                      reshaping: str | None = None) -> np.ndarray:
    """Y_dq^dfrc of eq. (8) at complex dq frequencies, without forming the three parts:
    ``Y = Y_ss + G_d Y_sr W (G_PLL^i_eff + G_i^-1 G_PLL^m - Y_rs)`` (one product instead of
    three; the stability functions evaluate it many times)."""
    y_ss, y_rs, ysr_w, gi_inv, gpi, gm = _loop_terms(case, s, op, reshaping)
    return y_ss + mat2.mul(ysr_w, gpi + gi_inv * gm - y_rs)


def admittance_parts_s(case: Case, s: np.ndarray, op: OperatingPoint | None = None,
                       reshaping: str | None = None) -> AdmittanceParts:
    """Y_SISO, Y_i, Y_m of eq. (8) at complex dq frequencies ``s`` [rad/s].

    ``reshaping`` (default ``case.reshaping.mode``) inserts G_z before the PI, which
    replaces G_PLL^i by G_PLL^i - G_z (I - G_PLL^v) in Y_i (docs/reshaping.md).
    Written with W = (G_i^{-1} I + G_d Y_rr)^{-1} so that s = 0 (PI pole) is regular::

        Y_SISO = Y_ss - G_d Y_sr W Y_rs
        Y_i    = G_d Y_sr W G_PLL^i_eff
        Y_m    = G_d G_i^{-1} Y_sr W G_PLL^m

    which equal the three terms of eq. (8) when R_s = 0.
    """
    y_ss, y_rs, ysr_w, gi_inv, gpi, gm = _loop_terms(case, s, op, reshaping)
    return AdmittanceParts(siso=y_ss - mat2.mul(ysr_w, y_rs), i=mat2.mul(ysr_w, gpi),
                           m=gi_inv * mat2.mul(ysr_w, gm))


def _f_array(f_hz) -> np.ndarray:
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    if f.ndim != 1 or not np.all(np.isfinite(f)):
        raise ValueError("f_hz: expected a 1-D array of finite frequencies [Hz]")
    return f


def admittance_dq(case: Case, f_hz, part: str = "full", op: OperatingPoint | None = None,
                  reshaping: str | None = None) -> FrequencyResponse:
    """Y_dq (eq. (8)) or one combination of its parts on the dq frequency axis [Hz]."""
    f = _f_array(f_hz)
    parts = admittance_parts_s(case, 2j * np.pi * f, op, reshaping)
    return FrequencyResponse(f, parts.combination(part), "dq", "admittance", part)


def admittance_alphabeta(case: Case, f_hz, part: str = "full",
                         op: OperatingPoint | None = None,
                         reshaping: str | None = None) -> FrequencyResponse:
    """Y_alpha-beta (eq. (9)) at stationary-frame frequencies ``f_hz`` (negative allowed)."""
    f = _f_array(f_hz)
    parts = admittance_parts_s(case, 2j * np.pi * (f - case.machine.f1_hz), op, reshaping)
    return FrequencyResponse(f, dq_to_sequence(parts.combination(part)), "alphabeta",
                             "admittance", part)


def admittance_parts_alphabeta(case: Case, f_hz, op: OperatingPoint | None = None,
                               reshaping: str | None = None) -> dict[str, FrequencyResponse]:
    """All four combinations of Fig. 3 (eq. (10)), computed from one evaluation of the parts."""
    f = _f_array(f_hz)
    parts = admittance_parts_s(case, 2j * np.pi * (f - case.machine.f1_hz), op, reshaping)
    return {p: FrequencyResponse(f, dq_to_sequence(parts.combination(p)), "alphabeta",
                                 "admittance", p) for p in ADMITTANCE_PARTS}
