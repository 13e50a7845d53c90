"""Command-line interface: exit codes, JSON fields, never overwriting results."""

import json

import pytest

from dfiglab.cli import main


def test_analyze_json_fields(capsys):
    assert main(["analyze", "--set", "pll.kp_pu=2.57", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["stable"] is False
    assert d["gnc"]["encirclements"] == 2
    assert len(d["gnc"]["oscillation_hz"]) == 2
    assert {"sequence", "f_hz", "phase_difference_deg"} <= set(d["intersections"][0])
    assert {"real_per_s", "f_hz"} <= set(d["closed_loop_poles"][0])
    assert d["closed_loop_poles"][0]["real_per_s"] > 0
    assert d["operating_point"]["v_sd0"] == pytest.approx(0.7071, abs=1e-4)


def test_analyze_json_gives_the_gnc_growth_and_its_near_axis_poles(capsys):
    """The unstable case's growth rates pair with its oscillation frequencies and agree in
    sign with the located RHP poles; with R_s the stator-flux pole (dq -0.41 +- j w_1 1/s,
    the state space's) is the near-axis pole the GNC refined around, at alpha-beta
    f_1 +- (f_1 - 0.22 Hz), i.e. 0.22 and 99.78 Hz."""
    assert main(["analyze", "--set", "pll.kp_pu=2.57", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    g = d["gnc"]
    assert len(g["growth_per_s"]) == len(g["oscillation_hz"]) == 2
    assert all(r > 0 for r in g["growth_per_s"])
    assert g["near_axis_poles"] == [] and g["near_axis_poles_left_out"] == 0
    assert main(["analyze", "--set", "model.include_stator_resistance=true", "--json"]) == 0
    g = json.loads(capsys.readouterr().out)["gnc"]
    poles = sorted(g["near_axis_poles"], key=lambda p: p["alphabeta_hz"])
    assert len(poles) == 2
    assert all(-1.0 < p["real_per_s"] < -0.1 for p in poles)
    assert poles[0]["alphabeta_hz"] + poles[1]["alphabeta_hz"] == pytest.approx(100.0, abs=1e-6)
    assert 0.1 < poles[0]["alphabeta_hz"] < 0.4


def test_analyze_reshaping_text(capsys):
    assert main(["analyze", "--set", "pll.kp_pu=2.57", "--reshaping", "gz1"]) == 0
    out = capsys.readouterr().out
    assert "STABLE" in out and "intersections" in out


def test_analyze_no_operating_point_exits_2(capsys):
    assert main(["analyze", "--set", "grid.scr=1.5", "--json"]) == 2
    captured = capsys.readouterr()
    assert "no steady state" in json.loads(captured.out)["error"]
    assert captured.err.count("\n") == 1


def test_analyze_bad_key_exits_2(capsys):
    assert main(["analyze", "--set", "grid.scrr=3"]) == 2
    assert "grid.scrr: unknown key" in capsys.readouterr().err


def test_figure_fig3_and_no_overwrite(tmp_path, capsys):
    out = tmp_path / "f3"
    assert main(["figure", "fig3", "--out", str(out)]) == 0
    assert (out / "fig3.png").stat().st_size > 10_000
    header = (out / "fig3.csv").read_text().splitlines()[0]
    assert header == "f_hz,part,element,real,imag"
    (out / "mine.txt").write_text("user data")
    assert main(["figure", "fig3", "--out", str(out)]) == 2      # non-empty: refuse
    assert (out / "mine.txt").read_text() == "user data"
