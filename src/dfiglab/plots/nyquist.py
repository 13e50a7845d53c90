"""Generalized Nyquist diagrams (eq. (15), Fig. 6): eigen-loci in the plane and a 3-D view
with frequency as the third axis."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from dfiglab.stability import GNCResult

__all__ = ["plot_nyquist", "plot_nyquist_3d"]


def plot_nyquist(results: Mapping[str, GNCResult], zoom: float = 3.0) -> Figure:
    """Eigen-loci of Y_ab Z_g (eq. 15) for each labelled result, zoomed on (-1, j0).

    Parameters
    ----------
    results : mapping
        Label -> :class:`GNCResult` (eigen-loci (n_freq, 2), dimensionless).
    zoom : float
        Half-width of the square window around the origin.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(7.5, 6.5), constrained_layout=True)
    ax = fig.subplots()
    colors = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    for (label, g), color in zip(results.items(), colors):
        verdict = "stable" if g.stable else f"unstable, {g.encirclements} encirclements"
        for b in range(g.eigenloci.shape[1]):
            lam = g.eigenloci[:, b]
            ax.plot(lam.real, lam.imag, color=color, lw=1.2,
                    label=f"{label} ({verdict})" if b == 0 else None)
    ax.plot([-1], [0], "k+", ms=14, mew=2)
    ax.annotate("(-1, j0)", (-1, 0), xytext=(-8, 10), textcoords="offset points")
    ax.set_xlim(-zoom, zoom)
    ax.set_ylim(-zoom, zoom)
    ax.set_aspect("equal")
    ax.axhline(0, color="gray", lw=0.6)
    ax.axvline(0, color="gray", lw=0.6)
    ax.set_xlabel(r"Re $\lambda$")
    ax.set_ylabel(r"Im $\lambda$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(r"Eigen-loci of $Y_{\alpha\beta}Z_g$ (eq. 15, paper Fig. 6a)")
    return fig


def plot_nyquist_3d(g: GNCResult, f_window_hz: tuple[float, float] = (-300.0, 300.0),
                    box: float = 2.5, title: str = "") -> Figure:
    """Eigen-loci against frequency (paper Fig. 6(b)); crossings left of -1 are marked.

    Parameters
    ----------
    g : GNCResult
        Eigen-loci (n_freq, 2) on ``g.f_hz`` [Hz] and the oscillation frequencies [Hz].
    f_window_hz : (float, float)
        Frequency window [Hz].
    box : float
        Half-width of the drawn box in the lambda plane (points outside are not drawn).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(8, 6.5), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    keep = (g.f_hz >= f_window_hz[0]) & (g.f_hz <= f_window_hz[1])
    for b, color in zip(range(g.eigenloci.shape[1]), ("tab:blue", "tab:orange")):
        lam = g.eigenloci[keep, b]
        inside = (np.abs(lam.real) < box) & (np.abs(lam.imag) < box)
        re = np.where(inside, lam.real, np.nan)
        im = np.where(inside, lam.imag, np.nan)
        ax.plot(g.f_hz[keep], re, im, color=color, lw=1.2, label=f"locus {b + 1}")
    ax.plot(list(f_window_hz), [-1, -1], [0, 0], "k--", lw=0.8)
    for f in g.oscillation_hz:
        ax.scatter([f], [-1], [0], color="red", s=30)
        ax.text(f, -1, 0.3, f"{f:+.1f} Hz", color="red", fontsize=9)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel(r"Re $\lambda$")
    ax.set_zlabel(r"Im $\lambda$")
    ax.set_ylim(-box, box)
    ax.set_zlim(-box, box)
    ax.legend(fontsize=8)
    ax.set_title(title or "Eigen-loci against frequency (paper Fig. 6b)")
    return fig
