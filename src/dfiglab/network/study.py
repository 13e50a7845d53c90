"""The farm study of docs/networks.md: is the single aggregated turbine right about the
critical series compensation and the mode frequency of a farm whose turbines run at
different wind speeds, and where does it go wrong?

* :func:`aggregate_network`: the farm as published studies model it, one turbine of
  ``count = N`` behind the equivalent collector impedance of equal losses,
  ``Z_eq = sum_b |I_b|^2 Z_b / |I_total|^2`` over the collector branches (load-flow currents;
  for identical turbines on a string of segments Z_1..Z_M this is the classical
  ``sum_i i^2 Z_i / M^2``), with the collector's shunt capacitance lumped at its bus and the
  power-weighted mean rotor frequency and set-point.
* :func:`critical_compensation`: the smallest series compensation of a line at which the
  network GNC turns unstable, by bisection (bounded), and the mode there (state space,
  rightmost eigenvalue by :func:`~dfiglab.network.sparse_modes.least_damped_modes`, the
  same Pade model) with the turbines' participation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dfiglab.network.elements import Bus, Line, Network, Turbine, per_unit_branches
from dfiglab.network.loadflow import load_flow
from dfiglab.network.nodal import build_network_system, radial_order
from dfiglab.network.sparse_modes import least_damped_modes
from dfiglab.network.stability import network_gnc
from dfiglab.network.statespace import network_model
from dfiglab.params import ParameterError, with_overrides

__all__ = ["aggregate_network", "critical_compensation", "CriticalCompensation",
           "with_compensation", "study_variants", "farm_study", "STUDY_UPDATES"]

STUDY_UPDATES = {"converter.delay_model": "pade"}
"""The study's turbines use the Pade delay, so that the GNC and the eigenvalues are one model."""


def with_compensation(net: Network, line: str, k: float) -> Network:
    """``net`` with ``line``'s series compensation set to k."""
    lines = tuple(replace(ln, series_compensation=k) if ln.name == line else ln
                  for ln in net.lines)
    if lines == net.lines and not any(ln.name == line for ln in net.lines):
        raise ParameterError(f"line.{line}: no such line")
    return replace(net, lines=lines)


def _subtree(net: Network, pcc: str) -> set[int]:
    pu = per_unit_branches(net)
    order = radial_order(pu)
    if order is None:
        raise ParameterError("aggregate: the collector must be radial")
    parent = dict(order)
    root = net.bus_index()[pcc]
    out = set()
    for k in parent:
        j = k
        while j >= 0:
            if j == root:
                out.add(k)
                break
            j = parent[j]
    return out


def aggregate_network(net: Network, pcc: str = "mv") -> Network:
    """One turbine of count N behind the equal-loss collector impedance (module docstring)."""
    lf = load_flow(net)
    pu = per_unit_branches(net)
    below = _subtree(net, pcc)
    k_pcc = net.bus_index()[pcc]
    i_tot = 0j
    loss = 0j
    w1 = pu.omega1
    c_sum = sum(pu.c_bus[k] for k in below if k != k_pcc)
    for br in pu.branches:
        if br.b >= 0 and br.a in below and br.b in below:
            i = (lf.voltages[br.a] / br.ratio - lf.voltages[br.b]) / br.impedance(1j * w1)
            loss += abs(i) ** 2 * br.impedance(1j * w1)
    act = net.active_turbines
    for t in act:
        v = lf.voltages[net.bus_index()[t.bus]]
        s = complex(t.case.operating.p_ref_pu, t.case.operating.q_ref_pu) \
            * t.count * t.s_rated_mva / net.s_base_mva
        i_tot += np.conj(s / v)
    z_eq = loss / abs(i_tot) ** 2
    n = sum(t.count for t in act)
    w = np.array([t.count * abs(t.case.operating.p_ref_pu) for t in act])
    w = w / w.sum() if w.sum() > 0 else np.full(len(act), 1 / len(act))
    f_r = float(np.dot(w, [t.case.machine.rotor_frequency_hz for t in act]))
    p = float(np.mean([t.case.operating.p_ref_pu for t in act]))
    q = float(np.mean([t.case.operating.q_ref_pu for t in act]))
    first = act[0]
    case = with_overrides(first.case, {"machine.rotor_frequency_hz": round(f_r, 9),
                                       "operating.p_ref_pu": p, "operating.q_ref_pu": q})
    vb = next(b.v_base_kv for b in net.buses if b.name == pcc)
    z_b = vb ** 2 / net.s_base_mva
    keep_bus = [b for k, b in enumerate(net.buses) if k not in below or k == k_pcc]
    keep = {b.name for b in keep_bus}
    lines = [ln for ln in net.lines if ln.from_bus in keep and ln.to_bus in keep]
    # c_uf_per_km of the equivalent: the collector's total shunt C, split as a pi section
    c_uf = 2 * c_sum / z_b * 1e6 if c_sum else 0.0
    lines.append(Line("collector_eq", pcc, "agg", 1.0, z_eq.real * z_b,
                      max(z_eq.imag, 1e-9) * z_b, c_uf))
    return replace(net, name=f"{net.name}_aggregate", buses=(*keep_bus, Bus("agg", vb)),
                   lines=tuple(lines),
                   shunts=tuple(s for s in net.shunts if s.bus in keep),
                   filters=tuple(f for f in net.filters if f.bus in keep),
                   transformers=tuple(t for t in net.transformers
                                      if t.from_bus in keep and t.to_bus in keep),
                   turbines=(Turbine("aggregate", "agg", case, n, True, first.case_ref,
                                     {**first.overrides,
                                      "machine.rotor_frequency_hz": f_r}),))


