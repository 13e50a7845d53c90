"""Fig. 9(a)-style multi-panel plot of a simulation: abc stator voltage, stator current,
rotor current, P and Q, PLL frequency, with the scenario's events marked."""

from __future__ import annotations

from collections.abc import Sequence

from matplotlib.figure import Figure

from dfiglab.timeseries import TimeSeries

__all__ = ["plot_timeseries", "PANELS"]

PANELS: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("stator voltage", ("v_sa", "v_sb", "v_sc"), "v_s [p.u.]"),
    ("stator current", ("i_sa", "i_sb", "i_sc"), "i_s [p.u.]"),
    ("rotor current", ("i_ra", "i_rb", "i_rc"), "i_r [p.u.]"),
    ("power", ("p", "q"), "P, Q [p.u.]"),
    ("PLL", ("f_pll",), "f_PLL [Hz]"),
)
"""(title, columns, y label) per panel."""


def plot_timeseries(ts: TimeSeries, events: Sequence[tuple[float, str]] = (),
                    title: str = "", panels=PANELS) -> Figure:
    """One panel per entry of ``panels`` sharing the time axis (paper Fig. 9(a)).

    Parameters
    ----------
    ts : TimeSeries
        Simulated waveforms, time ``t_s`` [s], columns in p.u. (``f_pll`` in Hz); P and Q use
        the motor sign convention (P = -1 p.u. is rated generation).
    events : sequence of (float, str)
        (t [s], label) drawn as dotted vertical lines.
    title : str
        Figure title.
    panels : sequence
        (title, columns, y label) per panel; columns absent from ``ts`` are skipped.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = Figure(figsize=(10, 2.0 * len(panels) + 0.6), constrained_layout=True)
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (name, cols, ylabel) in zip(axes, panels, strict=True):
        for c in cols:
            if c in ts.names:
                ax.plot(ts.t_s, ts.column(c), lw=0.6, label=c)
        ax.set_ylabel(ylabel)
        ax.set_title(name, fontsize=9, loc="left")
        if len(cols) > 1:
            ax.legend(loc="upper right", fontsize=7, ncol=len(cols))
        for t, _ in events:
            ax.axvline(t, color="0.4", ls=":", lw=0.8)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
