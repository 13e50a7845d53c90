"""``dfiglab boundary``: critical value of one parameter for each value of another (e.g.
critical K_pPLL vs SCR) by bracketing + bisection on the GNC verdict.

Example: ``dfiglab boundary --param grid.scr --values 2 2.5 3 --critical pll.kp_pu
--range 0.5 10 --tol 0.01``
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from dfiglab.cli.common import add_case_arguments, case_from_args, fail, print_json
from dfiglab.constants import RESHAPING_MODES
from dfiglab.params import ParameterError, parse_override

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("boundary", help="stability boundary by bisection on the GNC verdict",
                       description=__doc__)
    add_case_arguments(p)
    p.add_argument("--param", required=True, metavar="KEY",
                   help="parameter held at each of --values (e.g. grid.scr)")
    p.add_argument("--values", required=True, nargs="+", metavar="V",
                   help="values of --param")
    p.add_argument("--critical", required=True, metavar="KEY",
                   help="parameter whose critical value is searched (e.g. pll.kp_pu)")
    p.add_argument("--range", required=True, nargs=2, type=float, metavar=("LOW", "HIGH"),
                   help="search range of --critical")
    p.add_argument("--tol", type=float, default=0.01,
                   help="absolute tolerance on the critical value (default 0.01)")
    p.add_argument("--scan", type=int, default=9, metavar="N",
                   help="coarse scan points that bracket the crossing (default 9)")
    p.add_argument("--log", action="store_true", help="log-spaced coarse scan")
    p.add_argument("--reshaping", choices=RESHAPING_MODES, default=None,
                   help="reshaping mode (default: the case's)")
    p.add_argument("--dask", action="store_true",
                   help="run the values on a Dask LocalCluster (default: serial)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="address of a running dask scheduler")
    p.add_argument("--workers", type=int, default=2, metavar="N")
    p.add_argument("--out", default=None, metavar="CSV", help="also write the results as CSV")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dfiglab.boundary import stability_boundary
    from dfiglab.executors import make_executor

    try:
        case = case_from_args(args)
        if args.reshaping:
            case = case.with_updates({"reshaping.mode": args.reshaping})
        values = [parse_override(f"v={v}")[1] for v in args.values]
        executor = make_executor(serial=not (args.dask or args.scheduler),
                                 scheduler=args.scheduler, n_workers=args.workers)
        with executor:
            points = stability_boundary(case, args.param, values, args.critical,
                                        args.range[0], args.range[1], args.tol, args.scan,
                                        "log" if args.log else "linear", executor)
    except (ParameterError, ValueError) as exc:
        return fail(str(exc), args.json)
    except (OSError, TimeoutError) as exc:
        return fail(f"{type(exc).__name__}: {exc}".replace("\n", " "), args.json)
    rows = [p.as_dict() for p in points]
    if args.out:
        with Path(args.out).open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    if args.json:
        print_json({"reshaping": case.reshaping.mode, "points": rows})
    else:
        print(f"critical {args.critical} vs {args.param} (reshaping {case.reshaping.mode}, "
              f"tol {args.tol:g}, GNC verdict):")
        for p in points:
            if p.status == "found":
                side = "stable below" if p.stable_side == "below" else "stable above"
                print(f"  {args.param} = {p.fixed_value!s:>8}: {p.critical:.4g} "
                      f"(bracket {p.lower:.4g}..{p.upper:.4g}, {side}, "
                      f"{p.n_evaluations} evaluations) {p.message}")
            else:
                print(f"  {args.param} = {p.fixed_value!s:>8}: {p.status}: {p.message}")
    return 0
