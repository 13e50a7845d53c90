"""The machinery of case parameters: :class:`ParamSpec` (one definition per key: unit,
range, meaning; :data:`dfiglab.params.PARAMETERS` is the table), the reading of one value
as typed on a command line, and the reading of a small TOML file with one-line errors.

Imports only the standard library: the bottom of the package, under :mod:`dfiglab.params`.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["ParameterError", "ParamSpec", "TINY", "MAX_VALUE_CHARS", "MAX_CASE_FILE_BYTES",
           "parse_number", "parse_value", "read_toml"]


class ParameterError(ValueError):
    """An invalid case parameter; the message names the dotted key and the allowed range."""


TINY = 1e-30
"""Smallest non-zero magnitude of any parameter: below it (subnormals, 5e-324) a value
only brings overflow in its reciprocal, never physics."""


@dataclass(frozen=True)
class ParamSpec:
    """Definition of one case parameter (one row of docs/cases.md).

    ``low``/``high`` bound the value (``low_open``/``high_open`` make a bound strict);
    ``zero_ok`` additionally allows exactly 0 below ``low`` (a term switched off);
    ``allow_inf`` allows +inf (e.g. a purely inductive grid); ``choices`` lists the
    allowed strings. ``per_unit`` says what "p.u." means for this key.
    """

    key: str
    unit: str
    meaning: str
    per_unit: str = ""
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    zero_ok: bool = False
    allow_inf: bool = False
    choices: tuple[str, ...] = ()
    choices_from: Callable[[], tuple[str, ...]] | None = None

    @property
    def allowed(self) -> tuple[str, ...]:
        """The allowed strings: ``choices``, or the registry ``choices_from`` reads now."""
        return self.choices_from() if self.choices_from is not None else self.choices

    @property
    def range_text(self) -> str:
        """The allowed values as text, e.g. ``[1, 1000]`` or ``0 or [1e-12, 0.5]``."""
        if self.allowed:
            return ", ".join(self.allowed)
        if self.unit == "file":
            return 'a file name ("" = none)'
        if self.low is None and self.high is None:
            return "true, false" if self.unit == "bool" else "any"
        lo = "(-inf" if self.low is None else ("(" if self.low_open else "[") + f"{self.low:g}"
        hi = ("inf]" if self.allow_inf else "inf)") if self.high is None else \
            f"{self.high:g}" + (")" if self.high_open else "]")
        if self.allow_inf and self.high is not None:
            hi += " or inf"
        return ("0 or " if self.zero_ok else "") + f"{lo}, {hi}"

    def check(self, value: Any) -> None:
        """Raise :class:`ParameterError` naming the key and the allowed range."""
        key = self.key
        if self.unit == "bool":
            if not isinstance(value, bool):
                raise ParameterError(f"{key}: expected true or false, got {_short(value)}")
            return
        if self.unit == "file":
            if not isinstance(value, str) or len(value) > 4096 or any(c in value for c in
                                                                       "\n\r\x00"):
                raise ParameterError(f"{key}: expected a file name (a string, \"\" = none), "
                                     f"got {_short(value)}")
            return
        if self.allowed:
            if not isinstance(value, str) or value not in self.allowed:
                raise ParameterError(f"{key}: {_short(value)} is not one of {', '.join(self.allowed)}")
            return
        if self.unit == "1 (integer)":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(f"{key}: expected an integer in {self.range_text}, "
                                     f"got {_short(value)}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{key}: expected a number in {self.range_text}, "
                                 f"got {type(value).__name__} {_short(value)}")
        if isinstance(value, int) and abs(value) > 2**1023:
            raise ParameterError(f"{key}: integer beyond the float range, allowed {self.range_text}")
        x = float(value)
        if math.isnan(x):
            raise ParameterError(f"{key}: NaN is not allowed (allowed {self.range_text})")
        if math.isinf(x):
            if self.allow_inf and x > 0:
                return
            raise ParameterError(f"{key}: must be finite, got {x} (allowed {self.range_text})")
        if self.zero_ok and x == 0.0:
            return
        if 0.0 < abs(x) < TINY:
            raise ParameterError(f"{key}: {value!r} is too small to be meaningful (give 0 where "
                                 f"allowed, or a magnitude >= {TINY:g}); allowed {self.range_text}")
        below = self.low is not None and (x <= self.low if self.low_open else x < self.low)
        above = self.high is not None and (x >= self.high if self.high_open else x > self.high)
        if below or above:
            raise ParameterError(f"{key}: {value!r} is out of range, allowed {self.range_text}")


def _short(value: Any, limit: int = 60) -> str:
    """repr of a value, cut to ``limit`` characters (never a megabyte error line)."""
    return _cut(repr(value), limit)


def _cut(text: str, limit: int = 80) -> str:
    """``text`` cut to ``limit`` characters, on one line."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_INTEGER = re.compile(r"[+-]?\d+")
