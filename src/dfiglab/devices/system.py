"""A case as a system at the PCC: operating point, device and grid, built in one place.

``build_system(case)`` is the only place where a case becomes a device and a grid element;
every method then reads the :class:`System`: the stability functions work on the pair
(:mod:`dfiglab.stability`, :mod:`dfiglab.stability.poles`), the operating point comes from the grid's
:meth:`~dfiglab.grids.grid.Grid.equivalent_at_f1`, the state-space and discrete models and the
simulator integrate the grid's :meth:`~dfiglab.grids.grid.Grid.series_branch`, and the devices get
the grid's series inductance (the PCC voltage jump a sampled measurement sees) from the
same element, never from ``case.grid``. A method that cannot handle an element refuses it by
name (:class:`dfiglab.grids.elements.UnsupportedElementError`). The reshaping mode is part of the
case (``case.reshaping.mode``), so it is part of what builds the device and is not threaded
through call sites.

The grid is the case's Thevenin grid (:func:`dfiglab.grids.grid.thevenin_grid`, with the series
capacitor of ``grid.series_compensation``), or, when ``grid.impedance_file`` names a table,
a :class:`dfiglab.grids.grid_table.TabulatedGrid`, or any element given as ``grid=`` (the
:class:`dfiglab.grids.grid.Grid` protocol; docs/architecture.md, "A new grid element").
With ``gsc.enabled`` the device is the whole turbine: the stator path and the grid-side
converter (:class:`dfiglab.devices.gsc.GscDevice`, coupled through the DC link) in a
:class:`dfiglab.devices.device.ParallelDevice` (docs/gsc.md).

Series capacitor and R_s: with R_s neglected the stator flux has an undamped mode at
alpha-beta 0 Hz that an inductive grid cancels in Y Z_g; a series capacitor (a pole of Z_g
at 0 Hz) no longer cancels it, so the result would hinge on a marginal mode that the
simulator (which always keeps R_s) does not have. A tabulated grid need not cancel it either
(and cannot be indented around it: no model off the axis). With a grid element that has
poles on the axis or is not analytic (``grid.series_compensation > 0``, a
``grid.impedance_file``) the device is therefore built with
``model.include_stator_resistance = true``; ``System.case`` carries that and ``describe()``
says so (docs/grids.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from dfiglab.devices.device import (
    FREQUENCY_DOMAIN,
    Device,
    DFIGDevice,
    ParallelDevice,
    device_methods,
    device_name,
    device_parts,
)
from dfiglab.devices.operating import (
    GscSteadyState,
    OperatingPoint,
    operating_point,
    steady_state_branches,
)
from dfiglab.grids.elements import UnsupportedElementError
from dfiglab.grids.grid import Grid, check_grid, thevenin_grid
from dfiglab.params import Case, ParameterError, with_overrides

__all__ = ["System", "build_system", "system_case", "grid_of", "require", "turbine_device"]


@dataclass(frozen=True, eq=False)
class System:
    """One case at its operating point: the device and the grid element that meet at the
    PCC (the device built with the grid's series inductance, from
    :meth:`~dfiglab.grids.grid.Grid.equivalent_at_f1`)."""

    case: Case
    operating_point: OperatingPoint
    device: Device
    grid: Grid

    def describe(self) -> dict:
        """Model options used, for summaries (device and grid)."""
        d = {**self.device.describe(), **self.grid.describe()}
        if _forces_stator_resistance(self.grid):
            d["stator_resistance_forced_by_grid"] = True
        return d


def require(system: System, method: str) -> None:
    """Refuse, by name, every element of ``system`` that ``method`` has no model of: each
    device's ``methods`` (:func:`dfiglab.devices.device.device_methods`), the grid's
    :meth:`~dfiglab.grids.grid.Grid.series_branch` for the time-domain methods.

    Raises
    ------
    UnsupportedElementError
        ``"{method}: device 'grid-side converter' is not modelled there (its models: ...)"``.
    """
    for d in device_parts(system.device):
        if method not in device_methods(d):
            raise UnsupportedElementError(
                f"{method}: device {device_name(d)!r} is not modelled there (its models: "
                f"{', '.join(sorted(device_methods(d)))})")
    if method != FREQUENCY_DOMAIN:
        system.grid.series_branch(method)


def _forces_stator_resistance(grid: Grid) -> bool:
    """A grid with poles on the axis (a series capacitor) or known on the axis only (a
    table) does not cancel the undamped stator-flux mode of R_s = 0: R_s is kept."""
    return bool(grid.axis_poles_ab_hz()) or not grid.analytic


def grid_of(case: Case):
    """The grid of ``case``: a tabulated grid when ``grid.impedance_file`` is set, else the
    Thevenin R-L(-C) grid. Raises ParameterError naming the file for a bad table."""
    if case.grid.impedance_file:   # with grid.series_compensation: table + capacitor
        from dfiglab.grids.grid_table import tabulated_grid
        return tabulated_grid(case)
    return thevenin_grid(case)


def system_case(case: Case, grid: Grid, reshaping: str | None = None) -> Case:
    """``case`` as the system models it against ``grid``: with ``reshaping`` (when given)
    and with R_s kept where the grid forces it (:func:`_forces_stator_resistance`). Every
    method that builds its own model of a case (the state space, the discrete model, the
    batched sweeps) goes through this, so that it models the system ``analyze`` assesses."""
    updates = {}
    if reshaping is not None and reshaping != case.reshaping.mode:
        updates["reshaping.mode"] = reshaping
    if _forces_stator_resistance(grid) and not case.model.include_stator_resistance:
        updates["model.include_stator_resistance"] = True
    return with_overrides(case, updates) if updates else case


def build_system(case: Case, reshaping: str | None = None, device: Device | None = None,
                 grid: Grid | None = None) -> System:
    """Operating point, DFIG device and grid element of ``case``.

    Parameters
    ----------
    case : Case
        The case; ``case.reshaping.mode`` selects the reshaping branch.
    reshaping : str, optional
        A mode that replaces ``case.reshaping.mode`` (none|gz1|gz2|ideal); the returned
        ``System.case`` carries it.
    device : Device, optional
        A device that replaces the case's DFIG model (a measured admittance,
        :class:`dfiglab.devices.device.ResponseDevice`, or a fitted one) against the case's grid.
    grid : Grid, optional
        A grid element that replaces the case's (``[grid]``); it must give every
        capability of :class:`dfiglab.grids.grid.Grid` (or refuse one by name). The operating
        point is solved behind its :meth:`~dfiglab.grids.grid.Grid.equivalent_at_f1`; R_s is
        kept for a grid that is not analytic (a measured grid), as with a table.

    Raises
    ------
    NoOperatingPointError : when the case has no steady state.
    ParameterError : when ``grid.impedance_file`` cannot be read.
    TypeError : when ``grid`` lacks a capability of the protocol (named).
    """
    if grid is None:
        grid = grid_of(case)
    else:
        check_grid(grid)
    case = system_case(case, grid, reshaping)
    equivalent = grid.equivalent_at_f1()
    branches = steady_state_branches(case)     # the case's converters, as elements
    op = operating_point(case, equivalent, branches)
    if device is None:
        device = turbine_device(case, op, equivalent.inductance_pu_s, branches)
    return System(case, op, device, grid)


def turbine_device(case: Case, op: OperatingPoint, l_g: float | None = None,
                   branches: tuple | None = None) -> Device:
    """The device of the case's turbine at its terminal, the same for a single turbine and a
    network's: the DFIG with what the case adds to it (the drive train or the RSC decoupling:
    :class:`~dfiglab.devices.drive_train.DriveTrainDFIGDevice`; the outer loops:
    :class:`~dfiglab.devices.outer_loops.OuterLoopDFIGDevice`; else eq. (8)) and its converters in
    parallel (:func:`dfiglab.devices.operating.steady_state_branches`, default: the case's).

    ``l_g``: the grid element's series inductance [p.u. s] the sampled PLL sees (None: the
    case's Thevenin line). Raises ParameterError (naming the key) for a combination the
    models do not have."""
    if branches is None:
        branches = steady_state_branches(case)
    if case.drive_train.enabled or case.current_control.decoupling != "none":
        if branches:     # the converters' DC-link coupling reads the paper's rotor
            key = ("drive_train.enabled: true" if case.drive_train.enabled else
                   f"current_control.decoupling: {case.current_control.decoupling!r}")
            raise ParameterError(f"{key} cannot be combined with a converter in parallel "
                                 "(gsc.enabled = true); allowed: gsc.enabled = false")
        from dfiglab.devices.drive_train import DriveTrainDFIGDevice
        stator = DriveTrainDFIGDevice(case, op, l_g)
    elif case.outer.enabled:
        if branches:     # the converters' DC-link coupling reads the fixed-reference rotor
            raise ParameterError("outer.enabled: true cannot be combined with a converter "
                                 "in parallel (gsc.enabled = true: its DC-link coupling "
                                 "reads the rotor response without the outer loops); "
                                 "allowed: gsc.enabled = false")
        from dfiglab.devices.outer_loops import OuterLoopDFIGDevice
        stator = OuterLoopDFIGDevice(case, op)
    else:
        stator = DFIGDevice(case, op, l_g)
    parts = (stator, *(_BRANCH_DEVICES[type(b)](case, op, l_g) for b in branches))
    return parts[0] if len(parts) == 1 else ParallelDevice(parts)


def _gsc_device(case: Case, op: OperatingPoint, l_g: float | None) -> Device:
    from dfiglab.devices.gsc import GscDevice
    return GscDevice(case, op, grid_inductance_pu_s=l_g)


_BRANCH_DEVICES = {GscSteadyState: _gsc_device}
"""The device of each steady-state branch (:func:`dfiglab.devices.operating.steady_state_branches`)."""
