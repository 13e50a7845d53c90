"""Sweep axes: explicit values, ranges and seeded random samples of one dotted parameter.

Three kinds of axis, each producing the value at any position on its own (nothing ever
materialises an axis):

- :class:`ValuesAxis`: an explicit list (any parameter type);
- :class:`RangeAxis`: ``num`` values from ``start`` to ``stop``, linear or log spaced;
- :class:`RandomAxis`: ``n`` seeded Monte Carlo samples (uniform, normal or loguniform),
  drawn in fixed blocks from ``SeedSequence([seed, crc32(key), block])``, so sample ``i``
  is the same whatever chunk it is generated in.

The TOML form is documented in ``docs/sweeps.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from dfiglab.params import Case, ParameterError, with_overrides

__all__ = ["SweepSpecError", "ValuesAxis", "RangeAxis", "RandomAxis", "Axis", "axis_from_dict",
           "DISTRIBUTIONS", "SCALES", "RANDOM_BLOCK", "MAX_AXIS_LENGTH"]

Scale = Literal["linear", "log"]
SCALES: tuple[str, ...] = ("linear", "log")
Distribution = Literal["uniform", "normal", "loguniform"]
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal", "loguniform")

RANDOM_BLOCK = 4096
"""Random axes are drawn in blocks of this many samples (one seeded stream per block)."""

MAX_AXIS_LENGTH = 10**8
"""Most values on one axis (a range's ``num``, a random axis's ``n``, a values list)."""

MAX_SEED = 2**64 - 1
"""Largest accepted random seed."""


class SweepSpecError(ValueError):
    """An invalid sweep specification; the message names the offending field."""


# --- helpers ---------------------------------------------------------------------------------
def _template(base: Case, key: str, where: str) -> Any:
    """Current value of dotted ``key`` in ``base``; an unknown key raises with the
    message of :func:`dfiglab.params.with_overrides` (which lists the known keys). ``base``
    may also be a network (:class:`dfiglab.network.points.NetworkBase`: ``value(key)`` and
    ``network(sets)``), whose addresses are checked by the network file's reader."""
    if not isinstance(base, Case):              # a network: its address's current value
        try:
            return base.value(key)
        except ParameterError as exc:
            raise SweepSpecError(f"{where}: {exc}") from None
    section, _, fname = key.partition(".")
    sec = getattr(base, section, None)
    names = {f.name for f in dataclasses.fields(sec)} if dataclasses.is_dataclass(sec) else ()
    if fname not in names:
        try:
            with_overrides(base, {key: 0})
        except ParameterError as exc:
            raise SweepSpecError(f"{where}: {exc}") from None
        raise SweepSpecError(f"{where}: {key}: unknown key")  # pragma: no cover
    return getattr(sec, fname)


def _check_value(base: Case, key: str, value: Any, where: str) -> None:
    """Raise naming ``where`` if ``key = value`` is rejected by :mod:`dfiglab.params` (or,
    for a network, by the network file's reader)."""
    try:
        if isinstance(base, Case):
            with_overrides(base, {key: value})
        else:
            base.network([(key, value)])
    except (ParameterError, OverflowError, TypeError, ValueError) as exc:
        raise SweepSpecError(f"{where}: {exc}") from None


