"""The main job, ``dfiglab reproduce``: every file it promises, with the numbers in them."""

import csv
import json

import pytest

from dfiglab.cli import main


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "--out", str(out), "--force"]) == 0
    return out


def test_files(reproduced):
    for name in ("fig3.png", "fig3.csv", "fig3_scan.csv", "fig6a.png", "fig6b.png", "fig7a.png",
                 "fig7b.png", "fig8_gz1.png", "fig8_gz2.png", "fig9a.png", "table2.csv",
                 "table2.json", "summary.json", "index.html"):
        assert (reproduced / name).stat().st_size > 0, name


def test_table2_csv(reproduced):
    with (reproduced / "table2.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["method", "case", "paper_f_hz", "paper_phase_deg", "f_hz", "phase_deg"]
    assert len(rows) == 14                      # Table II of the paper has 14 rows
    assert {r["method"] for r in rows} == {"gz1", "gz2"}
    infeasible = [r for r in rows if r["f_hz"] == ""]
    assert {r["case"] for r in infeasible} == {"p-0.95_q+0.31"}


def test_summary_headline_numbers(reproduced):
    s = json.loads((reproduced / "summary.json").read_text())
    by = {(r["source"], r["method"]): r for r in s["section_3b"]}
    none = by[("Sec. III-B Fig. 7(a)", "none")]
    assert none["paper_f_hz"] == 114 and none["paper_phase_deg"] == 180.9
    assert none["phase_deg"] > 180 and none["stable"] is False
    assert by[("Sec. III-B Fig. 7(a)", "gz1")]["stable"] is True
    assert s["gnc_kp_2_57"]["encirclements"] == 2 and s["gnc_kp_1"]["stable"] is True
    assert 2.5 < s["critical_kp_pll_pu"]["none"] < 2.57
    td = s["fig9b_time_domain"]["continuous"]["peaks_hz"]
    assert td[0] < 0 < td[1] and abs(td[1] - 114.0) > 10      # not the paper's 114 Hz
    assert s["fig3_scan"]["scan_max_error_db"] < 1.0


def test_index_html_links_every_discrepancy(reproduced):
    html = (reproduced / "index.html").read_text()
    for anchor in ("oscillation-frequency", "gz1-rows", "gz2-rows", "scr5", "pq-plus",
                   "time-domain-verdict"):
        assert f"reproduction.md#{anchor}" in html, anchor
    assert "<img src='fig7a.png'" in html
