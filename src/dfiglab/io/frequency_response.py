"""CSV exchange format for 2x2 frequency responses.

One row per (frequency, element[, part]): columns ``f_hz, [part,] element, real, imag``
with element in 11|12|21|22. A JSON side file (same stem, ``.json``) carries the frame, the
quantity and any metadata (case parameters, conventions) so that a file read back is the
same :class:`~dfiglab.response.FrequencyResponse`.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from dfiglab.constants import ELEMENTS
from dfiglab.response import FrequencyResponse

__all__ = ["write_frequency_response_csv", "read_frequency_response_csv"]


def write_frequency_response_csv(path: str | Path,
                                 responses: FrequencyResponse | Mapping[str, FrequencyResponse],
                                 metadata: Mapping[str, Any] | None = None) -> Path:
    """Write one response (columns f_hz, element, real, imag) or several keyed by part
    (columns f_hz, part, element, real, imag), plus ``<stem>.json`` with frame/quantity."""
    path = Path(path)
    single = isinstance(responses, FrequencyResponse)
    items = {"": responses} if single else dict(responses)
    first = next(iter(items.values()))
    header = ["f_hz", "element", "real", "imag"] if single else \
        ["f_hz", "part", "element", "real", "imag"]
    tmp = path.with_suffix(path.suffix + ".tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for part, resp in items.items():
            for k, f in enumerate(resp.f_hz):
                for e in ELEMENTS:
                    v = resp.values[k, int(e[0]) - 1, int(e[1]) - 1]
                    row = [repr(float(f)), e, repr(float(v.real)), repr(float(v.imag))]
                    if not single:
                        row.insert(1, part)
                    w.writerow(row)
    tmp.replace(path)
    meta = {"frame": first.frame, "quantity": first.quantity,
            "columns": header, "units": {"f_hz": "Hz", "real": "p.u.", "imag": "p.u."}}
    meta.update(metadata or {})
    path.with_suffix(".json").write_text(json.dumps(meta, indent=2, default=str))
    return path


def read_frequency_response_csv(path: str | Path, frame: str | None = None,
                                quantity: str | None = None
                                ) -> FrequencyResponse | dict[str, FrequencyResponse]:
    """Read a file written by :func:`write_frequency_response_csv` (or by another tool in
    the same layout). Frame and quantity come from the JSON side file when present."""
    path = Path(path)
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text()) if side.is_file() else {}
    frame = frame or meta.get("frame")
    quantity = quantity or meta.get("quantity")
    if frame is None or quantity is None:
        raise ValueError(f"{path}: frame and quantity unknown (no {side.name}); pass them")
    rows: dict[str, dict[float, dict[str, complex]]] = {}
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        need = {"f_hz", "element", "real", "imag"}
        if not need <= set(reader.fieldnames or []):
            raise ValueError(f"{path}: expected columns {sorted(need)}, got {reader.fieldnames}")
        has_part = "part" in reader.fieldnames
        for r in reader:
            if r["element"] not in ELEMENTS:
                raise ValueError(f"{path}: element {r['element']!r} is not one of {ELEMENTS}")
            part = r["part"] if has_part else ""
            rows.setdefault(part, {}).setdefault(float(r["f_hz"]), {})[r["element"]] = \
                complex(float(r["real"]), float(r["imag"]))
    out = {}
    for part, by_f in rows.items():
        f = np.array(sorted(by_f))
        vals = np.empty((f.size, 2, 2), complex)
        for k, fk in enumerate(f):
            el = by_f[fk]
            missing = [e for e in ELEMENTS if e not in el]
            if missing:
                raise ValueError(f"{path}: f_hz {fk} lacks element(s) {missing}")
            for e in ELEMENTS:
                vals[k, int(e[0]) - 1, int(e[1]) - 1] = el[e]
        out[part] = FrequencyResponse(f, vals, frame, quantity, part)
    return out[""] if list(out) == [""] else out
