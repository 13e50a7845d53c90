"""EMT kernel steps of the rotor-side converter's outer loops (``outer.enabled``;
docs/turbine.md eqs. (T1)-(T3), docs/simulator.md "Outer loops").

Plain numba functions that the time loop of :mod:`dfiglab.emt.kernels` calls at each
control sample t_k, only in the kernel specialised with them (``p[P_OUTER]`` = 1): without
the outer loops the kernel never calls them and the rotor current references stay the
operating point's, bit for bit as before.

Discrete controller at the control sample rate, like the current PI: from the samples the
current controller takes, v_s(t_k^-) and i_s(t_k) (w1 frame; P and Q do not depend on the
frame), the deviations of eq. (T2)::

    m_P = P - P_0,                          P = Re(v_s i_s*)
    m_Q = Q_0 - Q  (or |v_s| - |v_s0|),     Q = Im(v_s i_s*)

through the first-order filter F = 1/(1 + s/w_f) and the PI K_p + K_i/s of eq. (T1), both
by the Tustin (bilinear) rule, the current PI's::

    x_k = b0 m_k + f_k,   f_{k+1} = b0 m_k + a x_k,   b0 = c/(1 + c), a = (1 - c)/(1 + c),
    c = w_f T_s / 2;
    u_k = (K_p + K_i T_s / 2) x_k + z_k,   z_{k+1} = z_k + K_i T_s x_k;
    i_ref,k = i_r0 + u_k   (PLL frame, d: P loop, q: Q or |v_s| loop)

The operating point's rotor current i_r0 is the feed-forward, so every state starts at 0
at the steady state (no start-up transient). At the outer loops' frequencies (below ~30
Hz, w T_s < 0.02 at T_s = 100 us) the Tustin rule's error against the continuous K(s) F(s)
of the analytical model is below 1e-4 relative; the half-sample lag of v_s(t_k^-) on the
converter-driven part of v_s (docs/scan.md) below 0.6 deg at 30 Hz.
"""

from __future__ import annotations

import math

from dfiglab.emt.jit import jit
from dfiglab.emt.layout import (
    C_OF_P,
    C_OF_Q,
    C_OZ_P,
    C_OZ_Q,
    P_IRD_REF,
    P_IRQ_REF,
    P_O_P0,
    P_O_Q0,
    P_O_VMODE,
    P_OF_A,
    P_OF_B0,
    P_OKI_P,
    P_OKI_Q,
    P_OKP_P,
    P_OKP_Q,
    P_TS,
)

__all__ = ["outer_measurements", "tustin_lowpass", "tustin_pi", "outer_references"]


@jit()
def outer_measurements(p, vsd, vsq, isd, isq):
    """(m_P, m_Q) of eq. (T2), signed as the loops read them: P - P_0 and Q_0 - Q (or
    |v_s| - |v_s0| with ``P_O_VMODE`` = 1) [p.u.], from v_s, i_s in any one frame."""
    m_p = vsd * isd + vsq * isq - p[P_O_P0]
    if p[P_O_VMODE] != 0.0:
        m_q = math.sqrt(vsd * vsd + vsq * vsq) - p[P_O_Q0]
    else:
        m_q = p[P_O_Q0] - (vsq * isd - vsd * isq)
    return m_p, m_q


@jit()
def tustin_lowpass(ctrl, slot, m, b0, a):
    """One Tustin step of F = 1/(1 + s/w_f) (direct form II transposed, state
    ``ctrl[slot]``): returns the filtered x_k of the sample m_k."""
    x = b0 * m + ctrl[slot]
    ctrl[slot] = b0 * m + a * x
    return x


@jit()
def tustin_pi(ctrl, slot, x, kp, ki, ts):
    """One Tustin step of K_p + K_i/s (integrator ``ctrl[slot]``), the current PI's form."""
    u = (kp + 0.5 * ki * ts) * x + ctrl[slot]
    ctrl[slot] += ki * ts * x
    return u


@jit()
def outer_references(p, ctrl, vsd, vsq, isd, isq, p_ref):
    """The rotor current references (d, q) in the PLL frame at t_k: the operating point's
    plus the outer PIs' outputs on the filtered deviations (module docstring); ``p_ref``
    the deviation of the P loop's reference (the drive train's torque reference, eq.
    (D4), not filtered; 0 without it)."""
    m_p, m_q = outer_measurements(p, vsd, vsq, isd, isq)
    b0, a, ts = p[P_OF_B0], p[P_OF_A], p[P_TS]
    x_p = tustin_lowpass(ctrl, C_OF_P, m_p, b0, a)
    x_q = tustin_lowpass(ctrl, C_OF_Q, m_q, b0, a)
    u_d = tustin_pi(ctrl, C_OZ_P, x_p - p_ref, p[P_OKP_P], p[P_OKI_P], ts)
    u_q = tustin_pi(ctrl, C_OZ_Q, x_q, p[P_OKP_Q], p[P_OKI_Q], ts)
    return p[P_IRD_REF] + u_d, p[P_IRQ_REF] + u_q
