"""Stability boundaries by bracketing and bisection on the GNC verdict.

For each value of a *fixed* parameter (e.g. ``grid.scr``) the *critical* value of another
(e.g. ``pll.kp_pu``) is where the generalized Nyquist verdict (eq. (15)) changes. A coarse
scan of ``n_scan`` points over ``[low, high]`` brackets the first change; bisection then
halves the bracket until it is at most ``2 tol`` wide, and the midpoint is returned, so the
true crossing is within ``tol`` of it (if the verdict changes only once inside the
bracketing interval). Each verdict costs one operating point and one GNC evaluation, no
intersections, so a boundary point needs ``n_scan + log2(width / (2 tol))`` of them
instead of a dense grid.

Validity: the scan can miss two crossings that fall between neighbouring scan points
(``n_crossings_scan`` reports how many it saw; more than one means the verdict is not
monotone in the range and the first crossing from ``low`` is returned).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from dfiglab.operating import NoOperatingPointError
from dfiglab.params import Case, ParameterError, with_overrides
from dfiglab.system import build_system

__all__ = ["CriticalValue", "gnc_verdict", "critical_value", "stability_boundary",
           "BOUNDARY_STATUSES"]

BoundaryStatus = Literal["found", "stable_throughout", "unstable_throughout",
                         "no_operating_point", "error"]
BOUNDARY_STATUSES: tuple[str, ...] = ("found", "stable_throughout", "unstable_throughout",
                                      "no_operating_point", "error")


@dataclass(frozen=True)
class CriticalValue:
    """Critical value of ``critical_key`` at ``fixed_key = fixed_value``.

    ``critical`` [same unit as the parameter] is the midpoint of the final bracket
    ``[lower, upper]`` (``upper - lower <= 2 tol``); NaN unless ``status == "found"``.
    ``stable_side`` is ``"below"`` if the case is stable for values under ``critical``.
    ``n_evaluations`` counts GNC evaluations, ``n_crossings_scan`` verdict changes seen in
    the coarse scan, ``message`` explains any status other than ``found``.
    """

    fixed_key: str
    fixed_value: Any
    critical_key: str
    status: BoundaryStatus
    critical: float
    lower: float
    upper: float
    tol: float
    stable_side: str | None
    n_evaluations: int
    n_crossings_scan: int
    message: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"fixed_key": self.fixed_key, "fixed_value": self.fixed_value,
                "critical_key": self.critical_key, "status": self.status,
                "critical": self.critical, "lower": self.lower, "upper": self.upper,
                "tol": self.tol, "stable_side": self.stable_side,
                "n_evaluations": self.n_evaluations,
                "n_crossings_scan": self.n_crossings_scan, "message": self.message}


def gnc_verdict(case: Case) -> bool:
    """GNC verdict (eq. (15)) of ``case``: True if stable (raises NoOperatingPointError)."""
    from dfiglab.stability import generalized_nyquist

    sy = build_system(case)
    return bool(generalized_nyquist(sy.device, sy.grid).stable)


def _verdict(case: Case, key: str, x: float) -> bool | None | str:
    """True/False verdict, None for no operating point, or an error message."""
    try:
        return gnc_verdict(with_overrides(case, {key: float(x)}))
    except NoOperatingPointError:
        return None
    except ParameterError as exc:
        return f"{exc}"


def critical_value(case: Case, critical_key: str, low: float, high: float,
                   tol: float = 1e-2, n_scan: int = 9, scale: str = "linear",
                   fixed_key: str = "", fixed_value: Any = None) -> CriticalValue:
    """Critical value of ``critical_key`` in ``[low, high]`` for ``case``.

    Parameters
    ----------
    case : Case
        Everything but ``critical_key`` fixed (reshaping from ``case.reshaping.mode``).
    critical_key : str
        Dotted real-valued parameter, e.g. ``"pll.kp_pu"``.
    low, high : float
        Search range [parameter unit], ``low < high``.
    tol : float
        Absolute tolerance on the result [parameter unit], > 0.
    n_scan : int
        Coarse scan points (>= 2), linear or log (``scale``) spaced, that bracket the
        first verdict change.
    fixed_key, fixed_value
        Labels copied to the result.
    """
    if not (math.isfinite(low) and math.isfinite(high) and low < high):
        raise ValueError(f"--range: need low < high, got {low!r}, {high!r}")
    if not tol > 0:
        raise ValueError(f"--tol: must be > 0, got {tol!r}")
    if n_scan < 2:
        raise ValueError(f"--scan: need at least 2 points, got {n_scan!r}")
    if scale == "log":
        if low <= 0:
            raise ValueError("--range: a log scan needs low > 0")
        xs = np.geomspace(low, high, n_scan)
    else:
        xs = np.linspace(low, high, n_scan)
    nan = float("nan")

    def result(status, crit=nan, lo=nan, hi=nan, side=None, n=0, nc=0, msg=""):
        return CriticalValue(fixed_key, fixed_value, critical_key, status, crit, lo, hi, tol,
                             side, n, nc, msg)

    verdicts = [_verdict(case, critical_key, x) for x in xs]
    n_eval = len(xs)
    errors = [v for v in verdicts if isinstance(v, str)]
    if errors:
        return result("error", n=n_eval, msg=errors[0])
    known = [(x, v) for x, v in zip(xs, verdicts, strict=True) if v is not None]
    if not known:
        return result("no_operating_point", n=n_eval,
                      msg=f"no steady state anywhere in {critical_key} = {low:g}..{high:g}")
    changes = [k for k in range(len(known) - 1) if known[k][1] != known[k + 1][1]]
    n_missing = len(xs) - len(known)
    note = f" ({n_missing} scan point(s) without steady state)" if n_missing else ""
    if not changes:
        status = "stable_throughout" if known[0][1] else "unstable_throughout"
        return result(status, lo=float(known[0][0]), hi=float(known[-1][0]), n=n_eval,
                      msg=f"GNC verdict {'stable' if known[0][1] else 'unstable'} at all "
                          f"{len(known)} scan points of {critical_key} = "
                          f"{low:g}..{high:g}{note}")
    k = changes[0]
    (a, va), (b, _) = known[k], known[k + 1]
    a, b = float(a), float(b)
    while b - a > 2 * tol:
        m = 0.5 * (a + b)
        vm = _verdict(case, critical_key, m)
        n_eval += 1
        if vm is None or isinstance(vm, str):
            what = "no steady state" if vm is None else vm
            return result("no_operating_point" if vm is None else "error", lo=a, hi=b,
                          n=n_eval, nc=len(changes),
                          msg=f"{what} at {critical_key} = {m:g} inside the bracket")
        if vm == va:
            a = m
        else:
            b = m
    msg = note.strip()
    if len(changes) > 1:
        msg = (f"{len(changes)} verdict changes in the scan (not monotone); the first from "
               f"{low:g} is returned. " + msg).strip()
    return result("found", 0.5 * (a + b), a, b, "below" if va else "above", n_eval,
                  len(changes), msg)


def _boundary_task(case: Case, params: dict, value: Any) -> CriticalValue:
    fixed_key = params["fixed_key"]
    try:
        c = with_overrides(case, {fixed_key: value})
    except ParameterError as exc:
        nan = float("nan")
        return CriticalValue(fixed_key, value, params["critical_key"], "error", nan, nan, nan,
                             params["tol"], None, 0, 0, str(exc))
    return critical_value(c, params["critical_key"], params["low"], params["high"],
                          params["tol"], params["n_scan"], params["scale"], fixed_key, value)


def stability_boundary(case: Case, fixed_key: str, values: Iterable[Any], critical_key: str,
                       low: float, high: float, tol: float = 1e-2, n_scan: int = 9,
                       scale: str = "linear", executor=None) -> list[CriticalValue]:
    """:func:`critical_value` for each value of ``fixed_key`` (e.g. critical K_pPLL vs
    SCR), in the order of ``values``; run on ``executor`` (default serial, or a
    :class:`~dfiglab.executors.DaskExecutor` entered by the caller)."""
    from dfiglab.executors import SerialExecutor

    values = list(values)
    if fixed_key == critical_key:
        raise ValueError("--param and --critical must differ")
    for key in (fixed_key, critical_key):
        section, _, name = key.partition(".")
        current = getattr(getattr(case, section, None), name, 0.0)
        with_overrides(case, {key: current})   # an unknown key raises ParameterError
    if not (low < high) or not tol > 0 or n_scan < 2:
        critical_value(case, critical_key, low, high, tol, n_scan, scale)  # raises, naming it
    params = {"fixed_key": fixed_key, "critical_key": critical_key, "low": float(low),
              "high": float(high), "tol": float(tol), "n_scan": int(n_scan), "scale": scale}
    executor = SerialExecutor() if executor is None else executor
    out: dict[int, CriticalValue] = {}
    for res in executor.map_unordered(_indexed_task, range(len(values)), case, params, values):
        k = res.task
        if res.error is not None:
            nan = float("nan")
            out[k] = CriticalValue(fixed_key, values[k], critical_key, "error", nan, nan, nan,
                                   tol, None, 0, 0, res.error)
        else:
            out[k] = res.result
    return [out[k] for k in range(len(values))]


def _indexed_task(case: Case, params: dict, values: list, k: int) -> CriticalValue:
    return _boundary_task(case, params, values[k])
