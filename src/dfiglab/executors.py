"""Running sweeps: batching, a serial in-process executor and a Dask executor, and the
resumable driver :func:`run_sweep`.

Work goes out as *batches* (contiguous ranges of point indices); a batch task builds its
own points from the spec (nothing but two integers and the shared spec travel), evaluates
them and returns an Arrow table. The driver keeps at most ``max_in_flight`` batches
submitted (a sliding window over ``distributed.as_completed``), so memory stays flat
whatever the number of points, and writes each finished batch as a part file at once
(:class:`dfiglab.io.parquet.SweepStore`).

A point that fails is recorded with its error by the evaluation itself. A batch that
fails as a whole (a worker died, an exception outside the per-point guard) is retried up
to ``retries`` times; if it still fails, each of its points is written with status
``error`` and the batch's message, and the run summary lists it. Nothing is dropped.
"""

from __future__ import annotations

import logging
import math
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dfiglab.sweeps import SweepSpec, _empty_result, evaluate_case, evaluate_chunk

__all__ = ["Batch", "TaskOutcome", "SerialExecutor", "DaskExecutor", "make_executor",
           "missing_batches", "run_batch", "run_sweep", "SweepRunSummary",
           "default_batch_size"]


@dataclass(frozen=True)
class Batch:
    """Points ``start <= i < stop`` of a sweep."""

    start: int
    stop: int

    def __len__(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class TaskOutcome:
    """Result of one task: ``result`` or, after ``attempts`` tries, ``error``."""

    task: Any
    result: Any = None
    error: str | None = None
    attempts: int = 1


def missing_batches(done: np.ndarray, batch_size: int) -> Iterator[Batch]:
    """Contiguous runs of not-done points, cut into batches of at most ``batch_size``
    (lazy: only the run boundaries are computed up front)."""
    todo = ~np.asarray(done, dtype=bool)
    if not todo.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], todo.view(np.int8), [0]])))
    for a, b in zip(edges[0::2], edges[1::2], strict=True):
        for s in range(int(a), int(b), batch_size):
            yield Batch(s, min(s + batch_size, int(b)))


def default_batch_size(n_todo: int, n_slots: int) -> int:
    """About 16 batches per worker slot, between 1 and 256 points each (at ~10 ms a
    point, a 256-point batch takes a few seconds: task overhead is negligible)."""
    return int(max(1, min(256, math.ceil(n_todo / (16 * max(n_slots, 1))))))


def run_batch(spec: SweepSpec, evaluate: Callable, batch: Batch):
    """Evaluate one batch with ``evaluate`` (Case -> result dict) and return it as an
    Arrow table (runs on a worker)."""
    from dfiglab.io.parquet import rows_to_table, sweep_schema

    rows = evaluate_chunk(spec, spec.points(batch.start, batch.stop), evaluate)
    return rows_to_table(rows, _schema_cached(spec, sweep_schema), spec.keys)


_SCHEMAS: dict = {}


def _schema_cached(spec, build):
    key = id(spec)
    if key not in _SCHEMAS or _SCHEMAS[key][0] is not spec:
        _SCHEMAS.clear()
        _SCHEMAS[key] = (spec, build(spec))
    return _SCHEMAS[key][1]


def failed_batch_table(spec: SweepSpec, batch: Batch, message: str):
    """Every point of a batch that could not be evaluated, with status ``error``."""
    from dfiglab.io.parquet import rows_to_table, sweep_schema

    chunk = spec.points(batch.start, batch.stop)
    rows = []
    for j in range(len(chunk)):
        row = {"point_index": int(chunk.indices[j]), **chunk.overrides(j)}
        row.setdefault("reshaping.mode", spec.case.reshaping.mode)
        row.update(_empty_result("error", message))
        rows.append(row)
    return rows_to_table(rows, sweep_schema(spec), spec.keys)


# --- executors -------------------------------------------------------------------------------
class SerialExecutor:
    """Runs tasks one after the other in this process (tests, benchmark baseline).

    Parameters
    ----------
    retries : int
        Further attempts for a task that raises an ``Exception`` (``BaseException`` such as
        KeyboardInterrupt stops the run).
    """

    description = "serial"

    def __init__(self, retries: int = 2):
        self.retries = retries
        self.n_slots = 1

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def map_unordered(self, fn: Callable, tasks: Iterable, *shared: Any) -> Iterator[TaskOutcome]:
        for task in tasks:
            err = None
            for attempt in range(1, self.retries + 2):
                try:
                    yield TaskOutcome(task, fn(*shared, task), None, attempt)
                    break
                except Exception as exc:  # noqa: BLE001 - retried, then reported
                    err = f"{type(exc).__name__}: {exc}"
            else:
                yield TaskOutcome(task, None, err, self.retries + 1)