def _number(where: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SweepSpecError(f"{where}: expected a number, got {_short(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise SweepSpecError(f"{where}: {_short(value)} is beyond the float range "
                             f"(|x| < 1.8e308)") from None
    if not math.isfinite(x):
        raise SweepSpecError(f"{where}: must be finite, got {value!r}")
    if positive and x <= 0:
        raise SweepSpecError(f"{where}: must be > 0, got {value!r}")
    return x


def _count(where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepSpecError(f"{where}: expected an integer >= 1, got {_short(value)}")
    if value > MAX_AXIS_LENGTH:
        # an int beyond the float range cannot be formatted with .3g (OverflowError)
        n = f"{value:.3g}" if value < 10**308 else _short(value)
        raise SweepSpecError(f"{where}: {n} values on one axis; at most "
                             f"{MAX_AXIS_LENGTH:.0e} are allowed")
    return value


def _short(value: Any, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters (huge integers and long lists too)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 190:
        return f"an integer of {value.bit_length()} bits"
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


@dataclass(frozen=True)
class ValuesAxis:
    """An explicit list of values for one dotted parameter ``key``."""

    key: str
    values: tuple
    group: str | None = None

    def __len__(self) -> int:
        return len(self.values)

    def values_at(self, idx: np.ndarray) -> np.ndarray:
        """Values at axis positions ``idx`` (int array)."""
        arr = np.empty(len(self.values), dtype=object)
        arr[:] = list(self.values)
        return arr[idx]

    def to_dict(self) -> dict[str, Any]:
        return _with_group({"key": self.key, "values": list(self.values)}, self.group)


@dataclass(frozen=True)
class RangeAxis:
    """``num`` values from ``start`` to ``stop`` inclusive, ``scale`` linear or log
    (geometric; both ends > 0)."""

    key: str
    start: float
    stop: float
    num: int
    scale: Scale = "linear"
    group: str | None = None

    def __len__(self) -> int:
        return self.num

    def values_at(self, idx: np.ndarray) -> np.ndarray:
        t = np.asarray(idx, dtype=float) / max(self.num - 1, 1)
        if self.scale == "log":
            a, b = math.log(self.start), math.log(self.stop)
            out = np.exp(a + (b - a) * t)
        else:
            out = self.start + (self.stop - self.start) * t
        # the ends exactly as written, whatever the rounding
        out = np.where(np.asarray(idx) == 0, self.start, out)
        return np.where(np.asarray(idx) == self.num - 1, self.stop, out)

    def to_dict(self) -> dict[str, Any]:
        return _with_group({"key": self.key, "range": {
            "start": self.start, "stop": self.stop, "num": self.num, "scale": self.scale}},
            self.group)


@dataclass(frozen=True)
class RandomAxis:
    """``n`` seeded Monte Carlo samples of ``distribution``: ``uniform`` and
    ``loguniform`` on [low, high), ``normal`` with ``mean`` and ``std``."""

    key: str
    distribution: Distribution
    n: int
    seed: int
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None
    group: str | None = None

    def __len__(self) -> int:
        return self.n

    def values_at(self, idx: np.ndarray) -> np.ndarray:
        idx = np.asarray(idx, dtype=np.int64)
        out = np.empty(idx.shape, dtype=float)
        blocks = idx // RANDOM_BLOCK
        for b in np.unique(blocks):
            sel = blocks == b
            out[sel] = self._block(int(b))[idx[sel] - b * RANDOM_BLOCK]
        return out

    def _block(self, block: int) -> np.ndarray:
        return _random_block(self.distribution, self.low, self.high, self.mean, self.std,
                             self.seed, zlib.crc32(self.key.encode()), block)

    def to_dict(self) -> dict[str, Any]:
        rnd: dict[str, Any] = {"distribution": self.distribution, "n": self.n, "seed": self.seed}
        for name in ("low", "high", "mean", "std"):
            if getattr(self, name) is not None:
                rnd[name] = getattr(self, name)
        return _with_group({"key": self.key, "random": rnd}, self.group)


@functools.lru_cache(maxsize=64)
def _random_block(distribution, low, high, mean, std, seed, key_crc, block) -> np.ndarray:
    rng = np.random.default_rng(np.random.SeedSequence([seed, key_crc, block]))
    if distribution == "uniform":
        return rng.uniform(low, high, RANDOM_BLOCK)
    if distribution == "normal":
        return rng.normal(mean, std, RANDOM_BLOCK)
    return np.exp(rng.uniform(math.log(low), math.log(high), RANDOM_BLOCK))


def _with_group(d: dict, group: str | None) -> dict:
    if group is not None:
        d["group"] = group
    return d


Axis = ValuesAxis | RangeAxis | RandomAxis


# --- building from the TOML form -------------------------------------------------------------
_AXIS_KEYS = ("key", "values", "range", "random", "group")
_RANGE_KEYS = ("start", "stop", "num", "scale")
_RANDOM_KEYS = ("distribution", "n", "seed", "low", "high", "mean", "std")


def axis_from_dict(case: Case, data: Any, where: str) -> Axis:
    """Build and validate one axis from its TOML table (``key``, optional ``group`` and
    exactly one of ``values``, ``range``, ``random``); errors name ``where`` and the field.
    Each kind has its own builder (:data:`_BUILDERS`)."""
    if not isinstance(data, Mapping):
        raise SweepSpecError(f"{where}: expected a table with key = and one of values/range/random")
    _refuse_unknown(data, _AXIS_KEYS, where)
    key = data.get("key")
    if not isinstance(key, str) or not key:
        raise SweepSpecError(f"{where}.key: expected a dotted parameter name, "
                             f"got {_short(key)}")
    where = f"{where} ({key})"
    template = _template(case, key, where)
    group = data.get("group")
    if group is not None and not isinstance(group, str):
        raise SweepSpecError(f"{where}.group: expected a string, got {_short(group)}")
    kinds = [k for k in _BUILDERS if k in data]
    if len(kinds) != 1:
        raise SweepSpecError(f"{where}: give exactly one of values, range, random "
                             f"(got {', '.join(kinds) or 'none'})")
    kind = kinds[0]
    if kind != "values":
        if not isinstance(template, float):
            raise SweepSpecError(f"{where}.{kind}: {key} is a {type(template).__name__} "
                                 f"parameter; ranges and random axes need a real-valued one "
                                 f"(use values = [...])")
        if not isinstance(data[kind], Mapping):
            raise SweepSpecError(f"{where}.{kind}: expected a table, got {_short(data[kind])}")
        _refuse_unknown(data[kind], _RANGE_KEYS if kind == "range" else _RANDOM_KEYS,
                        f"{where}.{kind}")
    return _BUILDERS[kind](case, key, template, data[kind], group, where)


def _refuse_unknown(table: Mapping, allowed: tuple[str, ...], where: str) -> None:
    unknown = [k for k in table if k not in allowed]
    if unknown:
        raise SweepSpecError(f"{where}.{unknown[0]}: unknown field (allowed: "
                             f"{', '.join(allowed)})")


def _values_axis(case: Case, key: str, template: Any, values: Any, group: str | None,
                 where: str) -> ValuesAxis:
    if not isinstance(values, (list, tuple)):
        raise SweepSpecError(f"{where}.values: expected a list, got {_short(values)}")
    if len(values) == 0:
        raise SweepSpecError(f"{where}.values: empty axis")
    if len(values) > MAX_AXIS_LENGTH:
        raise SweepSpecError(f"{where}.values: {len(values)} values; at most "
                             f"{MAX_AXIS_LENGTH:.0e} are allowed")
    for j, v in enumerate(values):
        _check_value(case, key, v, f"{where}.values[{j}]")
    if isinstance(template, float):
        values = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                  for v in values]
    return ValuesAxis(key, tuple(values), group)


def _range_axis(case: Case, key: str, template: Any, sub: Mapping, group: str | None,
                where: str) -> RangeAxis:
    for req in ("start", "stop", "num"):
        if req not in sub:
            raise SweepSpecError(f"{where}.range.{req}: missing")
    start = _number(f"{where}.range.start", sub["start"])
    stop = _number(f"{where}.range.stop", sub["stop"])
    num = _count(f"{where}.range.num", sub["num"])
    scale = sub.get("scale", "linear")
    if scale not in SCALES:
        raise SweepSpecError(f"{where}.range.scale: {scale!r} is not one of "
                             f"{', '.join(SCALES)}")
    if scale == "log" and (start <= 0 or stop <= 0):
        raise SweepSpecError(f"{where}.range: a log range needs start > 0 and stop > 0, "
                             f"got {start:g}, {stop:g}")
    if num == 1 and start != stop:
        raise SweepSpecError(f"{where}.range.num: 1 point cannot span {start:g}..{stop:g}")
    _check_value(case, key, start, f"{where}.range.start")
    _check_value(case, key, stop, f"{where}.range.stop")
    return RangeAxis(key, start, stop, num, scale, group)


def _random_header(sub: Mapping, where: str) -> tuple[str, int, int]:
    """(distribution, n, seed) of a random table, checked."""
    dist = sub.get("distribution")
    if dist not in DISTRIBUTIONS:
        raise SweepSpecError(f"{where}.random.distribution: {dist!r} is not one of "
                             f"{', '.join(DISTRIBUTIONS)}")
    if "n" not in sub:
        raise SweepSpecError(f"{where}.random.n: missing (number of samples)")
    if "seed" not in sub:
        raise SweepSpecError(f"{where}.random.seed: missing (every random axis is seeded)")
    n = _count(f"{where}.random.n", sub["n"])
    seed = sub["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise SweepSpecError(f"{where}.random.seed: expected an integer in [0, 2**64 - 1], "
                             f"got {_short(seed)}")
    return dist, n, seed


def _distribution_parameters(case: Case, key: str, dist: str, sub: Mapping,
                             where: str) -> dict[str, float]:
    """``mean``/``std`` (normal) or ``low``/``high`` (uniform, loguniform), checked."""
    need = ("mean", "std") if dist == "normal" else ("low", "high")
    for req in need:
        if req not in sub:
            raise SweepSpecError(f"{where}.random.{req}: missing for a {dist} distribution")
    extra = [k for k in ("low", "high", "mean", "std") if k in sub and k not in need]
    if extra:
        raise SweepSpecError(f"{where}.random.{extra[0]}: not used by a {dist} distribution "
                             f"(it takes {' and '.join(need)})")
    p = {k: _number(f"{where}.random.{k}", sub[k]) for k in need}
    if dist == "normal":
        if p["std"] <= 0:
            raise SweepSpecError(f"{where}.random.std: must be > 0, got {p['std']:g}")
        _check_value(case, key, p["mean"], f"{where}.random.mean")
        return p
    if not p["low"] < p["high"]:
        raise SweepSpecError(f"{where}.random: need low < high, got {p['low']:g}, "
                             f"{p['high']:g}")
    if dist == "loguniform" and p["low"] <= 0:
        raise SweepSpecError(f"{where}.random.low: a loguniform distribution needs "
                             f"low > 0, got {p['low']:g}")
    _check_value(case, key, p["low"], f"{where}.random.low")
    return p


def _random_axis(case: Case, key: str, template: Any, sub: Mapping, group: str | None,
                 where: str) -> RandomAxis:
    dist, n, seed = _random_header(sub, where)
    p = _distribution_parameters(case, key, dist, sub, where)
    return RandomAxis(key, dist, n, seed, group=group, **p)


_BUILDERS = {"values": _values_axis, "range": _range_axis, "random": _random_axis}
"""One builder per axis kind: (case, key, template, table, group, where) -> axis."""
