"""Devices at the point of common coupling (PCC): anything with an admittance there.

The PCC is the seam between what is connected (devices) and what it is connected to (the
grid, :mod:`dfiglab.grids.grid`). The stability functions (:mod:`dfiglab.stability`,
:mod:`dfiglab.stability.poles`) take a device and a grid, never a case, so the DFIG stator path of
the paper, an aggregate of several turbines, a measured (scanned) admittance or, later, a
grid-side converter in parallel all go through the same code. Admittances of devices in
parallel add.

Every device gives its small-signal admittance in the real **dq** frame (stator-voltage
oriented, motor convention: current positive into the device) at complex dq frequencies
``s`` [rad/s] as an (n, 2, 2) stack; :func:`admittance` tags it with a frame (dq or the
alpha-beta modified-sequence frame of eq. (9) of [1]_) on a Hz axis.

Analytic devices (a model) can be evaluated anywhere in the s-plane, which the pole search
needs; tabulated devices only on the imaginary axis inside their frequency range.

References
----------
.. [1] X. Xiong et al., "Impedance Reshaping Method of DFIG System Based on Compensating
   Rotor Current Dynamic to Eliminate PLL Influence."
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from dfiglab.core import mat2
from dfiglab.core.frames import dq_to_sequence, sequence_to_dq
from dfiglab.core.response import FrequencyResponse
from dfiglab.core.roots import polished_zeros
from dfiglab.core.tabulated import mirrored_axis_values, mirrored_range_ab_hz
from dfiglab.devices.dfig import admittance_full_s, open_loop_rhp_poles
from dfiglab.devices.operating import OperatingPoint
from dfiglab.grids.pcc import CaseModel, PCCSide, near_axis_poles_ab
from dfiglab.params import Case

__all__ = ["Device", "device_parts", "device_methods", "device_name", "FREQUENCY_DOMAIN",
           "DFIGDevice", "ParallelDevice", "ScaledDevice", "ResponseDevice",
           "admittance"]


FREQUENCY_DOMAIN = "frequency domain"
"""The method every device supports (its admittance): GNC, eq. (16), poles."""


@runtime_checkable
class Device(PCCSide, Protocol):
    """What the stability functions need of a device at the PCC: a :class:`~dfiglab.grids.pcc.PCCSide`
    with an admittance. A device may also declare ``name`` (for messages) and ``methods``,
    the methods that have a model of it besides the admittance (``"state space"``,
    ``"discrete model"``, ``"simulate"``); one that declares none has only the frequency
    domain, and :func:`dfiglab.devices.system.require` refuses it by name elsewhere."""

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        """(n, 2, 2) dq admittance [p.u.] at complex dq frequencies ``s_dq`` (n,) [rad/s]."""


def device_parts(device) -> tuple:
    """The elementary devices of ``device`` (a :class:`ParallelDevice`'s parts, a
    :class:`ScaledDevice`'s device, recursively)."""
    if isinstance(device, ParallelDevice):
        return tuple(d for p in device.parts for d in device_parts(p))
    if isinstance(device, ScaledDevice):
        return device_parts(device.device)
    return (device,)


def device_methods(device) -> frozenset[str]:
    """The methods with a model of ``device`` (:data:`FREQUENCY_DOMAIN` always)."""
    return frozenset(getattr(device, "methods", ())) | {FREQUENCY_DOMAIN}


def device_name(device) -> str:
    """``device.name``, else its class name (messages)."""
    return str(getattr(device, "name", type(device).__name__))


STATOR_FLUX_SEEDS = np.array([-3.0, -1.7, -0.5, 1.0])
"""Newton starts for the stator-flux pole: Im s = w_1 + k r, Re s = -r / 2, with r =
R_s w_b / l_s [1/s] the stator's rate (the mode sits near -0.5 r + j (w_1 - 1.7 r) for the
paper's controls, tests/devices/test_device_near_axis.py)."""


@functools.lru_cache(maxsize=256)
def _stator_flux_poles_dq(case: Case, op: OperatingPoint, l_g: float | None
                          ) -> tuple[complex, ...]:
    """Poles of Y near dq +-j w_1 within 10 1/s of the axis [1/s] (both of the conjugate
    pair): zeros of 1 / det Y_dq by :func:`dfiglab.core.roots.polished_zeros` from
    :data:`STATOR_FLUX_SEEDS` (one mode: the first to converge), steps clipped to r.
    Cached per case."""
    m = case.machine
    rate = m.r_s_pu * case.bases.omega_rad_s / (m.l_ls_pu + m.l_m_pu)
    w1 = 2 * np.pi * m.f1_hz

    def fun(s):
        with np.errstate(all="ignore"):
            return 1.0 / mat2.det(admittance_full_s(case, s, op, l_g))

    scale = float(np.median(np.abs(fun(1j * (w1 + 2 * np.pi * np.array([-5.0, 5.0]))))))
    seeds = -0.5 * rate + 1j * (w1 + STATOR_FLUX_SEEDS * rate)
    upper = polished_zeros(fun, seeds, rate, 10.0, 1e-8 * scale, max_iter=25, first_only=True)
    return tuple(sorted({q for p in upper for q in (p, p.conjugate())}, key=lambda q: q.imag))


@dataclass(frozen=True, eq=False)
class DFIGDevice(CaseModel):
    """The paper's device: DFIG stator path with RSC current control, PLL, delay and the
    optional reshaping branch (eq. (8); the mode is ``case.reshaping.mode``).

    Parameters
    ----------
    case : the case (machine, controls, reshaping mode, model options).
    op : its operating point (:func:`dfiglab.devices.operating.operating_point`).
    grid_inductance_pu_s : the series inductance [p.u. s] of the grid element it is
        connected to (what a sampled PLL's measurement sees,
        :meth:`dfiglab.grids.grid.Grid.equivalent_at_f1`); None: the case's Thevenin line.
    """

    case: Case
    op: OperatingPoint
    grid_inductance_pu_s: float | None = None

    name = "DFIG stator path"
    methods = frozenset({"state space", "discrete model", "simulate"})

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        """Y_dq^dfrc of eq. (8) at complex dq frequencies (reshaping per the case)."""
        return admittance_full_s(self.case, s_dq, self.op, self.grid_inductance_pu_s)

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        """Alpha-beta 0 and 2 f_1 (dq -+f_1) when R_s is neglected: the undamped stator-flux
        mode of eq. (3) (docs/conventions.md)."""
        if self.case.model.include_stator_resistance:
            return ()
        return (0.0, 2.0 * self.f1_hz)

    def near_axis_poles_ab(self, max_re_per_s: float) -> tuple[complex, ...]:
        """With R_s the stator-flux mode of eq. (3), a pole of Y a few tenths of 1/s left of
        dq -+j w_1 (alpha-beta 0 and 2 f_1), in the alpha-beta frame [1/s] when |Re p| <=
        ``max_re_per_s`` (:func:`_stator_flux_poles_dq`); without R_s it is on the axis
        (:meth:`axis_poles_ab_hz`). The rotor-current loop's, the PLL's and the reshaping
        filters' poles are not given (the seed grid and the refinement resolve them)."""
        if not self.case.model.include_stator_resistance:
            return ()
        w1 = 2j * np.pi * self.f1_hz
        return tuple(p + w1 for p in _stator_flux_poles_dq(self.case, self.op,
                                                          self.grid_inductance_pu_s)
                     if abs(p.real) <= max_re_per_s)

    def open_loop_rhp_poles(self) -> int:
        """RHP poles of Y (:func:`dfiglab.devices.dfig.open_loop_rhp_poles`): the rotor-current
        loop's and, with the sampled PLL, the measurement-feedthrough loop's, checked at run
        time. The PLL, the reshaping filters and the machine with R_r > 0 are stable by
        construction."""
        return open_loop_rhp_poles(self.case, self.grid_inductance_pu_s, self.op)

    def describe(self) -> dict:
        c = self.case
        return {"device": "dfig_stator_path", "reshaping": c.reshaping.mode,
                "pll_discretization": c.pll.discretization,
                "hold_model": c.converter.hold_model,
                "delay_samples": c.converter.delay_samples,
                "delay_model": c.converter.delay_model,
                **({"pade_order": c.converter.pade_order}
                   if c.converter.delay_model == "pade" else {}),
                "include_stator_resistance": c.model.include_stator_resistance}


@dataclass(frozen=True, eq=False)
class ParallelDevice:
    """Devices in parallel at the PCC: their admittances add (same f_1 for all)."""

    parts: tuple

    def __post_init__(self) -> None:
        if not self.parts:
            raise ValueError("ParallelDevice: needs at least one device")
        f1 = {p.f1_hz for p in self.parts}
        if len(f1) != 1:
            raise ValueError(f"ParallelDevice: devices differ in f_1 ({sorted(f1)} Hz)")

    @property
    def f1_hz(self) -> float:
        return self.parts[0].f1_hz

    @property
    def analytic(self) -> bool:
        return all(p.analytic for p in self.parts)

    @property
    def frequency_range_ab_hz(self) -> tuple[float, float] | None:
        ranges = [p.frequency_range_ab_hz for p in self.parts if p.frequency_range_ab_hz]
        if not ranges:
            return None
        return max(r[0] for r in ranges), min(r[1] for r in ranges)

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        total = self.parts[0].admittance_s(s_dq)
        for p in self.parts[1:]:
            total = total + p.admittance_s(s_dq)
        return total

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        return tuple(sorted({f for p in self.parts for f in p.axis_poles_ab_hz()}))

    def open_loop_rhp_poles(self) -> int | None:
        counts = [p.open_loop_rhp_poles() for p in self.parts]
        return None if any(c is None for c in counts) else sum(counts)

    def near_axis_poles_ab(self, max_re_per_s: float) -> tuple[complex, ...]:
        """The parts' poles near the axis [1/s] (alpha-beta), what each can give
        (:func:`dfiglab.grids.pcc.near_axis_poles_ab`)."""
        return tuple(q for p in self.parts for q in near_axis_poles_ab(p, max_re_per_s))

    def describe(self) -> dict:
        return {"device": "parallel", "parts": [p.describe() for p in self.parts]}


@dataclass(frozen=True, eq=False)
class ScaledDevice:
    """``count`` identical devices in parallel (an aggregated wind farm): Y = count Y_1."""

    device: object
    count: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.count) and self.count > 0):
            raise ValueError(f"ScaledDevice.count: {self.count!r} is not a positive number")

    f1_hz = property(lambda self: self.device.f1_hz)
    analytic = property(lambda self: self.device.analytic)
    frequency_range_ab_hz = property(lambda self: self.device.frequency_range_ab_hz)

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        return self.count * self.device.admittance_s(s_dq)

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        return self.device.axis_poles_ab_hz()

    def open_loop_rhp_poles(self) -> int | None:
        return self.device.open_loop_rhp_poles()

    def near_axis_poles_ab(self, max_re_per_s: float) -> tuple[complex, ...]:
        return near_axis_poles_ab(self.device, max_re_per_s)

    def describe(self) -> dict:
        return {"device": "scaled", "count": self.count, "unit": self.device.describe()}