class DaskExecutor:
    """Runs tasks on a dask.distributed cluster: a new LocalCluster (``n_workers``
    processes, ``threads_per_worker`` threads each) or an existing scheduler.

    Parameters
    ----------
    scheduler : str, optional
        Address ``tcp://HOST:PORT`` of a running scheduler; default: start a LocalCluster.
    n_workers, threads_per_worker : int
        LocalCluster size (default 2 worker processes x 1 thread).
    max_in_flight : int, optional
        Most tasks submitted at once (default 3 x the cluster's thread count, at least 4).
    retries : int
        Further attempts for a task that fails (e.g. its worker died).
    """

    def __init__(self, scheduler: str | None = None, n_workers: int = 2,
                 threads_per_worker: int = 1, max_in_flight: int | None = None,
                 retries: int = 2):
        self.scheduler = scheduler
        self.n_workers = n_workers
        self.threads_per_worker = threads_per_worker
        self.max_in_flight = max_in_flight
        self.retries = retries
        self.client = None
        self.cluster = None
        self.n_slots = n_workers * threads_per_worker

    @property
    def description(self) -> str:
        where = self.scheduler or f"LocalCluster {self.n_workers}x{self.threads_per_worker}"
        return f"dask ({where})"

    def __enter__(self) -> DaskExecutor:
        from distributed import Client, LocalCluster

        if self.scheduler is None:
            self.cluster = LocalCluster(n_workers=self.n_workers,
                                        threads_per_worker=self.threads_per_worker,
                                        processes=True, dashboard_address=None,
                                        silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
        else:
            self.client = Client(self.scheduler, timeout="10s")
        self.client.wait_for_workers(1, timeout=60)
        threads = sum(w.get("nthreads", 1)
                      for w in self.client.scheduler_info()["workers"].values())
        self.n_slots = max(1, threads)
        return self

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()
        self.client = self.cluster = None

    def map_unordered(self, fn: Callable, tasks: Iterable, *shared: Any) -> Iterator[TaskOutcome]:
        from distributed import as_completed

        client = self.client
        if client is None:
            raise RuntimeError("use DaskExecutor as a context manager")
        window = self.max_in_flight or max(4, 3 * self.n_slots)
        # data (the spec) goes to every worker once; functions travel by reference
        shared_f = [s if callable(s) else client.scatter(s, broadcast=True, hash=False)
                    for s in shared]
        it = iter(tasks)
        attempts: dict[str, tuple[Any, int]] = {}
        ac = as_completed()

        def submit(task, attempt):
            fut = client.submit(fn, *shared_f, task, pure=False)
            attempts[fut.key] = (task, attempt)
            ac.add(fut)

        for task in it:
            submit(task, 1)
            if len(attempts) >= window:
                break
        for fut in ac:
            task, attempt = attempts.pop(fut.key)
            if fut.status == "finished":
                outcome = TaskOutcome(task, fut.result(), None, attempt)
            else:
                try:
                    exc = fut.exception()
                    err = f"{type(exc).__name__}: {exc}"
                except Exception as e:  # noqa: BLE001 - e.g. cancelled
                    err = f"{type(e).__name__}: {e}"
                outcome = None
                if attempt <= self.retries:
                    submit(task, attempt + 1)
                else:
                    outcome = TaskOutcome(task, None, err, attempt)
            fut.release()
            if outcome is not None:
                yield outcome
                for nxt in it:
                    submit(nxt, 1)
                    if len(attempts) >= window:
                        break


def make_executor(serial: bool = False, scheduler: str | None = None, n_workers: int = 2,
                  threads_per_worker: int = 1, retries: int = 2):
    """The executor the CLI options describe."""
    if serial:
        return SerialExecutor(retries=retries)
    return DaskExecutor(scheduler=scheduler, n_workers=n_workers,
                        threads_per_worker=threads_per_worker, retries=retries)


# --- the driver ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SweepRunSummary:
    """What a run did: ``n_computed`` points this run (``n_already_done`` found stored),
    counts per status among the computed ones, batches retried and failed, timing."""

    path: Path
    n_points: int
    n_already_done: int
    n_computed: int
    status_counts: dict[str, int]
    n_batches: int
    batch_size: int
    retried_batches: tuple[tuple[int, int, int], ...] = ()
    failed_batches: tuple[tuple[int, int, str], ...] = ()
    wall_time_s: float = 0.0
    executor: str = "serial"
    spec_hash: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def points_per_s(self) -> float:
        return self.n_computed / self.wall_time_s if self.wall_time_s > 0 else float("nan")

    def as_dict(self) -> dict[str, Any]:
        return {"path": str(self.path), "n_points": self.n_points,
                "n_already_done": self.n_already_done, "n_computed": self.n_computed,
                "status_counts": self.status_counts, "n_batches": self.n_batches,
                "batch_size": self.batch_size,
                "retried_batches": [list(b) for b in self.retried_batches],
                "failed_batches": [list(b) for b in self.failed_batches],
                "wall_time_s": self.wall_time_s, "points_per_s": self.points_per_s,
                "executor": self.executor, "spec_hash": self.spec_hash}


def run_sweep(spec: SweepSpec, out: str | Path, executor=None, batch_size: int | None = None,
              progress: bool = True, evaluate: Callable = evaluate_case,
              compact: bool = True) -> SweepRunSummary:
    """Run (or resume) ``spec`` into the Parquet file ``out``.

    Points already stored at ``out`` (final file or parts of an interrupted run) are
    skipped; the rest run in batches on ``executor`` (default :class:`SerialExecutor`) and
    each finished batch is written at once. At the end the results are compacted into
    ``out``: every point exactly once, sorted by ``point_index``.

    Parameters
    ----------
    spec : SweepSpec
    out : path
        Final Parquet file; ``<out>.parts/`` holds the batches while running.
    executor : SerialExecutor or DaskExecutor, optional
        Entered here if it has no client yet.
    batch_size : int, optional
        Points per task (default :func:`default_batch_size`).
    progress : bool
        Show a tqdm progress bar (stderr) with rate and ETA.
    evaluate : callable
        Case -> result dict (default :func:`dfiglab.sweeps.evaluate_case`).
    compact : bool
        Write the final file at the end (False leaves the parts, as a killed run would).

    Raises
    ------
    dfiglab.io.parquet.SweepResumeError
        ``out`` holds results of a different spec.
    """
    from tqdm.auto import tqdm

    from dfiglab.io.parquet import SweepStore

    t0 = time.perf_counter()
    store = SweepStore(out, spec)
    done = store.done_mask()
    n_done = int(done.sum())
    n_todo = spec.n_points - n_done
    executor = SerialExecutor() if executor is None else executor
    own = isinstance(executor, DaskExecutor) and executor.client is None
    counts: dict[str, int] = {}
    retried: list[tuple[int, int, int]] = []
    failed: list[tuple[int, int, str]] = []
    n_batches = n_computed = 0
    size = batch_size
    if n_todo:
        store.open()
        if own:
            executor.__enter__()
        try:
            size = batch_size or default_batch_size(n_todo, executor.n_slots)
            bar = tqdm(total=n_todo, unit="pt", disable=not progress, smoothing=0.1,
                       desc=spec.name, dynamic_ncols=True)
            with bar:
                for res in executor.map_unordered(run_batch, missing_batches(done, size),
                                                  spec, evaluate):
                    b = res.task
                    table = res.result
                    if res.error is not None:
                        failed.append((b.start, b.stop, res.error))
                        table = failed_batch_table(
                            spec, b, f"batch {b.start}-{b.stop} failed after "
                                     f"{res.attempts} attempts: {res.error}")
                        bar.write(f"dfiglab: batch {b.start}-{b.stop} failed after "
                                  f"{res.attempts} attempts; its points are recorded as "
                                  f"errors: {res.error}", file=sys.stderr)
                    elif res.attempts > 1:
                        retried.append((b.start, b.stop, res.attempts))
                    store.write_part(table, b.start, b.stop)
                    for s, c in zip(*np.unique(table.column("status").to_numpy(
                            zero_copy_only=False), return_counts=True), strict=True):
                        counts[str(s)] = counts.get(str(s), 0) + int(c)
                    n_batches += 1
                    n_computed += len(b)
                    bar.update(len(b))
                    if counts.get("error") or failed:
                        bar.set_postfix(errors=counts.get("error", 0), refresh=False)
        finally:
            if own:
                executor.__exit__(None, None, None)
    if compact and (n_todo or store.parts.exists() or not store.path.exists()):
        store.compact()
    return SweepRunSummary(Path(out), spec.n_points, n_done, n_computed, counts, n_batches,
                           size or 0, tuple(retried), tuple(failed),
                           time.perf_counter() - t0, executor.description, store.hash)
