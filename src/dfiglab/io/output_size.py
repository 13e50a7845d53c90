"""How many bytes a waveform export will write, before anything is computed or written.

``simulate`` refuses a run whose requested files would exceed a stated limit
(``--max-output-mb``, default :data:`DEFAULT_MAX_OUTPUT_MB`): ``converter.sample_time_s =
1e-6`` over fig9's 4 s once wrote 2.7 GB without a word. The estimate per format is
``rows x (bytes_per_value x values_per_row + bytes_per_row)`` with the constants of
:data:`WAVEFORM_BYTES`, upper bounds of what the writers in :mod:`dfiglab.io.timeseries`,
:mod:`dfiglab.io.matlab` and :mod:`dfiglab.io.comtrade` produce per row (checked against
the real writers in tests/cli/test_simulate_output_limits.py: every file is within
[0.4, 1] of its estimate). Fixed headers (a few kB) are left out.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FormatSize", "WAVEFORM_BYTES", "DEFAULT_MAX_OUTPUT_MB", "estimate_waveform_bytes"]

DEFAULT_MAX_OUTPUT_MB = 500.0
"""Default limit of the waveform files of one ``simulate`` run [MB, 1e6 bytes]."""


@dataclass(frozen=True)
class FormatSize:
    """Bytes per stored value and per row of one waveform format (the time column counts
    as a value when ``time_is_value``)."""

    per_value: float
    per_row: float = 0.0
    time_is_value: bool = True
    note: str = ""


WAVEFORM_BYTES: dict[str, FormatSize] = {
    # shortest round-trip float64 text: sign, 17 digits, the point, "e-308" and the comma
    "csv": FormatSize(25.0, 0.0, True, "text, at most 25 bytes a value"),
    "npz": FormatSize(8.0, 0.0, True, "float64"),
    # the 'values' matrix and one field per channel: every value twice
    "mat": FormatSize(16.0, 8.0, False, "float64, each channel twice (matrix and field)"),
    # 'n,timestamp,' (10 digits each at most) and '-99998,' a value, CR LF
    "comtrade-ascii": FormatSize(7.0, 24.0, False, "integers as text"),
    "comtrade-binary": FormatSize(2.0, 8.0, False, "int16, uint32 sample number and time"),
    "comtrade-binary32": FormatSize(4.0, 8.0, False, "int32, uint32 sample number and time"),
    "comtrade-primary": FormatSize(4.0, 8.0, False, "int32, uint32 sample number and time"),
}


def estimate_waveform_bytes(fmt: str, rows: int, channels: int) -> int:
    """Bytes the waveform format ``fmt`` writes for ``rows`` samples of ``channels`` columns
    (besides the time) [bytes], an upper bound up to the fixed headers.

    Raises
    ------
    KeyError
        ``fmt`` is not a waveform format of :data:`WAVEFORM_BYTES`.
    """
    size = WAVEFORM_BYTES[fmt]
    values = channels + (1 if size.time_is_value else 0)
    return int(rows * (size.per_value * values + size.per_row))
