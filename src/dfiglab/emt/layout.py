"""Array layout of the simulator's kernels (plain integers, no numba): state ``y``,
controller state ``ctrl``, parameters ``p``, record columns, status and divergence codes.
:mod:`dfiglab.emt.model` packs and unpacks the arrays by these names."""

# --- continuous state y -------------------------------------------------------------------
# fluxes, PLL angle and first loop-filter state, slip angle, two more PLL filter states,
# series-capacitor voltage (zero without one)
(Y_PSI_TD, Y_PSI_TQ, Y_PSI_RD, Y_PSI_RQ, Y_THETA, Y_XPLL, Y_THETA_SL, Y_XPLL2,
 Y_XPLL3, Y_VC_D, Y_VC_Q) = range(11)
N_Y = 11

# --- controller state ctrl ----------------------------------------------------------------
C_XI_D, C_XI_Q, C_F1, C_F2, C_VA_D, C_VA_Q = range(6)
N_CTRL = 6

# --- parameters p -------------------------------------------------------------------------
(P_W1, P_WSL, P_RS, P_RR, P_RG, P_LG, P_C11, P_C12, P_C22, P_VG, P_PHIG, P_PLL0, _P_PLL1,
 _P_PLL2, _P_PLL3, _P_PLL4, _P_PLL5, P_KP_I, P_KI_I, P_TS, P_IRD_REF, P_IRQ_REF, P_B0, P_B1,
 P_B2, P_A1, P_A2, P_G12, P_G22, P_VLIM, P_ITRIP, P_BOUND, P_NSUB, P_NDELAY, P_T_INJ, P_VGD,
 P_VGQ, P_VBOUND, P_FLUXBOUND, P_SBOUND, P_WBOUND, P_CINV, P_PLL_LOGAMP) = range(43)
N_P = 43
N_PLL_P = 6
"""PLL parameter slots p[P_PLL0 : P_PLL0 + N_PLL_P] (the built-ins use K_p, K_i)."""
P_KP_PLL, P_KI_PLL = P_PLL0, P_PLL0 + 1
# P_PLL_LOGAMP: 1.0 for a PLL type whose x2 (Y_XPLL2) is the log-amplitude estimate rho (the
# symmetrical PLL, ``PllModel.log_amplitude``): the PLL frame is then e^{-rho} e^{-j theta};
# 0.0 (every SRF-PLL) keeps the frame's amplitude factor exactly 1.0
# (kernels.pll_frame_gains).

# --- record columns (sync frame, at the sample instants t_k) ------------------------------
(R_VSD, R_VSQ, R_ISD, R_ISQ, R_IRD, R_IRQ, R_THETA, R_DW, R_THETA_SL, R_VRD, R_VRQ,
 R_VSQ_CTRL, R_G12, R_G22) = range(14)
N_REC = 14

# --- status codes -------------------------------------------------------------------------
ST_OK, ST_NONFINITE, ST_BOUND, ST_TRIP = 0, 1, 2, 3

# --- what went beyond its bound (info[2] with ST_BOUND; a state index with ST_NONFINITE) ----
(Q_IS, Q_IR, Q_VS, Q_PSI_T, Q_PSI_R, Q_S, Q_F_PLL, Q_CTRL) = range(100, 108)
