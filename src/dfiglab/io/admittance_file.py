"""Read a measured (scanned) device admittance: dfiglab's own ``scan.csv`` (with its
``scan.json`` side file, :mod:`dfiglab.io.frequency_response`) or a plain CSV table as other
scan tools export it (:mod:`dfiglab.io.table_csv`, quantity admittance, frame ``alphabeta``
or ``dq``; docs/grids.md). Both come back as one
:class:`~dfiglab.response.FrequencyResponse` in p.u.
"""

from __future__ import annotations

from pathlib import Path

from dfiglab.io.table_csv import TableError, read_response_table
from dfiglab.response import FrequencyResponse

__all__ = ["read_admittance_file"]


def _is_plain_table(path: Path) -> bool:
    """A plain table states its frame in a ``#`` line; dfiglab's CSV has a JSON side file."""
    with path.open(errors="replace") as fh:
        for line in fh:
            s = line.strip()
            if s:
                if s.startswith("#"):
                    return True
                break
    return not path.with_suffix(".json").is_file()


def read_admittance_file(path: str | Path, impedance_base_ohm: float) -> FrequencyResponse:
    """The admittance in ``path`` [p.u.] (``impedance_base_ohm`` converts a table in S).

    Raises
    ------
    TableError : naming the file (and line) for anything that cannot be read, a sequence
        table (a DFIG is not mirror-frequency decoupled: the 2x2 matrix is needed), or a
        dfiglab CSV that is not an admittance.
    """
    path = Path(path)
    if not path.is_file():
        raise TableError(f"{path}: the file does not exist")
    if _is_plain_table(path):
        t = read_response_table(path, "admittance")
        if t.frame == "sequence":
            raise TableError(f"{path}: a device admittance needs the 2x2 matrix (frame "
                             "alphabeta or dq), not sequence values: the DFIG couples f and "
                             "2 f_1 - f")
        return FrequencyResponse(t.f_hz, t.in_pu(impedance_base_ohm),
                                 "alphabeta" if t.frame == "alphabeta" else "dq",
                                 "admittance", path.name)
    from dfiglab.io.frequency_response import read_frequency_response_csv

    try:
        r = read_frequency_response_csv(path)
    except (ValueError, KeyError, OSError) as exc:
        raise TableError(f"{path}: {str(exc).removeprefix(str(path) + ': ')}") from None
    if isinstance(r, dict):
        raise TableError(f"{path}: holds several parts ({', '.join(r)}); give one response")
    if r.quantity != "admittance":
        raise TableError(f"{path}: holds a {r.quantity}, expected an admittance")
    if r.n_freq < 4:
        raise TableError(f"{path}: {r.n_freq} frequencies; at least 4 are needed")
    return r
