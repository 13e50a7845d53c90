"""Price of the GNC's local grids around the open-loop poles near the axis
(dfiglab.stability.nyquist, "Near-axis poles"), same run, three cases: the paper case (R_s
neglected: no near-axis pole, the price is the query), the paper case with R_s (the stator
path's stator-flux pole, -0.41 1/s, searched once per case) and the GSC case of docs/gsc.md
with its DC-loop pair +0.06 +- 37.2j 1/s. "before": the near-axis query replaced by one that
gives nothing (the GNC of main); "after": as shipped. "first": a call with the near-axis
searches' caches cleared (the first GNC of a case; the open-loop count is cached in both);
"again": a repeated call. Best of 9 each.

Run: python benchmarks/bench_gnc_near_axis.py  (prints times, ratios and the counts)
"""

from timing import best_of

import dfiglab.stability.nyquist as nyquist
from dfiglab import PAPER_CASE, with_overrides
from dfiglab.devices import device, gsc
from dfiglab.devices.system import build_system

GSC_CASE = with_overrides(PAPER_CASE, {
    "gsc.enabled": True, "converter.delay_model": "pade", "converter.pade_order": 2,
    "pll.kp_pu": 1.0, "grid.scr": 4.85, "grid.x_over_r": 5.0, "operating.p_ref_pu": -0.255,
    "operating.q_ref_pu": 0.15, "model.include_stator_resistance": True,
    "gsc.l_f_pu": 0.432, "gsc.r_f_pu": 0.0135, "gsc.kp_i": 3.1, "gsc.ki_i": 0.0,
    "gsc.delay_samples": 0.0, "gsc.dc_time_constant_s": 0.02, "gsc.dc_kp": 0.02,
    "gsc.dc_ki": 60.0, "gsc.q_ref_pu": 0.155, "gsc.pll": "own", "gsc.pll_kp_pu": 1.1})
CASES = (("paper case", PAPER_CASE),
         ("paper case with R_s", with_overrides(PAPER_CASE, {"model.include_stator_resistance": True})),
         ("GSC near-axis pair", GSC_CASE))


def _first(sy):
    device._stator_flux_poles_dq.cache_clear()
    gsc._loop_near_axis_zeros.cache_clear()
    return nyquist.generalized_nyquist(sy.device, sy.grid)


def main() -> None:
    shipped = nyquist.near_axis_poles
    for name, case in CASES:
        sy = build_system(case)
        sy.device.open_loop_rhp_poles()                 # cached in both (as on main)
        row = {}
        for label, query in (("before", lambda *a, **k: ()), ("after", shipped)):
            nyquist.near_axis_poles = query
            g = _first(sy)
            row[label] = (best_of(lambda sy=sy: _first(sy), 9),
                          best_of(lambda sy=sy: nyquist.generalized_nyquist(sy.device, sy.grid), 9),
                          g.closed_loop_rhp_poles, g.f_hz.size)
        nyquist.near_axis_poles = shipped
        (b1, b2, zb, nb), (a1, a2, za, na) = row["before"], row["after"]
        print(f"{name:20s} first {b1 * 1e3:6.2f} -> {a1 * 1e3:6.2f} ms ({a1 / b1:5.2f}x), "
              f"again {b2 * 1e3:6.2f} -> {a2 * 1e3:6.2f} ms ({a2 / b2:5.2f}x); "
              f"Z {zb} -> {za}, points {nb} -> {na}")


if __name__ == "__main__":
    main()
