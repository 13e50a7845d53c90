"""Command-line interface: exit codes, JSON fields, never overwriting results."""

import json

import pytest

from dfiglab.cli import main
from dfiglab.params import PAPER_CASE, with_overrides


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
    """The unstable case's growth rates pair with its oscillation frequencies, positive as
    its located RHP poles; with R_s the near-axis poles the GNC refined around are the
    device's open-loop eigenvalues within 10 1/s of the axis (the state space, an
    independent method: the stator-flux mode, dq -+ j w_1), shifted to alpha-beta."""
    import numpy as np

    from dfiglab.devices.system import build_system
    from dfiglab.modal.statespace import device_model

    assert main(["analyze", "--set", "pll.kp_pu=2.57", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    g = d["gnc"]
    assert len(g["growth_per_s"]) == len(g["oscillation_hz"]) == 2
    assert all(r > 0 for r in g["growth_per_s"])
    assert g["near_axis_poles"] == [] and g["near_axis_poles_left_out"] == 0
    assert main(["analyze", "--set", "model.include_stator_resistance=true", "--json"]) == 0
    g = json.loads(capsys.readouterr().out)["gnc"]
    got = [complex(p["real_per_s"], 2 * np.pi * (p["alphabeta_hz"] - 50.0))
           for p in g["near_axis_poles"]]
    case = build_system(with_overrides(PAPER_CASE, {"model.include_stator_resistance": True})).case
    lam = np.linalg.eigvals(device_model(case).a)
    got.sort(key=lambda z: z.imag)
    assert len(got) == 2 and abs(got[0] - got[1].conjugate()) <= 1e-9 * abs(got[0])
    for p in got:
        assert abs(p.real) <= 10.0
        assert np.min(np.abs(lam - p)) <= 1e-6 * abs(p), (p, lam[np.argmin(np.abs(lam - p))])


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
