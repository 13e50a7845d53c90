"""Bode diagrams: Fig. 3 (elements of Y_alpha-beta by part) and Figs. 7-8 (equivalent SISO
impedances of eq. (16))."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from dfiglab.constants import ELEMENTS
from dfiglab.response import FrequencyResponse
from dfiglab.stability import EquivalentSISO, Intersection

__all__ = ["plot_fig3", "plot_equivalent_siso"]

PART_STYLE = {
    "full": dict(color="k", lw=2.0, label=r"$Y^{dfrc}_{\alpha\beta}$ (full)"),
    "siso_i": dict(color="tab:red", lw=1.3, ls="--", label=r"$Y^{SISO}+Y^{i}$"),
    "siso_m": dict(color="tab:blue", lw=1.3, ls="-.", label=r"$Y^{SISO}+Y^{m}$"),
    "siso": dict(color="tab:green", lw=1.3, ls=":", label=r"$Y^{SISO}$"),
}


def plot_fig3(parts: Mapping[str, FrequencyResponse], scan: FrequencyResponse | None = None,
              f_range_hz: tuple[float, float] = (1.0, 1000.0)) -> Figure:
    """Magnitude and phase of the four alpha-beta elements for each part (paper Fig. 3).

    Positive frequencies are drawn on a log axis; ``scan`` (measured points) is overlaid
    as markers when given.
    """
    fig = Figure(figsize=(12, 7.5), constrained_layout=True)
    axes = fig.subplots(4, 2, sharex=True)
    for col, e in enumerate(ELEMENTS):
        r, c = 2 * (col // 2), col % 2
        ax_m, ax_p = axes[r, c], axes[r + 1, c]
        for name, resp in parts.items():
            keep = (resp.f_hz >= f_range_hz[0]) & (resp.f_hz <= f_range_hz[1])
            v = resp.element(e)[keep]
            v = np.where(np.abs(v) > 1e-12, v, np.nan)   # Y_SISO's zero off-diagonals: not drawn
            style = PART_STYLE.get(name, {"label": name})
            with np.errstate(divide="ignore"):
                ax_m.semilogx(resp.f_hz[keep], 20 * np.log10(np.abs(v)), **style)
            ax_p.semilogx(resp.f_hz[keep], np.degrees(np.angle(v)), **style)
        if scan is not None:
            keep = (scan.f_hz >= f_range_hz[0]) & (scan.f_hz <= f_range_hz[1])
            v = scan.element(e)[keep]
            ax_m.semilogx(scan.f_hz[keep], 20 * np.log10(np.abs(v)), "o", ms=4, mfc="none",
                          color="tab:orange", label="time-domain scan")
            ax_p.semilogx(scan.f_hz[keep], np.degrees(np.angle(v)), "o", ms=4, mfc="none",
                          color="tab:orange")
        ax_m.set_title(rf"$Y_{{{e}}}$")
        ax_m.set_ylabel("magnitude [dB]")
        ax_p.set_ylabel("phase [deg]")
        ax_p.set_ylim(-200, 200)
        ax_p.set_yticks([-180, -90, 0, 90, 180])
        for ax in (ax_m, ax_p):
            ax.grid(True, which="both", alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz] (alpha-beta)")
    axes[0, 0].legend(fontsize=8, loc="best")
    fig.suptitle(r"Admittance $Y_{\alpha\beta}$ of DFIG + RSC with PLL by part (paper Fig. 3, eqs. 9-10)")
    return fig


def plot_equivalent_siso(curves: Mapping[str, EquivalentSISO],
                         marks: Mapping[str, list[Intersection]] | None = None,
                         title: str = "", show_z11: bool = True,
                         f_range_hz: tuple[float, float] = (10.0, 2000.0)) -> Figure:
    """|Z_peq|, arg Z_peq against the grid Z_pgeq (eq. (16)) for several variants (Figs. 7-8).

    ``curves`` maps a label to its :class:`EquivalentSISO`; the grid curve is taken from the
    first. Intersections in ``marks`` are annotated with their phase difference.
    """
    fig = Figure(figsize=(8.5, 6.5), constrained_layout=True)
    ax_m, ax_p = fig.subplots(2, 1, sharex=True)
    colors = ["tab:red", "tab:blue", "tab:green", "tab:purple", "tab:brown"]
    first = next(iter(curves.values()))
    keep = (first.f_hz >= f_range_hz[0]) & (first.f_hz <= f_range_hz[1])
    f = first.f_hz[keep]
    ax_m.semilogx(f, 20 * np.log10(np.abs(first.z_pgeq[keep])), "k-", lw=2, label=r"$Z_{pgeq}$ (grid)")
    ax_p.semilogx(f, np.degrees(np.angle(first.z_pgeq[keep])), "k-", lw=2)
    for idx, ((label, eq), color) in enumerate(zip(curves.items(), colors)):
        k = (eq.f_hz >= f_range_hz[0]) & (eq.f_hz <= f_range_hz[1])
        ax_m.semilogx(eq.f_hz[k], 20 * np.log10(np.abs(eq.z_peq[k])), color=color,
                      label=rf"$Z_{{peq}}$ {label}")
        ax_p.semilogx(eq.f_hz[k], np.degrees(np.angle(eq.z_peq[k])), color=color)
        if show_z11:
            ax_m.semilogx(eq.f_hz[k], 20 * np.log10(np.abs(eq.z11[k])), color=color, ls=":",
                          lw=1, label=rf"$Z_{{11}}$ {label}")
        for it in (marks or {}).get(label, []):
            if it is None or it.sequence != "positive" or not (f_range_hz[0] <= it.f_hz <= f_range_hz[1]):
                continue
            y = 20 * np.log10(np.abs(np.interp(it.f_hz, eq.f_hz, np.abs(eq.z_pgeq))))
            ax_m.plot(it.f_hz, y, "o", color=color, mfc="white")
            # stagger the labels of different curves so crossings close together stay legible
            ax_m.annotate(f"{label}: {it.f_hz:.0f} Hz / {it.phase_difference_deg:.1f} deg",
                          (it.f_hz, y), xytext=(10, -40 - 14 * idx), textcoords="offset points",
                          fontsize=8, color=color,
                          arrowprops=dict(arrowstyle="-", color=color, lw=0.6))
    ax_p.axhline(-90, color="gray", lw=0.8, ls="--")
    ax_p.axhline(90, color="gray", lw=0.8, ls="--")
    ax_m.set_ylabel("magnitude [dB p.u.]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz] (positive sequence)")
    ax_p.set_yticks([-180, -90, 0, 90, 180])
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(fontsize=8, ncol=2)
    if title:
        fig.suptitle(title)
    return fig
