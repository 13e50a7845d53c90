"""dfiglab: impedance-based stability analysis and time-domain simulation of a DFIG with
rotor-side vector control and PLL on a weak grid, after Xiong et al., "Impedance Reshaping
Method of DFIG System Based on Compensating Rotor Current Dynamic to Eliminate PLL Influence".

The names below are imported on first use (PEP 562), so ``import dfiglab`` (and
``dfiglab --version``) does not load numpy.

Examples
--------
>>> import dfiglab
>>> dfiglab.PAPER_CASE.grid.scr
2.0
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from dfiglab.version import __version__

_EXPORTS: dict[str, str] = {
    "Case": "dfiglab.params", "PAPER_CASE": "dfiglab.params", "ParameterError": "dfiglab.params",
    "load_case": "dfiglab.params", "with_overrides": "dfiglab.params",
    "OperatingPoint": "dfiglab.operating", "NoOperatingPointError": "dfiglab.operating",
    "operating_point": "dfiglab.operating",
    "FrequencyResponse": "dfiglab.response",
    "admittance_dq": "dfiglab.admittance", "admittance_alphabeta": "dfiglab.admittance",
    "admittance_parts_alphabeta": "dfiglab.admittance",
}
"""Public name -> module that defines it."""

__all__ = [
    "Case", "PAPER_CASE", "ParameterError", "load_case", "with_overrides",
    "OperatingPoint", "NoOperatingPointError", "operating_point",
    "FrequencyResponse", "admittance_dq", "admittance_alphabeta", "admittance_parts_alphabeta",
    "__version__",
]

if TYPE_CHECKING:  # pragma: no cover
    from dfiglab.admittance import admittance_alphabeta, admittance_dq, admittance_parts_alphabeta
    from dfiglab.operating import NoOperatingPointError, OperatingPoint, operating_point
    from dfiglab.params import PAPER_CASE, Case, ParameterError, load_case, with_overrides
    from dfiglab.response import FrequencyResponse


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'dfiglab' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
