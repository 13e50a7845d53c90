"""The RSC decoupling feed-forward (``current_control.decoupling``, eq. (F1)) in the simulator
(emt/decoupling_steps.py, the kernel specialised with it).

Checked against independent methods, not against the simulator's own output:
* the kernel step against the matrices F_i, F_v of dfiglab.devices.decoupling (the analysis' form);
* a flat run from the analytical operating point stays there (1e-9 p.u. for 1 s), with
  the PI integrator holding V_r0 minus the feed-forward; any slip and gains: equilibrium;
* the kernel with the feed-forward and zero gains is the kernel without, bit for bit;
* the growth and frequency of an unstable sub-synchronous mode fitted to the waveform
  against the state-space eigenvalue (0.01 1/s, 0.01 Hz) at K_pI 5, where the feed-forward
  moves that eigenvalue by 0.5 1/s and the sample v_s(t_k^-) of eq. (F2') by 0.026 1/s;
* the critical series compensation: the sign of the EMT growth rate either side of the
  GNC's k_crit (default suite: 1 % at the paper's gains, 0.5 % at K_pI 5) and the EMT
  bisection within 0.5 % of it at K_pI 15.75, 5 and 30 (slow).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dfiglab import PAPER_CASE, with_overrides
from dfiglab.core.spectrum import fit_mode, space_vector
from dfiglab.devices.decoupling import feed_forward_matrices
from dfiglab.emt import kernels as K
from dfiglab.emt.decoupling_steps import feed_forward
from dfiglab.emt.model import (
    SimEvent,
    SimOptions,
    initial_state,
    kernel_steps,
    pack_params,
    simulation_case,
    simulation_operating_point,
)
from dfiglab.emt.simulate import SimulationEventError, equilibrium_offset, simulate_case
from dfiglab.params import ParameterError
from dfiglab.studies.subsync import critical_compensation_emt, emt_growth_rate
from dfiglab.verdicts.boundary import critical_value
from tests.emt.mode_checks import emt_mode_fit, least_damped_positive

FF = {"current_control.decoupling": "feed_forward", "grid.x_over_r": 10.0}
"""The paper case with the feed-forward on the X/R = 10 line of docs/turbine.md section 4c."""

NONE = {"current_control.decoupling": "none"}


def _kernel_run(case, n, tone_hz=None, zero_gains=False):
    """``n`` samples of the kernel from the operating point (optionally with a 0.01 p.u.
    tone from t = 0.01 s, and the feed-forward's gains zeroed)."""
    options = SimOptions()
    case = simulation_case(case, options)
    op = simulation_operating_point(case)
    p = pack_params(case, op, options, injection_start_s=0.01)
    if zero_gains:
        p[K.P_DEC_FI] = p[K.P_DEC_FV] = 0.0
    st0 = initial_state(case, p, op)
    y, ctrl, buf = st0.y.copy(), st0.ctrl.copy(), st0.buf.copy()
    out = np.zeros((n, K.N_REC_DRIVE if p[K.P_DRIVE] else K.N_REC))
    tone_f = np.array([] if tone_hz is None else [tone_hz], float)
    tone_a = np.array([[0.01, 0.0]] if tone_hz is not None else np.zeros((0, 2)))
    info = np.zeros(4, np.int64)
    status = K.run_samples(y, ctrl, buf, p, tone_f, tone_a, 0, n, 1, out, 0, 0,
                           np.zeros((0, 4)), info, *kernel_steps(case))
    assert status == K.ST_OK
    return case, op, p, st0, y, ctrl, out


def test_kernel_step_is_eq_f1_with_the_matrices_of_the_analysis():
    """feed_forward(p, i_r^c, v_s^c) = F_i i_r^c + F_v v_s^c with (F_i, F_v) of
    dfiglab.devices.decoupling (1e-15 relative), on seeded random samples and slips either side."""
    rng = np.random.default_rng(0)
    for f_r in (35.0, 47.0, 55.0, 62.0):
        case = with_overrides(PAPER_CASE, {**FF, "machine.rotor_frequency_hz": f_r})
        p = pack_params(simulation_case(case), simulation_operating_point(case), SimOptions())
        f_i, f_v = feed_forward_matrices(case)
        assert p[K.P_DEC] == 1.0 and np.abs(f_i).max() > 0 and np.abs(f_v).max() > 0
        for _ in range(5):
            i_r, v_s = rng.normal(size=2), rng.normal(size=2)
            got = np.array(feed_forward(p, i_r[0], i_r[1], v_s[0], v_s[1]))
            want = f_i @ i_r + f_v @ v_s
            assert np.allclose(got, want, rtol=1e-15, atol=1e-15), (f_r, got, want)
    assert pack_params(simulation_case(PAPER_CASE), simulation_operating_point(PAPER_CASE),
                       SimOptions())[K.P_DEC:K.P_DEC_FV + 1].tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("extra", [
    {}, {"grid.x_over_r": float("inf")}, {"grid.series_compensation": 0.002},
    {"reshaping.mode": "gz1", "pll.kp_pu": 2.57}, {"pll.discretization": "symmetrical"},
    {"machine.rotor_frequency_hz": 40.0, "current_control.kp_printed": 5.0},
    {"drive_train.enabled": True, "outer.enabled": True}])   # one more kernel to compile
def test_flat_run_with_the_feed_forward_stays_at_the_operating_point(extra):
    """1 s from the analytical operating point: every plant and controller state within
    1e-9 p.u.; the PI integrator holds V_r0 - F_i I_r0 - F_v V_s0 (eq. (F1)), the applied
    voltage V_r0 (the feed-forward is a large part of it: > 1 % of |V_r0|)."""
    case, op, p, st0, y, ctrl, out = _kernel_run(with_overrides(PAPER_CASE, {**FF, **extra}),
                                                 10_000)
    assert p[K.P_DEC] == 1.0
    f_i, f_v = feed_forward_matrices(case)
    v_r0 = np.array([op.v_rd0, op.v_rq0])
    ff0 = f_i @ [op.i_rd0, op.i_rq0] + f_v @ [op.v_sd0, op.v_sq0]
    assert np.allclose(st0.ctrl[[K.C_XI_D, K.C_XI_Q]], v_r0 - ff0, rtol=0, atol=1e-15)
    assert np.linalg.norm(ff0) > 0.01 * np.linalg.norm(v_r0)
    dy = np.abs(y - st0.y)
    dy[:4] *= case.bases.omega_rad_s                # fluxes [p.u. s] -> [p.u.]
    dy[K.Y_THETA_SL] = 0.0                          # advances by design
    assert dy.max() < 1e-9
    assert np.abs(ctrl - st0.ctrl).max() < 1e-9
    for col in (K.R_VSD, K.R_VSQ, K.R_ISD, K.R_ISQ, K.R_IRD, K.R_IRQ, K.R_DW, K.R_VRD,
                K.R_VRQ):
        assert np.abs(out[:, col] - out[0, col]).max() < 1e-9, col


def test_feed_forward_kernel_with_zero_gains_is_the_kernel_without_bit_for_bit():
    """The specialisation adds F_i i_r^c + F_v v_s^c: with the gains zeroed its waveforms
    under a 20 Hz tone equal those of the kernel without it, bit for bit (two compiled
    kernels); with the gains they differ (the comparison can fail)."""
    base = with_overrides(PAPER_CASE, {"grid.x_over_r": 10.0})
    off = _kernel_run(base, 3000, tone_hz=20.0)[-1]
    zero = _kernel_run(with_overrides(base, FF), 3000, tone_hz=20.0, zero_gains=True)[-1]
    assert np.array_equal(off, zero)
    steps = kernel_steps(simulation_case(base))
    assert K.kernels_for(*steps, ("dfig", "decoupling")) is not K.kernels_for(*steps)
    on = _kernel_run(with_overrides(base, FF), 3000, tone_hz=20.0)[-1]
    assert not np.allclose(on, off, rtol=0, atol=1e-4)


@settings(max_examples=10, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(f_r=st.floats(30.0, 70.0), kp=st.floats(1.0, 40.0),
       ki_ratio=st.one_of(st.just(0.0), st.floats(10.0, 300.0)),
       p_ref=st.floats(-1.0, -0.2), q_ref=st.one_of(st.just(0.0), st.floats(-0.3, -0.01),
                                                   st.floats(0.01, 0.3)))
def test_any_slip_and_gains_start_at_their_equilibrium(f_r, kp, ki_ratio, p_ref, q_ref):
    """Whatever the slip (either side of synchronism), the rotor-current PI (incl. P only)
    and the operating point (SCR 4: every drawn P, Q has one): one sample from the operating
    point moves no state by more than 1e-12 (the PI integrator's start carries the
    feed-forward exactly)."""
    c = with_overrides(PAPER_CASE, {**FF, "grid.scr": 4.0, "machine.rotor_frequency_hz": f_r,
                                    "current_control.kp_printed": kp,
                                    "current_control.ki_printed": kp * ki_ratio,
                                    "operating.p_ref_pu": p_ref, "operating.q_ref_pu": q_ref})
    assert equilibrium_offset(c) < 1e-12


KP5 = {**FF, "current_control.kp_printed": 5.0, "grid.series_compensation": 0.0016}
"""K_pI 5 (docs/turbine.md section 4c: the feed-forward lowers k_crit by 19 % there) at
k = 0.0016, 1.5 times its k_crit with the feed-forward."""


def test_unstable_subsynchronous_mode_growth_and_frequency_vs_state_space():
    """K_pI 5, k = 0.0016: the growing oscillation of the stator current, fitted as one dq
    mode (spectrum.fit_mode, 1-4 s after a 1e-3 deg phase step: linear range), against
    the least-damped state-space eigenvalue with the feed-forward (Pade delay, eq. (F2')):
    0.01 1/s and 0.01 Hz (measured 0.0023 1/s, 0.0001 Hz); the PI-only eigenvalue is
    0.5 1/s away, and without the sample term of eq. (F2') the eigenvalue was +1.1190 1/s,
    0.028 1/s from the fit (the check can fail)."""
    c = with_overrides(PAPER_CASE, KP5)
    mode = least_damped_positive(c)
    pi_only = least_damped_positive(with_overrides(c, NONE))
    assert mode.real_per_s > 0.5 and abs(mode.real_per_s - pi_only.real_per_s) > 0.4
    fit = emt_mode_fit(c)
    assert abs(fit.growth_per_s - mode.real_per_s) < 0.01, (fit, mode.real_per_s)
    assert abs(fit.f_hz - (mode.f_dq_hz + c.machine.f1_hz)) < 0.01, (fit, mode.f_dq_hz)


def _gnc_critical(case):
    cv = critical_value(case, "grid.series_compensation", 1e-4, 0.01, tol=1e-7, n_scan=6,
                        scale="log")
    assert cv.status == "found" and cv.stable_side == "below"
    return cv.critical


def test_emt_growth_changes_sign_at_the_gnc_critical_compensation():
    """Paper gains with the feed-forward: the EMT decays at 0.99 k_crit (GNC) and grows at
    1.01 k_crit (so the EMT's k_crit is within 1 %); the PI alone still decays at 1.01 k_crit
    of the feed-forward (its own k_crit is 1.4 % higher: the check can fail)."""
    c = with_overrides(PAPER_CASE, FF)
    k = _gnc_critical(c)

    def growth(case, factor):
        return emt_growth_rate(with_overrides(case, {"grid.series_compensation":
                                                     factor * k})).growth_per_s
    assert growth(c, 0.99) < 0 < growth(c, 1.01)
    assert growth(with_overrides(c, NONE), 1.01) < 0


def test_emt_growth_changes_sign_at_the_gnc_critical_compensation_at_slow_current_pi():
    """K_pI 5 with the feed-forward: the EMT decays at 0.995 k_crit (GNC, eq. (F2')) and grows
    at 1.005 k_crit. Without the sample v_s(t_k^-) in the F_v path the GNC's k_crit was
    1.2 % below the EMT's (docs/turbine.md section 6c), so 1.005 of it still decayed."""
    c = with_overrides(PAPER_CASE, {**FF, "current_control.kp_printed": 5.0})
    k = _gnc_critical(c)

    def growth(factor):
        return emt_growth_rate(with_overrides(c, {"grid.series_compensation":
                                                  factor * k})).growth_per_s
    assert growth(0.995) < 0 < growth(1.005)


@pytest.mark.slow
@pytest.mark.parametrize("kp", [15.75, 5.0, 30.0])
def test_critical_compensation_emt_bisection_vs_gnc_within_one_percent(kp):
    """Critical k = X_C/X_L with the feed-forward, current PI K_pI 15.75 (the paper's), 5
    and 30: bisection on the sign of the simulator's growth rate (dfiglab.studies.subsync,
    bracket 0.2 %) vs bisection on the GNC verdict (exact delay, eq. (F2')). Acceptance 1 %,
    asserted 0.5 % (measured +0.13 %, bracket +0.04 .. +0.21 %, on all three; without the
    sample term of eq. (F2') K_pI 5 was +1.18 %)."""
    c = with_overrides(PAPER_CASE, {**FF, "current_control.kp_printed": kp})
    k = _gnc_critical(c)
    emt = critical_compensation_emt(c, 0.8 * k, 1.25 * k, rtol=0.002)
    assert emt.critical == pytest.approx(k, rel=0.005), (k, emt)


def test_voltage_limit_clips_the_pi_output_plus_the_feed_forward():
    """The optional converter voltage limit acts on the sum of eq. (F1) (what the converter
    must synthesise): an unstable run (K_pPLL 4 from t = 0) stays within it, and reaches it."""
    lim = 0.12
    res = simulate_case(with_overrides(PAPER_CASE, {**FF, "grid.x_over_r": float("inf")}), 1.5,
                        events=[SimEvent(0.0, set=(("pll.kp_pu", 4.0),),
                                         grid_phase_step_deg=0.5)],
                        options=SimOptions(voltage_limit_pu=lim, state_bound_pu=1e3),
                        raise_on_divergence=False)
    v_r = np.hypot(res.timeseries.column("v_rd"), res.timeseries.column("v_rq"))
    assert v_r.max() <= lim * (1 + 1e-12)
    assert v_r.max() == pytest.approx(lim)


def test_decoupling_cannot_be_switched_during_a_run_and_refusals_name_it():
    model = simulate_case(with_overrides(PAPER_CASE, FF), 0.01).summary()["model_options"]
    assert model["current_control.decoupling"] == "feed_forward"
    assert "current_control.decoupling" not in simulate_case(
        PAPER_CASE, 0.01).summary()["model_options"]           # off: the summary as before
    with pytest.raises(SimulationEventError, match="current_control.decoupling"):
        simulate_case(with_overrides(PAPER_CASE, FF), 0.02,
                      events=[SimEvent(0.01, set=(("current_control.decoupling", "none"),))])
    # one case, one system: what the analysis of the feed-forward refuses, the run refuses
    with pytest.raises(ParameterError, match="current_control.decoupling"):
        simulate_case(with_overrides(PAPER_CASE, {**FF, "pll.discretization": "sampled"}),
                      0.01)
    with pytest.raises(ParameterError, match="current_control.decoupling"):
        simulate_case(with_overrides(PAPER_CASE, {**FF, "gsc.enabled": True}), 0.01)


def _report() -> None:
    """The numbers of docs/turbine.md (decoupling section), about a minute:
    ``PYTHONPATH=src python tests/emt/test_decoupling_emt.py``."""
    print("| case | k_crit GNC | k_crit EMT bisection | difference |")
    print("|---|---|---|---|")
    for label, extra in (("paper, K_pI 15.75", {}),
                         ("paper, K_pI 5", {"current_control.kp_printed": 5.0}),
                         ("paper, K_pI 30", {"current_control.kp_printed": 30.0})):
        for dec in ("feed_forward", "none"):
            c = with_overrides(PAPER_CASE, {**FF, **extra, "current_control.decoupling": dec})
            k = _gnc_critical(c)
            emt = critical_compensation_emt(c, 0.8 * k, 1.25 * k, rtol=0.002)
            print(f"| {label}, {dec} | {k:.7f} | {emt.critical:.7f} "
                  f"[{emt.lower:.7f}, {emt.upper:.7f}] | "
                  f"{100 * (emt.critical / k - 1):+.2f} % (bracket "
                  f"{100 * (emt.lower / k - 1):+.2f} .. {100 * (emt.upper / k - 1):+.2f} %) |",
                  flush=True)
    c = with_overrides(PAPER_CASE, KP5)
    mode = least_damped_positive(c)
    pi_only = least_damped_positive(with_overrides(c, NONE))
    r = simulate_case(c, 4.0, events=[SimEvent(0.05, grid_phase_step_deg=1e-3)],
                      decimation=10)
    ts = r.timeseries
    fit = fit_mode(ts.t_s, space_vector(ts.column("i_sa"), ts.column("i_sb"),
                                        ts.column("i_sc")), 1.0, 4.0)
    print(f"K_pI 5, k = 0.0016: state space {mode.real_per_s:+.4f} 1/s at "
          f"{mode.f_dq_hz + 50:.4f} Hz (PI alone {pi_only.real_per_s:+.4f} 1/s); "
          f"EMT fit {fit.growth_per_s:+.4f} 1/s at {fit.f_hz:.4f} Hz")


if __name__ == "__main__":
    _report()
