"""Case parameters, the per-unit system and the built-in paper case (Table I of [1]_).

A :class:`Case` is a frozen tree of small dataclasses, one per section of a case file:
``machine``, ``converter``, ``current_control``, ``pll``, ``reshaping``, ``grid``,
``operating`` and ``model``. Every field is addressable by a dotted key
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
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from dfiglab.constants import (
    CURRENT_GAIN_BASES,
    PLL_GAIN_BASES,
    RESHAPING_MODES,
    pll_type_names,
)

__all__ = [
    "ParameterError",
    "MachineParams",
    "ConverterParams",
    "CurrentControlParams",
    "PllParams",
    "ReshapingParams",
    "GridParams",
    "OperatingParams",
    "ModelOptions",
    "Case",
    "Bases",
    "PAPER_CASE",
    "load_case",
    "case_from_dict",
    "with_overrides",
    "parse_override",
    "case_to_dict",
]


class ParameterError(ValueError):
    """An invalid case parameter; the message names the dotted key and the allowed range."""


# --- validation helpers ------------------------------------------------------------------
def _check(key: str, value: Any, *, low: float | None = None, high: float | None = None,
           low_open: bool = True, high_open: bool = False, allow_inf: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(f"{key}: expected a number, got {type(value).__name__} {value!r}")
    if math.isnan(value):
        raise ParameterError(f"{key}: NaN is not allowed")
    if math.isinf(value) and not allow_inf:
        raise ParameterError(f"{key}: must be finite, got {value}")
    if low is not None and (value <= low if low_open else value < low):
        rng = _range_text(low, high, low_open, high_open)
        raise ParameterError(f"{key}: {value!r} is out of range, allowed {rng}")
    if high is not None and (value >= high if high_open else value > high):
        rng = _range_text(low, high, low_open, high_open)
        raise ParameterError(f"{key}: {value!r} is out of range, allowed {rng}")


def _range_text(low, high, low_open, high_open) -> str:
    lo = "(-inf" if low is None else ("(" if low_open else "[") + f"{low:g}"
    hi = "inf)" if high is None else f"{high:g}" + (")" if high_open else "]")
    return f"{lo}, {hi}"


def _check_choice(key: str, value: Any, choices: tuple[str, ...]) -> None:
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(f"{key}: {value!r} is not one of {', '.join(choices)}")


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
        _check(f"{p}.rated_voltage_v", self.rated_voltage_v, low=0)
        _check(f"{p}.rated_power_w", self.rated_power_w, low=0)
        _check(f"{p}.f1_hz", self.f1_hz, low=0)
        _check(f"{p}.rotor_frequency_hz", self.rotor_frequency_hz, low=-1000, high=1000)
        if not isinstance(self.pole_pairs, int) or isinstance(self.pole_pairs, bool) or self.pole_pairs < 1:
            raise ParameterError(f"{p}.pole_pairs: expected an integer >= 1, got {self.pole_pairs!r}")
        _check(f"{p}.dc_voltage_v", self.dc_voltage_v, low=0)
        _check(f"{p}.l_ls_pu", self.l_ls_pu, low=0)
        _check(f"{p}.l_lr_pu", self.l_lr_pu, low=0)
        _check(f"{p}.l_m_pu", self.l_m_pu, low=0)
        _check(f"{p}.r_s_pu", self.r_s_pu, low=0, low_open=False)
        _check(f"{p}.r_r_pu", self.r_r_pu, low=0, low_open=False)
        _check(f"{p}.turns_ratio", self.turns_ratio, low=0)
        if self.sigma <= 0:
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


HOLD_MODELS: tuple[str, ...] = ("delay", "sampled")
"""Values of ``converter.hold_model`` (see :class:`ConverterParams`)."""


@dataclass(frozen=True)
class ConverterParams:
    """Rotor-side converter sampling and delay. The delay model is
    ``G_d = exp(-delay_samples * T_s * s)``: one sample of computation plus half a sample
    of PWM hold gives the default 1.5 (see docs/conventions.md).

    ``hold_model`` (analytical model only; the simulator is always sampled):
    ``"delay"`` (default, the paper's continuous model) uses G_d as above;
    ``"sampled"`` multiplies it by ``(s T_s/2) / sinh(s T_s/2)``, the images at
    ``f + k/T_s`` of the held voltage folded back by the synchronous samplers through an
    inductive machine (exact for a pure inductance: sum_k ZOH/(s + j k w_s) =
    T_s/(e^{s T_s} - 1)). It closes the 0.15 dB / 1 deg residual of the frequency scan at
    1 kHz to 0.01 dB / 0.1 deg (docs/scan.md).
    """

    sample_time_s: float = 1e-4
    delay_samples: float = 1.5
    hold_model: str = "delay"

    def validate(self, p: str = "converter") -> None:
        _check(f"{p}.sample_time_s", self.sample_time_s, low=0, high=0.01)
        _check(f"{p}.delay_samples", self.delay_samples, low=0, high=10, low_open=False)
        _check_choice(f"{p}.hold_model", self.hold_model, HOLD_MODELS)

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
        _check(f"{p}.kp_printed", self.kp_printed, low=0)
        _check(f"{p}.ki_printed", self.ki_printed, low=0, low_open=False)
        _check_choice(f"{p}.gain_basis", self.gain_basis, CURRENT_GAIN_BASES)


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
        _check(f"{p}.kp_pu", self.kp_pu, low=0)
        _check(f"{p}.ki_pu", self.ki_pu, low=0, low_open=False)
        _check(f"{p}.kp_table", self.kp_table, low=0)
        _check(f"{p}.ki_table", self.ki_table, low=0, low_open=False)
        _check_choice(f"{p}.gain_basis", self.gain_basis, PLL_GAIN_BASES)
        _check_choice(f"{p}.discretization", self.discretization, pll_type_names())


@dataclass(frozen=True)
class ReshapingParams:
    """Reshaping branch of Figs. 4-5: mode and the HPF of eq. (13)
    (omega_HPF = 2 pi 1 rad/s, Q = 1, A(inf) = 1 in [1]_)."""

    mode: str = "none"
    hpf_cutoff_hz: float = 1.0
    hpf_q: float = 1.0
    hpf_gain: float = 1.0

    def validate(self, p: str = "reshaping") -> None:
        _check_choice(f"{p}.mode", self.mode, RESHAPING_MODES)
        _check(f"{p}.hpf_cutoff_hz", self.hpf_cutoff_hz, low=0, high=1000)
        _check(f"{p}.hpf_q", self.hpf_q, low=0, high=100)
        _check(f"{p}.hpf_gain", self.hpf_gain, low=0, high=100)


@dataclass(frozen=True)
class GridParams:
    """Thevenin grid: ideal source behind R_g + L_g, |Z_g| = 1/SCR p.u.,
    ``x_over_r = inf`` for a purely inductive grid."""

    scr: float = 2.0
    x_over_r: float = math.inf
    voltage_pu: float = 1.0

    def validate(self, p: str = "grid") -> None:
        _check(f"{p}.scr", self.scr, low=0, high=1e4)
        _check(f"{p}.x_over_r", self.x_over_r, low=0, allow_inf=True)
        _check(f"{p}.voltage_pu", self.voltage_pu, low=0, high=2)

    @property
    def impedance_pu(self) -> complex:
        """Z_g at f_1 [p.u.]: magnitude 1/SCR, angle atan(X/R)."""
        z = 1.0 / self.scr
        if math.isinf(self.x_over_r):
            return complex(0.0, z)
        r = z / math.sqrt(1.0 + self.x_over_r**2)
        return complex(r, r * self.x_over_r)


@dataclass(frozen=True)
class OperatingParams:
    """Power references at the stator, motor sign convention: P_ref = -1 p.u. generates."""

    p_ref_pu: float = -1.0
    q_ref_pu: float = 0.0

    def validate(self, p: str = "operating") -> None:
        _check(f"{p}.p_ref_pu", self.p_ref_pu, low=-3, high=3, low_open=False)
        _check(f"{p}.q_ref_pu", self.q_ref_pu, low=-3, high=3, low_open=False)


@dataclass(frozen=True)
class ModelOptions:
    """Analytical-model options. The paper's model neglects R_s (below eq. (2) of [1]_)."""

    include_stator_resistance: bool = False

    def validate(self, p: str = "model") -> None:
        if not isinstance(self.include_stator_resistance, bool):
            raise ParameterError(f"{p}.include_stator_resistance: expected true or false, "
                                 f"got {self.include_stator_resistance!r}")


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

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise ParameterError(f"name: expected a string, got {self.name!r}")
        for section in _SECTIONS:
            getattr(self, section).validate(section)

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

    def with_updates(self, updates: Mapping[str, Any]) -> Case:
        return with_overrides(self, updates)


_SECTIONS = ("machine", "converter", "current_control", "pll", "reshaping", "grid",
             "operating", "model")
_SECTION_TYPES = {f.name: f.type for f in fields(Case) if f.name in _SECTIONS}

PAPER_CASE = Case()
"""The built-in case of Table I in [1]_ at rated power, SCR 2, K_pPLL = 1 p.u."""

BUILTIN_CASES = {"paper": PAPER_CASE}


# --- construction from data -----------------------------------------------------------------
def _section_fields(section: str) -> dict[str, dataclasses.Field]:
    obj = getattr(PAPER_CASE, section)
    return {f.name: f for f in fields(obj)}


def _coerce(key: str, template: Any, value: Any) -> Any:
    """Convert a TOML/CLI value to the field's type, or raise naming the key."""
    if isinstance(template, bool):
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        raise ParameterError(f"{key}: expected true or false, got {value!r}")
    if isinstance(template, int):
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise ParameterError(f"{key}: expected an integer, got {value!r}")
    if isinstance(template, float):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if isinstance(value, str):
            try:
                return float(value)
            except ValueError:
                pass
        raise ParameterError(f"{key}: expected a number, got {value!r}")
    if isinstance(template, str):
        if isinstance(value, str):
            return value
        raise ParameterError(f"{key}: expected a string, got {value!r}")
    raise ParameterError(f"{key}: unsupported value {value!r}")  # pragma: no cover


def with_overrides(case: Case, updates: Mapping[str, Any]) -> Case:
    """Return a new case with dotted-key updates applied, e.g. ``{"pll.kp_pu": 2.57}``.

    Unknown keys and values of the wrong type raise :class:`ParameterError`.
    """
    per_section: dict[str, dict[str, Any]] = {}
    name = case.name
    for key, value in updates.items():
        if key == "name":
            name = str(value)
            continue
        section, _, fname = key.partition(".")
        if section not in _SECTIONS or not fname:
            raise ParameterError(f"{key}: unknown key (sections: {', '.join(_SECTIONS)})")
        known = _section_fields(section)
        if fname not in known:
            raise ParameterError(f"{key}: unknown key (known in {section}: {', '.join(known)})")
        template = getattr(getattr(case, section), fname)
        per_section.setdefault(section, {})[fname] = _coerce(key, template, value)
    kwargs = {s: replace(getattr(case, s), **v) for s, v in per_section.items()}
    return replace(case, name=name, **kwargs)


def case_from_dict(data: Mapping[str, Any], base: Case = PAPER_CASE) -> Case:
    """Build a case from nested mappings (as read from TOML) on top of ``base``."""
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if key == "name":
            flat["name"] = value
        elif isinstance(value, Mapping):
            for sub, v in value.items():
                flat[f"{key}.{sub}"] = v
        else:
            raise ParameterError(f"{key}: unknown key or not a section")
    return with_overrides(base, flat)


def load_case(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Case:
    """Load a case from a TOML file (or the built-in ``paper`` case when ``path`` is None
    or ``"paper"``) and apply dotted-key ``overrides``.

    ``x_over_r = "inf"`` is accepted in TOML (TOML also has ``inf``).
    """
    if path is None or str(path) in BUILTIN_CASES:
        case = BUILTIN_CASES["paper" if path is None else str(path)]
    else:
        p = Path(path)
        if not p.is_file():
            raise ParameterError(f"case file {str(p)!r} does not exist")
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"case file {str(p)!r} is not valid TOML: {exc}") from None
        case = case_from_dict(data)
    return with_overrides(case, overrides or {})


def parse_override(text: str) -> tuple[str, Any]:
    """Parse ``key=value`` from the command line (value as TOML scalar or bare string)."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise ParameterError(f"--set {text!r}: expected key=value")
    raw = raw.strip()
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key.strip(), value


def case_to_dict(case: Case) -> dict[str, Any]:
    """Nested plain-data view of a case (for JSON/TOML metadata)."""
    out: dict[str, Any] = {"name": case.name}
    for s in _SECTIONS:
        out[s] = {k: (str(v) if isinstance(v, float) and math.isinf(v) else v)
                  for k, v in dataclasses.asdict(getattr(case, s)).items()}
    return out
