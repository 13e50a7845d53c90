"""Sweep results as a plain CSV (for spreadsheets), converted from the sweep's Parquet file.

``write_sweep_csv(parquet_path, csv_path)`` writes ``csv_path`` (header line first, one row
per point, sorted by ``point_index``; list columns such as ``gnc_oscillation_hz`` as JSON
arrays in one cell; missing floats empty) and the sidecar ``<stem>.json`` with the columns
and their Arrow types and the Parquet schema's ``dfiglab.*`` metadata (spec, spec hash,
version, number of points). The Parquet file stays the primary, resumable store; the CSV is
an export. :func:`read_sweep_csv` reads it back with pandas (an optional dependency).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from dfiglab.io.atomic import atomic_write_text, temporary_path

__all__ = ["write_sweep_csv", "read_sweep_csv"]


def write_sweep_csv(parquet_path: str | Path, csv_path: str | Path) -> Path:
    """Convert a finished sweep file to CSV plus ``<stem>.json``; returns ``csv_path``."""
    import pyarrow as pa
    import pyarrow.compute as pc
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    parquet_path, csv_path = Path(parquet_path), Path(csv_path)
    if not parquet_path.is_file():
        raise FileNotFoundError(f"{parquet_path}: no finished sweep file to convert")
    table = pq.read_table(parquet_path)
    if "point_index" in table.column_names:
        table = table.sort_by("point_index")
    columns = {f.name: str(f.type) for f in table.schema}
    cols = []
    for f, col in zip(table.schema, table.columns, strict=True):
        if pa.types.is_list(f.type):
            col = pa.array([None if v is None else json.dumps(v, allow_nan=False)
                            for v in col.to_pylist()], pa.string())
        elif pa.types.is_floating(f.type):
            col = pc.if_else(pc.is_nan(col), pa.scalar(None, f.type), col)
        cols.append(col)
    table = pa.table(cols, names=table.column_names)
    tmp = temporary_path(csv_path)
    try:
        pacsv.write_csv(table, tmp)
        tmp.replace(csv_path)
    finally:
        if tmp.exists():
            tmp.unlink()
    meta = {k.decode(): v.decode() for k, v in (pq.read_schema(parquet_path).metadata or {}
                                                 ).items() if k.startswith(b"dfiglab.")}
    side = {"format": "dfiglab.sweep_csv", "source": parquet_path.name, "n_rows": table.num_rows,
            "columns": columns, "list_columns": "JSON arrays in one cell",
            "missing": "empty cell (NaN or null)", "parquet_metadata": meta}
    atomic_write_text(csv_path.with_suffix(".json"), json.dumps(side, indent=1))
    return csv_path


def read_sweep_csv(path: str | Path) -> tuple[Any, dict[str, Any]]:
    """Read a CSV written by :func:`write_sweep_csv`: ``(pandas.DataFrame, sidecar)``, list
    columns parsed back into lists."""
    import pandas as pd

    path = Path(path)
    side = json.loads(path.with_suffix(".json").read_text())
    df = pd.read_csv(path)
    for name, typ in side["columns"].items():
        if typ.startswith("list") and name in df:
            df[name] = [json.loads(v) if isinstance(v, str) else None for v in df[name]]
    return df, side
