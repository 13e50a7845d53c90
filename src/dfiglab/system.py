"""A case as a system at the PCC: operating point, device and grid, built in one place.

``build_system(case)`` is the only place where a case becomes a device and a grid; the
stability functions then work on the pair (:mod:`dfiglab.stability`, :mod:`dfiglab.poles`).
The reshaping mode is part of the case (``case.reshaping.mode``), so it is part of what
builds the device and is not threaded through call sites.

The grid is the case's Thevenin grid (:func:`dfiglab.grid.thevenin_grid`, with the series
capacitor of ``grid.series_compensation``) or, when ``grid.impedance_file`` names a table,
a :class:`dfiglab.grid_table.TabulatedGrid`, whose Z_g(f_1) then sets the operating point.
With ``gsc.enabled`` the device is the whole turbine: the stator path and the grid-side
converter (:class:`dfiglab.gsc.GscDevice`, coupled through the DC link) in a
:class:`dfiglab.device.ParallelDevice` (docs/gsc.md).

Series capacitor and R_s: with R_s neglected the stator flux has an undamped mode at
alpha-beta 0 Hz that an inductive grid cancels in Y Z_g; a series capacitor (a pole of Z_g
at 0 Hz) no longer cancels it, so the result would hinge on a marginal mode that the
simulator (which always keeps R_s) does not have. A tabulated grid need not cancel it either
(and cannot be indented around it: no model off the axis). With
``grid.series_compensation > 0`` or a ``grid.impedance_file`` the device is therefore built
with ``model.include_stator_resistance = true``; ``System.case`` carries that and
``describe()`` says so (docs/grids.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from dfiglab.device import DFIGDevice, ParallelDevice
from dfiglab.grid import impedance_at_f1, thevenin_grid
from dfiglab.operating import OperatingPoint, operating_point
from dfiglab.params import Case, ParameterError, with_overrides

__all__ = ["System", "build_system", "grid_of"]


@dataclass(frozen=True, eq=False)
class System:
    """One case at its operating point: the device and the grid that meet at the PCC."""

    case: Case
    operating_point: OperatingPoint
    device: object
    grid: object

    def describe(self) -> dict:
        """Model options used, for summaries (device and grid)."""
        d = {**self.device.describe(), **self.grid.describe()}
        if _forces_stator_resistance(self.case):
            d["stator_resistance_forced_by_grid"] = True
        return d


def _forces_stator_resistance(case: Case) -> bool:
    return case.grid.series_compensation > 0 or bool(case.grid.impedance_file)


def grid_of(case: Case):
    """The grid of ``case``: a tabulated grid when ``grid.impedance_file`` is set, else the
    Thevenin R-L(-C) grid. Raises ParameterError naming the file for a bad table."""
    if case.grid.impedance_file:
        if case.grid.series_compensation > 0:
            raise ParameterError(f"grid.series_compensation: {case.grid.series_compensation!r} "
                                 "cannot be combined with grid.impedance_file (the table holds "
                                 "the whole grid); allowed 0 with a table")
        from dfiglab.grid_table import tabulated_grid
        return tabulated_grid(case)
    return thevenin_grid(case)


def build_system(case: Case, reshaping: str | None = None, device=None) -> System:
    """Operating point, DFIG device and grid of ``case``.

    Parameters
    ----------
    case : the case; ``case.reshaping.mode`` selects the reshaping branch.
    reshaping : optional mode that replaces ``case.reshaping.mode`` (none|gz1|gz2|ideal);
        the returned ``System.case`` carries it.
    device : optional device that replaces the case's DFIG model (a measured admittance,
        :class:`dfiglab.device.ResponseDevice`, or a fitted one) against the case's grid.

    Raises
    ------
    NoOperatingPointError : when the case has no steady state.
    ParameterError : when ``grid.impedance_file`` cannot be read.
    """
    updates = {}
    if reshaping is not None and reshaping != case.reshaping.mode:
        updates["reshaping.mode"] = reshaping
    if _forces_stator_resistance(case) and not case.model.include_stator_resistance:
        updates["model.include_stator_resistance"] = True
    if updates:
        case = with_overrides(case, updates)
    grid = grid_of(case)
    op = operating_point(case, None if not case.grid.impedance_file else impedance_at_f1(grid))
    if device is None:
        device = DFIGDevice(case, op)
        if case.gsc.enabled:
            from dfiglab.gsc import GscDevice
            device = ParallelDevice((device, GscDevice(case, op)))
    return System(case, op, device, grid)