_SPECIAL_FLOATS = {"inf": math.inf, "+inf": math.inf, "-inf": -math.inf, "nan": math.nan,
                   "+nan": math.nan, "-nan": math.nan}
MAX_VALUE_CHARS = 200
"""Longest accepted text of one value (a number of more digits is a typo or an attack)."""


def parse_number(text: str) -> float | None:
    """A plain decimal number (``2``, ``-0.5``, ``1e-4``, ``inf``), else None.

    Hexadecimal, octal, binary and ``1_000`` forms are not numbers here: a parameter value
    is read the same way from the command line and from any spreadsheet it came from.
    """
    t = text.strip().lower()
    if t in _SPECIAL_FLOATS:
        return _SPECIAL_FLOATS[t]
    if len(t) > MAX_VALUE_CHARS or not _DECIMAL.fullmatch(t):
        return None
    return float(t)      # never raises for the grammar above; overflow gives +-inf


def parse_value(raw: str) -> Any:
    """Read one value as written on a command line: ``true``/``false``, a plain decimal
    number (int or float; ``inf``/``nan`` are read and left to the range checks), a quoted
    or bare string. ``0x10``, ``1_000`` stay strings, so a numeric key refuses them."""
    raw = raw.strip()
    if len(raw) > MAX_VALUE_CHARS:
        raise ParameterError(f"value of {len(raw)} characters, allowed at most {MAX_VALUE_CHARS}")
    low = raw.lower()
    if low in ("true", "false"):
        return low == "true"
    if _INTEGER.fullmatch(raw) and len(raw) < 19:
        return int(raw)
    x = parse_number(raw)
    if x is not None:
        return x
    if len(raw) >= 2 and raw[0] == raw[-1] and raw[0] in "\"'":
        return raw[1:-1]
    return raw


MAX_CASE_FILE_BYTES = 1 << 20
"""Largest case file read (1 MiB; the full commented paper case is about 8 kB)."""


def read_toml(path: str | Path, what: str = "case file", hint: str = "") -> dict[str, Any]:
    """Read a small UTF-8 TOML file; every failure is a :class:`ParameterError` naming it.

    Refuses missing or unreadable files, directories, files over 1 MiB, non-UTF-8 bytes,
    invalid TOML and nesting too deep for the parser (one line each); ``hint`` is added
    to the message for a missing file.
    """
    p = Path(path)
    name = repr(_cut(str(p), 120))
    if "\x00" in str(p):
        raise ParameterError(f"{what} {name}: a path cannot hold a NUL character")
    try:
        if not p.exists():
            raise ParameterError(f"{what} {name} does not exist{hint}")
        if not p.is_file():
            raise ParameterError(f"{what} {name} is not a regular file")
        size = p.stat().st_size
        if size > MAX_CASE_FILE_BYTES:
            raise ParameterError(f"{what} {name} is {size} bytes, allowed at most "
                                 f"{MAX_CASE_FILE_BYTES}")
        raw = p.read_bytes()
    except OSError as exc:
        raise ParameterError(f"{what} {name} cannot be read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{what} {name} is not UTF-8 text (byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{what} {name} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ParameterError(f"{what} {name} is nested too deeply to be a {what}") from None
    except ValueError as exc:       # e.g. an integer of more than 4300 digits
        raise ParameterError(f"{what} {name}: a value cannot be read ({_cut(exc, 70)})") from None
