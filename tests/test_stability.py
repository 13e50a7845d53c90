"""GNC (eq. 15), equivalent SISO (eq. 16) and closed-loop poles: identities and cross-checks."""

import numpy as np
import pytest

from dfiglab.operating import NoOperatingPointError, operating_point
from dfiglab.params import with_overrides
from dfiglab.poles import characteristic, closed_loop_poles
from dfiglab.stability import (
    _siso_terms,
    assess,
    default_axis_hz,
    equivalent_siso,
    generalized_nyquist,
    intersections,
    loop_gain_alphabeta,
    track_eigenvalues,
    wrap_phase_deg,
)


def test_wrap_phase():
    assert wrap_phase_deg(180.9) == pytest.approx(180.9)
    assert wrap_phase_deg(-179.1) == pytest.approx(180.9)
    assert wrap_phase_deg(-95.0) == pytest.approx(265.0)


def test_eigen_tracking_is_continuous(kp257):
    g = generalized_nyquist(kp257)
    lam = g.eigenloci
    # wherever the assignment is well defined (steps small against the branch separation),
    # the tracked branches are the nearest-neighbour continuation: no jumps from sorting
    keep_cost = np.abs(np.diff(lam, axis=0)).sum(axis=1)
    swap_cost = np.abs(lam[1:] - lam[:-1, ::-1]).sum(axis=1)
    sep = np.abs(lam[:, 0] - lam[:, 1])
    defined = keep_cost < 0.5 * np.minimum(sep[1:], sep[:-1])
    assert defined.mean() > 0.5
    assert np.all(keep_cost[defined] <= swap_cost[defined])
    # and sorting by real part (what a naive code does) would jump
    naive = np.sort_complex(lam)
    naive_cost = np.abs(np.diff(naive, axis=0)).sum(axis=1)
    assert naive_cost.max() > keep_cost.max()


def test_eigenvalues_match_numpy(kp257, rng):
    f = rng.uniform(-500, 500, 64)
    f = np.sort(f[np.abs(f - 100) > 1] )
    L = loop_gain_alphabeta(kp257, f).values
    ours = np.sort_complex(track_eigenvalues(L).ravel())
    ref = np.sort_complex(np.linalg.eigvals(L).ravel())
    np.testing.assert_allclose(ours, ref, rtol=1e-9, atol=1e-12)


def test_gnc_count_independent_of_initial_grid(kp257):
    coarse = generalized_nyquist(kp257, f_hz=default_axis_hz(points_per_decade=8))
    fine = generalized_nyquist(kp257, f_hz=default_axis_hz(points_per_decade=200))
    assert coarse.encirclements == fine.encirclements == 2
    assert coarse.winding_residual_rad < 1e-6
    np.testing.assert_allclose(coarse.oscillation_hz, fine.oscillation_hz, atol=0.05)


def test_open_loop_is_stable(paper):
    # the GNC relies on P = 0: the rotor-current loop with delay is stable on its own
    assert generalized_nyquist(paper).open_loop_rhp_poles == 0


def test_open_loop_count_detects_an_unstable_current_loop(paper):
    # taken literally (15.75 p.u.) the current loop is unstable with the delay (notes)
    from dfiglab.stability import open_loop_rhp_poles
    c = with_overrides(paper, {"current_control.gain_basis": "referred"})
    assert open_loop_rhp_poles(c) > 0


def test_grid_resistance_indentation(paper):
    # with R_g > 0 the loop has axis poles at alpha-beta 0 and 2 f1 (R_s neglected); the
    # indented contour must still count correctly: compare with the pole search
    for kp in (1.0, 3.0):
        c = with_overrides(paper, {"grid.x_over_r": 20.0, "grid.scr": 2.2, "pll.kp_pu": kp})
        g = generalized_nyquist(c)
        assert g.winding_residual_rad < 1e-6
        assert g.closed_loop_rhp_poles == closed_loop_poles(c).rhp_count


