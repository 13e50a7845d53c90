"""EMT kernel step of the rotor-side decoupling feed-forward (``current_control.decoupling``;
docs/turbine.md eq. (F1), :mod:`dfiglab.devices.decoupling`, docs/simulator.md).

A plain numba function that the time loop of :mod:`dfiglab.emt.kernels` calls at each
control sample t_k, only in the kernel specialised with it (``p[P_DEC]`` = 1): with
``current_control.decoupling = "none"`` the kernel never calls it and the PI output is the
converter voltage, bit for bit as before.

At the control sample t_k, from the samples the current PI takes (the same order of
operations as the small-signal model of eq. (F2), where the feed-forward shares the PI's
path through the delay G_d): the rotor current i_r(t_k) and the PCC voltage v_s(t_k^-)
(left limit, with the converter voltage of the previous interval), both rotated into the
PLL frame of t_k (angle theta_k, amplitude factor of
:func:`dfiglab.emt.kernels.pll_frame_gains`)::

    v_rot,k = PI_k(e_k) + F_i i_r^c(t_k) + F_v v_s^c(t_k^-)              (eq. (F1))
    F_i = w_sl0 sigma l_r J,   F_v = (L_m / L_s)(w_sl0 / w_1) I

with the gains at the operating point's slip (as :func:`dfiglab.devices.decoupling.feed_forward_matrices`:
the analytical model holds them fixed, also with the drive train), i_r^c without the
reshaping branch's output (eq. (F2) reads G^i, not G^i - G_z). The sum is what the
optional voltage limit (``SimOptions.voltage_limit_pu``) clips, and it is frozen in the PLL
frame of t_k and applied n_delay samples later, as the PI's output alone is without it.

The PI integrator starts at V_r0 - F_i I_r0 - F_v V_s0 (:func:`integrator_start`), so
the operating point is the sampled system's equilibrium as without the feed-forward.

The sample v_s(t_k^-) is the left limit of a voltage that steps at every hold update
(docs/scan.md, Finding 1); the analytical model reads that sample too, eq. (F2')
(:func:`dfiglab.devices.decoupling.sample_feedthrough`): with eq. (F2) alone, which read
the continuous v_s, the EMT's critical series compensation was +0.3 % at the paper's current
PI and +1.2 % at K_pI 5 against the GNC, with eq. (F2') +0.13 % on both (docs/turbine.md
section 6c).
"""

from __future__ import annotations

import numpy as np

from dfiglab.emt.jit import jit
from dfiglab.emt.layout import P_DEC, P_DEC_FI, P_DEC_FV

__all__ = ["feed_forward", "pack_decoupling", "integrator_start"]


@jit()
def feed_forward(p, ird_c, irq_c, vsd_c, vsq_c):
    """The feed-forward (d, q) of eq. (F1) [p.u. rotor voltage] in the PLL frame: F_i i_r^c +
    F_v v_s^c with F_i = ``p[P_DEC_FI]`` J, F_v = ``p[P_DEC_FV]`` I.

    Parameters
    ----------
    p : the kernel's parameter array (slots ``P_DEC_FI``, ``P_DEC_FV``).
    ird_c, irq_c : the measured rotor current at t_k in the PLL frame [p.u.].
    vsd_c, vsq_c : the measured PCC voltage at t_k^- in the PLL frame [p.u.].
    """
    fi, fv = p[P_DEC_FI], p[P_DEC_FV]
    return -fi * irq_c + fv * vsd_c, fi * ird_c + fv * vsq_c


def pack_decoupling(case, p: np.ndarray) -> None:
    """The decoupling slots of ``p``: ``P_DEC`` = 1 and the scalar gains of F_i, F_v
    (:func:`dfiglab.devices.decoupling.feed_forward_matrices`); left 0 with decoupling = "none"."""
    from dfiglab.devices.decoupling import decoupled, feed_forward_matrices

    if not decoupled(case):
        return
    f_i, f_v = feed_forward_matrices(case)
    p[P_DEC] = 1.0
    p[P_DEC_FI] = f_i[1, 0]          # F_i = f J, J = [[0, -1], [1, 0]]
    p[P_DEC_FV] = f_v[0, 0]


def integrator_start(p: np.ndarray, op) -> complex:
    """The feed-forward at the operating point, F_i I_r0 + F_v V_s0 (PLL frame = the
    operating point's dq frame) [p.u.]: the PI integrator holds V_r0 minus this; 0 without
    the decoupling (``p[P_DEC]`` = 0)."""
    if p[P_DEC] == 0.0:
        return 0j
    step = getattr(feed_forward, "py_func", feed_forward)     # plain Python, the same code
    d, q = step(p, op.i_rd0, op.i_rq0, op.v_sd0, op.v_sq0)
    return complex(d, q)
