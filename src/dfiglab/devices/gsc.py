"""The grid-side converter (GSC) at the PCC, coupled to the stator path through the DC link.

Small-signal model in the stator-voltage-oriented dq frame (V_sq0 = 0), motor convention
(currents into the device), p.u. with time in seconds, vectorised over complex dq
frequencies ``s`` [rad/s]; the derivation and the choices are in docs/gsc.md::

    filter      (R_f I + l_f (s I + w_1 J)) di_f = dv - de            l_f = L_f / omega_b
    converter   de = G_dg (du^c + G^e dv)                            G_dg: the GSC delay
    current PI  du^c = G_ci (di_f^c - di_ref),  di_f^c = di_f - G^f dv   (i_f flows into
                the GSC: a higher e lowers i_f, so the PI acts on i_f - i_ref)
    DC voltage  di_ref,d = -G_dc dv_dc
    q axis      di_ref,q = 0 (reactive_power) | -G_ac [(I - G^v) dv + F_g u_g + F_r u_r]_d
                (ac_voltage: the PI reads v_s(t_k^-), ``u_g = du^c + G^e dv`` the GSC's and
                ``u_r = T_vr / G_d dv`` the RSC's controller output, F_x = D_x (e^{-(n_x +
                1/2) s T_s} - G_dx), :func:`pcc_jump_coefficients`; docs/gsc.md)
    DC link     2 H_c s dv_dc = dp_g - dp_r,  dp_g = e_0^T di_f + i_f0^T de,
                dp_r = (v_r0^T T_ir + i_r0^T T_vr) dv                 (the coupling)

G^x are the PLL's frame matrices of eq. (6) for the GSC's PLL (the RSC's or its own, of the
same type) at the GSC's steady state x_0 (i_f0, e_0, v_0); T_vr, T_ir are the stator path's
rotor voltage and current per PCC voltage (:func:`dfiglab.devices.dfig.rotor_response_s`).
The coupling enters only the right-hand side: the GSC's own poles are the zeros of the
determinant of its loop matrix, independent of the stator path, and the rotor power adds a
term ``Y_c = A^{-1} b_c`` proportional to dp_r. The unknowns are
``(di_f, du^c, di_ref,d, di_ref,q)`` with the PIs written through their inverses
``s/(K_p s + K_i)``, so s = 0 (where the integrators sit) is regular.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from dfiglab.core.roots import near_axis_zeros
from dfiglab.core.winding import refine_path, turns_to_count, winding_angle
from dfiglab.devices.dfig import (
    SingularFrequencyError,
    delay,
    rotor_response_s,
    symmetric_axis_hz,
)
from dfiglab.devices.operating import OperatingPoint, case_grid_equivalent
from dfiglab.devices.pll import pll_model
from dfiglab.grids.pcc import CaseModel
from dfiglab.params import Case, ParameterError, with_overrides

__all__ = ["GscDevice", "GscResponse", "gsc_response_s", "gsc_pll_case", "check_gsc_case",
           "pcc_jump_coefficients", "ac_measurement_feedthrough"]

_N = 6
"""Unknowns of the GSC loop: di_f (2), du^c (2), di_ref,d, di_ref,q."""


@functools.lru_cache(maxsize=256)
def gsc_pll_case(case: Case) -> Case:
    """The case whose ``pll`` section is the GSC's PLL: the case itself (``gsc.pll =
    shared``) or its PLL type with the gains ``gsc.pll_kp_pu``, ``gsc.pll_ki_pu`` (cached,
    as :func:`_gsc_delay_case`)."""
    g = case.gsc
    if g.pll == "shared":
        return case
    return with_overrides(case, {"pll.kp_pu": g.pll_kp_pu, "pll.ki_pu": g.pll_ki_pu})


def check_gsc_case(case: Case) -> None:
    """Refuse what the GSC model does not cover (ParameterError naming the keys)."""
    probe = np.array([1j])
    if pll_model(case).measurement_feedthrough(case, probe, delay(case, probe), 0.1) is not None:
        raise ParameterError(
            f"pll.discretization: {case.pll.discretization!r} cannot be combined with "
            "gsc.enabled = true (its measurement model is the stator path's alone); allowed "
            "with the GSC: a PLL type that reads the PCC voltage, e.g. continuous")


def pcc_jump_coefficients(case: Case, grid_inductance_pu_s: float | None = None
                          ) -> tuple[float, float]:
    """(D_g, D_r): the jump of the PCC voltage per unit step of the GSC's held voltage e_f
    and of the RSC's held rotor voltage v_r (dimensionless, the same on d and q).

    From the node formula of docs/gsc.md, ``v_s (1 + b) = A + b (e_f + ...)``, ``b = l_g (1 -
    c_11 l_g) / l_f``, in which ``A`` holds ``-l_g c_12 psi_r'`` and ``psi_r' = v_r - ...``:
    ``D_g = b / (1 + b)``, ``D_r = -l_g c_12 / (1 + b)``, with ``c_11 = l_r / det``, ``c_12 =
    -l_m / det``, ``det = (l_s + l_g) l_r - l_m^2`` and ``l_g`` the line without its series
    capacitor (whose voltage does not jump). Without the GSC (b = 0) ``D_r`` is the stator
    path's ``D`` of :meth:`dfiglab.devices.pll.SampledSrfPll.measurement_feedthrough`.

    Parameters
    ----------
    case : Case
    grid_inductance_pu_s : float, optional
        l_g [p.u. s] of the grid element (:meth:`dfiglab.grids.grid.Grid.equivalent_at_f1`);
        default the case's Thevenin line.

    Returns
    -------
    (float, float)
    """
    m, wb = case.machine, case.bases.omega_rad_s
    l_s, l_r, l_m = m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb
    l_g = (case_grid_equivalent(case).inductance_pu_s if grid_inductance_pu_s is None
           else grid_inductance_pu_s)
    l_f = case.gsc.l_f_pu / wb
    det = (l_s + l_g) * l_r - l_m**2
    b = l_g * (1.0 - l_r / det * l_g) / l_f
    return b / (1.0 + b), l_g * l_m / det / (1.0 + b)


@functools.lru_cache(maxsize=256)
def _gsc_delay_case(case: Case) -> Case:
    """The case whose converter delay is the GSC's (so :func:`dfiglab.devices.dfig.delay` gives
    G_dg with the same hold and delay models). Cached: the response is evaluated many times
    per case (refinement, pole search), and building a validated case costs ~75 us."""
    return with_overrides(case, {"converter.delay_samples": case.gsc.delay_samples})


def ac_measurement_feedthrough(case: Case, s: np.ndarray,
                               grid_inductance_pu_s: float | None = None
                               ) -> tuple[np.ndarray, np.ndarray]:
    """(F_g, F_r), each (n,): the AC-voltage PI's left-limit measurement of the PCC voltage,
    ``v_meas = v_s + F_g u_g + F_r u_r`` (u_g, u_r the GSC's and the RSC's controller output
    in the system frame, ``e_f = G_dg u_g``, ``v_r = G_d u_r``).

    ``F_x = D_x (e^{-(n_x + 1/2) s T_s} - G_dx)``: at t_k^- the converter holds u_{k-n-1}
    (delay_samples = n + 1/2), the averaged model has G_dx u (docs/gsc.md, "Sampled
    AC-voltage measurement"; the stator path's analogue is
    :meth:`dfiglab.devices.pll.SampledSrfPll.measurement_feedthrough`). Both vanish at s = 0 and as
    T_s -> 0.

    Parameters
    ----------
    case : Case
    s : ndarray, shape (n,)
        Complex dq frequencies [rad/s].
    grid_inductance_pu_s : float, optional
        As for :func:`pcc_jump_coefficients`.

    Returns
    -------
    (ndarray, ndarray), each shape (n,)
    """
    s = np.asarray(s, dtype=complex)
    d_g, d_r = pcc_jump_coefficients(case, grid_inductance_pu_s)
    ts = case.converter.sample_time_s
    f_g = d_g * (np.exp(-(case.gsc.delay_samples + 0.5) * ts * s)
                 - delay(_gsc_delay_case(case), s))
    f_r = d_r * (np.exp(-(case.converter.delay_samples + 0.5) * ts * s) - delay(case, s))
    return f_g, f_r


def _pi_inverse(kp: float, ki: float, s: np.ndarray) -> np.ndarray:
    """1/(K_p + K_i/s) = s/(K_p s + K_i), finite at s = 0."""
    if ki == 0.0:
        return np.full(s.shape, 1.0 / kp, dtype=complex)
    return s / (kp * s + ki)


@dataclass(frozen=True)
class GscResponse:
    """The GSC's small-signal response to the PCC voltage at the same s.

    admittance : (n, 2, 2) di_f/dv [p.u.], coupling through the DC link included.
    dc_voltage : (n, 1, 2) dv_dc/dv [p.u. DC per p.u. AC].
    coupling : (n, 2, 2) the part of ``admittance`` due to the rotor power (0 if
        ``coupled`` was false).
    """

    admittance: np.ndarray
    dc_voltage: np.ndarray
    coupling: np.ndarray


def _loop_matrix(case: Case, op: OperatingPoint, s: np.ndarray, l_g: float | None = None):
    """(A, B_0, b_p, G_dc^-1): ``A z = B_0 dv - b_p dp_r`` for z = (di_f, du^c, di_ref)."""
    g = case.gsc
    n = s.shape[0]
    l_f = g.l_f_pu / case.bases.omega_rad_s
    w1 = case.omega1
    pll_case = gsc_pll_case(case)
    pll = pll_model(pll_case)
    h = pll.h(pll_case, op, s)
    g_v = pll.frame_matrix(op.v_sd0, op.v_sq0, h)
    g_f = pll.frame_matrix(op.i_fd0, op.i_fq0, h)
    g_e = pll.frame_matrix(op.e_fd0, op.e_fq0, h)
    gdg = delay(_gsc_delay_case(case), s)
    ci_inv = _pi_inverse(g.kp_i, g.ki_i, s)
    dc_inv = _pi_inverse(g.dc_kp, g.dc_ki, s)
    h_c = case.gsc_dc_time_constant_s
    a = np.zeros((n, _N, _N), dtype=complex)
    b = np.zeros((n, _N, 2), dtype=complex)
    eye = np.eye(2)
    # rows 0-1, filter: Z_f di_f + G_dg du^c = (I - G_dg G^e) dv
    a[:, 0, 0] = a[:, 1, 1] = g.r_f_pu + s * l_f
    a[:, 0, 1], a[:, 1, 0] = -w1 * l_f, w1 * l_f
    a[:, 0, 2] = a[:, 1, 3] = gdg
    b[:, 0:2, :] = eye - gdg[:, None, None] * g_e
    # rows 2-3, current PI: G_ci^-1 du^c - di_f + di_ref = -G^f dv
    a[:, 2, 0] = a[:, 3, 1] = -1.0
    a[:, 2, 2] = a[:, 3, 3] = ci_inv
    a[:, 2, 4] = a[:, 3, 5] = 1.0
    b[:, 2:4, :] = -g_f
    # row 4, DC link with dv_dc = -G_dc^-1 di_ref,d:
    # -2 H_c s G_dc^-1 di_ref,d - e_0^T di_f - G_dg i_f0^T du^c = G_dg i_f0^T G^e dv - dp_r
    i_f0 = np.array([op.i_fd0, op.i_fq0])
    a[:, 4, 4] = -2.0 * h_c * s * dc_inv
    a[:, 4, 0], a[:, 4, 1] = -op.e_fd0, -op.e_fq0
    a[:, 4, 2], a[:, 4, 3] = -gdg * op.i_fd0, -gdg * op.i_fq0
    b[:, 4, :] = gdg[:, None] * np.einsum("k,nkj->nj", i_f0, g_e)
    b_p = np.zeros((n, _N, 1), dtype=complex)
    b_p[:, 4, 0] = 1.0
    # row 5, q axis
    if g.q_control == "ac_voltage":
        # G_ac^-1 di_ref,q = -[(I - G^v) dv + F_g u_g]_d (- F_r [u_r]_d, added by the caller)
        # with u_g = du^c + G^e dv: the sampled measurement closes a loop through du^c_d
        f_g = ac_measurement_feedthrough(case, s, l_g)[0]
        a[:, 5, 5] = _pi_inverse(g.ac_kp, g.ac_ki, s)
        a[:, 5, 2] = f_g
        b[:, 5, :] = -(eye - g_v)[:, 0, :] - f_g[:, None] * g_e[:, 0, :]
    else:
        a[:, 5, 5] = 1.0
    return a, b, b_p, dc_inv


def gsc_response_s(case: Case, op: OperatingPoint, s: np.ndarray, coupled: bool = True,
                   grid_inductance_pu_s: float | None = None) -> GscResponse:
    """The GSC's admittance (and DC-voltage response) at complex dq frequencies ``s``.

    Parameters
    ----------
    case : Case
        With the ``[gsc]`` section (its ``enabled`` flag is not read here).
    op : OperatingPoint
        The turbine's steady state (with the GSC: :func:`dfiglab.devices.operating.operating_point`).
    s : ndarray, shape (n,)
        Complex dq frequencies [rad/s].
    coupled : bool
        Include the rotor power's drive of the DC link (default); false gives the GSC on a
        DC link that the stator path does not load (the coupling term is then 0).
    grid_inductance_pu_s : float, optional
        l_g [p.u. s] of the grid element (the sampled AC-voltage measurement's jump);
        default the case's Thevenin line.

    Returns
    -------
    GscResponse
    """
    l_g = grid_inductance_pu_s
    s = np.atleast_1d(np.asarray(s, dtype=complex))
    if _has_voltage_integrator(case) and np.any(np.abs(s) < 1e-9):
        raise SingularFrequencyError(
            "the GSC's AC-voltage PI (gsc.q_control = ac_voltage, gsc.ac_ki > 0) has a pole "
            "at dq 0 (alpha-beta f_1): do not evaluate exactly there")
    a, b, b_p, dc_inv = _loop_matrix(case, op, s, l_g)
    ac = case.gsc.q_control == "ac_voltage"
    if coupled or ac:
        t_vr, t_ir = rotor_response_s(case, s, op)
    if ac:
        # the RSC's held voltage in the AC PI's sample: -F_r [u_r]_d, u_r = T_vr / G_d dv
        f_r = ac_measurement_feedthrough(case, s, l_g)[1]
        b = b.copy()
        b[:, 5, :] -= (f_r / delay(case, s))[:, None] * t_vr[:, 0, :]
    # one factorisation for both right-hand sides: z = z_0 - z_p dp_r
    z_all = np.linalg.solve(a, np.concatenate([b, b_p], axis=2))
    z0, z_p = z_all[:, :, 0:2], z_all[:, :, 2:3]
    if coupled:
        v_r0 = np.array([op.v_rd0, op.v_rq0])
        i_r0 = np.array([op.i_rd0, op.i_rq0])
        dp_r = np.einsum("k,nkj->nj", v_r0, t_ir) + np.einsum("k,nkj->nj", i_r0, t_vr)
        zc = -z_p * dp_r[:, None, :]
    else:
        zc = np.zeros_like(z0)
    z = z0 + zc
    v_dc = -dc_inv[:, None, None] * z[:, 4:5, :]
    return GscResponse(z[:, 0:2, :], v_dc, zc[:, 0:2, :])


def _has_voltage_integrator(case: Case) -> bool:
    """The AC-voltage PI's integrator holds |v_PCC| at DC: the GSC's q current answers a
    constant voltage deviation without bound, a pole of Y at dq s = 0 (alpha-beta f_1)."""
    return case.gsc.q_control == "ac_voltage" and case.gsc.ac_ki > 0


def _scaled_loop_det(case: Case, op: OperatingPoint, l_g: float | None, s: np.ndarray
                     ) -> np.ndarray:
    """det A at complex dq frequencies ``s`` [rad/s], each row divided by a stable scalar of
    its growth so that det -> a constant at +-j inf (the q row multiplied by G_ac, which has
    no RHP zero or pole): the same zeros as det A off s = 0."""
    g = case.gsc
    l_f = g.l_f_pu / case.bases.omega_rad_s
    a = _loop_matrix(case, op, s, l_g)[0]
    # AC-voltage mode: row 5 is (F_g in column 2, G_ac^-1 = s/(K_p s + K_i) in column 5);
    # times G_ac = K_p + K_i/s it is (F_g G_ac, 1), regular at s = 0 (the declared axis
    # pole) since F_g(0) = 0 with F_g/s -> -D_g T_s/2 (every delay model has G_d'(0) =
    # -tau); G_ac's zero -K_i/K_p is in the LHP, so the RHP count is unchanged
    a[:, 5, :] = 0.0
    a[:, 5, 5] = 1.0
    if g.q_control == "ac_voltage":
        f_g = ac_measurement_feedthrough(case, s, l_g)[0]
        s0 = np.abs(s) < 1e-9
        f_over_s = np.where(s0, -0.5 * pcc_jump_coefficients(case, l_g)[0]
                            * case.converter.sample_time_s, f_g / np.where(s0, 1.0, s))
        a[:, 5, 2] = g.ac_kp * f_g + g.ac_ki * f_over_s
    scale = np.ones((s.shape[0], _N), dtype=complex)
    scale[:, 0:2] = (l_f * (s + 1e3))[:, None]
    scale[:, 4] = (s + 1e3) / 1e3
    return np.linalg.det(a / scale[:, :, None])


@functools.lru_cache(maxsize=256)
def _loop_axis_path(case: Case, op: OperatingPoint, l_g: float | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(f [Hz], det) of :func:`_scaled_loop_det` along the dq axis, refined until no step
    turns it by more than 0.3 rad (:func:`dfiglab.core.winding.refine_path`)."""
    def fn(f):
        return _scaled_loop_det(case, op, l_g, 2j * np.pi * f)

    # a log seed (fine at low f) and a 5 Hz linear one: a zero near the axis turns the phase
    # by ~pi within a few Hz, which a sparse seed could step over as a whole turn (the
    # delay makes such zeros likely: tests/devices/test_gsc_verdicts.py)
    f = np.unique(np.concatenate([symmetric_axis_hz(20e3, case.machine.f1_hz, False),
                                  np.linspace(-20e3, 20e3, 8001)]))
    f, d, _ = refine_path(f, fn(f), fn, tol_rad=0.3, max_passes=14)
    return f, d


@functools.lru_cache(maxsize=256)
def _loop_rhp_zeros(case: Case, op: OperatingPoint, l_g: float | None = None) -> int:
    """RHP zeros of det A (the GSC's own poles) by the winding of :func:`_loop_axis_path`,
    closed from the top end back to the bottom."""
    _, d = _loop_axis_path(case, op, l_g)
    count, _ = turns_to_count(winding_angle(d) + float(np.angle(d[0] / d[-1])))
    return max(0, -count)


@functools.lru_cache(maxsize=256)
def _loop_near_axis_zeros(case: Case, op: OperatingPoint, l_g: float | None,
                          max_re_per_s: float) -> tuple[complex, ...]:
    """Zeros of det A (the GSC's own poles, dq frame [1/s], both of each conjugate pair)
    with |Re s| <= ``max_re_per_s``: seeded where the phase of :func:`_loop_axis_path` turns
    faster than a zero at that distance makes it turn, polished by Newton's method
    (:func:`dfiglab.core.roots.near_axis_zeros`)."""
    f, d = _loop_axis_path(case, op, l_g)
    return near_axis_zeros(lambda s: _scaled_loop_det(case, op, l_g, s), f, d, max_re_per_s)


@dataclass(frozen=True, eq=False)
class GscDevice(CaseModel):
    """The grid-side converter as a device at the PCC (it adds to the stator path's
    admittance in a :class:`dfiglab.devices.device.ParallelDevice`; docs/gsc.md).

    Parameters
    ----------
    case : Case
        With ``[gsc]``.
    op : OperatingPoint
        The turbine's steady state with the GSC.
    coupled : bool
        Include the DC-link coupling to the rotor power (default).
    """

    case: Case
    op: OperatingPoint
    coupled: bool = True
    grid_inductance_pu_s: float | None = None

    name = "grid-side converter"
    methods = frozenset({"simulate", "state space"})   # no discrete model (docs/gsc.md)

    def __post_init__(self) -> None:
        check_gsc_case(self.case)

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        """di_f/dv (n, 2, 2) [p.u.] at complex dq frequencies (coupling per ``coupled``)."""
        return gsc_response_s(self.case, self.op, s_dq, self.coupled,
                              self.grid_inductance_pu_s).admittance

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        """The rotor power carries the stator path's undamped stator-flux mode (alpha-beta 0
        and 2 f_1) when R_s is neglected and the coupling is on; the AC-voltage PI's
        integrator puts a pole at alpha-beta f_1 (dq 0)."""
        poles = []
        if not self.case.model.include_stator_resistance and self.coupled:
            poles += [0.0, 2.0 * self.f1_hz]
        if _has_voltage_integrator(self.case):
            poles.append(self.f1_hz)
        return tuple(sorted(poles))

    def open_loop_rhp_poles(self) -> int:
        """RHP zeros of the GSC loop's determinant (its current, DC-voltage, AC-voltage and
        PLL loops), counted at run time. The rotor-power term has the stator path's poles,
        which its own device counts."""
        return _loop_rhp_zeros(self.case, self.op, self.grid_inductance_pu_s)

    def near_axis_poles_ab(self, max_re_per_s: float) -> tuple[complex, ...]:
        """The GSC loop's own poles (zeros of det A) with |Re s| <= ``max_re_per_s`` [1/s],
        in the alpha-beta frame (s_dq + j w_1, both of each conjugate pair) [1/s]; the
        rotor-power term's (the stator path's) are its device's to give."""
        w1 = 2j * np.pi * self.f1_hz
        return tuple(p + w1 for p in _loop_near_axis_zeros(
            self.case, self.op, self.grid_inductance_pu_s, float(max_re_per_s)))

    def describe(self) -> dict:
        g = self.case.gsc
        d = {"device": "grid_side_converter", "dc_link_coupling": self.coupled,
             "gsc_q_control": g.q_control, "gsc_pll": g.pll,
             "gsc_dc_time_constant_s": self.case.gsc_dc_time_constant_s,
             "gsc_delay_samples": g.delay_samples}
        if g.pll == "own":
            d.update(gsc_pll_kp_pu=g.pll_kp_pu, gsc_pll_ki_pu=g.pll_ki_pu)
        if g.q_control == "ac_voltage":
            # the AC PI's input: v_s(t_k^-), the held converter voltages' jumps included
            d["gsc_ac_measurement"] = "sampled"
        return d