def test_negative_sequence_is_the_mirror(kp257):
    # Z_neq(f) = conj(Z_peq(2 f1 - f)) by the real-signal symmetry of the modified sequence
    f = np.geomspace(110, 1500, 50)
    op = operating_point(kp257)
    zp, zgp, zn, zgn, _, _ = _siso_terms(kp257, op, f, "none")
    zp_m, zgp_m, _, _, _, _ = _siso_terms(kp257, op, 100 - f, "none")
    np.testing.assert_allclose(zn, np.conj(zp_m), rtol=1e-9)
    np.testing.assert_allclose(zgn, np.conj(zgp_m), rtol=1e-12)


def test_intersections_are_roots(kp257):
    for mode in ("none", "gz1", "gz2"):
        for it in intersections(kp257, reshaping=mode):
            f_ab = it.f_hz if it.sequence == "positive" else 100.0 - it.f_hz
            e = equivalent_siso(kp257, [f_ab], reshaping=mode)
            zeq, zg = (e.z_peq, e.z_pgeq) if it.sequence == "positive" else (e.z_neq, e.z_ngeq)
            assert abs(zeq[0]) == pytest.approx(abs(zg[0]), rel=1e-6)


def test_intersections_not_grid_limited(kp257):
    a = intersections(kp257, reshaping="none", points_per_decade=30)
    b = intersections(kp257, reshaping="none", points_per_decade=300)
    assert [i.sequence for i in a] == [i.sequence for i in b]
    np.testing.assert_allclose([i.f_hz for i in a], [i.f_hz for i in b], rtol=1e-6)


def test_poles_are_zeros_of_the_characteristic_function(kp257):
    ps = closed_loop_poles(kp257)
    assert ps.rhp_count == 2
    for p in ps.least_damped(4):
        assert abs(characteristic(kp257, [p.s])[0]) < 1e-6


def test_unstable_pole_frequency_matches_gnc(kp257):
    # an independent method: the RHP pole pair's alpha-beta frequencies vs the GNC crossings
    ps = closed_loop_poles(kp257)
    rhp = sorted(p.alphabeta_hz for p in ps.poles if p.real_per_s > 0)
    g = generalized_nyquist(kp257)
    np.testing.assert_allclose(rhp, sorted(g.oscillation_hz), atol=1.0)


def test_verdicts_agree_on_random_cases(paper, rng):
    """GNC, closed-loop poles and eq. (16) agree on >= 200 seeded random cases, except in a
    band around the boundary: |180 - phase difference| < 3 deg or the least-damped pole
    within 3 1/s of the imaginary axis (there a sub-degree reading decides)."""
    checked = disagree_siso = 0
    n = 0
    while checked < 200:
        n += 1
        over = {"pll.kp_pu": float(rng.uniform(0.5, 5.0)), "grid.scr": float(rng.uniform(2.0, 6.0)),
                "operating.p_ref_pu": float(rng.uniform(-1.0, 0.0)),
                "operating.q_ref_pu": float(rng.uniform(-0.5, 0.3)),
                "machine.rotor_frequency_hz": float(rng.uniform(40, 60))}
        mode = ["none", "gz1", "gz2"][n % 3]
        c = with_overrides(paper, over)
        try:
            a = assess(c, mode)
        except NoOperatingPointError:
            continue
        ps = closed_loop_poles(c, a.operating_point, mode, n_freq=401, n_sigma=31)
        lead = max((p.real_per_s for p in ps.poles), default=-np.inf)
        pr = a.principal("positive")
        near = (abs(lead) < 3.0) or (pr is not None and abs(pr.phase_difference_deg - 180) < 3)
        if near:
            continue
        checked += 1
        assert a.gnc.closed_loop_rhp_poles == ps.rhp_count, (over, mode)
        disagree_siso += a.siso_stable != a.stable
    assert disagree_siso == 0
