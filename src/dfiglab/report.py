"""Write the paper reproduction: figures, CSV/JSON tables and an HTML page (I/O only; all
numbers come from :mod:`dfiglab.reproduction` and :mod:`dfiglab.stability`)."""

from __future__ import annotations

import csv
import html
import json
import math
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from dfiglab import __version__
from dfiglab.admittance import admittance_parts_alphabeta
from dfiglab.io.frequency_response import write_frequency_response_csv
from dfiglab.io.jsonable import to_jsonable
from dfiglab.params import PAPER_CASE, Case, case_to_dict, with_overrides
from dfiglab.plots.bode import plot_equivalent_siso, plot_fig3
from dfiglab.plots.nyquist import plot_nyquist, plot_nyquist_3d
from dfiglab.reproduction import (
    compare,
    compare_all,
    critical_kp,
    frequency_axis_fig3,
    published_values,
)
from dfiglab.stability import assess, equivalent_siso, intersections
from dfiglab.system import build_system

__all__ = ["write_fig3", "write_reproduction", "EXPLANATIONS"]

EXPLANATIONS: dict[str, str] = {
    "oscillation-frequency": (
        "The paper's 114 Hz / -14 Hz do not follow from its own equations under any coherent "
        "convention: the critical mode sits near +144 / -44 Hz (dq ~94 Hz). Our time-domain "
        "simulation of the same system decides which one the modelled system does."),
    "phase-180": (
        "Near the stability boundary the phase difference is very sensitive (delay model, "
        "gain read-off); 180.5 vs 180.9 deg is within that sensitivity, and both say unstable."),
    "gz1-rows": (
        "G_z1 rows reproduce within a few Hz and a few degrees: the paper read them off Bode "
        "plots of an unpublished model whose delay and discretisation details are not given."),
    "gz2-rows": (
        "With the Table I PLL integral gain, K_pPLL s >> K_iPLL already holds above 50 Hz, so "
        "G_z2 behaves almost exactly like G_z1 and its crossing stays near 220 Hz, not 198 Hz."),
    "scr5": (
        "SCR 5 with reshaping: about 505 Hz / 62 deg under our conventions against the paper's "
        "524 Hz / 51.3 deg; the method used for Fig. 8 is not stated."),
    "pq-plus": (
        "P = -0.95, Q = +0.31 p.u. at SCR 2: no steady state exists with |V_g| = 1 on the "
        "paper's inductive grid (limit SCR 2.62; only X/R < 3.07 would carry it), so the paper "
        "cannot have solved the grid power flow for this row."),
}


def _explanation_key(row) -> str:
    if row.status.startswith("no operating point"):
        return "pq-plus"
    if row.method == "none":
        return "oscillation-frequency"
    if row.case == "scr5":
        return "scr5"
    return "gz2-rows" if row.method == "gz2" else "gz1-rows"


def _docs_link(anchor: str) -> str:
    docs = Path(__file__).resolve().parents[2] / "docs" / "reproduction.md"
    target = docs.as_uri() if docs.is_file() else "docs/reproduction.md"
    return f"{target}#{anchor}"


def _save(fig, path: Path) -> str:
    fig.savefig(path, dpi=110)
    return path.name


def write_fig3(out: Path, case: Case = PAPER_CASE, with_scan: bool = False) -> dict:
    """Fig. 3: Bode of the four Y_ab elements for full, SISO+i, SISO+m, SISO; fig3.csv.

    With ``with_scan`` the time-domain injection scan (default 61 points, serial) is drawn
    on top, as the paper's simulation points, and written as fig3_scan.csv; the agreement
    with the analytical model *with the simulator's R_s* is returned."""
    f = frequency_axis_fig3()
    parts = admittance_parts_alphabeta(case, f)
    write_frequency_response_csv(out / "fig3.csv", parts, {"case": case_to_dict(case),
                                 "figure": "Fig. 3", "dfiglab_version": __version__})
    result: dict = {"csv": "fig3.csv"}
    scan_resp = None
    if with_scan:
        from dfiglab.scan import ScanSpec, frequency_scan, model_for_scan, scan_errors

        scan = frequency_scan(case, ScanSpec())
        scan_resp = scan.response
        write_frequency_response_csv(out / "fig3_scan.csv", scan_resp,
                                     {"case": case_to_dict(case), "figure": "Fig. 3 scan",
                                      "failed_runs": list(scan.failed)})
        errs = [e for e in scan_errors(scan_resp, model_for_scan(case, scan_resp.f_hz))
                if e.relevant]
        result.update(scan_csv="fig3_scan.csv", scan_points=int(scan_resp.n_freq),
                      scan_simulated_s=scan.simulated_s, scan_wall_s=scan.wall_s,
                      scan_max_error_db=max(abs(e.error_db) for e in errs),
                      scan_max_error_deg=max(abs(e.error_deg) for e in errs))
    pos = {k: v for k, v in parts.items()}
    result["png"] = _save(plot_fig3(pos, scan=scan_resp), out / "fig3.png")
    return result


