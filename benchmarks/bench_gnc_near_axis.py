"""Price of the GNC's local grids around the open-loop poles near the axis
(dfiglab.stability.nyquist, "Near-axis poles"), same run: the paper case (no near-axis pole
given: the price is the query) and the documented GSC case with a DC-loop pole pair
+0.06 +- 37.2j 1/s (two local grids), each with the local grids on and off
(``MAX_NEAR_AXIS_POLES = 0``), best of 7 after a warm-up call (the device's own pole count
and near-axis poles are cached per case, as in every GNC call after the first).

Run: python benchmarks/bench_gnc_near_axis.py  (prints times, ratios and the verdicts)
"""

from timing import best_of

import dfiglab.stability.nyquist as nyquist
from dfiglab import PAPER_CASE, with_overrides
from dfiglab.devices.system import build_system

GSC_CASE = with_overrides(PAPER_CASE, {
    "gsc.enabled": True, "converter.delay_model": "pade", "converter.pade_order": 2,
    "pll.kp_pu": 1.0, "grid.scr": 4.85, "grid.x_over_r": 5.0, "operating.p_ref_pu": -0.255,
    "operating.q_ref_pu": 0.15, "model.include_stator_resistance": True,
    "gsc.l_f_pu": 0.432, "gsc.r_f_pu": 0.0135, "gsc.kp_i": 3.1, "gsc.ki_i": 0.0,
    "gsc.delay_samples": 0.0, "gsc.dc_time_constant_s": 0.02, "gsc.dc_kp": 0.02,
    "gsc.dc_ki": 60.0, "gsc.q_ref_pu": 0.155, "gsc.pll": "own", "gsc.pll_kp_pu": 1.1})


def _run(case, max_poles: int):
    nyquist.MAX_NEAR_AXIS_POLES = max_poles
    sy = build_system(case)
    g = nyquist.generalized_nyquist(sy.device, sy.grid)      # warm-up (cached counts)
    t = best_of(lambda: nyquist.generalized_nyquist(sy.device, sy.grid), 7)
    return t, g


def main() -> None:
    default = nyquist.MAX_NEAR_AXIS_POLES
    for name, case in (("paper case", PAPER_CASE), ("GSC near-axis pair", GSC_CASE)):
        t_off, g_off = _run(case, 0)
        t_on, g_on = _run(case, default)
        print(f"{name:20s} local grids off {t_off * 1e3:7.1f} ms (Z = {g_off.closed_loop_rhp_poles}, "
              f"{g_off.f_hz.size} points), on {t_on * 1e3:7.1f} ms (Z = {g_on.closed_loop_rhp_poles}, "
              f"{g_on.f_hz.size} points): ratio {t_on / t_off:.3f} (goal <= 1.10 for the paper case)")
    nyquist.MAX_NEAR_AXIS_POLES = default


if __name__ == "__main__":
    main()
