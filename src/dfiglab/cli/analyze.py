"""``dfiglab analyze``: is this case stable, at which frequency, with what margin?"""

from __future__ import annotations

import argparse
import math

from dfiglab.cli.common import add_case_arguments, case_from_args, count_arg, fail, print_json
from dfiglab.core.constants import RESHAPING_MODES
from dfiglab.devices.operating import NoOperatingPointError
from dfiglab.params import ParameterError, with_overrides
from dfiglab.params.workload import ANALYZE_POLE_GROWTH, pole_search_work
from dfiglab.stability import assess

__all__ = ["register", "run", "analysis_dict"]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``analyze`` sub-command to ``sub`` (the ``dfiglab`` sub-parsers)."""
    p = sub.add_parser("analyze", help="stability of one case: GNC, eq. (16) intersections, "
                       "closed-loop poles", description=__doc__)
    add_case_arguments(p)
    p.add_argument("--reshaping", choices=RESHAPING_MODES, default=None,
                   help="reshaping branch (default: the case's reshaping.mode)")
    p.add_argument("--poles", type=count_arg, default=6, metavar="N",
                   help="how many least-damped closed-loop poles to report (default 6)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    # data instead of models (docs/grids.md)
    p.add_argument("--admittance", default=None, metavar="FILE",
                   help="measured device admittance (dfiglab scan.csv or a plain CSV table) "
                        "instead of the DFIG model")
    p.add_argument("--grid-file", default=None, metavar="FILE",
                   help="grid impedance table (same as --set grid.impedance_file=FILE)")
    p.add_argument("--fit", action="store_true",
                   help="with --admittance: fit a rational model to get closed-loop poles")
    from dfiglab.cli.analyze_data import add_data_arguments
    add_data_arguments(p)          # --format, --grid-admittance, SI base (docs/formats.md)
    p.add_argument("--network", default=None, metavar="FILE",
                   help="a network file (many turbines and buses, docs/networks.md); --set "
                        "then addresses KIND.NAME.FIELD")
    p.set_defaults(func=run)


def analysis_dict(case, reshaping: str | None, n_poles: int = 6) -> dict:
    """Everything ``analyze --json`` prints, as plain data.

    Parameters
    ----------
    case : Case
        The system.
    reshaping : str or None
        Reshaping mode (None: the case's ``reshaping.mode``).
    n_poles : int
        How many least-damped closed-loop poles to list.

    Returns
    -------
    dict
        Verdicts, GNC details, eq. (16) intersections [Hz, deg], poles [1/s, Hz], operating
        point [p.u.] and the parameters used.
    """
    from dfiglab.verdicts.verdict import headline

    a = assess(case, reshaping, poles=True, max_pole_growth=ANALYZE_POLE_GROWTH)   # bounded
    h = headline(case, assessment=a)
    poles = a.poles
    principal = a.principal("positive")
    located = [p.as_dict() for p in poles.least_damped(n_poles)]
    if h.state_space.available:
        least = {"source": "state space", "delay": h.state_space.delay,
                 "modes": h.state_space.as_dicts(n_poles), "not_available_reason": None}
    else:
        least = {"source": None, "delay": None, "modes": [],
                 "not_available_reason": h.state_space.reason}
    return {
        **h.as_dict(),
        "case": case.name,
        "model_options": a.options,
        "reshaping": a.reshaping,
        "stable": a.stable,
        "gnc": {"encirclements": a.gnc.encirclements,
                "open_loop_rhp_poles": a.gnc.open_loop_rhp_poles,
                "closed_loop_rhp_poles": a.gnc.closed_loop_rhp_poles,
                "oscillation_hz": list(a.gnc.oscillation_hz),
                "growth_per_s": list(a.gnc.growth_per_s),
                "crossings": [c.as_dict() for c in a.gnc.crossings],
                "near_axis_poles": [{"real_per_s": p.real, "alphabeta_hz": p.imag / (2 * math.pi)}
                                    for p in a.gnc.near_axis_poles_ab],
                "near_axis_poles_left_out": a.gnc.near_axis_poles_left_out,
                "closest_approach_hz": list(a.gnc.closest_hz),
                "closest_distance": list(a.gnc.closest_distance)},
        "intersections": [it.as_dict() for it in a.intersections],   # principal, oscillation
        "principal_intersection": None if principal is None else principal.as_dict(),
        "siso_stable": a.siso_stable,
        "least_damped_modes": least,
        "poles_located_by_root_search": located,
        "closed_loop_poles": located,
        "closed_loop_rhp_poles_found": poles.rhp_count,
        "oscillation_from_poles_hz": sorted(p.alphabeta_hz for p in poles.poles
                                            if p.real_per_s > 0),
        "closed_loop_rhp_poles_expected": poles.rhp_expected,
        "pole_search_complete": poles.complete,
        "pole_search_region": {"real_per_s": list(poles.sigma_range), "f_max_hz": poles.f_max_hz},
        "pole_search_work": pole_search_work(max_growth=ANALYZE_POLE_GROWTH).as_dict(),
        "operating_point": a.operating_point.as_dict(),
        "parameters": {"pll.kp_pu": case.pll.kp_pu, "grid.scr": case.grid.scr,
                       "operating.p_ref_pu": case.operating.p_ref_pu,
                       "operating.q_ref_pu": case.operating.q_ref_pu,
                       "machine.rotor_frequency_hz": case.machine.rotor_frequency_hz},
    }


def _print_text(d: dict) -> None:
    from dfiglab.verdicts.verdict import headline_lines

    for line in headline_lines(d):
        print(line)
    op = d["operating_point"]
    print(f"case {d['case']}, reshaping {d['reshaping']}")
    if d.get("model_options"):
        opts = dict(d["model_options"])
        parts = opts.pop("parts", None) if opts.get("device") == "parallel" else None
        if parts is None:
            print("model options: " + ", ".join(f"{k} {v}" for k, v in opts.items()))
        else:                           # the turbine: one line per device at the PCC
            print("model options: " + ", ".join(f"{k} {v}" for k, v in opts.items()
                                                 if k != "device"))
            for part in parts:
                print("  device " + ", ".join(f"{k} {v}" for k, v in part.items()
                                             if k != "device") + f" ({part['device']})")
    parts = (d.get("model_options") or {}).get("parts", ())
    if not any(p.get("device") == "grid_side_converter" for p in parts):
        # the GSC's current and voltage only when the GSC is modelled (they are 0 then)
        op = {k: v for k, v in op.items() if k not in ("i_fd0", "i_fq0", "e_fd0", "e_fq0")}
    print("operating point [p.u.]: " + ", ".join(f"{k} {v:+.4f}" for k, v in op.items()))
    g = d["gnc"]
    verdict = "STABLE" if d["stable"] else "UNSTABLE"
    osc = ", ".join(f"{f:+.1f} Hz" for f in g["oscillation_hz"])
    if osc:
        reading = f"oscillation at {osc}"
    elif d["stable"]:
        reading = "no oscillation"
    else:   # the encirclements come from the arc of an axis pole (e.g. a series capacitor)
        reading = "no crossing away from the axis poles; see the closed-loop poles"
    print(f"GNC (eq. 15): {verdict}: {g['encirclements']} encirclement(s) of -1, "
          f"{g['open_loop_rhp_poles']} open-loop RHP pole(s); " + reading)
    print("intersections |Z_eq| = |Z_geq| (eq. 16):")
    for it in d["intersections"]:
        if it["oscillation"]:
            flag = "  <- principal, phase difference > 180 deg: oscillation"
        elif it["principal"]:
            flag = "  <- principal" + (" (the margin)" if it["sequence"] == "positive" else "")
        elif it["phase_difference_deg"] > 180.0:
            flag = "  (not principal: below f_1, not a margin)"
        else:
            flag = ""
        print(f"  {it['sequence']:>8}  {it['f_hz']:+9.2f} Hz  {it['phase_difference_deg']:7.2f} deg{flag}")
    if not d["intersections"]:
        print("  none in 1 Hz .. 5 kHz")
    m = d["margin_deg"]
    print("margin (eq. 16, 180 deg - principal phase difference): "
          + (f"not applicable ({d['margin_not_applicable_reason']})" if m is None
             else f"{m:.2f} deg"))
    print(f"eq. (16) verdict: {'stable' if d['siso_stable'] else 'UNSTABLE'}")
    lm = d["least_damped_modes"]
    if lm["source"] is None:
        print(f"least-damped modes not available ({lm['not_available_reason']})")
    else:
        print(f"least-damped modes (state space, {lm['delay']}; dq frame):")
        for p in lm["modes"]:
            print(f"  {p['real_per_s']:+9.3f} 1/s  {p['f_hz']:+8.2f} Hz (alpha-beta "
                  f"{p['alphabeta_hz']:+8.2f} Hz)  zeta {p['damping_ratio']:+.4f}")
    r = d["pole_search_region"]
    print("poles located by the root search (dq frame, exact delay; every RHP pole, LHP poles "
          f"only where found in Re s >= {r['real_per_s'][0]:+g} 1/s):")
    for p in d["poles_located_by_root_search"]:
        print(f"  {p['real_per_s']:+9.3f} 1/s  {p['f_hz']:+8.2f} Hz (alpha-beta {p['alphabeta_hz']:+8.2f} Hz)"
              f"  zeta {p['damping_ratio']:+.4f}")
    if not d["pole_search_complete"]:
        print(f"  pole search incomplete: {d['closed_loop_rhp_poles_found']} of "
              f"{d['closed_loop_rhp_poles_expected']} RHP poles located within the work bound "
              f"({d['pole_search_work']['worst_case_evaluations']} model evaluations); "
              "the GNC verdict stands")
    if not d["poles_located_by_root_search"]:
        print(f"  none found in Re s {r['real_per_s'][0]:+g} .. {r['real_per_s'][1]:+g} 1/s, "
              f"|f| <= {r['f_max_hz']:g} Hz")


def run(args: argparse.Namespace) -> int:
    """Run ``dfiglab analyze`` with the parsed ``args``.

    Returns
    -------
    int
        Exit status: 0 done, 2 bad input, no operating point, data that do not cover the
        band the analysis needs or cannot be analysed (one line on stderr).
    """
    from dfiglab.core.errors import AnalysisError, CoverageError

    if args.network is not None:                 # docs/networks.md
        from dfiglab.cli.network import analyze_network
        return analyze_network(args)
    data = args.admittance is not None or args.grid_admittance is not None
    try:
        case = case_from_args(args)
        if args.grid_file is not None:
            case = with_overrides(case, {"grid.impedance_file": args.grid_file})
        if data or case.grid.impedance_file:
            from dfiglab.cli.analyze_data import data_analysis_dict, data_options, print_data_text

            if args.reshaping is not None:
                case = with_overrides(case, {"reshaping.mode": args.reshaping})
            d = data_analysis_dict(case, args.admittance, args.fit, args.poles,
                                   data_options(args))
            print_json(d) if args.json else print_data_text(d)
            return 0
        d = analysis_dict(case, args.reshaping, args.poles)
        if args.screening_out is not None:          # passivity, small gain (docs/grids.md)
            from dfiglab.cli.analyze_data import model_screening
            d.update(model_screening(case, args.reshaping, d, args.screening_out))
    except (ParameterError, NoOperatingPointError, CoverageError, AnalysisError) as exc:
        return fail(str(exc), args.json)
    if args.json:
        print_json(d)
    else:
        _print_text(d)
    return 0
