"""Stability maps of a sweep (matplotlib only; figures are built with ``Figure`` directly, no
pyplot and no backend selection at import).

:func:`stability_map_figure` draws one panel per reshaping mode side by side: colour is
``margin_deg`` = 180 deg - principal phase difference (eq. (16)), the GNC boundary
(eq. (15)) a solid black line, the eq. (16) 180 deg line dashed, points with no steady
state grey, points with no intersection above f_1 hatched white. Data come in as
columns (a ``pyarrow.Table`` or a mapping of arrays), never from files.

The Table II text view is in :mod:`dfiglab.tables` (no plotting).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import ListedColormap, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.ticker import ScalarFormatter

__all__ = ["stability_map_figure", "as_columns"]

MARGIN_CMAP = "RdBu"
NO_OP_COLOR = "0.65"
MARGIN_LIMIT_DEG = 120.0


def as_columns(data: Any) -> dict[str, np.ndarray]:
    """A pyarrow Table or a mapping of sequences as a dict of numpy arrays (nulls -> NaN
    for numbers, None for objects)."""
    if hasattr(data, "column_names"):
        out = {}
        for name in data.column_names:
            col = data.column(name)
            vals = col.to_pylist()
            arr = np.array(vals, dtype=object)
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) or v is None
                   for v in vals) and any(v is not None for v in vals):
                arr = np.array([np.nan if v is None else v for v in vals], dtype=float)
            out[name] = arr
        return out
    return {k: np.asarray(v) for k, v in data.items()}


def _bool(arr: np.ndarray) -> np.ndarray:
    """Object array of True/False/None as float 1/0/NaN."""
    return np.array([np.nan if v is None or (isinstance(v, float) and math.isnan(v))
                     else float(bool(v)) for v in arr], dtype=float)


def _edges(v: np.ndarray, log: bool) -> np.ndarray:
    """Cell edges around sorted unique centres ``v`` (geometric midpoints if ``log``)."""
    if v.size == 1:
        return np.array([v[0] * 0.9, v[0] * 1.1]) if log else np.array([v[0] - 0.5,
                                                                         v[0] + 0.5])
    t = np.log(v) if log else v
    mid = 0.5 * (t[1:] + t[:-1])
    e = np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])
    return np.exp(e) if log else e


def _is_log(v: np.ndarray) -> bool:
    if v.size < 3 or np.any(v <= 0):
        return False
    r = v[1:] / v[:-1]
    d = np.diff(v)
    return bool(np.allclose(r, r[0], rtol=1e-6) and not np.allclose(d, d[0], rtol=1e-6))


def _grid(x: np.ndarray, y: np.ndarray):
    """(xs, ys, ix, iy) if every (x, y) occurs exactly once, else None."""
    xs, ix = np.unique(x, return_inverse=True)
    ys, iy = np.unique(y, return_inverse=True)
    flat = iy * xs.size + ix
    if x.size != xs.size * ys.size or np.unique(flat).size != flat.size:
        return None
    return xs, ys, ix, iy


def stability_map_figure(data: Any, x: str = "grid.scr", y: str = "pll.kp_pu",
                         color: str = "margin_deg", by: str = "reshaping.mode",
                         boundary: Sequence[Any] | Mapping[Any, Sequence[Any]] | None = None,
                         title: str | None = None) -> Figure:
    """Stability map of a sweep, one panel per value of ``by`` (default reshaping mode).

    Parameters
    ----------
    data : pyarrow.Table or mapping of arrays
        Sweep results (columns of ``docs/sweeps.md``).
    x, y : str
        Parameter columns for the axes (dotted keys).
    color : str
        Column for the colour, default ``margin_deg`` [deg] (positive = stable by eq. (16)).
    by : str
        Column whose values get one panel each.
    boundary : sequence of CriticalValue, or mapping of ``by`` value to one, optional
        Bisection results (:func:`dfiglab.boundary.stability_boundary`) to overlay, on
        every panel (a sequence) or on the panel of each key (a mapping).
    """
    cols = as_columns(data)
    for key in (x, y, color, "status"):
        if key not in cols:
            raise KeyError(f"{key}: no such column (have {', '.join(cols)})")
    groups = list(dict.fromkeys(cols[by].tolist())) if by in cols else [None]
    fig = Figure(figsize=(4.2 * len(groups) + 1.2, 4.0), layout="constrained")
    axes = fig.subplots(1, len(groups), sharex=True, sharey=True, squeeze=False)[0]
    norm = TwoSlopeNorm(vcenter=0.0, vmin=-MARGIN_LIMIT_DEG, vmax=MARGIN_LIMIT_DEG) \
        if color == "margin_deg" else None
    mappable = None
    for ax, g in zip(axes, groups, strict=True):
        sel = np.ones(cols[x].size, bool) if g is None else cols[by] == g
        xv, yv = cols[x][sel].astype(float), cols[y][sel].astype(float)
        cv = cols[color][sel].astype(float)
        noop = cols["status"][sel] != "ok"
        stable = _bool(cols["gnc_stable"][sel]) if "gnc_stable" in cols else None
        grid = _grid(xv, yv)
        if grid is not None:
            xs, ys, ix, iy = grid
            xlog, ylog = _is_log(xs), _is_log(ys)
            ex, ey = _edges(xs, xlog), _edges(ys, ylog)

            def img(v, xs=xs, ys=ys, ix=ix, iy=iy):
                m = np.full((ys.size, xs.size), np.nan)
                m[iy, ix] = v
                return m

            c = img(np.where(noop, np.nan, cv))
            mappable = ax.pcolormesh(ex, ey, np.ma.masked_invalid(c), cmap=MARGIN_CMAP,
                                     norm=norm, shading="flat")
            nomargin = img(np.where(~noop & np.isnan(cv), 1.0, np.nan))
            if np.isfinite(nomargin).any():
                ax.pcolormesh(ex, ey, np.ma.masked_invalid(nomargin), hatch="//",
                              cmap=ListedColormap(["white"]), shading="flat")
            grey = img(np.where(noop, 1.0, np.nan))
            if np.isfinite(grey).any():
                ax.pcolormesh(ex, ey, np.ma.masked_invalid(grey),
                              cmap=ListedColormap([NO_OP_COLOR]), shading="flat")
            if stable is not None and xs.size > 1 and ys.size > 1:
                s = img(stable)
                if np.nanmin(s) < 0.5 < np.nanmax(s):
                    ax.contour(xs, ys, np.ma.masked_invalid(s), levels=[0.5], colors="k",
                               linewidths=1.5)
            if color == "margin_deg" and xs.size > 1 and ys.size > 1 and \
                    np.nanmin(c) < 0 < np.nanmax(c):
                ax.contour(xs, ys, np.ma.masked_invalid(c), levels=[0.0], colors="k",
                           linewidths=1.0, linestyles="--")
            for on, axis, setter in ((xlog, ax.xaxis, ax.set_xscale),
                                     (ylog, ax.yaxis, ax.set_yscale)):
                if on:
                    setter("log")
                    axis.set_major_formatter(ScalarFormatter())
                    axis.set_minor_formatter(ScalarFormatter())
        else:
            mappable = ax.scatter(xv[~noop], yv[~noop], c=cv[~noop], cmap=MARGIN_CMAP,
                                  norm=norm, s=14, edgecolors="none")
            ax.scatter(xv[noop], yv[noop], c=NO_OP_COLOR, s=10, marker="s")
            if stable is not None:
                uns = ~noop & (stable == 0)
                ax.scatter(xv[uns], yv[uns], facecolors="none", edgecolors="k", s=22,
                           linewidths=0.6)
        bnd = boundary.get(g, ()) if isinstance(boundary, Mapping) else (boundary or ())
        if bnd:
            pts = [b for b in bnd if getattr(b, "status", "") == "found"]
            if pts:
                bx = np.array([float(b.fixed_value) for b in pts])
                by_ = np.array([b.critical for b in pts])
                if pts[0].fixed_key == y:
                    bx, by_ = by_, bx
                ax.plot(bx, by_, "o-", color="k", ms=3, lw=1.0, mfc="w")
        ax.set_title(f"{by} = {g}" if g is not None else (title or ""))
        ax.set_xlabel(x)
    axes[0].set_ylabel(y)
    if mappable is not None:
        cb = fig.colorbar(mappable, ax=list(axes), shrink=0.9)
        cb.set_label("180 deg - phase difference [deg]" if color == "margin_deg" else color)
    fig.suptitle(title or "Stability map: colour eq. (16) margin; solid GNC boundary, "
                 "dashed 180 deg; grey no steady state", fontsize=9)
    return fig
