"""What both sides of the point of common coupling give the stability functions.

A device (:class:`dfiglab.devices.device.Device`, an admittance) and a grid
(:class:`dfiglab.grids.grid.Grid`, an impedance) share this protocol; each adds its own
frequency-response method. Base layer: no dfiglab imports.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

__all__ = ["PCCSide", "CaseModel", "near_axis_poles_ab"]


@runtime_checkable
class PCCSide(Protocol):
    """One side of the PCC, in the real dq frame at fundamental ``f1_hz``."""

    @property
    def f1_hz(self) -> float:
        """Fundamental frequency of the dq frame [Hz]."""

    @property
    def analytic(self) -> bool:
        """True when the frequency response accepts any complex s (the pole search needs it);
        False for tabulated data (imaginary axis only)."""

    @property
    def frequency_range_ab_hz(self) -> tuple[float, float] | None:
        """Alpha-beta range [Hz] where the response is known (None: unbounded)."""

    def axis_poles_ab_hz(self) -> tuple[float, ...]:
        """Alpha-beta frequencies [Hz] of poles on the imaginary axis (to be indented)."""

    def open_loop_rhp_poles(self) -> int | None:
        """Right-half-plane poles of the response, or None when unknown (measured data)."""

    def describe(self) -> dict:
        """Model options that a summary must state."""


def near_axis_poles_ab(side, max_re_per_s: float) -> tuple[complex, ...]:
    """Open-loop poles of a PCC side [1/s] in the alpha-beta frame (s_dq + j w_1, both of
    each conjugate pair) with |Re p| <= ``max_re_per_s`` [1/s], from its optional method
    ``near_axis_poles_ab(max_re_per_s)`` (the GNC lays a local grid around them,
    :func:`dfiglab.stability.nyquist.local_pole_grid_hz`); () for a side without it or that
    cannot say (it returns None, e.g. tabulated data)."""
    fn = getattr(side, "near_axis_poles_ab", None)
    got = fn(max_re_per_s) if fn is not None else None
    return tuple(complex(p) for p in got) if got is not None else ()


class CaseModel:
    """What every device modelled from a case (``self.case``: machine, converter) shares:
    its fundamental, analytic everywhere, and the frequency range of the converter's hold
    model. With the opt-in ``converter.hold_model = "sampled"`` the image folding x/sinh(x)
    models the sampled currents below the Nyquist rate only (with poles on the axis at
    multiples of f_s), so such a device is valid for |f_dq| < f_s/2 (docs/scan.md); with
    the default it holds at every frequency (None)."""

    @property
    def f1_hz(self) -> float:
        return self.case.machine.f1_hz

    @property
    def analytic(self) -> bool:
        return True

    @property
    def frequency_range_ab_hz(self) -> tuple[float, float] | None:
        if self.case.converter.hold_model != "sampled":
            return None
        half = 0.5 / self.case.converter.sample_time_s
        return self.f1_hz - half, self.f1_hz + half
