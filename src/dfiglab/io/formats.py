"""Export formats by name: the registry behind ``--format`` (one writer per format).

Three kinds of result have formats:

========================  ==================================================================
kind                      formats (file written for ``stem``)
========================  ==================================================================
``waveforms``             csv (stem.csv), npz (stem.npz), mat (stem.mat), comtrade-ascii,
                          comtrade-binary (int16), comtrade-binary32, comtrade-primary
                          (int32, primary V/A with VT/CT ratios) (stem.cfg/.dat/.json)
``frequency_response``    csv (stem.csv, long layout), csv-wide (stem.wide.csv), mat
                          (stem.mat), json (stem.fr.json); CSVs have a stem.json sidecar
``sweep``                 parquet (the sweep's own file), csv (stem.csv + stem.json)
========================  ==================================================================

:func:`parse_formats` turns ``"csv,mat"`` into validated names (an unknown one raises
:class:`UnknownFormatError` listing the known ones); :func:`export` writes one result in
each named format and returns the files written. Writers are imported lazily.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dfiglab.params import ParameterError

__all__ = ["ExportFormat", "FORMATS", "UnknownFormatError", "parse_formats", "known_formats",
           "export"]


class UnknownFormatError(ParameterError):
    """A ``--format`` name that is not registered for this kind of result."""


@dataclass(frozen=True)
class ExportFormat:
    """One registered format: ``writer`` is ``"module:function"`` taking ``(obj, path,
    metadata, **options)``; ``suffix`` is appended to the stem."""

    name: str
    kind: str
    suffix: str
    writer: str
    description: str
    options: tuple[tuple[str, Any], ...] = ()

    def load_writer(self) -> Callable[..., Any]:
        module, func = self.writer.split(":")
        return getattr(importlib.import_module(module), func)


def _fr_csv(responses, path, metadata=None, layout="long"):
    from dfiglab.io.frequency_response import write_frequency_response_csv
    return write_frequency_response_csv(path, responses, metadata, layout=layout)


def _sweep_csv(source, path, metadata=None):
    from dfiglab.io.sweep_csv import write_sweep_csv
    return write_sweep_csv(source, path)


def _sweep_parquet(source, path, metadata=None):
    return Path(source)       # the sweep runner wrote it already


_TS = "dfiglab.io.timeseries"
_CT = "dfiglab.io.comtrade:write_comtrade"
FORMATS: dict[str, dict[str, ExportFormat]] = {
    "waveforms": {f.name: f for f in [
        ExportFormat("csv", "waveforms", ".csv", f"{_TS}:write_timeseries_csv",
                     "CSV, 'name [unit]' header after one '# meta:' JSON line"),
        ExportFormat("npz", "waveforms", ".npz", f"{_TS}:write_timeseries_npz",
                     "NumPy arrays (uncompressed .npz)"),
        ExportFormat("mat", "waveforms", ".mat", "dfiglab.io.matlab:write_timeseries_mat",
                     "MATLAB .mat, struct 'waveforms'"),
        ExportFormat("comtrade-ascii", "waveforms", ".cfg", _CT,
                     "COMTRADE 2013 ASCII", (("data_type", "ASCII"),)),
        ExportFormat("comtrade-binary", "waveforms", ".cfg", _CT,
                     "COMTRADE 2013 BINARY (int16)", (("data_type", "BINARY"),)),
        ExportFormat("comtrade-binary32", "waveforms", ".cfg", _CT,
                     "COMTRADE 2013 BINARY32 (int32)", (("data_type", "BINARY32"),)),
        ExportFormat("comtrade-primary", "waveforms", ".cfg",
                     "dfiglab.io.comtrade:write_comtrade_primary",
                     "COMTRADE 2013 BINARY32 in primary V/A/W with VT/CT ratios",
                     (("data_type", "BINARY32"),)),
    ]},
    "frequency_response": {f.name: f for f in [
        ExportFormat("csv", "frequency_response", ".csv", f"{__name__}:_fr_csv",
                     "plain CSV, long layout (f_hz, element, real, imag) + .json sidecar"),
        ExportFormat("csv-wide", "frequency_response", ".wide.csv", f"{__name__}:_fr_csv",
                     "plain CSV, one row per frequency (re_11, im_11, ...) + .json sidecar",
                     (("layout", "wide"),)),
        ExportFormat("mat", "frequency_response", ".mat",
                     "dfiglab.io.matlab:write_frequency_response_mat",
                     "MATLAB .mat, one struct per response (frd-ready)"),
        ExportFormat("json", "frequency_response", ".fr.json",
                     "dfiglab.io.frequency_response:write_frequency_response_json",
                     "JSON document (real/imag n x 2 x 2)"),
    ]},
    "sweep": {f.name: f for f in [
        ExportFormat("parquet", "sweep", ".parquet", f"{__name__}:_sweep_parquet",
                     "Parquet (always written; resumable)"),
        ExportFormat("csv", "sweep", ".csv", f"{__name__}:_sweep_csv",
                     "plain CSV + .json sidecar (spec, columns, units)"),
    ]},
}


def known_formats(kind: str) -> tuple[str, ...]:
    """The format names registered for ``kind``."""
    return tuple(FORMATS[kind])


def parse_formats(text: str | None, kind: str, default: str) -> tuple[ExportFormat, ...]:
    """``"csv,mat"`` -> the registered formats, in order, without duplicates.

    Raises
    ------
    UnknownFormatError
        One line naming the bad format and listing the known ones.
    """
    table = FORMATS[kind]
    names = [n.strip() for n in (text or default).split(",") if n.strip()]
    if not names:
        raise UnknownFormatError(f"--format: empty; known: {', '.join(table)}")
    bad = [n for n in names if n not in table]
    if bad:
        raise UnknownFormatError(f"--format: unknown format {bad[0]!r}; known: "
                                 f"{', '.join(table)}")
    chosen = tuple(table[n] for n in dict.fromkeys(names))
    by_suffix: dict[str, str] = {}
    for f in chosen:
        if f.suffix in by_suffix:
            raise UnknownFormatError(f"--format: {by_suffix[f.suffix]} and {f.name} both write "
                                     f"<stem>{f.suffix}; choose one")
        by_suffix[f.suffix] = f.name
    return chosen


def export(obj: Any, stem: str | Path, formats: tuple[ExportFormat, ...],
           metadata: Mapping[str, Any] | None = None) -> dict[str, list[str]]:
    """Write ``obj`` in every format of ``formats`` beside ``stem`` (a path without suffix).

    Returns
    -------
    dict format name -> names of the files written (for the summary/manifest).
    """
    stem = Path(stem)
    written: dict[str, list[str]] = {}
    for fmt in formats:
        path = stem.with_name(stem.name + fmt.suffix)
        out = fmt.load_writer()(obj, path, dict(metadata or {}), **dict(fmt.options))
        paths = out if isinstance(out, list) else [out]
        extra = [path.with_suffix(".json")] if fmt.name.startswith("csv") and \
            fmt.kind != "waveforms" else []
        written[fmt.name] = [Path(p).name for p in paths + extra]
    return written


def export_data_files(out: str | Path, written: Mapping[str, Any],
                      formats: tuple[ExportFormat, ...]) -> dict[str, str]:
    """Re-export the frequency-response CSVs a command wrote (``written`` values ending in
    ``.csv`` inside ``out``, read back losslessly) in the other ``formats``.

    Returns ``{"<csv stem>.<format>": file name}`` for every file added.
    """
    from dfiglab.io.frequency_response import read_frequency_responses

    out = Path(out)
    extra = tuple(f for f in formats if f.name != "csv")
    added: dict[str, str] = {}
    for name in [v for v in written.values() if isinstance(v, str) and v.endswith(".csv")]:
        responses, meta = read_frequency_responses(out / name)
        meta = {k: v for k, v in meta.items()          # drop the CSV's own description
                if k not in ("frame", "quantity", "layout", "columns", "units")}
        data = responses[""] if list(responses) == [""] else responses
        for fmt, files in export(data, out / Path(name).stem, extra, meta).items():
            for k, f in enumerate(files):
                added[f"{Path(name).stem}.{fmt}" + (f".{k}" if k else "")] = f
    return added
