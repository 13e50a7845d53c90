"""Plots of a network run (``dfiglab simulate --network``): one panel of the recorded bus
voltage magnitudes, one of each recorded turbine's active power and one of its stator
current amplitude, one of the power delivered into the sources, with the events marked."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["plot_network_run"]


def plot_network_run(result, title: str = "") -> Figure:
    """A Figure of a :class:`~dfiglab.emt.network.simulate.NetworkSimulationResult`:
    |v| per bus, P and |i_s| per turbine (its own base), P + jQ into each source."""
    panels = [("bus voltage |v| [p.u.]", [(c[:-2], result.buses.column(c))
                                           for c in result.buses.names if c.endswith(".v")])]
    tp, ti = [], []
    for name, ts in result.turbines.items():
        tp.append((name, ts.column("p")))
        # the space-vector amplitude sqrt(2/3 (a^2 + b^2 + c^2)) (plots.timeseries)
        ti.append((name, np.sqrt(2.0 / 3.0 * (ts.column("i_sa") ** 2 + ts.column("i_sb") ** 2
                                              + ts.column("i_sc") ** 2))))
    if tp:
        panels.append(("turbine P [p.u., own base; motor sign]", tp))
        panels.append(("turbine |i_s| [p.u., own base]", ti))
    if result.totals.names:
        panels.append(("into the sources P, Q [p.u. system base]",
                       [(c, result.totals.column(c)) for c in result.totals.names]))
    fig = Figure(figsize=(9, 2.2 * len(panels) + 0.6))
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (label, lines) in zip(axes, panels, strict=True):
        for name, y in lines[:12]:
            ax.plot(result.t_s, y, lw=0.8, label=name)
        ax.set_ylabel(label, fontsize=8)
        if lines:
            ax.legend(fontsize=6, ncol=4, loc="best")
        for t, _ in result.events_applied:
            ax.axvline(t, color="0.5", lw=0.6, ls="--")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title or "network run", fontsize=9)
    fig.tight_layout()
    return fig
