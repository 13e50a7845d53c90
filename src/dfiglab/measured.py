"""Stability of a measured device: a scanned admittance against a case's grid.

The device is known only on the imaginary axis (:class:`dfiglab.device.ResponseDevice`), so
the GNC (eq. (15) of [1]_) and the equivalent-SISO intersections (eq. (16)) run on the data,
and what the data cannot say is stated in :attr:`MeasuredAssessment.notes`:

* the open-loop RHP poles of the measured admittance are assumed 0 (a stable device was
  measured; the data cannot show them);
* the GNC contour runs over the band the data covers and is closed across the rest (the loop
  gain is taken as flat outside, as at infinity for a model);
* no closed-loop poles without a model: with ``fit=True`` a rational model is fitted to the
  data (:mod:`dfiglab.fitting`) and its poles are reported with the fit error.

Coverage: the data (with its mirror image Y_dq(-f) = conj(Y_dq(f))) must cover at least
alpha-beta -f_1 .. 3 f_1 (dq -+2 f_1), where the PLL and current-loop features of [1]_
live; otherwise :class:`~dfiglab.errors.CoverageError` names the missing band.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dfiglab.device import ResponseDevice
from dfiglab.errors import AnalysisError, CoverageError
from dfiglab.nyquist import F_MAX_HZ, GNCResult, generalized_nyquist
from dfiglab.params import Case
from dfiglab.response import FrequencyResponse
from dfiglab.siso import Intersection, intersections
from dfiglab.system import System, build_system

__all__ = ["MeasuredAssessment", "assess_measured", "required_band_ab_hz"]


def required_band_ab_hz(f1_hz: float) -> tuple[float, float]:
    """The alpha-beta band [Hz] a measured admittance must cover: -f_1 .. 3 f_1."""
    return -f1_hz, 3.0 * f1_hz


@dataclass(frozen=True, eq=False)
class MeasuredAssessment:
    """GNC and eq. (16) of a measured device on the case's grid, with what the data cannot
    say (``notes``) and, when fitted, the fitted model's poles (``fit``)."""

    system: System
    gnc: GNCResult
    intersections: list[Intersection]
    covered_ab_hz: tuple[float, float]
    notes: tuple[str, ...]
    fit: object | None = None
    fit_poles: object | None = None

    @property
    def stable(self) -> bool:
        return self.gnc.stable

    def principal(self, sequence: str = "positive") -> Intersection | None:
        return next((it for it in self.intersections
                     if it.sequence == sequence and it.principal), None)


def assess_measured(case: Case, response: FrequencyResponse | None = None, fit: bool = False,
                    fit_poles: int = 10) -> MeasuredAssessment:
    """GNC + intersections of a measured device (``response``) and/or a tabulated grid
    (``case.grid.impedance_file``) at the PCC.

    Parameters
    ----------
    case : gives the grid (Thevenin, compensated or ``grid.impedance_file``), f_1 and, when
        ``response`` is None, the DFIG model as the device.
    response : the measured admittance (alpha-beta or dq frame) [p.u.], or None.
    fit : fit a rational model to ``response`` and search its closed-loop poles (needs an
        analytic grid).
    fit_poles : number of poles of the fit.

    Raises
    ------
    CoverageError : the data does not cover the band of :func:`required_band_ab_hz`.
    AnalysisError : the GNC cannot be trusted on this data (for example a series capacitor's
        axis poles, which need a model of the device to indent around).
    """
    f1 = case.machine.f1_hz
    notes = []
    device = None
    if response is not None:
        device = ResponseDevice(response, f1, rhp_poles=0)
        lo, hi = device.frequency_range_ab_hz
        need = required_band_ab_hz(f1)
        if lo > need[0] or hi < need[1]:
            raise CoverageError(f"admittance data covers alpha-beta {lo:g}..{hi:g} Hz (with "
                                f"its mirror about f_1); the analysis needs at least "
                                f"{need[0]:g}..{need[1]:g} Hz")
        # no gap inside the band either (a table that starts above f_1 leaves one at dq 0)
        device.admittance_s(2j * np.pi * (np.linspace(need[0], need[1], 401) - f1))
        notes.append("open-loop RHP poles of the measured admittance assumed 0 (the data "
                     "cannot show them)")
    sy = build_system(case, device=device)
    if sy.grid.axis_poles_ab_hz() and not sy.device.analytic:
        # measured on a series-compensated line: the GNC must indent around the capacitor's
        # poles at alpha-beta 0 and 2 f_1, right where the device's lightly damped stator-flux
        # pole sits; a rational fit does not pin that pole down well enough (scan at K_pPLL 2,
        # k = 0.3: 8/10/12/16-pole fits give 3/3/1/1 RHP zeros, the model 2), so refuse
        raise AnalysisError("a measured admittance on a grid with poles on the imaginary axis "
                            "(a series capacitor, alpha-beta 0 and 2 f_1) is not analysed: the "
                            "verdict hinges on the device's stator-flux pole next to them, "
                            "which the data cannot pin down; use the model (docs/grids.md)")
    fitted = search = None
    if fit and response is not None:
        from dfiglab.fitting import fit_device
        from dfiglab.poles import closed_loop_poles

        fitted = fit_device(response, f1, n_poles=fit_poles, label=response.label)
        notes.append(f"rational fit of the admittance: {fitted.n_poles} poles, max relative "
                     f"fit error {fitted.max_rel_error:.2g} over dq "
                     f"{fitted.fit_band_dq_hz[0]:g}..{fitted.fit_band_dq_hz[1]:g} Hz (poles "
                     "outside the data band are not measured)")
        if sy.grid.analytic:
            search = closed_loop_poles(fitted, sy.grid)
        else:
            notes.append("no closed-loop poles: the grid is a table (the fitted device is "
                         "analytic, the grid is not)")
    gnc_device = sy.device
    ranges = [r for r in (gnc_device.frequency_range_ab_hz, sy.grid.frequency_range_ab_hz)
              if r]
    lo = max([-F_MAX_HZ] + [r[0] for r in ranges])
    hi = min([F_MAX_HZ] + [r[1] for r in ranges])
    gnc = generalized_nyquist(gnc_device, sy.grid)
    # the negative sequence is read at alpha-beta 2 f_1 + |f|: stay inside the data there too
    its = intersections(gnc_device, sy.grid, f_max_hz=min(5000.0, 0.999 * (hi - 2 * f1)))
    if ranges:
        notes.append(f"GNC contour over alpha-beta {gnc.axis_hz[0]:g}..{gnc.axis_hz[1]:g} Hz "
                     f"(the data), closed across the rest of -{F_MAX_HZ:g}..{F_MAX_HZ:g} Hz as "
                     "if the loop gain were flat there")
    if case.grid.impedance_file:
        notes.append("grid from a table: open-loop RHP poles of Z_g assumed 0 (a passive "
                     "network); the simulator cannot use a table")
    if fitted is None and ranges:
        notes.append("no closed-loop poles: tabulated data has no model off the imaginary "
                     "axis" + (" (fit a rational model to get them)" if response is not None
                               else ""))
    return MeasuredAssessment(sy, gnc, its, (lo, hi), tuple(notes), fitted, search)
