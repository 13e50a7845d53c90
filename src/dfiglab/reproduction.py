"""The paper's published numbers and dfiglab's values for them (Sections III-B, IV, Table II).

Computation only: this module returns plain data; ``dfiglab.report`` writes files and
``dfiglab.plots`` draws. The published values are the transcription shipped as package data
(``data/published_values.csv``), one row per number with its operating conditions.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import asdict, dataclass
from importlib import resources

import numpy as np

from dfiglab.operating import NoOperatingPointError
from dfiglab.params import PAPER_CASE, Case, with_overrides
from dfiglab.stability import assess

__all__ = ["PublishedValue", "published_values", "published_overrides", "case_for", "Comparison", "compare",
           "compare_all", "KP_CRITICAL_SEARCH"]


@dataclass(frozen=True)
class PublishedValue:
    """One published intersection (frequency, phase difference) and its conditions."""

    source: str
    method: str          # none | gz1 | gz2 | reshaped (method not stated)
    case: str
    p_ref_pu: float
    q_ref_pu: float
    rotor_frequency_hz: float
    leakage_scale: float
    scr: float
    kp_pll_pu: float
    f_hz: float
    phase_difference_deg: float
    note: str

    @property
    def key(self) -> str:
        return f"{self.source}|{self.method}|{self.case}"


def published_values() -> list[PublishedValue]:
    """All rows of the shipped transcription of the paper's numbers."""
    text = resources.files("dfiglab").joinpath("data/published_values.csv").read_text()
    out = []
    for r in csv.DictReader(io.StringIO(text)):
        out.append(PublishedValue(
            r["source"], r["method"], r["case"], float(r["p_ref_pu"]), float(r["q_ref_pu"]),
            float(r["rotor_frequency_hz"]), float(r["leakage_scale"]), float(r["scr"]),
            float(r["kp_pll_pu"]), float(r["f_hz"]), float(r["phase_difference_deg"]), r["note"]))
    return out


def published_overrides(pv: PublishedValue, base: Case = PAPER_CASE) -> dict[str, float]:
    """Dotted-key values a published row fixes (leakage_scale scales both leakages of
    ``base``); the reshaping method is not included."""
    m = base.machine
    return {"operating.p_ref_pu": pv.p_ref_pu, "operating.q_ref_pu": pv.q_ref_pu,
            "machine.rotor_frequency_hz": pv.rotor_frequency_hz,
            "machine.l_ls_pu": m.l_ls_pu * pv.leakage_scale,
            "machine.l_lr_pu": m.l_lr_pu * pv.leakage_scale,
            "grid.scr": pv.scr, "pll.kp_pu": pv.kp_pll_pu}


def case_for(pv: PublishedValue, base: Case = PAPER_CASE) -> Case:
    """The dfiglab case for a published row (leakage_scale scales both leakages)."""
    return with_overrides(base, published_overrides(pv, base))


@dataclass(frozen=True)
class Comparison:
    """Paper vs dfiglab for one published row. ``f_hz``/``phase_deg`` are NaN when dfiglab
    has no value (``status`` says why: no operating point, no intersection)."""

    source: str
    method: str
    case: str
    paper_f_hz: float
    paper_phase_deg: float
    f_hz: float
    phase_deg: float
    stable: bool | None
    status: str
    reshaping_used: str

    @property
    def df_hz(self) -> float:
        return self.f_hz - self.paper_f_hz

    @property
    def dphase_deg(self) -> float:
        return self.phase_deg - self.paper_phase_deg

    def as_dict(self) -> dict:
        d = asdict(self)
        d.update(df_hz=self.df_hz, dphase_deg=self.dphase_deg)
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in d.items()}


def compare(pv: PublishedValue, base: Case = PAPER_CASE) -> Comparison:
    """dfiglab's principal positive-sequence intersection for a published row.

    Rows whose method is "reshaped" (Sec. IV, Fig. 8: method not stated) use G_z1.
    """
    mode = "gz1" if pv.method == "reshaped" else pv.method
    try:
        a = assess(case_for(pv, base), mode)
    except NoOperatingPointError as exc:
        return Comparison(pv.source, pv.method, pv.case, pv.f_hz, pv.phase_difference_deg,
                          math.nan, math.nan, None, f"no operating point: {exc}", mode)
    it = a.principal("positive")
    if it is None:
        return Comparison(pv.source, pv.method, pv.case, pv.f_hz, pv.phase_difference_deg,
                          math.nan, math.nan, a.stable, "no intersection above f_1", mode)
    return Comparison(pv.source, pv.method, pv.case, pv.f_hz, pv.phase_difference_deg,
                      it.f_hz, it.phase_difference_deg, a.stable, "ok", mode)


def compare_all(base: Case = PAPER_CASE) -> list[Comparison]:
    return [compare(pv, base) for pv in published_values()]


KP_CRITICAL_SEARCH = (1.0, 6.0)
"""Bracket [p.u.] for the critical K_pPLL search of the rated case."""


def critical_kp(base: Case = PAPER_CASE, reshaping: str = "none",
                bracket: tuple[float, float] = KP_CRITICAL_SEARCH, tol: float = 1e-3) -> float:
    """Smallest K_pPLL [p.u.] in ``bracket`` at which the GNC verdict turns unstable, to
    within ``tol`` / 2 (bisection by :func:`dfiglab.boundary.critical_value` on the GNC
    verdict alone; NaN unless the bracket is stable at its low end and unstable at its
    high end)."""
    from dfiglab.boundary import critical_value

    case = with_overrides(base, {"reshaping.mode": reshaping})
    cv = critical_value(case, "pll.kp_pu", *bracket, tol=tol / 2, n_scan=2)
    return cv.critical if cv.status == "found" and cv.stable_side == "below" else math.nan


def frequency_axis_fig3() -> np.ndarray:
    """Fig. 3 axis: 1 Hz .. 1 kHz on both sides of zero (alpha-beta), avoiding 2 f_1."""
    pos = np.geomspace(1.0, 1000.0, 601)
    pos = pos[np.abs(pos - 100.0) > 1e-3]
    return np.concatenate([-pos[::-1], pos])
