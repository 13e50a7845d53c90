"""Network state space at scale (sparse shift-and-invert against the dense QZ), the
aggregate of the farm study, and the commands around them (issue 20, sections 2-3)."""

import json
import tomllib

import numpy as np
import pytest

from dfiglab.cli import main
from dfiglab.network.elements import per_unit_branches
from dfiglab.network.netfile import apply_sets, network_from_dict, parse_set
from dfiglab.network.nodal import build_network_system
from dfiglab.network.statespace import network_model, network_modes, sparse_modes
from dfiglab.network.study import aggregate_network, critical_compensation
from dfiglab.network.templates import farm_template

PADE = parse_set("turbine.*.converter.delay_model=pade")


def _farm(strings, per, k=0.0, sets=()):
    data = tomllib.loads(farm_template(strings, per, k))
    return network_from_dict(apply_sets(data, [PADE, *map(parse_set, sets)]))


def test_sparse_modes_are_the_dense_ones_with_the_same_participation():
    model = network_model(build_network_system(_farm(2, 3, 0.4)))
    dense = network_modes(model)
    shifts = 20.0 + 2j * np.pi * np.array([0.0, 100.0, 300.0])
    sp = sparse_modes(model, shifts, k=6)
    assert sp.eigenvalues.size >= 6
    n_simple = 0
    for j, z in enumerate(sp.eigenvalues):
        d = np.abs(dense.eigenvalues - z)
        k = int(np.argmin(d))
        simple = np.partition(d, 1)[1] > 1e-3 * abs(z)
        # a simple eigenvalue: both solvers to 1e-8 (ARPACK tolerance 1e-10, then the
        # Rayleigh quotient); the identical turbines of the two strings make double
        # eigenvalues, which QZ splits by ~sqrt(eps) |z|
        assert d[k] <= (1e-8 if simple else 1e-6) * abs(z)
        if simple:                                     # unique vectors: same participation
            n_simple += 1
            np.testing.assert_allclose(np.abs(sp.participation[j]),
                                       np.abs(dense.participation[k]), rtol=1e-4, atol=1e-6)
    assert n_simple >= 2


def test_rhp_modes_of_a_compensated_farm_in_both_solvers():
    model = network_model(build_network_system(_farm(2, 3, 0.5)))
    dense = network_modes(model)
    rhp = dense.rhp[dense.rhp.imag >= 0]
    assert rhp.size >= 1
    sp = sparse_modes(model, rhp + 1.0, k=2)
    for z in rhp:
        assert np.min(np.abs(sp.eigenvalues - z)) <= 1e-8 * abs(z)


def test_equal_loss_collector_is_the_classical_string_equivalent():
    # one string of M identical turbines on equal segments Z: sum_i i^2 Z / M^2
    # (Muljadi et al., "Equivalencing the collector system of a large wind power plant",
    # IEEE PES GM 2006); the load-flow currents differ from M equal ones by the voltage
    # drop along the string (< 1 %), hence the tolerance
    m = 4
    net = _farm(1, m, 0.0, ["line.*.c_uf_per_km=0", "turbine.*.machine.rotor_frequency_hz=55"])
    agg = aggregate_network(net)
    eq = next(ln for ln in agg.lines if ln.name == "collector_eq")
    seg = next(ln for ln in net.lines if ln.name == "c1_1")
    classical = sum(i * i for i in range(1, m + 1)) / m**2
    assert eq.r_ohm_per_km == pytest.approx(classical * seg.r_ohm_per_km, rel=1e-2)
    assert eq.x_ohm_per_km == pytest.approx(classical * seg.x_ohm_per_km, rel=1e-2)
    assert agg.turbines[0].count == m
    # and the aggregate carries the farm's power: its load flow has the same grid bus voltage
    from dfiglab.network.loadflow import load_flow
    v_full = load_flow(net).voltage("grid")
    v_agg = load_flow(agg).voltage("grid")
    assert abs(v_full - v_agg) < 1e-4


def test_critical_compensation_brackets_the_gnc_boundary():
    net = _farm(1, 2)
    c = critical_compensation(net, tol=1e-3)
    lo, hi = c.bracket
    assert 0 < lo < hi <= lo + 1e-3
    from dfiglab.network.stability import network_gnc
    from dfiglab.network.study import STUDY_UPDATES, with_compensation
    stable = [network_gnc(build_network_system(with_compensation(net, "export", k),
                                               STUDY_UPDATES)).stable for k in (lo, hi)]
    assert stable == [True, False]
    assert c.mode_per_s.real > 0                 # the state space sees the same boundary
    assert sum(c.turbines.values()) == pytest.approx(1.0)


def test_capacitor_cut_set_gives_the_axis_poles():
    # the farm behind a series capacitor has no DC path to the source: a passive pole at
    # stationary s = 0, i.e. alpha-beta 0 and 2 f_1, declared for the GNC indentation
    nsys = build_network_system(_farm(1, 2, 0.3))
    assert {0.0, 100.0} <= set(nsys.axis_poles_ab_hz())
    assert per_unit_branches(nsys.network).has_capacitor


def test_cli_modes_and_analyze_network(tmp_path, capsys):
    path = tmp_path / "farm.toml"
    assert main(["network", "init", str(path), "--strings", "1", "--per-string", "1",
                 "--series-compensation", "0.3"]) == 0
    capsys.readouterr()
    assert main(["modes", "--network", str(path), "--json", "--modes", "3"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["rhp_modes"] >= 2 and not d["stable"] and len(d["modes"]) == 3
    assert d["modes"][0]["real_per_s"] > 0
    assert main(["analyze", "--network", str(path), "--json", "--set",
                 "turbine.*.converter.delay_model=pade"]) == 0
    a = json.loads(capsys.readouterr().out)
    assert a["gnc"]["closed_loop_rhp_poles"] == a["closed_loop_rhp_poles_found"] == d["rhp_modes"]
    assert a["modes"][0]["turbine_participation"]
    assert main(["analyze", "--network", str(path), "--case", "paper"]) == 2
    assert "--case: not with --network" in capsys.readouterr().err
    assert main(["simulate", "--network", str(path)]) == 2
    assert "--out DIR is required" in capsys.readouterr().err      # (simulated: docs/networks.md)


def test_farm_study_figure_is_a_figure():
    from matplotlib.figure import Figure

    from dfiglab.plots.network import plot_farm_study
    row = {"variant": "farm", "turbines": 2, "k_error": 0.01,
           "full": {"k_critical": 0.011, "turbine_participation": {"T1": 0.6, "T2": 0.4}},
           "aggregate": {"k_critical": 0.0111, "turbine_participation": {"aggregate": 1.0}}}
    assert isinstance(plot_farm_study([row, dict(row, variant="half_off")]), Figure)


@pytest.mark.slow
def test_network_study_cli(tmp_path, capsys):
    path = tmp_path / "farm.toml"
    assert main(["network", "init", str(path), "--strings", "1", "--per-string", "2"]) == 0
    capsys.readouterr()
    png = tmp_path / "study.png"
    assert main(["network", "study", str(path), "--json", "--figure", str(png)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["variant"] for r in rows] == ["farm", "uniform", "wide_spread",
                                            "long_collector", "half_off"]
    assert all(r["full"]["k_critical"] is not None for r in rows) and png.stat().st_size > 0
