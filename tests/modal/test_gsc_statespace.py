"""State-space model of the grid-side converter (dfiglab.modal.gsc_statespace through
dfiglab.modal.statespace): the same system as the GSC admittance of dfiglab.devices.gsc (docs/gsc.md) and
as det(I + Y Z_g) with it, on seeded random cases including strongly unstable ones."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.devices.gsc import gsc_response_s
from dfiglab.devices.operating import NoOperatingPointError
from dfiglab.devices.system import build_system
from dfiglab.modal.modes import modal_analysis
from dfiglab.modal.statespace import closed_loop_model, device_model
from dfiglab.params import ParameterError
from dfiglab.stability.nyquist import generalized_nyquist
from dfiglab.stability.poles import characteristic, closed_loop_poles, rhp_zero_count

PCC = ("i_pcc_d", "i_pcc_q")


def _random_case(rng: np.random.Generator, extra: dict | None = None):
    """A turbine with its GSC (Pade delay), every GSC option drawn; None without a steady
    state."""
    o = {"gsc.enabled": True, "converter.delay_model": "pade",
         "pll.kp_pu": float(rng.uniform(0.3, 8.0)), "grid.scr": float(rng.uniform(2.6, 6.0)),
         "operating.p_ref_pu": float(rng.uniform(-1.0, -0.2)),
         "grid.x_over_r": float(rng.choice([math.inf, 10.0, 5.0])),
         "reshaping.mode": str(rng.choice(["none", "gz1", "gz2", "ideal"])),
         "gsc.pll": str(rng.choice(["shared", "own"])),
         "gsc.pll_kp_pu": float(rng.uniform(0.3, 3.0)),
         "gsc.pll_ki_pu": float(rng.choice([0.0, 0.5, 1.0, 2.0])),
         "gsc.kp_i": float(rng.uniform(0.5, 4.0)),
         "gsc.ki_i": float(rng.choice([0.0, 50.0, 400.0])),
         "gsc.dc_kp": float(rng.uniform(0.05, 3.0)),
         "gsc.dc_ki": float(rng.choice([0.0, 10.0, 60.0])),
         "gsc.l_f_pu": float(rng.uniform(0.1, 0.5)),
         "gsc.r_f_pu": float(rng.uniform(0.001, 0.02)),
         "gsc.delay_samples": float(rng.choice([0.0, 1.0, 1.5, 2.0])),
         "gsc.dc_time_constant_s": float(rng.choice([0.0, 0.002, 0.02])),
         "converter.pade_order": int(rng.choice([2, 3, 4])),
         "model.include_stator_resistance": bool(rng.random() < 0.7),
         "gsc.q_ref_pu": float(rng.uniform(-0.3, 0.3)),
         "operating.q_ref_pu": float(rng.uniform(-0.2, 0.2))}
    o.update(extra or {})
    c = with_overrides(PAPER_CASE, o)
    try:
        build_system(c)
    except NoOperatingPointError:
        return None
    return c


UNSTABLE = ({"gsc.kp_i": 12.0, "gsc.l_f_pu": 0.15, "gsc.delay_samples": 2.0},  # GSC current
            {"gsc.dc_kp": 0.02, "gsc.dc_ki": 60.0, "gsc.dc_time_constant_s": 0.0},  # DC loop
            {"pll.kp_pu": 8.0, "reshaping.mode": "none", "grid.scr": 2.6, "gsc.pll": "shared",
             "operating.p_ref_pu": -1.0, "grid.x_over_r": math.inf})  # weak grid, fast PLL


def _cases(seed: int, n: int, extras=(None,)):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        c = _random_case(rng, extras[len(out) % len(extras)])
        if c is not None:
            out.append(c)
    return out


def _s_axis(case):
    """The dq axis to +-3 kHz and a line at Re s = +20, off the axis poles at +-j w1."""
    s = np.concatenate([2j * np.pi * np.linspace(-3000, 3000, 301) + 1e-3,
                        20 + 2j * np.pi * np.linspace(-3000, 3000, 151)])
    return s[np.abs(np.abs(s) - case.omega1) > 1.0]


def test_device_transfer_function_is_the_turbine_admittance():
    """C (sI - A)^-1 B + D from v_s to i_s + i_f == the system's device admittance (stator
    path of eq. (8) + gsc.gsc_response_s with its DC-link coupling, Pade delays); 1e-9
    relative to the largest entry at each s (round-off measured ~1e-13)."""
    for c in _cases(1, 12):
        sy = build_system(c)
        s = _s_axis(sy.case)
        y = sy.device.admittance_s(s)
        m = device_model(sy.case)
        y_ss = m.select(PCC, ("v_s_d", "v_s_q")).transfer_s(s)
        scale = np.abs(y).max(axis=(1, 2), keepdims=True)
        assert np.max(np.abs(y_ss - y) / scale) < 1e-9, c.gsc
        # the GSC's own part, di_f/dv of gsc.gsc_response_s (its DC-link coupling included)
        y_f = gsc_response_s(sy.case, sy.operating_point, s,
                             grid_inductance_pu_s=sy.grid.equivalent_at_f1().inductance_pu_s
                             ).admittance
        y_f_ss = m.select(("i_f_d", "i_f_q"), ("v_s_d", "v_s_q")).transfer_s(s)
        assert np.max(np.abs(y_f_ss - y_f) / np.abs(y_f).max(axis=(1, 2), keepdims=True)) < 1e-9


def test_closed_loop_transfer_is_feedback_of_the_turbine_and_the_grid():
    """v_g -> i_pcc of the closed-loop model == (I + Y Z_g)^-1 Y (matrix formula, the grid
    element's own impedance, series capacitor included); 1e-9 of the largest entry."""
    for c in _cases(2, 6, ({}, {"grid.series_compensation": 0.3, "grid.x_over_r": 10.0})):
        sy = build_system(c)
        s = _s_axis(sy.case)
        s = s[np.abs(np.abs(s) - sy.case.omega1) > 5.0]
        y, z = sy.device.admittance_s(s), sy.grid.impedance_s(s)
        expected = np.linalg.solve(np.eye(2) + y @ z, y)
        m = closed_loop_model(sy.case)
        got = m.select(PCC, ("v_g_d", "v_g_q")).transfer_s(s)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def _newton_on_det(sy, s0: complex) -> complex:
    """A zero of det(I + Y Z_g) (dfiglab.stability.poles.characteristic) by Newton from ``s0``
    (central-difference derivative)."""
    s = complex(s0)
    for _ in range(40):
        h = 1e-7 * max(1.0, abs(s))
        f = characteristic(sy.device, sy.grid, np.array([s, s + h, s - h]))
        step = f[0] / ((f[1] - f[2]) / (2 * h))
        s -= step
        if abs(step) < 1e-13 * max(1.0, abs(s)):
            break
    return s


def test_eigenvalues_are_the_zeros_of_det_i_plus_yz():
    """Every eigenvalue with |f| < 2 kHz, Re s > -3000 1/s (the rest are Pade and fast
    filter modes) is a zero of det(I + Y Z_g) with the same Pade delays: Newton from it
    stays within 1e-6 relative (measured <= 1e-10); and the RHP counts agree with the
    argument principle on det (dfiglab.stability.poles.rhp_zero_count), incl. strongly unstable
    cases (GSC current loop at ~kHz, DC loop, PLL). The count is compared where no
    open-loop pole of the device lies within 0.2 1/s of the axis: there the winding's seed
    grid can step over a pole-zero pair (test_near_axis_pole_pair below)."""
    cases = _cases(3, 12, (None,) + UNSTABLE)
    worst = {"max_re": -np.inf, "unstable": 0, "counted": 0}
    for c in cases:
        sy = build_system(c)
        m = closed_loop_model(sy.case)
        lam = np.linalg.eigvals(m.a)
        w1 = sy.case.omega1
        lossless = m.options["lossless_stator_flux"]
        hidden = lossless & (np.abs(np.abs(lam) - w1) < 1e-6 * w1) & (np.abs(lam.real) < 1e-6)
        sel = lam[(np.abs(lam.imag) < 2 * np.pi * 2000) & (lam.real > -3000) & ~hidden]
        for l0 in sel:
            root = _newton_on_det(sy, l0)
            assert abs(root - l0) < 1e-6 * max(1.0, abs(l0)), (c.gsc, l0, root)
        n_rhp = int((lam[~hidden].real > 0).sum())
        ol = np.linalg.eigvals(device_model(sy.case).a)
        axis = (np.abs(ol.real) < 1e-6) & (np.abs(np.abs(ol) - w1) < 1e-6 * w1)  # declared
        if not np.any((np.abs(ol.real) < 0.2) & ~axis):
            assert n_rhp == rhp_zero_count(sy.device, sy.grid), c.gsc
            worst["counted"] += 1
        worst["max_re"] = max(worst["max_re"], lam.real.max())
        worst["unstable"] += n_rhp > 0
    # the set holds strongly unstable cases (growth > 100 1/s) and most counts compared
    assert worst["max_re"] > 100.0 and worst["unstable"] >= 3 and worst["counted"] >= 8, worst


def test_near_axis_pole_pair_the_state_space_count_is_the_fine_winding():
    """A GSC whose DC loop is open-loop unstable by a hair (device pole +0.06 + 37.2j 1/s)
    and closed-loop stable by a hair (-0.006 + 36.85j): the eigenvalues say 0 RHP poles;
    the argument principle on a 20 uHz grid around the pair agrees, Z = P - (ccw turns)
    = 2 - 2, and so does the GNC: the GSC gives its near-axis poles, the GNC lays a local
    grid around them and its refinement then finds the zero beside each. (A log seed alone,
    ~0.3 Hz here, steps over the pair's two turns: Z = 2.)"""
    c = with_overrides(PAPER_CASE, {
        "gsc.enabled": True, "converter.delay_model": "pade", "converter.pade_order": 2,
        "pll.kp_pu": 1.0, "grid.scr": 4.85, "grid.x_over_r": 5.0, "operating.p_ref_pu": -0.255,
        "operating.q_ref_pu": 0.15, "model.include_stator_resistance": True,
        "gsc.l_f_pu": 0.432, "gsc.r_f_pu": 0.0135, "gsc.kp_i": 3.1, "gsc.ki_i": 0.0,
        "gsc.delay_samples": 0.0, "gsc.dc_time_constant_s": 0.02, "gsc.dc_kp": 0.02,
        "gsc.dc_ki": 60.0, "gsc.q_ref_pu": 0.155, "gsc.pll": "own", "gsc.pll_kp_pu": 1.1})
    sy = build_system(c)
    lam = np.linalg.eigvals(closed_loop_model(sy.case).a)
    assert lam.real.max() < 0
    ol = np.linalg.eigvals(device_model(sy.case).a)
    p_ol = int((ol.real > 0).sum())
    assert p_ol == sy.device.open_loop_rhp_poles() == 2
    # the pair sits at dq +-5.9 Hz: the phase over the band [5, 7] Hz (and its mirror) on a
    # 20 uHz grid vs on the GNC's own log seed (~0.3 Hz apart there)
    ccw = 0.0
    for lo, hi in ((5.0, 7.0), (-7.0, -5.0)):
        f = np.linspace(lo, hi, 100_001)
        fine = np.unwrap(np.angle(characteristic(sy.device, sy.grid, 2j * np.pi * f)))
        seed = np.geomspace(0.05, 20e3, 241)
        seed = np.concatenate([[lo], np.sort(np.concatenate([seed, -seed])), [hi]])
        seed = seed[(seed >= lo) & (seed <= hi)]
        coarse = np.unwrap(np.angle(characteristic(sy.device, sy.grid, 2j * np.pi * seed)))
        assert abs((fine[-1] - fine[0]) - (coarse[-1] - coarse[0])) > 1.9 * np.pi
        ccw += (fine[-1] - fine[0]) / (2 * np.pi)
    # each band: one ccw turn the seed misses (LHP zero left, RHP pole right of the axis)
    assert abs(ccw - 2.0) < 0.05 and p_ol - round(ccw) == 0
    gnc = generalized_nyquist(sy.device, sy.grid)
    assert (gnc.open_loop_rhp_poles, gnc.encirclements, gnc.stable) == (2, -2, True)
    # the local grids: around both poles of the pair (alpha-beta f_1 -+ 5.92 Hz) and of the
    # stator-flux mode (-0.41 1/s, alpha-beta 0.22 and 99.78 Hz)
    w1 = 2j * np.pi * sy.device.f1_hz
    near = sorted(ol[np.abs(ol.real) < 1.0] + w1, key=lambda q: q.imag)
    assert len(near) == 4
    assert np.allclose(sorted(gnc.near_axis_poles_ab, key=lambda q: q.imag), near, rtol=1e-6)


def test_pade_eigenvalue_vs_the_exact_delay_pole():
    """The exact-delay poles (pole search on det(I + Y Z_g) with exp(-s tau) in both
    converters, dfiglab.stability.poles) vs the state-space eigenvalues: a GSC current loop unstable
    at dq ~1.4 kHz (Re s = 1288 1/s, both RHP pairs). With Pade order 6 they agree to 1e-6
    relative (measured 1.3e-10; order 4: 2.8e-6, the Pade error at f tau = 0.28)."""
    c = with_overrides(PAPER_CASE, {"gsc.enabled": True, "grid.scr": 3.0, "gsc.kp_i": 8.0,
                                    "gsc.l_f_pu": 0.15, "gsc.delay_samples": 2.0,
                                    "converter.pade_order": 6})
    sy = build_system(c)
    assert c.converter.delay_model == "exact"
    exact = [p.s for p in closed_loop_poles(sy.device, sy.grid).poles if p.s.real > 0]
    ana = modal_analysis(closed_loop_model(sy.case))
    assert ana.rhp_count == 4 and len(exact) == 4
    for mode in ana.visible:
        if mode.real_per_s > 0:
            pole = min(exact, key=lambda p: abs(p - mode.s))
            assert abs(mode.s - pole) < 1e-6 * abs(pole)
    assert ana.critical.real_per_s > 1000.0


def test_states_groups_and_zero_gains():
    """The GSC adds its states in group "gsc" (participations sum to 1 with it); zero
    integral gains and zero delay drop their states (no decoupled eigenvalue at 0); the
    own PLL adds two."""
    base = {"gsc.enabled": True, "grid.scr": 3.0}
    m = closed_loop_model(with_overrides(PAPER_CASE, base))
    gsc = [s for s, g in zip(m.states, m.groups) if g == "gsc"]
    n = PAPER_CASE.converter.pade_order
    assert gsc == ["psi_f_d", "psi_f_q", "xi_gsc_d", "xi_gsc_q", "v_dc", "x_dc"] + [
        f"delay_gsc_{ax}{k + 1}" for ax in "dq" for k in range(n)]
    ana = modal_analysis(m)
    for mode in ana.modes:
        assert math.isclose(sum(ana.group_participation(mode).values()), 1.0, rel_tol=1e-12)
    # the DC-link mode is the GSC's: most of its participation is in "gsc"
    slow = min(ana.modes, key=lambda md: abs(md.s - (-2.0 * math.pi * 3)))
    assert ana.group_participation(slow)["gsc"] > 0.3
    m0 = closed_loop_model(with_overrides(PAPER_CASE, dict(
        base, **{"gsc.ki_i": 0.0, "gsc.dc_ki": 0.0, "gsc.delay_samples": 0.0})))
    assert [s for s, g in zip(m0.states, m0.groups) if g == "gsc"] == ["psi_f_d", "psi_f_q",
                                                                       "v_dc"]
    assert min(abs(md.s) for md in modal_analysis(m0).modes) > 1e-3
    m2 = closed_loop_model(with_overrides(PAPER_CASE, dict(base, **{"gsc.pll": "own"})))
    assert {"theta_gsc_pll", "x_gsc_pll"} <= set(m2.states)


def test_ac_voltage_control_is_refused_by_name():
    c = with_overrides(PAPER_CASE, {"gsc.enabled": True, "grid.scr": 3.0,
                                    "gsc.q_control": "ac_voltage"})
    with pytest.raises(ParameterError, match=r"gsc\.q_control: 'ac_voltage'"):
        closed_loop_model(c)


def test_modes_command_with_the_gsc(capsys, tmp_path):
    from dfiglab.cli import main

    assert main(["modes", "--set", "gsc.enabled=true", "--set", "grid.scr=3", "--json",
                 "--out", str(tmp_path / "m")]) == 0
    assert (tmp_path / "m" / "participation.png").stat().st_size > 0
    out = json.loads(capsys.readouterr().out)
    text = json.dumps(out)
    assert "gsc" in text and "NaN" not in text
    assert main(["modes", "--set", "gsc.enabled=true", "--set", "grid.scr=3", "--set",
                 "gsc.q_control=ac_voltage"]) == 2
    assert "gsc.q_control" in capsys.readouterr().err


@settings(max_examples=20, deadline=None)
@given(l_f=st.floats(0.05, 1.0), r_f=st.floats(1e-4, 0.05), kp_i=st.floats(0.1, 8.0),
       ki_i=st.sampled_from([0.0, 20.0, 300.0]), dc_kp=st.floats(0.01, 4.0),
       dc_ki=st.sampled_from([0.0, 5.0, 80.0]), delay=st.sampled_from([0.0, 0.5, 1.5, 3.0]),
       pll=st.sampled_from(["shared", "own"]), order=st.integers(1, 5),
       sigma=st.floats(-50.0, 50.0), f=st.floats(-2000.0, 2000.0))
def test_property_gsc_device_model_equals_the_turbine_admittance(l_f, r_f, kp_i, ki_i, dc_kp,
                                                                 dc_ki, delay, pll, order,
                                                                 sigma, f):
    c = with_overrides(PAPER_CASE, {
        "gsc.enabled": True, "grid.scr": 3.0, "converter.delay_model": "pade",
        "converter.pade_order": order, "gsc.l_f_pu": l_f, "gsc.r_f_pu": r_f,
        "gsc.kp_i": kp_i, "gsc.ki_i": ki_i, "gsc.dc_kp": dc_kp, "gsc.dc_ki": dc_ki,
        "gsc.delay_samples": delay, "gsc.pll": pll})
    s = np.array([complex(sigma, 2 * np.pi * f)])
    if abs(abs(s[0]) - c.omega1) < 1.0 or abs(s[0]) < 1e-3:
        return
    try:
        sy = build_system(c)
    except NoOperatingPointError:
        return
    y = sy.device.admittance_s(s)
    got = device_model(sy.case).select(PCC, ("v_s_d", "v_s_q")).transfer_s(s)
    assert np.max(np.abs(got - y)) <= 1e-9 * np.abs(y).max()
