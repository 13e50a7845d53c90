"""The network EMT kernel built with its templates and steps pasted in at the source level
(``emt.splice.splice_calls``, as :func:`dfiglab.emt.network.control.network_kernels_for`
builds it) gives the waveforms of the same kernel built with numba's IR inlining
(``emt.splice.inline_calls``, the way it was built before) bit for bit: the same
floating-point operations in the same order, only the calls are gone."""

import tomllib

import numpy as np
import pytest

from dfiglab.emt import layout as K
from dfiglab.emt.network import control as C
from dfiglab.emt.network import kernel as plant
from dfiglab.emt.network.assembly import assemble
from dfiglab.emt.network.simulate import Channels, simulate_network
from dfiglab.emt.splice import inline_calls
from dfiglab.network.events import resolve_events
from dfiglab.network.netfile import network_from_dict
from dfiglab.network.nodal import build_network_system
from dfiglab.network.templates import case_network_text, farm_template
from dfiglab.params import PAPER_CASE, with_overrides

RS = {"model.include_stator_resistance": True}


def _one_turbine():
    case = with_overrides(PAPER_CASE, {"grid.scr": 2.5, "reshaping.mode": "gz1"})
    net = network_from_dict(tomllib.loads(case_network_text(case, "paper",
                                                            {"reshaping.mode": "gz1"})))
    return build_network_system(net, RS)


def _mixed_farm():
    """One string of three turbines, three PLL types: T1_1 the GSC with its own PLL
    (symmetrical PLL), T1_2 the outer loops (voltage control), the drive train (speed PI)
    and the decoupling feed-forward (continuous PLL), T1_3 the reshaping branch G_z1
    (sampled PLL, which the case allows with none of those)."""
    data = tomllib.loads(farm_template(1, 3, 0.3))
    sets = [{"gsc.enabled": True, "gsc.pll": "own", "pll.discretization": "symmetrical"},
            {"outer.enabled": True, "outer.q_control": "voltage", "drive_train.enabled": True,
             "drive_train.torque_control": "speed_pi",
             "current_control.decoupling": "feed_forward"},
            {"pll.discretization": "sampled", "reshaping.mode": "gz1"}]
    for tb, s, f in zip(data["turbine"], sets, (47.0, 50.0, 53.0), strict=True):
        tb["set"] = {**tb.get("set", {}), **s, "machine.rotor_frequency_hz": f}
    return build_network_system(network_from_dict(data), RS)


def _run(nsys):
    acts = resolve_events(["t=0.01 source.grid.phase=1"], nsys)
    names = tuple(tm.turbine.name for tm in nsys.turbines)
    r = simulate_network(nsys, 0.05, actions=acts, channels=Channels(names, None, None))
    assert not r.diverged
    return [r.turbines[n].values for n in names] + [r.buses.values, r.branches.values,
                                                    r.totals.values]


@pytest.mark.slow                      # each build is a cold compile (~70 s cpu) of its own
@pytest.mark.parametrize("build, n_pll", [(_one_turbine, 1), (_mixed_farm, 3)])
def test_spliced_network_kernel_is_the_ir_inlined_kernel_bit_for_bit(monkeypatch, build,
                                                                      n_pll):
    """A 1 deg grid phase step: every recorded column of every turbine, bus and branch
    equal exactly."""
    nsys = build()
    assert len(set(assemble(nsys).steps)) == n_pll
    spliced = _run(nsys)
    monkeypatch.setattr(C, "_KERNELS", {})
    monkeypatch.setattr(C, "splice_calls", inline_calls)
    inlined = _run(nsys)
    for a, b in zip(spliced, inlined, strict=True):
        np.testing.assert_array_equal(a, b)
    assert np.ptp(spliced[0][:, 1:], axis=0).max() > 1e-3     # the step moved the run


def _loop_arguments(nsys, n_samples):
    arr = assemble(nsys)
    ts = arr.cases[0].converter.sample_time_s
    n_rec = arr.Y.shape[0]
    out_t = np.zeros((n_samples, n_rec, K.N_REC_DRIVE))
    out_b = np.zeros((n_samples, arr.bus_f.shape[0], 2))
    out_br = np.zeros((n_samples, arr.br_i.shape[0], 2))
    every = np.arange
    return arr, [np.array([[0.0, 45.0, 0.01, 0.0, 0.0]]), arr.xn, arr.Y, arr.CTRL, arr.BUF,
                 arr.P, arr.tb_i, arr.tb_scale, arr.br_i, arr.br_f, arr.emf, arr.bus_f,
                 arr.bus_alg, *arr.fac, arr.w1, ts, arr.substeps, 10.0, 0, n_samples, 1,
                 every(n_rec), every(arr.bus_f.shape[0]), every(arr.br_i.shape[0]), out_t,
                 out_b, out_br, np.zeros(6, np.int64)]


def test_spliced_network_loop_is_the_templates_with_calls_in_plain_python():
    """The sample loop as ``splice_calls`` writes it (every template and step pasted),
    run as plain Python, equals the templates with their calls (plain Python, the
    steps numba-compiled) on every state and record, bit for bit: 30 samples of a one-
    turbine network with a 45 Hz tone injected at the grid source. Fast: no network
    kernel is compiled."""
    from dfiglab.emt.network.kernel import PLL_RHS_0, PLL_SAMPLE_0
    nsys = _one_turbine()
    arr, args = _loop_arguments(nsys, 30)
    assert set(arr.steps) == {(PLL_RHS_0, PLL_SAMPLE_0)}    # the templates' own slots
    steps = (arr.steps[0],) * 3
    spliced = C._spliced("_run_samples", steps, {**vars(plant), **vars(C)})
    assert "_network_rhs" not in spliced.__code__.co_names   # pasted, no call left
    assert "rsc_control" not in spliced.__code__.co_names
    copies = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    assert spliced(*copies) == C._run_samples(*args) == K.ST_OK
    for a, b in zip(copies, args, strict=True):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b)
    assert np.ptp(args[-4][:, 0, :], axis=0).max() > 1e-6       # the tone moved the run
