"""Case parameters, the per-unit system and the built-in paper case (Table I of [1]_).

A :class:`Case` is a frozen tree of small dataclasses, one per section of a case file:
``machine``, ``converter``, ``current_control``, ``pll``, ``reshaping``, ``grid``,
``operating``, ``model`` and ``gsc`` (:mod:`dfiglab.gsc_params`). Every field is addressable by a dotted key
(``pll.kp_pu``, ``grid.scr`` ...), which is how TOML files, ``--set key=value`` and
sweeps change a case. Every value is validated when the case is built; a bad value
raises :class:`ParameterError` naming the key and the allowed range.

Per-unit system (see ``docs/conventions.md``): stator bases 690 V (line-line rms),
1.5 MW, 50 Hz, amplitude-invariant dq, so ``V_b`` = 563.4 V peak phase,
``I_b`` = 1775 A peak, ``Z_b`` = 0.3174 Ohm. Time stays in seconds: an inductance of
``L`` p.u. enters the dynamics as ``L / omega_b`` [p.u. s].

References
----------
.. [1] X. Xiong, B. Luo, L. Li, Z. Sun and F. Blaabjerg, "Impedance Reshaping Method of
   DFIG System Based on Compensating Rotor Current Dynamic to Eliminate PLL Influence."
.. [2] G. Abad, J. Lopez, M. A. Rodriguez, L. Marroyo and G. Iwanski, *Doubly Fed Induction
   Machine: Modeling and Control for Wind Energy Generation*, Wiley-IEEE Press, 2011
   (the 2 MW example machine).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from dfiglab.constants import (
    CURRENT_GAIN_BASES,
    PLL_GAIN_BASES,
    PLL_TYPES_WITHOUT_RESHAPING,
    RESHAPING_MODES,
    pll_type_names,
)
from dfiglab.gsc_params import GSC_PARAMETERS, GscParams
from dfiglab.paramspec import (
    _INTEGER,
    MAX_CASE_FILE_BYTES,
    MAX_VALUE_CHARS,
    TINY,
    ParameterError,
    ParamSpec,
    _cut,
    _short,
    parse_number,
    parse_value,
    read_toml,
)

__all__ = [
    "ParameterError", "MachineParams", "ConverterParams", "CurrentControlParams", "PllParams",
    "ReshapingParams", "GridParams", "OperatingParams", "ModelOptions", "GscParams", "Case",
    "Bases", "PAPER_CASE", "GENERIC_2MW_CASE", "BUILTIN_CASES", "PARAMETERS", "ParamSpec",
    "read_toml", "parse_value", "parse_number", "TINY", "MAX_VALUE_CHARS",
    "MAX_CASE_FILE_BYTES", "load_case", "case_from_dict", "with_overrides", "parse_override",
    "case_to_dict",
]


HOLD_MODELS: tuple[str, ...] = ("delay", "sampled")
"""Values of ``converter.hold_model`` (see :class:`ConverterParams`)."""

# --- the parameter table: one definition per key drives validation, `case init` and docs ---
_Z = "stator base impedance Z_b = V_b / I_b (reactance at f_1: X = omega_b L)"
PARAMETERS: dict[str, ParamSpec] = {s.key: s for s in (
    # machine (Table I of [1]_); rotor quantities referred to the stator
    ParamSpec("machine.rated_voltage_v", "V", "rated stator voltage, line-line rms (sets V_b)",
              low=100, high=50e3),
    ParamSpec("machine.rated_power_w", "W", "rated power, the power base S_b",
              low=1e3, high=1e8),
    ParamSpec("machine.f1_hz", "Hz", "grid (stator) frequency f_1, the frequency base (50 or "
              "60 Hz grids, with margin)", low=40, high=70),
    ParamSpec("machine.rotor_frequency_hz", "Hz",
              "rotor electrical frequency n_p omega_mech / (2 pi); f_1 - f_r is the slip frequency "
              "(0 = standstill, < 0 reverse rotation)", low=-150, high=150),
    ParamSpec("machine.pole_pairs", "1 (integer)", "pole pairs n_p", low=1, high=50),
    ParamSpec("machine.dc_voltage_v", "V", "DC-link voltage of the back-to-back converter",
              low=1, high=1e5),
    ParamSpec("machine.l_ls_pu", "p.u.", "stator leakage inductance L_ls", _Z, low=1e-4, high=2),
    ParamSpec("machine.l_lr_pu", "p.u.", "rotor leakage inductance L_lr, referred to the stator",
              _Z, low=1e-4, high=2),
    ParamSpec("machine.l_m_pu", "p.u.", "magnetising inductance L_m", _Z, low=0.1, high=50),
    ParamSpec("machine.r_s_pu", "p.u.", "stator resistance R_s (0 = lossless stator)", _Z,
              low=1e-12, high=0.5, zero_ok=True),
    ParamSpec("machine.r_r_pu", "p.u.", "rotor resistance R_r, referred to the stator", _Z,
              low=1e-12, high=0.5, zero_ok=True),
    ParamSpec("machine.turns_ratio", "1", "stator/rotor turns ratio N_s/N_r (reads "
              "current_control gains with gain_basis = rotor_actual)", low=0.05, high=20),
    # converter
    ParamSpec("converter.sample_time_s", "s", "control sample time T_s of the rotor-side converter",
              low=1e-6, high=1e-2),
    ParamSpec("converter.delay_samples", "1", "converter delay in samples: G_d = exp(-n T_s s) "
              "(1.5 = one sample of computation + half a sample of PWM hold)", low=0, high=10),
    ParamSpec("converter.hold_model", "-", "analytical hold model: delay (paper) or sampled "
              "(adds the folded images of the held voltage)", choices=HOLD_MODELS),
    ParamSpec("converter.delay_model", "-", "exact or Pade G_d (docs/modes.md)", choices=("exact", "pade")),
    ParamSpec("converter.pade_order", "1 (integer)", "Pade order (docs/modes.md)", low=1, high=10),
    # current control
    ParamSpec("current_control.kp_printed", "p.u.", "rotor-current PI proportional gain as printed",
              "p.u. rotor voltage per p.u. rotor current, read through gain_basis",
              low=1e-6, high=1e4),
    ParamSpec("current_control.ki_printed", "p.u./s", "rotor-current PI integral gain as printed "
              "(0 = P control)", "p.u. rotor voltage per p.u. rotor current per second",
              low=1e-9, high=1e7, zero_ok=True),
    ParamSpec("current_control.gain_basis", "-", "rotor_actual: stator-referred gain = "
              "turns_ratio^2 x printed; referred: taken literally", choices=CURRENT_GAIN_BASES),
    # PLL
    ParamSpec("pll.kp_pu", "1", "PLL proportional gain as a multiple m of kp_table "
              "(the paper's \"K_pPLL = m p.u.\")", "not a per-unit quantity: a multiplier",
              low=1e-12, high=100),
    ParamSpec("pll.ki_pu", "1", "PLL integral gain as a multiple of ki_table (0 = P-only PLL)",
              "not a per-unit quantity: a multiplier", low=1e-9, high=100, zero_ok=True),
    ParamSpec("pll.kp_table", "rad/s per V", "Table I PLL proportional gain (per p.u. V with "
              "gain_basis = per_unit)", low=1e-9, high=1e3),
    ParamSpec("pll.ki_table", "rad/s^2 per V", "Table I PLL integral gain (per p.u. V with "
              "gain_basis = per_unit)", low=1e-9, high=1e5, zero_ok=True),
    ParamSpec("pll.gain_basis", "-", "per_volt: V_sd0 in volts in eq. (7); per_unit: in p.u.",
              choices=PLL_GAIN_BASES),
    ParamSpec("pll.discretization", "-", "PLL type: continuous (eq. 7), sampled (digital SRF-PLL), "
              "symmetrical (ref. [17]) or a registered PLL type (dfiglab.pll)",
              choices_from=pll_type_names),
    # reshaping
    ParamSpec("reshaping.mode", "-", "impedance-reshaping branch of Figs. 4-5 (none, G_z1, G_z2, "
              "ideal)", choices=RESHAPING_MODES),
    ParamSpec("reshaping.hpf_cutoff_hz", "Hz", "cut-off of the high-pass filter of eq. (13)",
              low=1e-3, high=1000),
    ParamSpec("reshaping.hpf_q", "1", "quality factor Q of the HPF of eq. (13)", low=1e-3, high=100),
    ParamSpec("reshaping.hpf_gain", "1", "high-frequency gain A(inf) of the HPF of eq. (13)",
              low=1e-3, high=100),
    # grid
    ParamSpec("grid.scr", "1", "short-circuit ratio: |Z_g| = 1/SCR p.u. at f_1",
              "ratio of the grid's short-circuit power to machine.rated_power_w", low=1, high=1000),
    ParamSpec("grid.x_over_r", "1", "X/R of the grid impedance (inf = purely inductive)",
              low=0.1, allow_inf=True),
    ParamSpec("grid.voltage_pu", "p.u.", "grid source voltage |V_g|", "of V_b (rated peak phase "
              "voltage)", low=0.5, high=1.5),
    ParamSpec("grid.series_compensation", "1", "series capacitor k = X_C/X_L", low=0, high=1, high_open=True),
    ParamSpec("grid.impedance_file", "file", "Z_g(f) table, analytical model only (docs/grids.md)"),
    # operating point
    ParamSpec("operating.p_ref_pu", "p.u.", "stator active-power reference, motor sign "
              "(-1 = rated generation)", "of S_b = machine.rated_power_w", low=-2, high=2),
    ParamSpec("operating.q_ref_pu", "p.u.", "stator reactive-power reference, motor sign",
              "of S_b = machine.rated_power_w", low=-2, high=2),
    # model options
    ParamSpec("model.include_stator_resistance", "bool", "keep R_s in the analytical model "
              "(the paper neglects it; the simulator always keeps it); with r_s_pu = 0 it "
              "reads false: the lossless stator of eq. (3)"),
    *GSC_PARAMETERS,
)}
"""Every case key with unit, meaning, what "p.u." means for it and its allowed range.
The ranges bound what is physically meaningful for a DFIG from a lab machine to a large
turbine and what the numerics are tested over (docs/cases.md is generated from this)."""


def _validate_fields(obj: Any, section: str) -> None:
    """Check every field of a section against :data:`PARAMETERS`."""
    for f in fields(obj):
        PARAMETERS[f"{section}.{f.name}"].check(getattr(obj, f.name))


# --- sections ----------------------------------------------------------------------------
@dataclass(frozen=True)
class MachineParams:
    """DFIG machine data of Table I in [1]_, inductances and resistances in stator p.u.

    Rotor quantities are referred to the stator. ``rotor_frequency_hz`` is the rotor
    electrical frequency ``n_p * omega_mech / (2 pi)`` (Table I: 1.1 p.u. = 55 Hz,
    super-synchronous).
    """

    rated_voltage_v: float = 690.0        # line-line rms
    rated_power_w: float = 1.5e6
    f1_hz: float = 50.0
    rotor_frequency_hz: float = 55.0
    pole_pairs: int = 2
    dc_voltage_v: float = 1150.0
    l_ls_pu: float = 0.059
    l_lr_pu: float = 0.082
    l_m_pu: float = 2.919
    r_s_pu: float = 0.0076
    r_r_pu: float = 0.0063
    turns_ratio: float = 0.33

    def validate(self, p: str = "machine") -> None:
        _validate_fields(self, p)
        if self.sigma <= 0:  # pragma: no cover - unreachable within the ranges of PARAMETERS
            raise ParameterError(f"machine.l_ls_pu/l_lr_pu/l_m_pu: leakage factor sigma = "
                                 f"{self.sigma:.3g} must be > 0 (allowed (0, 1))")

    @property
    def l_s_pu(self) -> float:
        return self.l_ls_pu + self.l_m_pu

    @property
    def l_r_pu(self) -> float:
        return self.l_lr_pu + self.l_m_pu

    @property
    def sigma(self) -> float:
        """Leakage factor sigma = 1 - L_m^2 / (L_s L_r), below eq. (4) of [1]_."""
        return 1.0 - self.l_m_pu**2 / (self.l_s_pu * self.l_r_pu)

    @property
    def slip_frequency_hz(self) -> float:
        """f_sl = f_1 - f_r [Hz] (omega_sl below eq. (2) of [1]_)."""
        return self.f1_hz - self.rotor_frequency_hz


@dataclass(frozen=True)
class ConverterParams:
    """Rotor-side converter sampling and delay. The delay model is ``G_d = exp(-delay_samples *
    T_s * s)``: one sample of computation plus half a sample of PWM hold, default 1.5 (docs/conventions.md).

    ``hold_model`` (analytical model only; the simulator is always sampled): ``"delay"``
    (default, the paper's continuous model) uses G_d as above; ``"sampled"`` multiplies it by
    ``(s T_s/2) / sinh(s T_s/2)``, the images at ``f + k/T_s`` of the held voltage folded back
    by the synchronous samplers through an inductive machine (exact for a pure inductance:
    sum_k ZOH/(s + j k w_s) = T_s/(e^{s T_s} - 1)). It closes the 0.15 dB / 1 deg residual of
    the frequency scan at 1 kHz to 0.01 dB / 0.1 deg (docs/scan.md)."""

    sample_time_s: float = 1e-4
    delay_samples: float = 1.5
    hold_model: str = "delay"
    delay_model: str = "exact"
    pade_order: int = 3

    def validate(self, p: str = "converter") -> None:
        _validate_fields(self, p)

    @property
    def delay_s(self) -> float:
        return self.delay_samples * self.sample_time_s


@dataclass(frozen=True)
class CurrentControlParams:
    """Rotor-current PI (Table I: K_pI = 15.75 p.u., K_iI = 1575.3 p.u.).

    ``gain_basis`` says how the printed numbers are read:
    ``"rotor_actual"`` (default): they act on actual rotor quantities normalised by the
    stator bases, so the stator-referred gains are ``turns_ratio**2`` times them;
    ``"referred"``: they are taken literally as stator-referred p.u. gains.
    """

    kp_printed: float = 15.75
    ki_printed: float = 1575.3
    gain_basis: str = "rotor_actual"

    def validate(self, p: str = "current_control") -> None:
        _validate_fields(self, p)


@dataclass(frozen=True)
class PllParams:
    """SRF-PLL PI gains. ``kp_pu``/``ki_pu`` are the multipliers the paper calls
    "K_pPLL = m p.u." in Figs. 6-9 (1.0 = the Table I setting: 0.48 and 20.85).

    ``gain_basis`` ``"per_volt"`` (default) reads the Table I values as rad/s per volt
    (and rad/s^2 per volt) with V_sd0 in volts in eq. (7); ``"per_unit"`` reads them as
    rad/s per p.u. voltage.

    ``discretization`` is the PLL type (:mod:`dfiglab.pll`), the same in the analytical
    model, the simulator, the scan and the sweeps: ``"continuous"`` (default) is the analog
    PLL of eq. (7); ``"sampled"`` is the digital SRF-PLL at ``converter.sample_time_s``
    (forward Euler, fed with v_s(t_k^-)): H_pll(z) with ``z = e^{s T_s}`` plus the
    left-limit sampling of the PCC voltage (docs/conventions.md, "PLL discretisation").
    Types registered with :func:`dfiglab.pll.register_pll` are allowed too.
    """

    kp_pu: float = 1.0
    ki_pu: float = 1.0
    kp_table: float = 0.48
    ki_table: float = 20.85
    gain_basis: str = "per_volt"
    discretization: str = "continuous"

    def validate(self, p: str = "pll") -> None:
        _validate_fields(self, p)


@dataclass(frozen=True)
class ReshapingParams:
    """Reshaping branch of Figs. 4-5: mode and the HPF of eq. (13)
    (omega_HPF = 2 pi 1 rad/s, Q = 1, A(inf) = 1 in [1]_)."""

    mode: str = "none"
    hpf_cutoff_hz: float = 1.0
    hpf_q: float = 1.0
    hpf_gain: float = 1.0

    def validate(self, p: str = "reshaping") -> None:
        _validate_fields(self, p)


@dataclass(frozen=True)
class GridParams:
    """Thevenin grid R_g + L_g (|R_g + j X_L| = 1/SCR p.u.); capacitor, tables: docs/grids.md."""

    scr: float = 2.0
    x_over_r: float = math.inf
    voltage_pu: float = 1.0
    series_compensation: float = 0.0     # k = X_C / X_L of the line at f_1
    impedance_file: str = ""             # a Z_g(f) table for the analytical model

    def validate(self, p: str = "grid") -> None:
        _validate_fields(self, p)

    @property
    def impedance_pu(self) -> complex:
        """Z_g at f_1 [p.u.]: R_g + j X_L (1 - k), |R_g + j X_L| = 1/SCR, angle atan(X/R)."""
        z = 1.0 / self.scr
        if math.isinf(self.x_over_r):
            return complex(0.0, z * (1.0 - self.series_compensation))
        r = z / math.sqrt(1.0 + self.x_over_r**2)
        return complex(r, r * self.x_over_r * (1.0 - self.series_compensation))


@dataclass(frozen=True)
class OperatingParams:
    """Power references at the stator, motor sign convention: P_ref = -1 p.u. generates."""

    p_ref_pu: float = -1.0
    q_ref_pu: float = 0.0

    def validate(self, p: str = "operating") -> None:
        _validate_fields(self, p)


@dataclass(frozen=True)
class ModelOptions:
    """Analytical-model options. The paper's model neglects R_s (below eq. (2) of [1]_)."""

    include_stator_resistance: bool = False

    def validate(self, p: str = "model") -> None:
        _validate_fields(self, p)


@dataclass(frozen=True)
class Bases:
    """Per-unit bases, amplitude-invariant dq (peak phase quantities)."""

    voltage_v: float
    current_a: float
    impedance_ohm: float
    omega_rad_s: float
    power_w: float

    @property
    def inductance_h(self) -> float:
        return self.impedance_ohm / self.omega_rad_s


@dataclass(frozen=True)
class Case:
    """A complete study case: all sections, validated on construction."""

    name: str = "paper"
    machine: MachineParams = field(default_factory=MachineParams)
    converter: ConverterParams = field(default_factory=ConverterParams)
    current_control: CurrentControlParams = field(default_factory=CurrentControlParams)
    pll: PllParams = field(default_factory=PllParams)
    reshaping: ReshapingParams = field(default_factory=ReshapingParams)
    grid: GridParams = field(default_factory=GridParams)
    operating: OperatingParams = field(default_factory=OperatingParams)
    model: ModelOptions = field(default_factory=ModelOptions)
    gsc: GscParams = field(default_factory=GscParams)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ParameterError(f"name: expected a string, got {self.name!r}")
        for section in _SECTIONS:
            getattr(self, section).validate(section)
        if self.pll.discretization in PLL_TYPES_WITHOUT_RESHAPING and self.reshaping.mode != "none":
            raise ParameterError(
                f"reshaping.mode: {self.reshaping.mode!r} cannot be combined with "
                f"pll.discretization = {self.pll.discretization!r} (the branches G_z are "
                "designed for the SRF-PLL's q column); allowed: reshaping.mode = none")
        if self.model.include_stator_resistance and self.machine.r_s_pu == 0.0:
            # R_s kept but zero is the lossless stator: the R_s-free model of eq. (3) (the
            # 4x4 inversion of eqs. (1)-(2) would be singular at dq +-f_1, LinAlgError)
            object.__setattr__(self, "model", replace(self.model, include_stator_resistance=False))

    # --- derived quantities (computed once per immutable case, never given) ---
    @functools.cached_property
    def bases(self) -> Bases:
        m = self.machine
        v_b = m.rated_voltage_v * math.sqrt(2.0 / 3.0)
        i_b = 2.0 * m.rated_power_w / (3.0 * v_b)
        return Bases(v_b, i_b, v_b / i_b, 2.0 * math.pi * m.f1_hz, m.rated_power_w)

    @property
    def omega1(self) -> float:
        """omega_1 [rad/s]."""
        return 2.0 * math.pi * self.machine.f1_hz

    @functools.cached_property
    def current_pi_gains(self) -> tuple[float, float]:
        """(K_p [p.u./p.u.], K_i [p.u./p.u./s]) of G_i, stator-referred."""
        cc = self.current_control
        scale = self.machine.turns_ratio**2 if cc.gain_basis == "rotor_actual" else 1.0
        return cc.kp_printed * scale, cc.ki_printed * scale

    @functools.cached_property
    def pll_gains(self) -> tuple[float, float]:
        """(K_pPLL [rad/s per p.u. V], K_iPLL [rad/s^2 per p.u. V]) of eq. (7)."""
        p = self.pll
        scale = self.bases.voltage_v if p.gain_basis == "per_volt" else 1.0
        return p.kp_pu * p.kp_table * scale, p.ki_pu * p.ki_table * scale

    @functools.cached_property
    def gsc_dc_time_constant_s(self) -> float:
        """H_c = C V_dc^2 / (2 S_b) [s] of the DC link (``gsc.dc_time_constant_s`` if > 0)."""
        g = self.gsc
        if g.dc_time_constant_s > 0:
            return g.dc_time_constant_s
        return g.dc_capacitance_f * self.machine.dc_voltage_v**2 / (2 * self.machine.rated_power_w)

    def with_updates(self, updates: Mapping[str, Any]) -> Case:
        return with_overrides(self, updates)


_SECTIONS = ("machine", "converter", "current_control", "pll", "reshaping", "grid",
             "operating", "model", "gsc")
_SECTION_TYPES = {f.name: f.type for f in fields(Case) if f.name in _SECTIONS}

PAPER_CASE = Case()
"""The built-in case of Table I in [1]_ at rated power, SCR 2, K_pPLL = 1 p.u."""

# A generic 2 MW, 690 V, 50 Hz DFIG: the machine of Abad et al. [2]_ (2 MW example machine:
# R_s = 2.6 mOhm, L_ss = L_sr = 87 uH, L_m = 2.5 mH, R_r' = 2.9 mOhm, n_p = 2, u = 0.34,
# V_dc = 1150 V), in this module's p.u. system (S_b = 2 MW, Z_b = 0.2381 Ohm,
# L_b = 0.7578 mH). Current PI by internal-model tuning, K_p = alpha sigma L_r / omega_b
# with alpha = 2000 rad/s, zero at 100 rad/s as in Table I of [1]_; the PLL of Table I.
# Every value and its derivation: docs/cases.md.
_GENERIC_2MW_ZB = (690.0**2 / 2e6)                 # Z_b = V_ll^2 / S_b = 0.23805 Ohm
_GENERIC_2MW_LB = _GENERIC_2MW_ZB / (2 * math.pi * 50.0)
_G_L_LEAK = round(87e-6 / _GENERIC_2MW_LB, 4)      # 0.1148
_G_L_M = round(2.5e-3 / _GENERIC_2MW_LB, 4)        # 3.2991
_G_SIGMA_LR = (_G_L_LEAK + _G_L_M) - _G_L_M**2 / (_G_L_LEAK + _G_L_M)
_G_KP = round(2000.0 * _G_SIGMA_LR / (2 * math.pi * 50.0), 3)
GENERIC_2MW_CASE = Case(
    name="generic_2mw",
    machine=MachineParams(rated_voltage_v=690.0, rated_power_w=2e6, f1_hz=50.0,
                          rotor_frequency_hz=55.0, pole_pairs=2, dc_voltage_v=1150.0,
                          l_ls_pu=_G_L_LEAK, l_lr_pu=_G_L_LEAK, l_m_pu=_G_L_M,
                          r_s_pu=round(2.6e-3 / _GENERIC_2MW_ZB, 5),
                          r_r_pu=round(2.9e-3 / _GENERIC_2MW_ZB, 5), turns_ratio=0.34),
    current_control=CurrentControlParams(kp_printed=_G_KP, ki_printed=round(100.0 * _G_KP, 1),
                                         gain_basis="referred"),
    grid=GridParams(scr=2.5, x_over_r=10.0),
    model=ModelOptions(include_stator_resistance=True),
)
"""A generic 2 MW, 690 V, 50 Hz DFIG (Abad et al. [2]_), at rated power on an SCR 2.5,
X/R 10 grid, R_s kept in the model (docs/cases.md)."""

BUILTIN_CASES: dict[str, Case] = {"paper": PAPER_CASE, "generic_2mw": GENERIC_2MW_CASE}
"""Cases selectable by name (``--case NAME``, ``load_case(NAME)``, a file's ``base = NAME``)."""


# --- construction from data -----------------------------------------------------------------
def _section_fields(section: str) -> dict[str, dataclasses.Field]:
    obj = getattr(PAPER_CASE, section)
    return {f.name: f for f in fields(obj)}


def _coerce(key: str, template: Any, value: Any) -> Any:
    """Convert a TOML/CLI value to the field's type, or raise naming the key and range."""
    spec = PARAMETERS.get(key)
    rng = f" in {spec.range_text}" if spec is not None else ""
    if isinstance(template, bool):
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.strip().lower() in ("true", "false"):
            return value.strip().lower() == "true"
        raise ParameterError(f"{key}: expected true or false, got {_short(value)}")
    if isinstance(template, int):
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, str) and _INTEGER.fullmatch(value.strip()) and len(value) < 20:
            return int(value.strip())
        raise ParameterError(f"{key}: expected an integer{rng}, got {_short(value)}")
    if isinstance(template, float):
        if isinstance(value, int) and not isinstance(value, bool):
            if abs(value) > 2**1023:
                raise ParameterError(f"{key}: integer beyond the float range, allowed{rng or ' finite'}")
            return float(value)
        if isinstance(value, float):
            return value
        if isinstance(value, str):
            x = parse_number(value)
            if x is not None:
                return x
        raise ParameterError(f"{key}: expected a number{rng} (plain decimal), got {_short(value)}")
    if isinstance(template, str):
        if isinstance(value, str) and len(value) <= MAX_VALUE_CHARS:
            return value
        raise ParameterError(f"{key}: expected a string{rng}, got {_short(value)}")
    raise ParameterError(f"{key}: unsupported value {_short(value)}")  # pragma: no cover


