"""EMT kernel steps of the PLL types of :mod:`dfiglab.pll` (numba, first-class functions).

Each PLL type gives two functions, compiled eagerly with the signatures below so that the
kernel :func:`dfiglab.emt.kernels.run_samples` takes them as arguments (one cached kernel for
every PLL type; a new type compiles only its own two steps):

``rhs(y, vsd, vsq, p, dy) -> 0.0`` (:data:`RHS_SIGNATURE`)
    Inside the plant's RK4: set ``dy`` of the PLL states ``Y_THETA`` (angle offset from the
    omega_1 frame [rad]) and ``Y_XPLL``, ``Y_XPLL2``, ``Y_XPLL3`` (loop-filter states) from the
    continuous PCC voltage (vsd, vsq) in the omega_1 frame [p.u.]; zeros for a PLL that
    only updates at the control samples.
``sample(y, vq_c, vsd, vsq, p, ts) -> dw`` (:data:`SAMPLE_SIGNATURE`)
    At each control sample t_k, after the controller used theta_k: ``vq_c`` is the measured
    v_sq in the PLL frame, (vsd, vsq) the PCC voltage v_s(t_k^-) [p.u.]. Return the PLL
    frequency deviation omega_pll - omega_1 [rad/s] at t_k and apply the discrete update
    for t_{k+1} (nothing for a continuous PLL).

The PLL's parameters are ``p[P_PLL0 : P_PLL0 + N_PLL_P]``, filled from
:meth:`dfiglab.pll.PllModel.kernel_params` (the built-ins: K_p, K_i of eq. (7)).
"""

from __future__ import annotations

import math

from numba import types

from dfiglab.emt.jit import jit
from dfiglab.emt.layout import P_PLL0, Y_THETA, Y_XPLL, Y_XPLL2, Y_XPLL3

__all__ = ["RHS_SIGNATURE", "SAMPLE_SIGNATURE", "srf_continuous_rhs", "no_rhs",
           "no_sample_update", "srf_forward_euler_sample", "wrap_angle"]

_vec = types.float64[::1]
RHS_SIGNATURE = types.float64(_vec, types.float64, types.float64, _vec, _vec)
SAMPLE_SIGNATURE = types.float64(_vec, types.float64, types.float64, types.float64, _vec,
                                 types.float64)


@jit()
def wrap_angle(x):
    """x wrapped to [-pi, pi) [rad] (identity there)."""
    return x - 2.0 * math.pi * math.floor((x + math.pi) / (2.0 * math.pi))


@jit(RHS_SIGNATURE)
def srf_continuous_rhs(y, vsd, vsq, p, dy):
    """Analog SRF-PLL (eq. (7) large signal): d theta/dt = K_p v_q^c + x, dx/dt = K_i v_q^c."""
    th = y[Y_THETA]
    vq_c = -math.sin(th) * vsd + math.cos(th) * vsq
    dy[Y_THETA] = p[P_PLL0] * vq_c + y[Y_XPLL]
    dy[Y_XPLL] = p[P_PLL0 + 1] * vq_c
    dy[Y_XPLL2] = 0.0
    dy[Y_XPLL3] = 0.0
    return 0.0


@jit(RHS_SIGNATURE)
def no_rhs(y, vsd, vsq, p, dy):
    """A PLL that only changes at the samples: no continuous dynamics."""
    dy[Y_THETA] = 0.0
    dy[Y_XPLL] = 0.0
    dy[Y_XPLL2] = 0.0
    dy[Y_XPLL3] = 0.0
    return 0.0


@jit(SAMPLE_SIGNATURE)
def no_sample_update(y, vq_c, vsd, vsq, p, ts):
    """Continuous SRF-PLL at a sample: omega_pll - omega_1 = K_p v_q^c + x, no update."""
    return p[P_PLL0] * vq_c + y[Y_XPLL]


@jit(SAMPLE_SIGNATURE)
def srf_forward_euler_sample(y, vq_c, vsd, vsq, p, ts):
    """Digital SRF-PLL, forward Euler (the angle of t_{k+1} uses v_sq of t_k)."""
    dw = p[P_PLL0] * vq_c + y[Y_XPLL]
    y[Y_THETA] = wrap_angle(y[Y_THETA] + ts * dw)
    y[Y_XPLL] += ts * p[P_PLL0 + 1] * vq_c
    return dw
