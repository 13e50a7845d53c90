"""Grid impedance (issue 3 item 1) and the reshaping kernels of eqs. (11)-(14): identities."""

import numpy as np
import pytest

from dfiglab.grid import grid_impedance_alphabeta, grid_impedance_dq, grid_rl
from dfiglab.operating import operating_point
from dfiglab.params import with_overrides
from dfiglab.reshaping import _q_column_kernel, compensation_dq, g_hpf, gz_dq


@pytest.mark.parametrize("xr", [float("inf"), 5.0])
def test_grid_alphabeta_is_diagonal_with_shifted_second_channel(paper, xr):
    # modified sequence: diag(R + sL, R + (s - 2 j w1) L), i.e. Z_g22 = Z_g(s - 2 j w1)
    c = with_overrides(paper, {"grid.x_over_r": xr, "grid.scr": 3.0})
    f = np.array([-300.0, -14.0, 7.0, 114.0, 950.0])
    z = grid_impedance_alphabeta(c, f).values
    r, l_g = grid_rl(c)
    s = 2j * np.pi * f
    np.testing.assert_allclose(z[:, 0, 0], r + s * l_g, rtol=1e-12)
    np.testing.assert_allclose(z[:, 1, 1], r + (s - 2j * c.omega1) * l_g, rtol=1e-12)
    assert np.max(np.abs(z[:, 0, 1])) < 1e-15 and np.max(np.abs(z[:, 1, 0])) < 1e-15


def test_grid_magnitude_is_one_over_scr_at_f1(paper):
    c = with_overrides(paper, {"grid.scr": 4.0, "grid.x_over_r": 7.0})
    z = grid_impedance_dq(c, [0.0]).values[0]       # dq DC = the fundamental
    assert abs(complex(z[0, 0], z[1, 0])) == pytest.approx(0.25, rel=1e-12)
    assert z[1, 0].real / z[0, 0].real == pytest.approx(7.0, rel=1e-12)


def test_gz1_kernel_is_hpf_times_double_integrator(kp257):
    # eq. (12)-(13) as printed, G_HPF (K_p s + K_i)/s^2, equals the simplified kernel
    s = 2j * np.pi * np.geomspace(0.1, 2000, 200)
    kp, ki = kp257.pll_gains
    printed = g_hpf(kp257, s) * (kp * s + ki) / s**2
    np.testing.assert_allclose(_q_column_kernel(kp257, s, "gz1"), printed, rtol=1e-10)


def test_gz2_is_gz1_without_ki_and_first_order(kp257):
    # eq. (14): K_p/(s + w_HPF) = s/(s + w_HPF) * K_p/s
    s = 2j * np.pi * np.geomspace(0.1, 2000, 50)
    kp, _ = kp257.pll_gains
    w = 2 * np.pi * kp257.reshaping.hpf_cutoff_hz
    np.testing.assert_allclose(_q_column_kernel(kp257, s, "gz2"), s / (s + w) * kp / s,
                               rtol=1e-12)


def test_ideal_gz_cancels_g_pll_i_exactly(kp257):
    # eq. (11): G_z (I - G_PLL^v) = G_PLL^i, computed both ways
    from dfiglab.admittance import pll_matrices
    op = operating_point(kp257)
    s = 2j * np.pi * np.geomspace(0.5, 1000, 80)
    gv, gi, _ = pll_matrices(kp257, op, s)
    direct = gz_dq(kp257, op, s, "ideal") @ (np.eye(2) - gv)
    np.testing.assert_allclose(direct, gi, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(compensation_dq(kp257, op, s, "ideal"), gi, rtol=1e-9, atol=1e-12)