def with_overrides(case: Case, updates: Mapping[str, Any]) -> Case:
    """Return a new case with dotted-key updates applied, e.g. ``{"pll.kp_pu": 2.57}``.

    Values may be typed (TOML) or text (``"2.57"``, ``"true"``). Unknown keys and values of
    the wrong type or out of range raise :class:`ParameterError` naming the key.
    """
    per_section: dict[str, dict[str, Any]] = {}
    name = case.name
    for key, value in updates.items():
        if not isinstance(key, str):
            raise ParameterError(f"{_short(key)}: a key must be text")
        if key == "name":
            if not isinstance(value, str) or not value.strip() or len(value) > MAX_VALUE_CHARS:
                raise ParameterError(f"name: expected a non-empty string of at most "
                                     f"{MAX_VALUE_CHARS} characters, got {_short(value)}")
            name = value
            continue
        section, _, fname = key.partition(".")
        if section not in _SECTIONS or not fname:
            raise ParameterError(f"{_cut(key)}: unknown key (sections: {', '.join(_SECTIONS)})")
        known = _section_fields(section)
        if fname not in known:
            raise ParameterError(f"{_cut(key)}: unknown key (known in {section}: {', '.join(known)})")
        template = getattr(getattr(case, section), fname)
        per_section.setdefault(section, {})[fname] = _coerce(key, template, value)
    kwargs = {s: replace(getattr(case, s), **v) for s, v in per_section.items()}
    return replace(case, name=name, **kwargs)


