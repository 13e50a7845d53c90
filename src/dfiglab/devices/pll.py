"""Phase-locked loops: one registry of PLL types for the analytical model and the simulator.

A PLL type is one class registered under the name that ``pll.discretization`` takes in a
case; its name and capabilities live in :mod:`dfiglab.params.pll_registry` (below the
parameters, which validate against it), and its EMT kernel steps are registered there by
the simulator (:func:`dfiglab.emt.pll_steps.register_kernel_steps`), so the analytical
model, the simulator, the scan and the sweeps read one option with one default
(``"continuous"``, eq. (7) of [1]_). The class gives the analytical pieces the admittance
of eq. (8) needs::

    H_pll(s)                       ``h``             eq. (7) (the PLL's closed angle loop)
    1 - V_sd0 H_pll                ``sensitivity``   (I - G_PLL^v)_22, used by reshaping
    ideal G_z (I - G_PLL^v)        ``ideal_compensation``   eq. (11), regular at s = 0
    hold factor on G^i, G^m        ``plant_angle_gain``     1, or the hold's sinh(x)/x
    measurement feedthrough F(s)   ``measurement_feedthrough``  None when the PLL reads v_s
    G_PLL^x (x = v_s, i_r, v_r)    ``frame_matrix``  eq. (6): the q column for an SRF-PLL
    kernel parameter slots         ``kernel_params``  (K_p, K_i of eq. (7) by default)

Adding a PLL type means one class here (or in user code) decorated with
:func:`register_pll` plus its two kernel step functions registered with
:func:`dfiglab.emt.pll_steps.register_kernel_steps` (signatures there): nothing else.
``pll.discretization`` is the one key (no separate ``pll.type``): the SRF-PLLs
(``"continuous"``, ``"sampled"``) and the symmetrical PLL of [2]_ (``"symmetrical"``,
:class:`SymmetricalPll`, docs/symmetrical_pll.md) are names in one vocabulary, and
:data:`dfiglab.params.pll_registry.BUILTIN_PLL_TYPES` lists the built-ins.

This module does not import numba nor the simulator (the CLI's ``analyze`` never pays for it).

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
.. [2] D. Yang, X. Wang et al., "Symmetrical PLL for SISO Impedance Modeling and Enhanced
   Stability in Weak Grids," IEEE Trans. Power Electron., vol. 35, no. 2, 2020 (ref. [17]
   of [1]_).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from dfiglab.params import pll_registry as _registry
from dfiglab.params.paramspec import ParameterError
from dfiglab.params.pll_registry import DEFAULT_PLL

__all__ = ["PllModel", "ContinuousSrfPll", "SampledSrfPll", "SymmetricalPll",
           "register_pll", "unregister_pll", "pll_model", "pll_names", "PLL_REGISTRY",
           "DEFAULT_PLL", "hold_gain", "pcc_jump_gain", "pll_q_column", "complex_scalar_matrix"]

def _scalar(x: np.ndarray) -> np.ndarray:
    return np.asarray(x)[..., None, None]


def hold_gain(case, s: np.ndarray) -> np.ndarray:
    """The zero-order hold's fundamental gain without its half-sample lag.

    Parameters
    ----------
    case : Case
        Uses ``converter.sample_time_s`` T_s [s].
    s : ndarray, shape (n,)
        Complex dq frequencies [rad/s].

    Returns
    -------
    ndarray, shape (n,)
        ``sinh(x)/x``, ``x = s T_s/2`` (``(1 - e^{-s T_s})/(s T_s)`` times ``e^{x}``; G_d
        holds the lag). Real on the axis, zeros at k f_s, entire.
    """
    x = 0.5 * case.converter.sample_time_s * np.asarray(s, dtype=complex)
    small = np.abs(x) < 1e-8
    return np.where(small, 1.0, np.sinh(x) / np.where(small, 1.0, x))


class PllModel:
    """Base class of a PLL type: the analytical pieces.

    Subclasses set :attr:`name` and implement :meth:`h`, :meth:`sensitivity` and
    :meth:`ideal_compensation`; :meth:`plant_angle_gain`,
    :meth:`measurement_feedthrough` and :meth:`kernel_params` have defaults (a PLL that sees
    the continuous PCC voltage, gains K_p, K_i in the kernel's PLL parameter slots).
    Instances are stateless: every method takes the case.

    Class attributes: ``supports_reshaping`` (False: :func:`pll_model` refuses a case with
    ``reshaping.mode`` other than none, the branches G_z of eqs. (11)-(14) being designed
    for the SRF-PLL's q column) and ``log_amplitude`` (True: the kernel's PLL frame is
    scaled by e^{-x2} forward and e^{+x2} back, x2 the PLL's log-amplitude estimate, as in
    :class:`SymmetricalPll`; False, the default, keeps the factor exactly 1.0),
    ``state_space`` / ``discrete_model`` (True: the continuous state-space / the discrete
    model covers it) and ``srf`` (an SRF-PLL of eq. (7)). :func:`register_pll` turns them
    into the type's :class:`~dfiglab.params.pll_registry.PllType`; the built-ins are declared in
    :data:`dfiglab.params.pll_registry.BUILTIN_PLL_TYPES` (read the capabilities there, with
    :func:`dfiglab.params.pll_registry.pll_type`).
    """

    name: ClassVar[str] = ""
    description: ClassVar[str] = ""
    supports_reshaping: ClassVar[bool] = True
    log_amplitude: ClassVar[bool] = False
    state_space: ClassVar[bool] = False
    discrete_model: ClassVar[bool] = False
    srf: ClassVar[bool] = False

    def h(self, case, op, s: np.ndarray) -> np.ndarray:
        """H_pll at complex dq frequencies ``s`` (n,) [rad/s] -> (n,) [rad per p.u. V]."""
        raise NotImplementedError

    def sensitivity(self, case, op, s: np.ndarray) -> np.ndarray:
        """1 - V_sd0 H_pll (n,): the 22 entry of I - G_PLL^v (V_sq0 = 0), in a form regular
        at s = 0 (computed directly, not as 1 - V H, which would cancel)."""
        raise NotImplementedError

    def ideal_compensation(self, case, op, s: np.ndarray) -> np.ndarray:
        """k_ideal(s) (1 - V_sd0 H_pll), k_ideal = (K_p s + K_i)/s^2 of eq. (11), with the
        double pole at s = 0 cancelled analytically (n,)."""
        raise NotImplementedError

    def plant_angle_gain(self, case, s: np.ndarray) -> np.ndarray | float:
        """Factor on H_pll in G_PLL^i and G_PLL^m (whose angle reaches the plant through the
        hold); 1 for a continuous PLL."""
        return 1.0

    def measurement_feedthrough(self, case, s: np.ndarray, gd: np.ndarray,
                                l_g: float) -> np.ndarray | None:
        """F(s) (n,) of ``v_meas = v_s + F u`` (u: controller output in the system frame,
        ``gd`` the converter delay G_d (n,), ``l_g`` the grid inductance [p.u. s]), or None
        when the PLL sees the PCC voltage itself (no measurement loop)."""
        return None

    def frame_matrix(self, x_d0: float, x_q0: float, g: np.ndarray) -> np.ndarray:
        """G_PLL^x of eq. (6) for a quantity x with steady state (x_d0, x_q0) [p.u.]:
        ``Delta x^ctrl = Delta x - G^x Delta v_s`` (the frame error acting on x).

        Parameters
        ----------
        x_d0, x_q0 : float
            Steady state of x in the system dq frame [p.u.].
        g : ndarray, shape (n,)
            The angle gain, H_pll (times :meth:`plant_angle_gain` for G^i, G^m).

        Returns
        -------
        ndarray, shape (n, 2, 2)
            Default (an SRF-PLL, which estimates only the angle from v_sq):
            ``[[0, -x_q0 g], [0, x_d0 g]]``, the q column of eq. (6).
        """
        return pll_q_column(x_q0, x_d0, g)

    def kernel_params(self, case, op=None) -> tuple[float, ...]:
        """Values of the kernel's PLL parameter slots ``P_PLL0 ...`` (at most
        :data:`dfiglab.emt.kernels.N_PLL_P`); default (K_p, K_i) of eq. (7). ``op`` is the
        simulation's operating point (:func:`dfiglab.emt.model.pack_params` passes it when
        the override takes it; an override with ``(self, case)`` only still works)."""
        return case.pll_gains



PLL_REGISTRY: Mapping[str, type[PllModel]] = MappingProxyType(_registry._MODELS)
"""name -> PLL class, read-only (:func:`register_pll` adds to it); names and capabilities:
:mod:`dfiglab.params.pll_registry`."""


def register_pll(cls: type[PllModel]) -> type[PllModel]:
    """Class decorator: register a :class:`PllModel` subclass under ``cls.name``.

    Parameters
    ----------
    cls : type
        A :class:`PllModel` subclass with a non-empty ``name``; that name becomes a valid
        ``pll.discretization`` (analysis, simulation, scan, sweeps), with the capabilities
        of its class attributes (:class:`dfiglab.params.pll_registry.PllType`). Its EMT kernel
        steps are registered from the simulator's side
        (:func:`dfiglab.emt.pll_steps.register_kernel_steps`).

    Returns
    -------
    type
        ``cls`` itself.
    """
    _registry.register(_registry.PllType(
        cls.name, cls.description, supports_reshaping=cls.supports_reshaping,
        log_amplitude=cls.log_amplitude, state_space=cls.state_space,
        discrete_model=cls.discrete_model, srf=cls.srf), model=cls)
    return cls


def unregister_pll(name: str) -> None:
    """Remove a registered type (tests that register a toy PLL clean up with this)."""
    _registry.unregister(name)


def pll_names() -> tuple[str, ...]:
    """Registered PLL type names, built-ins first."""
    return _registry.pll_type_names()


def pll_model(case_or_name) -> PllModel:
    """The PLL model of a case (``case.pll.discretization``) or of a name.

    Parameters
    ----------
    case_or_name : Case or str

    Returns
    -------
    PllModel
        A new instance of the registered class.

    Raises
    ------
    ValueError
        The name is not registered (naming ``pll.discretization`` and the allowed names).
    ParameterError
        A case whose PLL type does not support reshaping (``supports_reshaping = False``)
        with ``reshaping.mode`` other than none: every analytical and simulated use of a
        case's PLL comes through here, so this is the one place that refuses it.
    """
    name = case_or_name if isinstance(case_or_name, str) else case_or_name.pll.discretization
    cls = _registry.model_class(name)
    if not isinstance(case_or_name, str) and not _registry.pll_type(name).supports_reshaping:
        mode = case_or_name.reshaping.mode
        if mode != "none":
            with_reshaping = ", ".join(_registry.types_with("supports_reshaping"))
            raise ParameterError(
                f"reshaping.mode: {mode!r} cannot be combined with pll.discretization = "
                f"{name!r} (the branches G_z are designed for the SRF-PLL's q column); "
                f"allowed: reshaping.mode = none, or pll.discretization in {with_reshaping}")
    return cls()


@register_pll
class ContinuousSrfPll(PllModel):
    """The analog SRF-PLL of eq. (7) (the paper's model, the default)::

        H_pll(s) = (K_p s + K_i) / (s^2 + V_sd0 (K_p s + K_i))

    In the simulator the angle and the PI integrator are integrated with the plant from the
    continuous PCC voltage; the controller samples the angle at t_k.
    """

    name = "continuous"      # capabilities: dfiglab.params.pll_registry.BUILTIN_PLL_TYPES

    def h(self, case, op, s):
        kp, ki = case.pll_gains
        if ki == 0.0:
            # K_p s/(s^2 + V_sd0 K_p s) = K_p/(s + V_sd0 K_p): the s cancels (no 0/0 at s = 0)
            return kp / (s + op.v_sd0 * kp)
        return (kp * s + ki) / (s**2 + op.v_sd0 * (kp * s + ki))

    def sensitivity(self, case, op, s):
        kp, ki = case.pll_gains
        if ki == 0.0:
            return s / (s + op.v_sd0 * kp)
        return s**2 / (s**2 + op.v_sd0 * (kp * s + ki))

    def ideal_compensation(self, case, op, s):
        # (K_p s + K_i)/s^2 * s^2/den = H_pll exactly (eq. (11) cancels G_PLL^i)
        return self.h(case, op, s)



@register_pll
class SampledSrfPll(PllModel):
    """The digital SRF-PLL at T_s (forward Euler, fed with v_s(t_k^-)), z = e^{s T_s}::

        H_pll(z) = T_s (K_p (z-1) + T_s K_i) / ((z-1)^2 + V_sd0 T_s (K_p (z-1) + T_s K_i))

    (valid for |f_dq| < f_s/2; eq. (7) as T_s -> 0). G^i and G^m carry the hold's gain, and
    the left-limit measurement adds the feedthrough F (docs/conventions.md, "PLL
    discretisation").
    """

    name = "sampled"         # capabilities: dfiglab.params.pll_registry.BUILTIN_PLL_TYPES

    @staticmethod
    def _terms(case, s):
        """(z - 1, N(z)), N(z) = T_s (K_p (z - 1) + T_s K_i): C(z) = N/(z - 1)^2."""
        kp, ki = case.pll_gains
        ts = case.converter.sample_time_s
        zm1 = np.expm1(ts * np.asarray(s, dtype=complex))
        return zm1, ts * (kp * zm1 + ts * ki)

    def h(self, case, op, s):
        kp, ki = case.pll_gains
        zm1, num = self._terms(case, s)
        if ki == 0.0:
            # T_s K_p (z-1)/((z-1)^2 + V T_s K_p (z-1)): the (z - 1) cancels (no 0/0 at z = 1)
            ts = case.converter.sample_time_s
            return ts * kp / (zm1 + op.v_sd0 * ts * kp)
        return num / (zm1**2 + op.v_sd0 * num)

    def sensitivity(self, case, op, s):
        kp, ki = case.pll_gains
        zm1, num = self._terms(case, s)
        if ki == 0.0:
            return zm1 / (zm1 + op.v_sd0 * case.converter.sample_time_s * kp)
        return zm1**2 / (zm1**2 + op.v_sd0 * num)

    def ideal_compensation(self, case, op, s):
        # (K_p s + K_i)/s^2 (z-1)^2/den = (K_p s + K_i) ((z-1)/s)^2/den, regular at s = 0
        kp, ki = case.pll_gains
        ts = case.converter.sample_time_s
        zm1, num = self._terms(case, s)
        s = np.asarray(s, dtype=complex)
        s0 = s == 0
        ratio = np.where(s0, ts, zm1 / np.where(s0, 1.0, s))
        if ki == 0.0:
            # K_p/s (z-1)/(z - 1 + V T_s K_p) = K_p ((z-1)/s)/(z - 1 + V T_s K_p)
            return kp * ratio / (zm1 + op.v_sd0 * ts * kp)
        return (kp * s + ki) * ratio**2 / (zm1**2 + op.v_sd0 * num)

    def plant_angle_gain(self, case, s):
        return hold_gain(case, s)

    def measurement_feedthrough(self, case, s, gd, l_g):
        """F = D (e^{-(delay_samples + 1/2) s T_s} - G_d): the PCC voltage at t_k^- jumps with
        the held converter voltage, ``D = l_g l_m / ((l_s + l_g) l_r - l_m^2)`` (the kernel's
        ``-l_g c12``); the averaged model has G_d u where the left limit holds u_{k-n-1}."""
        s = np.asarray(s, dtype=complex)
        held = np.exp(-(case.converter.delay_samples + 0.5) * case.converter.sample_time_s * s)
        return pcc_jump_gain(case, l_g) * (held - gd)


def pcc_jump_gain(case, l_g: float) -> float:
    """D = l_g l_m / ((l_s + l_g) l_r - l_m^2) [-]: the step of the PCC voltage per step of
    the held rotor voltage behind the grid inductance ``l_g`` [p.u. s] (the kernel's -l_g c12)."""
    m, wb = case.machine, case.bases.omega_rad_s
    l_s, l_r, l_m = m.l_s_pu / wb, m.l_r_pu / wb, m.l_m_pu / wb
    return l_g * l_m / ((l_s + l_g) * l_r - l_m**2)



@register_pll
class SymmetricalPll(PllModel):
    """The symmetrical PLL of [2]_ (our reading, docs/symmetrical_pll.md): a complex "angle"
    phi = rho + j theta, theta from the usual q-axis loop and rho (log of |v_s| relative to
    the operating point) from an identical PI loop on the d axis; every Park transformation
    uses e^{-phi} forward (x^c = e^{-rho} e^{-j theta} x) and e^{+phi} back. Large signal::

        d theta/dt = K_p v_q^c + x1,           dx1/dt = K_i v_q^c
        d rho/dt   = K_p (v_d^c - V_ref) + x3,  dx3/dt = K_i (v_d^c - V_ref),  V_ref = V_sd0

    Small signal both loops are H_pll of eq. (7), ``Delta phi = H_pll (Delta v_d + j Delta
    v_q)`` and ``Delta x^c = Delta x - x_0 Delta phi``, so
    ``G^x = H_pll [[x_d0, -x_q0], [x_q0, x_d0]]``: a complex scalar (symmetric; no
    frequency coupling from the PLL). Reshaping (G_z) is refused (``supports_reshaping``).
    """

    name = "symmetrical"     # capabilities: dfiglab.params.pll_registry.BUILTIN_PLL_TYPES

    def h(self, case, op, s):
        return ContinuousSrfPll().h(case, op, s)

    def sensitivity(self, case, op, s):
        return ContinuousSrfPll().sensitivity(case, op, s)

    def ideal_compensation(self, case, op, s):
        return ContinuousSrfPll().ideal_compensation(case, op, s)

    def frame_matrix(self, x_d0, x_q0, g):
        """``g [[x_d0, -x_q0], [x_q0, x_d0]]`` (x_0 Delta phi as a real 2x2 stack)."""
        return complex_scalar_matrix(complex(x_d0, x_q0), g)

    def kernel_params(self, case, op=None):
        """(K_p, K_i, V_ref) with V_ref = V_sd0 of the simulation's operating point."""
        if op is None:
            raise ValueError("SymmetricalPll.kernel_params: needs the operating point op "
                             "(V_ref = V_sd0)")
        kp, ki = case.pll_gains
        return kp, ki, float(op.v_sd0)



def pll_q_column(x0: float, y0: float, g: np.ndarray) -> np.ndarray:
    """[[0, -x0 g], [0, y0 g]] as an (n, 2, 2) stack: the q-column form of eq. (6)."""
    g = np.asarray(g)
    out = np.zeros(g.shape + (2, 2), dtype=complex)
    out[..., 0, 1] = -x0 * g
    out[..., 1, 1] = y0 * g
    return out


def complex_scalar_matrix(x0: complex, g: np.ndarray) -> np.ndarray:
    """The real 2x2 form of multiplication by the complex number ``x0 g``:
    ``g [[Re x0, -Im x0], [Im x0, Re x0]]`` as an (n, 2, 2) stack (a symmetric matrix, SISO
    in complex-vector form)."""
    g = np.asarray(g)
    out = np.empty(g.shape + (2, 2), dtype=complex)
    out[..., 0, 0] = x0.real * g
    out[..., 0, 1] = -x0.imag * g
    out[..., 1, 0] = x0.imag * g
    out[..., 1, 1] = x0.real * g
    return out