@dataclass(frozen=True, eq=False)
class ResponseDevice:
    """A device known only by its frequency response (a scan, a measurement, another tool).

    The response is converted once to the dq frame (eq. (9) inverted for an alpha-beta
    table) and interpolated there linearly in real and imaginary part, element by element,
    only on the imaginary axis. A real device obeys Y_dq(-j w) = conj(Y_dq(j w)), so a table
    of dq frequencies [a, b] also covers [-b, -a]; a request outside both raises
    :class:`~dfiglab.core.errors.CoverageError` naming the band. It cannot give closed-loop
    poles (no model off the axis).

    Parameters
    ----------
    response : an admittance, dq or alpha-beta frame, on a strictly increasing Hz axis.
    f1_hz : fundamental frequency [Hz] of its dq frame.
    rhp_poles : the number of RHP poles the data is assumed to have (the data cannot say;
        a measured stable device has 0). None: unknown.
    """

    response: FrequencyResponse
    f1_hz: float = 50.0
    rhp_poles: int | None = 0
    _f_dq: np.ndarray = field(init=False, repr=False)
    _y_dq: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        r = self.response
        if r.quantity != "admittance":
            raise ValueError(f"ResponseDevice: expected an admittance, got a {r.quantity}")
        if r.n_freq < 2:
            raise ValueError("ResponseDevice: needs at least 2 frequencies")
        if not np.all(np.isfinite(r.values)):
            raise ValueError("ResponseDevice: the response holds NaN or inf values")
        if r.frame == "dq":
            f_dq, y = r.f_hz, r.values
        else:
            f_dq, y = r.f_hz - self.f1_hz, sequence_to_dq(r.values)
        object.__setattr__(self, "_f_dq", np.asarray(f_dq, float))
        object.__setattr__(self, "_y_dq", np.asarray(y, complex))

    analytic = property(lambda self: False)

    @property
    def frequency_range_ab_hz(self) -> tuple[float, float]:
        """Alpha-beta range covered by the table and its mirror image (gaps raise)."""
        return mirrored_range_ab_hz(self._f_dq, self.f1_hz)

    def admittance_s(self, s_dq: np.ndarray) -> np.ndarray:
        return mirrored_axis_values(s_dq, self._f_dq, self._y_dq, self.f1_hz, "admittance data")

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        return ()

    def open_loop_rhp_poles(self) -> int | None:
        return self.rhp_poles

    def describe(self) -> dict:
        return {"device": "response", "label": self.response.label, "frame": self.response.frame,
                "range_ab_hz": list(self.frequency_range_ab_hz),
                "assumed_rhp_poles": self.rhp_poles}


def admittance(device, f_hz, frame: str = "alphabeta") -> FrequencyResponse:
    """The device admittance on a Hz axis in ``frame`` ("dq": dq frequencies; "alphabeta":
    stationary-frame frequencies of the modified-sequence frame, eq. (9))."""
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    if frame == "dq":
        return FrequencyResponse(f, device.admittance_s(2j * np.pi * f), "dq", "admittance")
    if frame == "alphabeta":
        y = device.admittance_s(2j * np.pi * (f - device.f1_hz))
        return FrequencyResponse(f, dq_to_sequence(y), "alphabeta", "admittance")
    raise ValueError(f"frame: {frame!r} is not 'dq' or 'alphabeta'")
