"""Case files: a commented TOML rendering of a :class:`~dfiglab.params.Case` (every key with
its unit, allowed range, what "p.u." means for it and its meaning, from
:data:`dfiglab.params.PARAMETERS`) that :func:`dfiglab.params.load_case` reads back to the
same case. Reading is :func:`dfiglab.params.load_case`."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

from dfiglab.params import PARAMETERS, Case

__all__ = ["case_toml_text", "write_case_toml", "toml_value"]

_SECTION_TITLES = {
    "machine": "machine data, stator-referred p.u. on the bases below",
    "converter": "rotor-side converter sampling and delay",
    "current_control": "rotor-current PI controller",
    "pll": "synchronous-reference-frame PLL",
    "reshaping": "impedance-reshaping branch (Figs. 4-5, eqs. 11-14)",
    "grid": "Thevenin grid: ideal source behind R_g + j X_g",
    "operating": "operating point (stator power references, motor sign)",
    "model": "analytical-model options",
    "gsc": "grid-side converter in parallel with the stator (docs/gsc.md); off by default",
    "outer": "rotor-side outer P, Q (or voltage) loops (docs/turbine.md); off by default",
    "drive_train": "two-mass drive train, rotor speed as a state (docs/turbine.md); off by default",
}


def toml_value(value: Any) -> str:
    """One TOML scalar for a case value (floats keep every digit: ``repr``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    return json.dumps(str(value))          # a TOML basic string


def case_toml_text(case: Case) -> str:
    """The commented TOML document of ``case`` (loads back to ``case`` exactly)."""
    b = case.bases
    lines = [
        "# dfiglab case file: every parameter with its unit, default, allowed range and meaning.",
        "# Load with `--case THIS_FILE`; change one value on the command line with",
        "# `--set section.key=value`. Keys, ranges and the p.u. system: docs/cases.md.",
        "#",
        f"# Per-unit bases of this case: V_b = {b.voltage_v:.4g} V (peak phase), I_b = "
        f"{b.current_a:.4g} A (peak), Z_b = {b.impedance_ohm:.4g} Ohm, S_b = {b.power_w:.4g} W,",
        f"# omega_b = 2 pi f_1 = {b.omega_rad_s:.5g} rad/s; time in seconds "
        f"(an inductance L p.u. acts as L / omega_b).",
        "",
        f"name = {toml_value(case.name)}",
    ]
    for section in _SECTION_TITLES:
        obj = getattr(case, section)
        lines += ["", f"[{section}]  # {_SECTION_TITLES[section]}"]
        for f in dataclasses.fields(obj):
            spec = PARAMETERS[f"{section}.{f.name}"]
            default = getattr(case, section).__class__.__dataclass_fields__[f.name].default
            pu = f"; p.u. of {spec.per_unit}" if spec.per_unit else ""
            lines.append(f"# {spec.meaning}")
            lines.append(f"#   unit {spec.unit}{pu}; allowed {spec.range_text}; "
                         f"default (paper case) {toml_value(default)}")
            lines.append(f"{f.name} = {toml_value(getattr(obj, f.name))}")
    return "\n".join(lines) + "\n"


def write_case_toml(case: Case, path: str | Path) -> Path:
    """Write :func:`case_toml_text` atomically to ``path`` (the caller checks overwriting)."""
    from dfiglab.io.manifest import atomic_write_text
    return atomic_write_text(path, case_toml_text(case))
