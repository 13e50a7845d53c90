"""Array layout of the network EMT kernel (plain integers, no numba).

The turbines reuse the single-turbine layout (:mod:`dfiglab.emt.layout`): one row of ``P``,
``Y``, ``CTRL`` per turbine with the ``P_*``, ``Y_*``, ``C_*`` slots, packed by
:func:`dfiglab.emt.model.pack_params` with a zero grid (the network is the grid), and its
record rows hold the ``R_*`` columns. The network adds the tables below.
"""

# --- branch integer table br_i (n_branch, 3) ----------------------------------------------
BI_A, BI_B, BI_SRC = range(3)
"""from bus, to bus (-1: ground), index into the source EMF table (-1: not a source)."""
N_BI = 3

# --- branch float table br_f (n_branch, 5) ------------------------------------------------
BF_COEF_A, BF_R, BF_G, BF_ELAST, BF_CLOSED = range(5)
"""1/t (the ratio's side), R [p.u.], 1/L [1/(p.u. s)], 1/C of a series capacitor [p.u./s]
(0: none or bypassed), 1.0 closed / 0.0 open."""
N_BF = 5

# --- bus table bus_f (n_bus, 1) and the algebraic index bus_alg (n_bus,) ------------------
BUS_CINV = 0
"""1/C of the bus's shunt capacitance [1/(p.u. s)]; 0: no capacitance (an algebraic bus)."""
N_BUSF = 1

# --- turbine integer table tb_i (n_turbine, 5) --------------------------------------------
TI_BUS, TI_PLL, TI_ON, TI_GSC, TI_PLL_G = range(5)
"""bus index, PLL slot (0..N_PLL_SLOTS - 1, :mod:`dfiglab.emt.network.kernel`), 1 in
service / 0 tripped, 1 with the grid-side converter (its row then has the GSC slots of
:mod:`dfiglab.emt.layout`), the PLL slot of the GSC's own PLL (``gsc.pll = own``)."""
N_TI = 5
N_PLL_SLOTS = 3
"""Distinct PLL types one network kernel holds (the built-ins are three)."""

# --- network state xn: [i_branch (2 nb) | v_c (2 nb) | v_bus (2 n_bus)] --------------------
# offsets are computed from the sizes: i at 2 j, v_c at 2 (nb + j), v_bus at 2 (2 nb + n)

# --- status (info[0]) and element kinds (info[4]) -----------------------------------------
EK_TURBINE, EK_BUS, EK_BRANCH = range(3)
N_INFO = 6
"""info: status, samples kept, what failed (a state index or a Q_* code), sample of the
failure, element kind (EK_*), element index."""
