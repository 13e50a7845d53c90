"""``simulate``: the output-size refusal (before anything runs or is written), channel
selection, and ``--case FILE`` (issue 23)."""

import json

import numpy as np
import pandas as pd
import pytest

from dfiglab.cli import main
from dfiglab.io.timeseries import read_timeseries_csv, read_timeseries_npz


def _err(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def test_microsecond_sample_time_is_refused_before_anything_is_written(tmp_path, capsys):
    # this once wrote 2.7 GB without a word: 4e6 rows of 22 columns
    out = tmp_path / "o"
    assert main(["simulate", "fig9", "--set", "converter.sample_time_s=1e-6", "--out",
                 str(out), "--no-progress"]) == 2
    err = _err(capsys)
    assert "above --max-output-mb 500" in err and "4000001 rows x 21 channels" in err
    assert "--decimation" in err and "--channels" in err
    # csv + npz, 21 channels and the time: at least 4e6 x 22 x (8 + 17) bytes
    total_mb = float(err.split("would take up to ")[1].split(" MB")[0])
    assert 4e6 * 22 * 25 / 1e6 * 0.9 < total_mb < 4e6 * 22 * 40 / 1e6
    assert not out.exists()


def test_estimates_bound_every_real_file_and_the_suggested_decimation_fits(tmp_path, capsys):
    out = tmp_path / "o"
    # 1 MB is too small for 4001 rows of every channel in CSV ...
    assert main(["simulate", "fig9", "--decimation", "10", "--format", "csv", "--out",
                 str(out), "--no-progress", "--no-plot", "--max-output-mb", "1"]) == 2
    err = _err(capsys)
    need = int(err.split("--decimation ")[1].split()[0])
    assert not out.exists()
    # ... the decimation it names fits
    assert main(["simulate", "fig9", "--decimation", str(need), "--format", "csv", "--out",
                 str(out), "--no-progress", "--no-plot", "--max-output-mb", "1"]) == 0
    capsys.readouterr()
    # every format's estimate against what its writer really wrote (headers aside)
    for fmt, name in [("csv,npz,mat", None), ("comtrade-ascii", "waveforms.dat"),
                      ("comtrade-binary", "waveforms.dat"),
                      ("comtrade-binary32", "waveforms.dat")]:
        one = tmp_path / fmt.replace(",", "_")
        assert main(["simulate", "fig9", "--decimation", "40", "--format", fmt, "--out",
                     str(one), "--no-progress", "--no-plot", "--json"]) == 0
        est = json.loads(capsys.readouterr().out)["output_estimate_bytes"]
        assert list(est) == fmt.split(",")
        for f, nbytes in est.items():
            real = (one / (name or f"waveforms.{f}")).stat().st_size
            assert 0.4 * nbytes <= real <= nbytes + 20_000, (f, real, nbytes)


def test_channel_selection_writes_only_those_columns(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["simulate", "fig9", "--decimation", "20", "--channels", "v_s[abc],p, f_pll",
                 "--out", str(out), "--no-progress", "--no-plot", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    want = ("v_sa", "v_sb", "v_sc", "p", "f_pll")
    assert tuple(summary["channels"]) == want
    ts, meta = read_timeseries_csv(out / "waveforms.csv")
    assert ts.names == want and meta["channels"] == list(want)
    npz, _ = read_timeseries_npz(out / "waveforms.npz")
    assert npz.names == want
    np.testing.assert_array_equal(ts.values, npz.values)    # the CSV is exact
    np.testing.assert_array_equal(ts.t_s, npz.t_s)
    # pandas reads it too (the '# meta:' line first), to the same bits
    df = pd.read_csv(out / "waveforms.csv", skiprows=1)
    assert list(df.columns) == ["t [s]", "v_sa [pu]", "v_sb [pu]", "v_sc [pu]", "p [pu]",
                                "f_pll [Hz]"]
    np.testing.assert_array_equal(df.to_numpy()[:, 1:], npz.values)
    # the spectrum still sees the voltages (every channel is in memory)
    assert json.loads((out / "spectrum.json").read_text())["peaks"]


@pytest.mark.parametrize("text", ["nope", "v_sa,zz*", ","])
def test_unknown_channel_lists_the_channels(tmp_path, capsys, text):
    out = tmp_path / "o"
    assert main(["simulate", "fig9", "--channels", text, "--out", str(out),
                 "--no-progress"]) == 2
    err = _err(capsys)
    assert "--channels" in err and "v_sa, v_sb" in err and "g22" in err
    assert not out.exists()


@pytest.mark.parametrize("bad", ["0", "-1", "nan", "inf", "x", "2e9"])
def test_bad_output_limit_is_one_line(tmp_path, capsys, bad):
    assert main(["simulate", "fig9", "--max-output-mb", bad, "--out",
                 str(tmp_path / "o")]) == 2
    assert "--max-output-mb" in _err(capsys) and not (tmp_path / "o").exists()


def _case_file(tmp_path):
    path = tmp_path / "weak.toml"
    path.write_text('base = "paper"\n[grid]\nscr = 3.0\n')
    return path


def test_case_alone_runs_the_steady_scenario_on_it(tmp_path, capsys):
    case = _case_file(tmp_path)
    out = tmp_path / "o"
    assert main(["simulate", "--case", str(case), "--decimation", "10", "--out", str(out),
                 "--no-progress", "--no-plot", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scenario"] == "steady" and summary["simulated_s"] == pytest.approx(2.0)
    assert summary["case"]["grid"]["scr"] == 3.0 and summary["case_source"] == str(case)
    assert not summary["diverged"]


def test_scenario_events_run_on_the_given_case(tmp_path, capsys):
    case = _case_file(tmp_path)
    out = tmp_path / "o"
    assert main(["simulate", "fig9", "--case", str(case), "--set", "grid.x_over_r=8",
                 "--decimation", "10", "--out", str(out), "--no-progress", "--no-plot",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["scenario"] == "fig9"
    assert summary["case"]["grid"]["scr"] == 3.0 and summary["case"]["grid"]["x_over_r"] == 8
    applied = summary["events"]
    assert len(applied) == 4 and summary["model_options"]["reshaping.mode (at the end)"] == "gz2"


def test_bad_case_file_names_the_flag(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[grid]\nscrr = 3.0\n")
    assert main(["simulate", "--case", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = _err(capsys)
    assert err.startswith("dfiglab: --case") or "--case" in err, err
    assert "scrr" in err
    assert main(["simulate", "--out", str(tmp_path / "o")]) == 2
    assert "--case" in _err(capsys)


def test_simulate_imports_neither_scipy_optimize_nor_pandas(tmp_path):
    # the causes of the whole-command time (issue 24, section 4; timing: bench_startup.py):
    # the mode fit is dfiglab's own, the CSV writer pyarrow's without its pandas shim
    import subprocess
    import sys
    code = ("import sys, json\nfrom dfiglab.cli import main\n"
            f"rc = main(['simulate', 'fig9', '--no-plot', '--no-progress', '--decimation', '10', "
            f"'--out', {str(tmp_path / 'o')!r}])\n"
            "print(json.dumps([rc, sorted(m for m in sys.modules if m.startswith(('scipy.optimize', "
            "'pandas')))]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    rc, loaded = json.loads(out.stdout.splitlines()[-1])
    assert rc == 0 and loaded == []
    assert (tmp_path / "o" / "waveforms.csv").is_file()


@pytest.mark.parametrize("gsc", [False, True])
def test_predicted_channels_are_the_recorded_ones(gsc):
    from dfiglab.cli.simulate import channel_names
    from dfiglab.emt import simulate_case
    from dfiglab.params import load_case
    case = load_case("paper", {"gsc.enabled": gsc, "grid.scr": 3.0})
    ts = simulate_case(case, 0.01).timeseries
    assert channel_names(case) == ts.names and len(ts.names) == (26 if gsc else 21)
    if not gsc:                            # the drive train's speeds come last
        case = load_case("paper", {"drive_train.enabled": True, "grid.scr": 3.0})
        ts = simulate_case(case, 0.01).timeseries
        assert channel_names(case) == ts.names and ts.names[-2:] == ("omega_g", "omega_t")


def test_channel_patterns_select_exactly_their_matches_in_recording_order():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from dfiglab.cli.simulate import select_channels
    names = ("v_sa", "v_sb", "v_sc", "i_sa", "p", "q", "f_pll", "v_sd", "v_sq", "i_fd")

    @settings(max_examples=60, deadline=None)
    @given(st.lists(st.sampled_from(names), min_size=1, max_size=6),
           st.sampled_from(["", " ", "*"]))
    def check(chosen, decoration):
        # exact names (with spaces around) and, for '*', their one-glob generalisation
        pats = [f"{decoration}{n}" if decoration != "*" else n[:-1] + "*" for n in chosen]
        got = select_channels(",".join(pats), names)
        want = {n for n in names for c in chosen
                if n == c or (decoration == "*" and n.startswith(c[:-1]))}
        assert got == tuple(n for n in names if n in want)
    check()
