"""What-if: the rotor-side converter's decoupling feed-forward and the critical series
compensation (docs/turbine.md section 4c). Not a case option: a state-space experiment.

Real RSC current controllers add to the PI output the cross-coupling term
j w_sl sigma L_r i_r and the steady-state stator-flux EMF j w_sl (L_m/L_s) psi_s with
psi_s ~ v_s / (j w_1), both in the PLL frame (so they carry the PLL's rotation of the
measured i_r and v_s); the paper's controller (eq. (5)) has neither. This script adds them
as a feed-forward block to the paper model's state space (Pade delay, the blocks of
dfiglab.statespace) and bisects the critical k = X_C/X_L on the largest real part of the
closed-loop eigenvalues (0.2 %), SCR 2, X/R 10, for the paper's current gain and K_pI
printed 5 and 30 (about a minute):

    PYTHONPATH=src python examples/turbine_decoupling_whatif.py
"""

from __future__ import annotations

import numpy as np

from dfiglab import PAPER_CASE, with_overrides
from dfiglab import statespace as ss
from dfiglab.system import build_system, grid_of, system_case

J = np.array([[0.0, -1.0], [1.0, 0.0]])


def _feed_forward_block(case, op, terms: str, out: str) -> ss.Block:
    """v_out = v_pi + F_i i_r^c + F_v v_s^c with i_r^c = i_r + theta [I_rq0; -I_rd0],
    v_s^c = v_s + theta [V_sq0; -V_sd0] (PLL frame); F_i = w_sl sigma l_r J ("i"),
    F_v = (L_m/L_s)(w_sl/w_1) I ("v")."""
    m, wb = case.machine, case.bases.omega_rad_s
    wsl = 2 * np.pi * m.slip_frequency_hz
    f_i = wsl * m.sigma * (m.l_r_pu / wb) * J if "i" in terms else np.zeros((2, 2))
    f_v = (m.l_m_pu / m.l_s_pu) * (wsl / case.omega1) * np.eye(2) if "v" in terms \
        else np.zeros((2, 2))
    d = np.zeros((2, 7))
    d[:, 0:2] = np.eye(2)
    d[:, 2:4] = f_i
    d[:, 4:6] = f_v
    d[:, 6] = f_i @ [op.i_rq0, -op.i_rd0] + f_v @ [op.v_sq0, -op.v_sd0]
    inputs = ("v_pi_d", "v_pi_q", "i_r_d", "i_r_q", "v_s_d", "v_s_q", "theta")
    return ss.Block(np.zeros((0, 0)), np.zeros((0, 7)), np.zeros((2, 0)), d, (), inputs,
                    (f"{out}_d", f"{out}_q"), "current_loop")


def closed_loop_eigenvalues(case, terms: str) -> np.ndarray:
    """Eigenvalues of the paper model (no reshaping, no outer loops) + grid with the
    feed-forward ``terms`` ("", "i", "v" or "iv")."""
    grid = grid_of(case)
    case = system_case(case, grid)
    op = build_system(case).operating_point
    branch = grid.series_branch("state space")
    delay = ss._delay_block(case)
    out = "v_rot" if delay else "v_r"
    blocks = [ss.plant_block(case, True, grid=branch), ss._pll_block(case, op),
              ss._current_block(case, op, False, "v_pi"), _feed_forward_block(case, op, terms, out)]
    blocks += [delay] if delay else []
    a, *_ = ss.connect(blocks, ("v_g_d", "v_g_q"), ("i_s_d", "i_s_q"))
    return np.linalg.eigvals(a)


def critical_k(case, terms, low=1e-5, high=0.9, rel=2e-3):
    def unstable(k):
        c = with_overrides(case, {"grid.series_compensation": k})
        return closed_loop_eigenvalues(c, terms).real.max() > 1e-6
    if unstable(low):
        return 0.0
    if not unstable(high):
        return None
    while high / low > 1 + rel:
        mid = np.sqrt(low * high)
        low, high = (low, mid) if unstable(mid) else (mid, high)
    return high


if __name__ == "__main__":
    base = with_overrides(PAPER_CASE, {"grid.x_over_r": 10.0, "converter.delay_model": "pade"})
    print("| feed-forward | k_crit K_pI 15.75 (paper) | K_pI 5 | K_pI 30 |")
    print("|---|---|---|---|")
    for terms, label in (("", "none (the paper's eq. (5))"), ("i", "cross-coupling"),
                         ("v", "stator-flux EMF"), ("iv", "both")):
        ks = [critical_k(with_overrides(base, {"current_control.kp_printed": kp}), terms)
              for kp in (15.75, 5.0, 30.0)]
        print(f"| {label} | " + " | ".join(f"{k:.5f}" for k in ks) + " |", flush=True)
