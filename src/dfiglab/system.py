"""A case as a system at the PCC: operating point, device and grid, built in one place.

``build_system(case)`` is the only place where a case becomes a device and a grid; the
stability functions then work on the pair (:mod:`dfiglab.stability`, :mod:`dfiglab.poles`).
The reshaping mode is part of the case (``case.reshaping.mode``), so it is part of what
builds the device and is not threaded through call sites.
"""

from __future__ import annotations

from dataclasses import dataclass

from dfiglab.device import DFIGDevice
from dfiglab.grid import thevenin_grid
from dfiglab.operating import OperatingPoint, operating_point
from dfiglab.params import Case, with_overrides

__all__ = ["System", "build_system"]


@dataclass(frozen=True, eq=False)
class System:
    """One case at its operating point: the device and the grid that meet at the PCC."""

    case: Case
    operating_point: OperatingPoint
    device: object
    grid: object

    def describe(self) -> dict:
        """Model options used, for summaries (device and grid)."""
        return {**self.device.describe(), **self.grid.describe()}


def build_system(case: Case, reshaping: str | None = None) -> System:
    """Operating point, DFIG device and Thevenin grid of ``case``.

    Parameters
    ----------
    case : the case; ``case.reshaping.mode`` selects the reshaping branch.
    reshaping : optional mode that replaces ``case.reshaping.mode`` (none|gz1|gz2|ideal);
        the returned ``System.case`` carries it.

    Raises
    ------
    NoOperatingPointError : when the case has no steady state.
    """
    if reshaping is not None and reshaping != case.reshaping.mode:
        case = with_overrides(case, {"reshaping.mode": reshaping})
    op = operating_point(case)
    return System(case, op, DFIGDevice(case, op), thevenin_grid(case))