def _kp(case: Case, kp: float) -> Case:
    return with_overrides(case, {"pll.kp_pu": kp})


def write_reproduction(out: Path, case: Case = PAPER_CASE,
                       progress: Callable[[str], None] | None = None) -> dict:
    """Everything of ``dfiglab reproduce``: figures 3, 6, 7, 8, Table II, summary, index.html."""
    t0 = time.perf_counter()
    step = progress or (lambda msg: None)
    files: dict[str, str] = {}
    step("Fig. 3")
    fig3 = write_fig3(out, case, with_scan=True)
    files.update({f"fig3_{k}": v for k, v in fig3.items() if isinstance(v, str)})

    step("Fig. 6 (generalized Nyquist)")
    g1 = assess(_kp(case, 1.0), "none")
    g257 = assess(_kp(case, 2.57), "none")
    files["fig6a"] = _save(plot_nyquist({"K_pPLL = 1 p.u.": g1.gnc,
                                         "K_pPLL = 2.57 p.u.": g257.gnc}), out / "fig6a.png")
    files["fig6b"] = _save(plot_nyquist_3d(g257.gnc, title="K_pPLL = 2.57 p.u. (paper Fig. 6b)"),
                           out / "fig6b.png")

    step("Figs. 7-8 (equivalent SISO)")
    f = np.geomspace(10.0, 2000.0, 1500)
    f = f[np.abs(f - 100.0) > 1e-3]
    fig7 = {}
    for tag, kp in (("a", 2.57), ("b", 5.0)):
        c = _kp(case, kp)
        systems = {m: build_system(c, m) for m in ("none", "gz1", "gz2")}
        curves = {m: equivalent_siso(sy.device, sy.grid, f) for m, sy in systems.items()}
        marks = {m: [assess(c, m).principal("positive")] for m in curves}
        files[f"fig7{tag}"] = _save(plot_equivalent_siso(
            curves, marks, title=f"Equivalent SISO impedance, K_pPLL = {kp} p.u. (paper Fig. 7{tag})"),
            out / f"fig7{tag}.png")
        fig7[tag] = {m: [it.as_dict() for it in intersections(systems[m].device, systems[m].grid)]
                     for m in marks}
    fig8 = {}
    for mode in ("gz1", "gz2"):
        curves, marks = {}, {}
        for scr in (2.0, 5.0, 10.0):
            c = with_overrides(_kp(case, 2.57), {"grid.scr": scr})
            label = f"SCR {scr:g}"
            a = assess(c, mode)
            curves[label] = equivalent_siso(a.system.device, a.system.grid, f)
            marks[label] = [it for it in [a.principal("positive")] if it is not None]
            fig8.setdefault(mode, {})[label] = [it.as_dict() for it in a.intersections]
        files[f"fig8_{mode}"] = _save(plot_equivalent_siso(
            curves, marks, show_z11=False,
            title=f"Equivalent SISO impedance with {mode.upper()} for SCR 2, 5, 10 (paper Fig. 8)"),
            out / f"fig8_{mode}.png")

    step("Fig. 9 (time domain)")
    fig9 = _fig9_time_domain(out, files)

    step("Table II and headline numbers")
    rows = compare_all(case)
    table2 = [r for r in rows if r.source == "Table II"]
    with (out / "table2.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "case", "paper_f_hz", "paper_phase_deg", "f_hz", "phase_deg"])
        for r in table2:
            w.writerow([r.method, r.case, r.paper_f_hz, r.paper_phase_deg,
                        "" if math.isnan(r.f_hz) else f"{r.f_hz:.2f}",
                        "" if math.isnan(r.phase_deg) else f"{r.phase_deg:.2f}"])
    (out / "table2.json").write_text(json.dumps(to_jsonable(
        [dict(r.as_dict(), explanation=_explanation_key(r)) for r in table2]), indent=2))
    files.update(table2_csv="table2.csv", table2_json="table2.json")

    headline = [r for r in rows if r.source != "Table II"]
    kp_crit = {m: critical_kp(case, m) for m in ("none",)}
    summary = {
        "dfiglab_version": __version__,
        "case": case_to_dict(case),
        "conventions": "docs/conventions.md",
        "section_3b": [dict(r.as_dict(), explanation=_explanation_key(r)) for r in headline],
        "gnc_kp_2_57": {"paper_oscillation_hz": [114.0, -14.0],
                        "oscillation_hz": list(g257.gnc.oscillation_hz),
                        "encirclements": g257.gnc.encirclements, "stable": g257.stable},
        "gnc_kp_1": {"encirclements": g1.gnc.encirclements, "stable": g1.stable},
        "fig9b_time_domain": fig9,
        "fig3_scan": {k: v for k, v in fig3.items() if k.startswith("scan_")},
        "critical_kp_pll_pu": kp_crit,
        "fig7": fig7,
        "fig8": fig8,
        "hypotheses": _hypotheses(case),
        "boundary_mode": _boundary_mode(case),
        "wall_s": None,
    }
    summary["wall_s"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(to_jsonable(summary), indent=2))
    files["summary"] = "summary.json"
    step("index.html")
    (out / "index.html").write_text(_html(rows, summary, files))
    files["index"] = "index.html"
    return {"files": files, "summary": summary}


def _fig9_time_domain(out: Path, files: dict) -> dict:
    """Fig. 9 in the time domain: FFT of the PCC voltage over 2.5-2.9 s for the continuous
    (like for like with eq. (7)) and the sampled PLL, and the waveform plot."""
    from dfiglab.emt import SimOptions, simulate_scenario
    from dfiglab.plots.timeseries import plot_timeseries
    from dfiglab.scenarios import load_scenario
    from dfiglab.spectrum import find_peaks, space_vector, spectrum

    scenario = load_scenario("fig9")
    result = {"paper_hz": [114.0, -14.0], "window_s": [2.5, 2.9]}
    for pll in ("continuous", "sampled"):
        r = simulate_scenario(scenario, options=SimOptions(pll=pll))
        ts = r.timeseries
        x = space_vector(ts.column("v_sa"), ts.column("v_sb"), ts.column("v_sc"))
        peaks = [p for p in find_peaks(spectrum(ts.t_s, x, 2.5, 2.9), 12)
                 if abs(p.f_hz - 50.0) > 5.0][:2]
        result[pll] = {"peaks_hz": sorted(p.f_hz for p in peaks),
                       "magnitudes_pu": [p.magnitude for p in sorted(peaks, key=lambda p: p.f_hz)],
                       "wall_s": r.wall_s}
        if pll == "sampled":
            files["fig9a"] = _save(plot_timeseries(ts, r.events_applied), out / "fig9a.png")
    return result


def _hypotheses(case: Case) -> list[dict]:
    """Alternative conventions tried against the headline numbers (docs/reproduction.md)."""
    variants = [
        ("baseline (delay 1.5 T_s, R_s neglected)", {}, "shifted"),
        ("delay 1.0 T_s", {"converter.delay_samples": 1.0}, "shifted"),
        ("R_s kept in the model", {"model.include_stator_resistance": True}, "shifted"),
        ("eq. (16) with Z_g22 = Z_g(s) (unshifted)", {}, "unshifted"),
    ]
    pv = {p.key: p for p in published_values()}
    targets = [pv["Sec. III-B Fig. 7(a)|none|base"], pv["Sec. III-B Fig. 7(a)|gz1|base"],
               pv["Sec. III-B Fig. 7(a)|gz2|base"]]
    out = []
    for label, over, g22 in variants:
        base = with_overrides(case, over)
        entry = {"variant": label, "rows": []}
        for t in targets:
            if g22 == "shifted":
                r = compare(t, base)
                entry["rows"].append({"method": t.method, "paper": [t.f_hz, t.phase_difference_deg],
                                      "dfiglab": [r.f_hz, r.phase_deg], "stable": r.stable})
            else:
                sy = build_system(with_overrides(base, {"pll.kp_pu": t.kp_pll_pu}), t.method)
                its = [i for i in intersections(sy.device, sy.grid, grid_22="unshifted")
                       if i.sequence == "positive" and i.f_hz > case.machine.f1_hz]
                best = max(its, key=lambda i: i.phase_difference_deg) if its else None
                entry["rows"].append({"method": t.method, "paper": [t.f_hz, t.phase_difference_deg],
                                      "dfiglab": [best.f_hz, best.phase_difference_deg] if best
                                      else [None, None], "stable": None})
        out.append(entry)
    return out


BOUNDARY_VARIANTS: tuple[dict, ...] = (
    {}, {"converter.delay_samples": 0.5}, {"converter.delay_samples": 1.0},
    {"converter.delay_samples": 2.0}, {"machine.rotor_frequency_hz": 40.0},
    {"machine.rotor_frequency_hz": 60.0}, {"grid.scr": 2.1}, {"pll.ki_pu": 0.2},
    {"model.include_stator_resistance": True},
    {"current_control.kp_printed": 8.0, "current_control.ki_printed": 800.0},
    {"current_control.kp_printed": 10.0, "current_control.ki_printed": 1000.0},
    {"current_control.kp_printed": 25.0, "current_control.ki_printed": 2500.0},
)
"""Conventions and parameters varied to see where the critical mode can sit."""


def _boundary_mode(case: Case) -> list[dict]:
    """Critical K_pPLL and the GNC oscillation frequencies just past it, per variant."""
    out = []
    for over in BOUNDARY_VARIANTS:
        base = with_overrides(case, over)
        kc = critical_kp(base, "none", bracket=(0.2, 30.0), tol=1e-3)
        osc = [] if math.isnan(kc) else list(
            assess(with_overrides(base, {"pll.kp_pu": kc * 1.01}), "none").gnc.oscillation_hz)
        out.append({"variant": over or "baseline", "critical_kp_pll_pu": kc,
                    "oscillation_hz_at_1.01_critical": osc})
    return out


def _fmt(x: float, nd: int = 1) -> str:
    return "&ndash;" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def _fig9_table(d: dict) -> str:
    rows = "".join(
        f"<tr><td>{pll} PLL, R<sub>s</sub> kept</td><td>+114 / &minus;14</td>"
        f"<td>{d[pll]['peaks_hz'][1]:+.1f} / {d[pll]['peaks_hz'][0]:+.1f}</td>"
        f"<td><a href='{_docs_link('time-domain-verdict')}'>time-domain-verdict</a></td></tr>"
        for pll in ("continuous", "sampled") if len(d[pll]["peaks_hz"]) == 2)
    return ("<h2>Fig. 9(b): FFT of the stator voltage, 2.5-2.9 s (time-domain simulation)</h2>"
            "<table><thead><tr><th>simulator</th><th>paper [Hz]</th><th>dfiglab [Hz]</th>"
            f"<th>why</th></tr></thead><tbody>{rows}</tbody></table>")


def _html(rows, summary: dict, files: dict) -> str:
    def table(rs, title):
        body = []
        for r in rs:
            key = _explanation_key(r)
            body.append(
                "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in (r.source, r.method, r.case))
                + f"<td>{_fmt(r.paper_f_hz, 0)}</td><td>{_fmt(r.paper_phase_deg)}</td>"
                + f"<td>{_fmt(r.f_hz)}</td><td>{_fmt(r.phase_deg)}</td>"
                + f"<td>{_fmt(r.df_hz)}</td><td>{_fmt(r.dphase_deg)}</td>"
                + f"<td><a href='{_docs_link(key)}' "
                f"title='{html.escape(EXPLANATIONS[key])}'>{key}</a></td></tr>")
        return (f"<h2>{title}</h2><table><thead><tr><th>source</th><th>method</th><th>case</th>"
                "<th>paper f [Hz]</th><th>paper phase [deg]</th><th>dfiglab f [Hz]</th>"
                "<th>dfiglab phase [deg]</th><th>&Delta;f [Hz]</th><th>&Delta;phase [deg]</th>"
                "<th>why</th></tr></thead><tbody>" + "".join(body) + "</tbody></table>")

    gnc = summary["gnc_kp_2_57"]
    osc = ", ".join(f"{f:+.1f} Hz" for f in gnc["oscillation_hz"])
    sc = summary.get("fig3_scan", {})
    scan_cap = (f"; markers: time-domain injection scan ({sc.get('scan_points')} points, R<sub>s</sub> "
                f"kept), within {sc.get('scan_max_error_db', float('nan')):.2f} dB / "
                f"{sc.get('scan_max_error_deg', float('nan')):.2f} deg of the model with R<sub>s</sub>"
                if sc else "")
    figs = [("fig3_png", "Fig. 3: Y<sub>&alpha;&beta;</sub> by part" + scan_cap),
            ("fig6a", "Fig. 6(a): eigen-loci, K<sub>pPLL</sub> = 1 and 2.57 p.u."),
            ("fig6b", "Fig. 6(b): 3-D view, K<sub>pPLL</sub> = 2.57 p.u."),
            ("fig7a", "Fig. 7(a): equivalent SISO, K<sub>pPLL</sub> = 2.57 p.u."),
            ("fig7b", "Fig. 7(b): equivalent SISO, K<sub>pPLL</sub> = 5 p.u."),
            ("fig8_gz1", "Fig. 8: SCR 2, 5, 10 with G<sub>z1</sub>"),
            ("fig8_gz2", "Fig. 8: SCR 2, 5, 10 with G<sub>z2</sub>"),
            ("fig9a", "Fig. 9(a): time domain, K<sub>pPLL</sub> 1 &rarr; 2.57 p.u. at 2 s, "
                      "G<sub>z1</sub> at 3 s, G<sub>z2</sub> at 3.5 s (sampled PLL)")]
    fig_html = "".join(f"<figure><img src='{files[k]}' alt='{html.escape(k)}'><figcaption>{cap}"
                       "</figcaption></figure>" for k, cap in figs if k in files)
    expl = "".join(f"<dt id='{k}'>{k}</dt><dd>{html.escape(v)} "
                   f"(<a href='{_docs_link(k)}'>docs/reproduction.md</a>)</dd>"
                   for k, v in EXPLANATIONS.items())
    head = [r for r in rows if r.source != "Table II"]
    t2 = [r for r in rows if r.source == "Table II"]
    kp = summary["critical_kp_pll_pu"]["none"]
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>dfiglab: paper reproduction</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; }}
table {{ border-collapse: collapse; margin: 1em 0; font-size: 0.9em; }}
th, td {{ border: 1px solid #bbb; padding: 4px 8px; text-align: right; }}
th {{ background: #eef; }} td:nth-child(-n+3) {{ text-align: left; }}
figure {{ display: inline-block; margin: 0.5em; width: 48%; vertical-align: top; }}
figure img {{ width: 100%; border: 1px solid #ddd; }} figcaption {{ font-size: 0.85em; }}
.verdict {{ padding: 0.6em 1em; background: #fff4e5; border-left: 4px solid #f90; }}
dt {{ font-weight: bold; margin-top: 0.6em; }}
</style></head><body>
<h1>dfiglab {__version__}: reproduction of Xiong et al., impedance reshaping of a DFIG</h1>
<p class="verdict">Rated case, SCR 2: K<sub>pPLL</sub> = 1 p.u. is
<b>{'stable' if summary['gnc_kp_1']['stable'] else 'unstable'}</b>; K<sub>pPLL</sub> = 2.57 p.u. is
<b>{'stable' if gnc['stable'] else 'unstable'}</b> ({gnc['encirclements']} encirclements of &minus;1,
oscillation at {osc}; the paper: +114 Hz and &minus;14 Hz). Critical K<sub>pPLL</sub> without
reshaping: {_fmt(kp, 3)} p.u. Conventions: docs/conventions.md.</p>
{table(head, "Section III-B and Fig. 8 headline numbers")}
{_fig9_table(summary["fig9b_time_domain"])}
{table(t2, "Table II (robustness, K<sub>pPLL</sub> = 2.57 p.u. assumed, SCR 2)")}
<h2>Figures</h2>{fig_html}
<h2>Why numbers differ</h2><dl>{expl}</dl>
<p>Generated in {summary['wall_s']:.1f} s. Data: table2.csv, table2.json, summary.json, fig3.csv.</p>
</body></html>
"""
