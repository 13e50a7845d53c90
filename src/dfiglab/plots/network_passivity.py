"""Passivity screening of a network (:func:`dfiglab.network.data_verdict.network_passivity`):
the passivity index of every device, device bus and the network side, the small-gain
product, and the bus participation of the critical mode."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_network_screening"]

MAX_CURVES = 12
"""Devices and buses drawn (the first ones, by name order of the result)."""


def plot_network_screening(passivity: dict, mode: dict | None = None) -> Figure:
    """Three panels: nu(f) of the devices (own base) and of the device buses and the network
    side (system base) [p.u.], the small-gain product, and the mode's bus participation.

    Parameters
    ----------
    passivity : the dict of ``network_passivity(..., curves=True)``.
    mode : the critical mode (``axis_mode`` or a mode's ``as_dict``) or None.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(9.0, 8.0), constrained_layout=True)
    ax1, ax2, ax3, ax4 = fig.subplots(4, 1)
    f = np.asarray(passivity["f_ab_hz"])
    for ax, rows in ((ax1, passivity["devices"]),
                     (ax2, [*passivity["buses"], passivity["network_side"]])):
        for r in rows[:MAX_CURVES]:
            ax.plot(f, np.asarray(r["index_pu"]), lw=1.0,
                    label=f"{r['kind']} {r['name']} (min {r['min_index_pu']:+.3g})")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_yscale("symlog", linthresh=1e-3)
        ax.legend(loc="best", fontsize=7)
    ax1.set_ylabel("device index [p.u. own]")
    ax2.set_ylabel("bus / network [p.u.]")
    sg = passivity["small_gain"]
    ax3.semilogy(f, np.asarray(sg["gain_product"]), color="tab:red", lw=1.0,
                 label="sigma_max(Y_dev) sigma_max(Z_net)")
    ax3.axhline(1.0, color="k", lw=0.8, ls="--", label="small-gain limit")
    ax3.set_xlabel("frequency, alpha-beta [Hz]")
    ax3.legend(loc="best", fontsize=7)
    if mode:
        fm = mode.get("alphabeta_hz")
        for ax in (ax1, ax2, ax3):
            ax.axvline(fm, color="tab:purple", lw=0.8, ls=":")
        bp = list(mode["bus_participation"].items())[:MAX_CURVES]
        ax4.bar([k for k, _ in bp], [v for _, v in bp], color="tab:purple")
        ax4.set_ylabel("bus participation")
        ax4.set_title(f"critical mode at alpha-beta {fm:+.2f} Hz", fontsize=9)
    else:
        ax4.set_axis_off()
    return fig