def case_from_dict(data: Mapping[str, Any], base: Case = PAPER_CASE) -> Case:
    """Build a case from nested mappings (as read from TOML) on top of ``base``.

    Every table must be a known section, even an empty one (a misspelt ``[gird]`` is an
    error, not a silent no-op); sub-tables inside a section are refused by key.
    """
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if key == "name":
            flat["name"] = value
        elif isinstance(value, Mapping):
            if key not in _SECTIONS:
                raise ParameterError(f"[{_cut(key)}]: unknown section "
                                     f"(sections: {', '.join(_SECTIONS)})")
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        else:
            raise ParameterError(f"{_cut(key)}: unknown key or not a section "
                                 f"(sections: {', '.join(_SECTIONS)})")
    return with_overrides(base, flat)


def load_case(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Case:
    """Load a case from a TOML file (or a built-in case: ``None`` or ``"paper"`` for the
    paper's, ``"generic_2mw"`` ...) and apply dotted-key ``overrides``.

    A file may start from a built-in case with ``base = "generic_2mw"`` (default ``paper``).
    ``x_over_r = inf`` (or ``"inf"``) is accepted.
    """
    if path is None or str(path) in BUILTIN_CASES:
        case = BUILTIN_CASES["paper" if path is None else str(path)]
    else:
        if not str(path).strip():
            raise ParameterError("case file: empty path")
        data = read_toml(path, hint=f" (built-in cases: {', '.join(BUILTIN_CASES)}; "
                                    f"`dfiglab case init FILE` writes one)")
        base = data.pop("base", "paper")
        if not isinstance(base, str) or base not in BUILTIN_CASES:
            raise ParameterError(f"base: {_short(base)} is not one of {', '.join(BUILTIN_CASES)}")
        case = case_from_dict(data, BUILTIN_CASES[base])
    return with_overrides(case, overrides or {})


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``key=value`` (value read by :func:`parse_value`)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ParameterError(f"{_short(text)}: expected key=value, e.g. pll.kp_pu=2.57")
    return key.strip(), parse_value(raw)


def case_to_dict(case: Case) -> dict[str, Any]:
    """Nested plain-data view of a case (for JSON/TOML metadata); +inf becomes ``"inf"``."""
    out: dict[str, Any] = {"name": case.name}
    for s in _SECTIONS:
        out[s] = {k: (str(v) if isinstance(v, float) and math.isinf(v) else v)
                  for k, v in dataclasses.asdict(getattr(case, s)).items()}
    return out