@dataclass(frozen=True)
class CriticalCompensation:
    """``k_critical`` (None: stable up to ``k_max``; 0: unstable without compensation),
    the bisection bracket, and the mode just above it: ``mode_per_s`` (dq) and its
    alpha-beta frequency [Hz], with the turbines' participation (state space)."""

    k_critical: float | None
    bracket: tuple[float, float]
    mode_per_s: complex | None
    mode_ab_hz: float | None
    turbines: dict[str, float]

    def as_dict(self) -> dict:
        return {"k_critical": self.k_critical, "bracket": list(self.bracket),
                "mode_real_per_s": None if self.mode_per_s is None else self.mode_per_s.real,
                "mode_alphabeta_hz": self.mode_ab_hz,
                "turbine_participation": self.turbines}


def _stable(net: Network, line: str, k: float) -> bool:
    nsys = build_network_system(with_compensation(net, line, k), STUDY_UPDATES)
    return network_gnc(nsys).stable


def critical_compensation(net: Network, line: str = "export", k_max: float = 0.9,
                          tol: float = 1e-5, max_steps: int = 22) -> CriticalCompensation:
    """Smallest k of ``line`` with a closed-loop RHP pole (GNC), to ``tol`` (bisection,
    at most ``max_steps`` GNC evaluations after the two ends)."""
    if not _stable(net, line, 0.0):
        lo, hi = 0.0, 0.0
    elif _stable(net, line, k_max):
        return CriticalCompensation(None, (k_max, k_max), None, None, {})
    else:
        lo, hi = 0.0, k_max
        for _ in range(max_steps):
            if hi - lo <= tol:
                break
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _stable(net, line, mid) else (lo, mid)
    nsys = build_network_system(with_compensation(net, line, hi), STUDY_UPDATES)
    # the rightmost mode (least_damped_modes: every eigenvalue of its strip, the dense QZ
    # for a small model); just above the boundary it is near the axis, inside the strip
    md = least_damped_modes(network_model(nsys), n_modes=1).modes
    lam = md.eigenvalues
    k = 0
    own = md.shares(k, "owners")
    tb = {name.split(".", 1)[1]: v for name, v in own.items() if name.startswith("turbine.")}
    tot = sum(tb.values()) or 1.0
    tb = dict(sorted(((n, v / tot) for n, v in tb.items()), key=lambda kv: -kv[1]))
    return CriticalCompensation(0.5 * (lo + hi), (lo, hi), complex(lam[k]),
                                float(lam[k].imag / (2 * math.pi) + nsys.f1_hz), tb)


def _set_turbines(net: Network, fn) -> Network:
    return replace(net, turbines=tuple(fn(t) for t in net.turbines))


def _with_rotor(t: Turbine, f_r: float) -> Turbine:
    return replace(t, case=with_overrides(t.case, {"machine.rotor_frequency_hz": f_r}))


def study_variants(net: Network, line: str = "export") -> dict[str, Network]:
    """The farm and the four variants of the study: every turbine at the fastest one's
    rotor frequency (``uniform``), the spread of rotor frequencies x4 (``wide_spread``),
    every line but ``line`` 5x longer (``long_collector``), the slower half of the turbines
    switched off (``half_off``)."""
    act = net.active_turbines
    f = {t.name: t.case.machine.rotor_frequency_hz for t in act}
    f_top = max(f.values())
    slow = sorted(act, key=lambda t: (f[t.name], t.name))[:len(act) // 2]
    off = {t.name for t in slow}
    return {
        "farm": net,
        "uniform": _set_turbines(net, lambda t: _with_rotor(t, f_top) if t.in_service else t),
        "wide_spread": _set_turbines(net, lambda t: _with_rotor(
            t, max(5.0, f_top - 4 * (f_top - f[t.name]))) if t.in_service else t),
        "long_collector": replace(net, lines=tuple(
            ln if ln.name == line else replace(ln, length_km=5 * ln.length_km)
            for ln in net.lines)),
        "half_off": _set_turbines(net, lambda t: replace(t, in_service=False)
                                  if t.name in off else t),
    }


def farm_study(net: Network, line: str = "export", pcc: str = "mv") -> list[dict]:
    """For the farm and each variant: the critical compensation of ``line`` and the mode
    there, of the full network and of its aggregate, and the relative differences."""
    rows = []
    for name, variant in study_variants(net, line).items():
        full = critical_compensation(variant, line)
        agg = critical_compensation(aggregate_network(variant, pcc), line)
        row = {"variant": name, "turbines": len(variant.active_turbines),
               "full": full.as_dict(), "aggregate": agg.as_dict()}
        if full.k_critical and agg.k_critical:
            row["k_error"] = agg.k_critical / full.k_critical - 1.0
        if full.mode_ab_hz is not None and agg.mode_ab_hz is not None:
            row["mode_error_hz"] = agg.mode_ab_hz - full.mode_ab_hz
        rows.append(row)
    return rows
