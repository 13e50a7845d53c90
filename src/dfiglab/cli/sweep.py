"""``dfiglab sweep SPEC --out FILE``: run (or resume) a robustness sweep into Parquet.

Runs on a Dask LocalCluster (2 worker processes x 1 thread) by default, on a running
cluster with ``--scheduler tcp://HOST:PORT``, or in this process with ``--serial``.
Re-running with the same ``--out`` computes only the missing points.
"""

from __future__ import annotations

import argparse
import sys

from dfiglab.cli.common import fail, print_json
from dfiglab.io.parquet import SweepResumeError
from dfiglab.params import ParameterError
from dfiglab.sweeps import SweepSpecError, load_spec

__all__ = ["register", "run"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep", help="robustness sweep over parameters into a Parquet file "
                       "(Dask, resumable)", description=__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("spec", metavar="SPEC", help="sweep spec TOML (see docs/sweeps.md)")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="results Parquet file (resumed if it or FILE.parts/ exists)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="address of a running dask scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="LocalCluster worker processes (default 2, 1 thread each)")
    p.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    p.add_argument("--batch-size", type=int, default=None, metavar="N",
                   help="points per task (default: about 16 tasks per worker, <= 256)")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="retries of a failing batch before its points are recorded as errors")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dfiglab.executors import make_executor, run_sweep

    if args.workers < 1:
        return fail(f"--workers: must be >= 1, got {args.workers}", args.json)
    if args.batch_size is not None and args.batch_size < 1:
        return fail(f"--batch-size: must be >= 1, got {args.batch_size}", args.json)
    if args.retries < 0:
        return fail(f"--retries: must be >= 0, got {args.retries}", args.json)
    if args.serial and args.scheduler:
        return fail("--serial and --scheduler exclude each other", args.json)
    try:
        spec = load_spec(args.spec)
        executor = make_executor(serial=args.serial, scheduler=args.scheduler,
                                 n_workers=args.workers, retries=args.retries)
        summary = run_sweep(spec, args.out, executor, batch_size=args.batch_size,
                            progress=not args.no_progress)
    except (SweepSpecError, SweepResumeError, ParameterError) as exc:
        return fail(str(exc), args.json)
    except (OSError, TimeoutError) as exc:
        where = f" (scheduler {args.scheduler})" if args.scheduler else ""
        return fail(f"{type(exc).__name__}{where}: {exc}".replace("\n", " "), args.json)
    except KeyboardInterrupt:
        print(f"dfiglab: interrupted; finished batches are kept in {args.out}.parts/, "
              f"re-run the same command to resume", file=sys.stderr)
        return 130
    d = summary.as_dict()
    if args.json:
        print_json(d)
    else:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(d["status_counts"].items())) or "-"
        print(f"sweep {spec.name}: {d['n_points']} points, {d['n_already_done']} already "
              f"done, {d['n_computed']} computed ({counts}) in {d['wall_time_s']:.1f} s "
              f"[{d['executor']}, batch size {d['batch_size']}]")
        if d["n_computed"]:
            print(f"rate {d['points_per_s']:.1f} points/s")
        for a, b, n in d["retried_batches"]:
            print(f"batch {a}-{b} succeeded after {n} attempts")
        for a, b, msg in d["failed_batches"]:
            print(f"batch {a}-{b} FAILED (points recorded as errors): {msg}")
        print(f"results: {args.out}")
    return 1 if d["failed_batches"] else 0
