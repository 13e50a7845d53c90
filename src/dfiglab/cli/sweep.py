"""``dfiglab sweep SPEC --out FILE``: run (or resume) a robustness sweep into Parquet.

Runs on a Dask LocalCluster (2 worker processes x 1 thread, 127.0.0.1, TLS) by default, on
a running cluster with ``--scheduler tcp://HOST:PORT`` (or ``tls://`` with ``--tls-*``), or
in this process with ``--serial``. Re-running with the same ``--out`` computes only the
missing points. Exit status: 0 done, 1 stopped (cluster lost or a batch failing every
retry; re-run to resume), 2 bad input or ``--out`` in use / of another sweep.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dfiglab.cli.common import fail, print_json
from dfiglab.io.formats import export, parse_formats
from dfiglab.params import ParameterError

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
    p.add_argument("--tls-ca-file", default=None, metavar="PEM",
                   help="CA certificate for a tls:// --scheduler")
    p.add_argument("--tls-cert", default=None, metavar="PEM",
                   help="client certificate for a tls:// --scheduler")
    p.add_argument("--tls-key", default=None, metavar="PEM",
                   help="client key for a tls:// --scheduler")
    p.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to reach --scheduler and to wait for a worker (default 10); "
                        "a cluster lost for 3x this long stops the run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--format", default="parquet", metavar="FMT[,FMT]",
                   help="parquet (always written) and/or csv (FILE stem + .csv/.json after the run)")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dfiglab.executors import ExecutorError, make_executor
    from dfiglab.io.lock import LockedError
    from dfiglab.io.parquet import SweepResumeError
    from dfiglab.sweeps.runner import SweepInterrupted, run_sweep
    from dfiglab.sweeps.spec import SweepSpecError, load_spec

    if not 1 <= args.workers <= 256:
        return fail(f"--workers: must be in [1, 256], got {args.workers}", args.json)
    if args.batch_size is not None and not 1 <= args.batch_size <= 100_000:
        return fail(f"--batch-size: must be in [1, 100000], got {args.batch_size}", args.json)
    if not 0 <= args.retries <= 100:
        return fail(f"--retries: must be in [0, 100], got {args.retries}", args.json)
    if not 0.1 <= args.connect_timeout <= 3600:
        return fail(f"--connect-timeout: must be in [0.1, 3600] s, got {args.connect_timeout}",
                    args.json)
    if args.serial and args.scheduler:
        return fail("--serial and --scheduler exclude each other", args.json)
    try:
        formats = parse_formats(args.format, "sweep", "parquet")
    except ParameterError as exc:
        return fail(str(exc), args.json)
    try:
        spec = load_spec(args.spec)
        executor = make_executor(serial=args.serial, scheduler=args.scheduler,
                                 n_workers=args.workers, retries=args.retries,
                                 tls_ca_file=args.tls_ca_file, tls_cert=args.tls_cert,
                                 tls_key=args.tls_key, connect_timeout_s=args.connect_timeout,
                                 lost_timeout_s=3 * args.connect_timeout)
    except SweepSpecError as exc:
        return fail(str(exc), args.json)
    except ValueError as exc:
        opt = "--scheduler" if "scheduler address" in str(exc) else "--tls-*"
        return fail(f"{opt}: {exc}", args.json)
    if not str(args.out).strip():
        return fail("--out: give a file name such as results.parquet", args.json)
    try:
        summary = run_sweep(spec, args.out, executor, batch_size=args.batch_size,
                            progress=not args.no_progress)
        exported = export(args.out, Path(args.out).with_suffix(""), formats)
    except (SweepResumeError, ParameterError, LockedError) as exc:
        return fail(str(exc), args.json)
    except SweepInterrupted as exc:
        return fail(str(exc), args.json, status=1)
    except ExecutorError as exc:
        return fail(f"{exc}; re-run the same command to resume", args.json, status=1)
    except OSError as exc:
        return fail(f"{args.out}: {exc.strerror or exc}", args.json)
    except KeyboardInterrupt:
        print(f"dfiglab: interrupted; finished batches are kept in {args.out}.parts/, "
              f"re-run the same command to resume", file=sys.stderr)
        return 130
    d = dict(summary.as_dict(), files=[f for v in exported.values() for f in v])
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
        print(f"results: {args.out}")
    return 0
