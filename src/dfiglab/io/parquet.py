"""Sweep results as Parquet: written incrementally, resumable, read back with metadata.

Layout for ``--out results.parquet``:

- ``results.parquet.parts/`` while a sweep runs: ``manifest.json`` (spec, spec hash,
  version) and one part file per finished batch, ``part-<start>-<stop>.parquet`` holding
  exactly the points ``start <= i < stop``. Each part is written to a temporary name and
  renamed, so a part file either is complete or does not exist; a run killed with SIGKILL
  loses only the batches in flight.
- ``results.parquet`` when a run ends: every point exactly once, sorted by
  ``point_index``, compacted by streaming (an earlier final file plus the parts, deduplicated
  on ``point_index``) into a temporary file that replaces the final one atomically; then
  the parts folder is removed.

The schema's metadata carries ``dfiglab.sweep_spec`` (canonical JSON),
``dfiglab.sweep_spec_source`` (the spec file's TOML text, when it came from a file),
``dfiglab.spec_hash``, ``dfiglab.version`` and ``dfiglab.n_points``. Columns are listed in
``docs/sweeps.md``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import uuid
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from dfiglab import __version__
from dfiglab.sweeps import RESULT_COLUMNS, SweepSpec, parameter_types, spec_hash, spec_to_dict

__all__ = ["SweepMeta", "SweepResumeError", "SweepStore", "sweep_schema", "rows_to_table",
           "read_sweep", "read_sweep_meta", "parts_dir", "point_key"]

PART_RE = re.compile(r"^part-(\d{12})-(\d{12})\.parquet$")
ROW_GROUP_ROWS = 65536
_ARROW_TYPES = {"string": pa.string(), "float64": pa.float64(), "int32": pa.int32(),
                "int64": pa.int64(), "bool": pa.bool_(), "list<float64>": pa.list_(pa.float64())}
_PY_TYPES = {float: pa.float64(), int: pa.int64(), bool: pa.bool_(), str: pa.string()}


class SweepResumeError(ValueError):
    """``--out`` holds results that cannot be resumed with this spec."""


@dataclass(frozen=True)
class SweepMeta:
    """Metadata of a sweep file: the spec (canonical JSON and source text), its hash, the
    dfiglab version that wrote it, the number of points of the spec and of rows present."""

    spec: dict
    spec_source: str | None
    spec_hash: str
    version: str
    n_points: int
    n_rows: int

    @property
    def complete(self) -> bool:
        return self.n_rows == self.n_points


def parts_dir(path: str | Path) -> Path:
    """Folder of the part files of the sweep whose final file is ``path``."""
    p = Path(path)
    return p.with_name(p.name + ".parts")


def point_key(values: Mapping[str, Any]) -> str:
    """Stable 16-hex key of a point's parameter values (same values, same key, whatever
    sweep they come from; the base case is not part of it)."""
    text = json.dumps({k: values[k] for k in sorted(values)}, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _metadata(spec: SweepSpec) -> dict[bytes, bytes]:
    meta = {
        b"dfiglab.sweep_spec": json.dumps(spec_to_dict(spec), sort_keys=True, default=str),
        b"dfiglab.spec_hash": spec_hash(spec),
        b"dfiglab.version": __version__,
        b"dfiglab.n_points": str(spec.n_points),
    }
    if spec.source_text is not None:
        meta[b"dfiglab.sweep_spec_source"] = spec.source_text
    return {k: v.encode() for k, v in meta.items()}


def sweep_schema(spec: SweepSpec) -> pa.Schema:
    """Arrow schema of a sweep's results: ``point_index``, ``point_key``, one column per
    parameter (dotted key, plus the effective ``reshaping.mode``), then the result columns
    of :data:`dfiglab.sweeps.RESULT_COLUMNS`; the spec is in the schema metadata."""
    fields = [pa.field("point_index", pa.int64(), nullable=False),
              pa.field("point_key", pa.string(), nullable=False)]
    for key, typ in parameter_types(spec).items():
        fields.append(pa.field(key, _PY_TYPES[typ]))
    fields += [pa.field(name, _ARROW_TYPES[typ]) for name, typ, _ in RESULT_COLUMNS]
    return pa.schema(fields, metadata=_metadata(spec))


def rows_to_table(rows: Sequence[Mapping[str, Any]], schema: pa.Schema,
                  axis_keys: Sequence[str]) -> pa.Table:
    """Result rows (from :func:`dfiglab.sweeps.evaluate_chunk`) as a table of ``schema``;
    ``point_key`` is computed from the ``axis_keys`` values."""
    cols = {}
    for f in schema:
        if f.name == "point_key":
            vals = [point_key({k: r.get(k) for k in axis_keys}) for r in rows]
        else:
            vals = [r.get(f.name) for r in rows]
            if pa.types.is_floating(f.type):
                vals = [float("nan") if v is None else v for v in vals]
            elif f.type == pa.string():
                vals = [None if v is None else str(v) for v in vals]
        cols[f.name] = pa.array(vals, type=f.type)
    return pa.table(cols, schema=schema)


def _atomic_write_table(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(f".tmp-{uuid.uuid4().hex}-{path.name}")
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _write_json_atomic(obj: Any, path: Path) -> None:
    tmp = path.with_name(f".tmp-{uuid.uuid4().hex}-{path.name}")
    tmp.write_text(json.dumps(obj, indent=1, sort_keys=True, default=str))
    os.replace(tmp, path)


class SweepStore:
    """Incremental, resumable storage of one sweep's results at ``path``.

    Opening checks that any results already at ``path`` (final file or parts) come from a
    spec with the same hash, else raises :class:`SweepResumeError`.
    """

    def __init__(self, path: str | Path, spec: SweepSpec):
        self.path = Path(path)
        self.spec = spec
        self.hash = spec_hash(spec)
        self.parts = parts_dir(self.path)
        self.schema = sweep_schema(spec)
        self._check_existing()

    # --- opening / resuming ---
    def _check_existing(self) -> None:
        if self.path.exists():
            if self.path.is_dir():
                raise SweepResumeError(f"--out {str(self.path)!r} is a directory; give a "
                                       f"file name such as results.parquet")
            try:
                meta = read_sweep_meta(self.path)
            except Exception as exc:  # noqa: BLE001 - any unreadable file is refused
                raise SweepResumeError(f"--out {str(self.path)!r} exists and is not a dfiglab "
                                       f"sweep file ({exc}); choose another --out") from None
            self._check_hash(meta.spec_hash, str(self.path))
        manifest = self.parts / "manifest.json"
        if manifest.exists():
            data = json.loads(manifest.read_text())
            self._check_hash(data.get("spec_hash", ""), str(manifest))
        elif self.parts.exists() and any(self.parts.glob("part-*.parquet")):
            raise SweepResumeError(f"{str(self.parts)!r} has part files but no manifest; "
                                   f"remove it or choose another --out")

    def _check_hash(self, found: str, where: str) -> None:
        if found != self.hash:
            raise SweepResumeError(
                f"--out {str(self.path)!r} holds results of a different sweep (spec hash "
                f"{found[:12]} in {where}, this spec {self.hash[:12]}); choose another --out "
                f"or delete the old results")

    def open(self) -> None:
        """Create the parts folder and its manifest (idempotent)."""
        self.parts.mkdir(parents=True, exist_ok=True)
        manifest = self.parts / "manifest.json"
        if not manifest.exists():
            _write_json_atomic({"spec_hash": self.hash, "version": __version__,
                                "n_points": self.spec.n_points,
                                "spec": spec_to_dict(self.spec),
                                "spec_source": self.spec.source_text}, manifest)

    def part_ranges(self) -> list[tuple[int, int]]:
        """(start, stop) of every complete part file, sorted."""
        if not self.parts.is_dir():
            return []
        out = []
        for name in os.listdir(self.parts):
            m = PART_RE.match(name)
            if m:
                out.append((int(m.group(1)), int(m.group(2))))
        return sorted(out)

    def done_mask(self) -> np.ndarray:
        """Boolean mask (n_points,) of the points already stored (final file or parts)."""
        done = np.zeros(self.spec.n_points, dtype=bool)
        if self.path.is_file():
            idx = pq.read_table(self.path, columns=["point_index"]).column(0).to_numpy()
            done[idx] = True
        for a, b in self.part_ranges():
            done[a:b] = True
        return done

    # --- writing ---
    def write_part(self, table: pa.Table, start: int, stop: int) -> Path:
        """Atomically write the results of points ``start <= i < stop`` (all of them)."""
        if table.num_rows != stop - start:
            raise ValueError(f"part {start}-{stop} has {table.num_rows} rows, "
                             f"expected {stop - start}")
        path = self.parts / f"part-{start:012d}-{stop:012d}.parquet"
        _atomic_write_table(table.replace_schema_metadata(None), path)
        return path

    def _sources(self) -> list[tuple[int, Any]]:
        """(first index, loader) of each row group of the final file and each part."""
        src: list[tuple[int, Any]] = []
        if self.path.is_file():
            pf = pq.ParquetFile(self.path)
            for g in range(pf.num_row_groups):
                stats = pf.metadata.row_group(g).column(0).statistics
                first = stats.min if stats is not None and stats.has_min_max else 0
                src.append((int(first), (lambda g=g, f=self.path:
                                         pq.ParquetFile(f).read_row_group(g))))
        for a, b in self.part_ranges():
            p = self.parts / f"part-{a:012d}-{b:012d}.parquet"
            src.append((a, (lambda p=p: pq.read_table(p))))
        return sorted(src, key=lambda t: t[0])

    def iter_tables(self) -> Iterator[pa.Table]:
        """Stored results as tables in point order, each point once (streamed)."""
        seen = np.zeros(self.spec.n_points, dtype=bool)
        for _, load in self._sources():
            t = load()
            idx = t.column("point_index").to_numpy()
            keep = ~seen[idx]
            # a point may be in an old final file and a left-over part: keep the first
            _, first = np.unique(idx, return_index=True)
            once = np.zeros(idx.size, bool)
            once[first] = True
            keep &= once
            seen[idx[keep]] = True
            if not keep.all():
                t = t.filter(pa.array(keep))
            if t.num_rows:
                yield t.cast(self.schema)

    def compact(self) -> Path:
        """Stream the final file and the parts into a new final file (atomic replace),
        then remove the parts folder. Returns the final path."""
        tmp = self.path.with_name(f".tmp-{uuid.uuid4().hex}-{self.path.name}")
        try:
            with pq.ParquetWriter(tmp, self.schema) as writer:
                buf: list[pa.Table] = []
                n = 0
                for t in self.iter_tables():
                    buf.append(t)
                    n += t.num_rows
                    if n >= ROW_GROUP_ROWS:
                        writer.write_table(pa.concat_tables(buf), row_group_size=ROW_GROUP_ROWS)
                        buf, n = [], 0
                if buf:
                    writer.write_table(pa.concat_tables(buf), row_group_size=ROW_GROUP_ROWS)
            os.replace(tmp, self.path)
        finally:
            if tmp.exists():
                tmp.unlink()
        if self.parts.is_dir():
            shutil.rmtree(self.parts)
        return self.path


# --- reading ---------------------------------------------------------------------------------
def _meta_from_schema(schema: pa.Schema, n_rows: int) -> SweepMeta:
    md = schema.metadata or {}
    if b"dfiglab.spec_hash" not in md:
        raise ValueError("no dfiglab sweep metadata in the file")
    src = md.get(b"dfiglab.sweep_spec_source")
    return SweepMeta(spec=json.loads(md[b"dfiglab.sweep_spec"]),
                     spec_source=None if src is None else src.decode(),
                     spec_hash=md[b"dfiglab.spec_hash"].decode(),
                     version=md[b"dfiglab.version"].decode(),
                     n_points=int(md[b"dfiglab.n_points"]), n_rows=n_rows)


def read_sweep_meta(path: str | Path) -> SweepMeta:
    """Metadata of a final sweep file without reading its rows."""
    pf = pq.ParquetFile(path)
    return _meta_from_schema(pf.schema_arrow, pf.metadata.num_rows)


def read_sweep(path: str | Path, columns: Iterable[str] | None = None,
               allow_partial: bool = False) -> tuple[pa.Table, SweepMeta]:
    """Read a sweep's results and metadata.

    Parameters
    ----------
    path : path
        The final file (``--out`` of ``dfiglab sweep``).
    columns : iterable of str, optional
        Read only these columns.
    allow_partial : bool
        If the final file does not exist yet but a parts folder does (a run in progress or
        interrupted), read the parts instead.
    """
    p = Path(path)
    cols = None if columns is None else list(columns)
    if p.is_file():
        table = pq.read_table(p, columns=cols)
        return table, read_sweep_meta(p)
    parts = parts_dir(p)
    if allow_partial and (parts / "manifest.json").is_file():
        data = json.loads((parts / "manifest.json").read_text())
        files = sorted(f for f in os.listdir(parts) if PART_RE.match(f))
        tables = [pq.read_table(parts / f, columns=cols) for f in files]
        if not tables:
            raise FileNotFoundError(f"{str(parts)!r} has no finished batches yet")
        table = pa.concat_tables(tables).sort_by("point_index") if cols is None or \
            "point_index" in cols else pa.concat_tables(tables)
        meta = SweepMeta(data["spec"], data.get("spec_source"), data["spec_hash"],
                         data["version"], int(data["n_points"]), table.num_rows)
        return table, meta
    hint = " (a run is in progress or was interrupted: re-run the sweep to finish it)" \
        if parts.is_dir() else ""
    raise FileNotFoundError(f"no sweep file {str(p)!r}{hint}")
