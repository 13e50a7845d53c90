"""String options shared across dfiglab, kept in one place (each a ``Literal`` alias and the
tuple of its allowed values)."""

from typing import Literal

ReshapingMode = Literal["none", "gz1", "gz2", "ideal"]
RESHAPING_MODES: tuple[str, ...] = ("none", "gz1", "gz2", "ideal")

Frame = Literal["dq", "alphabeta"]
FRAMES: tuple[str, ...] = ("dq", "alphabeta")

Quantity = Literal["admittance", "impedance", "loop_gain"]
QUANTITIES: tuple[str, ...] = ("admittance", "impedance", "loop_gain")

CurrentGainBasis = Literal["rotor_actual", "referred"]
CURRENT_GAIN_BASES: tuple[str, ...] = ("rotor_actual", "referred")

PllGainBasis = Literal["per_volt", "per_unit"]
PLL_GAIN_BASES: tuple[str, ...] = ("per_volt", "per_unit")

AdmittancePart = Literal["full", "siso_i", "siso_m", "siso"]
ADMITTANCE_PARTS: tuple[str, ...] = ("full", "siso_i", "siso_m", "siso")

ELEMENTS: tuple[str, ...] = ("11", "12", "21", "22")

PllDiscretization = Literal["continuous", "sampled", "symmetrical"]
PLL_DISCRETIZATIONS: tuple[str, ...] = ("continuous", "sampled", "symmetrical")

_EXTRA_PLL_TYPES: list[str] = []
"""Names added by :func:`dfiglab.pll.register_pll` beyond the built-ins (kept here, at the
base, so that ``params`` validates ``pll.discretization`` against every registered type
without importing the models)."""


PLL_TYPES_WITHOUT_RESHAPING: set[str] = {"symmetrical"}
"""PLL types whose ``supports_reshaping`` is False (:mod:`dfiglab.pll` keeps it in step):
``params`` refuses them with a reshaping branch when the case is built."""


def pll_type_names() -> tuple[str, ...]:
    """Allowed values of ``pll.discretization``: the built-ins, then registered types."""
    return PLL_DISCRETIZATIONS + tuple(n for n in _EXTRA_PLL_TYPES
                                       if n not in PLL_DISCRETIZATIONS)
