"""Robustness sweeps: a sweep specification, lazy point generation and per-point evaluation.

A :class:`SweepSpec` is a base case (the built-in ``"paper"`` case or a case file) plus
fixed dotted-key overrides and a tuple of axes over dotted parameters (``pll.kp_pu``,
``grid.scr``, ``reshaping.mode`` ...). Axes are grouped: axes that share a ``group`` are
zipped (equal lengths, varied together), and the groups are combined by a cartesian
product. ``combine = "zip"`` puts every axis in one group. Each point has a stable integer
index ``0 <= i < n_points`` (C order over the groups, the first group varying slowest), so
any range of points can be produced on its own: nothing ever materialises all points.

Three kinds of axis:

- :class:`ValuesAxis`: an explicit list (any parameter type);
- :class:`RangeAxis`: ``num`` values from ``start`` to ``stop``, linear or log spaced;
- :class:`RandomAxis`: ``n`` seeded Monte Carlo samples (uniform, normal or loguniform),
  drawn in fixed blocks from ``SeedSequence([seed, crc32(key), block])``, so sample ``i``
  is the same whatever chunk it is generated in.

The TOML form and the Parquet schema of the results are documented in ``docs/sweeps.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
import tomllib
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from dfiglab.operating import NoOperatingPointError
from dfiglab.params import (
    BUILTIN_CASES,
    PAPER_CASE,
    Case,
    ParameterError,
    case_from_dict,
    case_to_dict,
    load_case,
    with_overrides,
)

__all__ = [
    "SweepSpecError", "ValuesAxis", "RangeAxis", "RandomAxis", "SweepSpec",
    "make_spec", "spec_from_dict", "load_spec", "spec_to_dict", "spec_hash",
    "PointChunk", "iter_chunks", "point_case", "evaluate_case", "evaluate_chunk",
    "RESULT_COLUMNS", "STATUSES", "EmtCheck", "emt_confirm", "DISTRIBUTIONS",
    "published_values", "compare_published",
]

Combine = Literal["product", "zip"]
COMBINES: tuple[str, ...] = ("product", "zip")
Scale = Literal["linear", "log"]
SCALES: tuple[str, ...] = ("linear", "log")
Distribution = Literal["uniform", "normal", "loguniform"]
DISTRIBUTIONS: tuple[str, ...] = ("uniform", "normal", "loguniform")
Status = Literal["ok", "no_operating_point", "invalid", "error"]
STATUSES: tuple[str, ...] = ("ok", "no_operating_point", "invalid", "error")
"""Point outcomes: ``ok`` assessed; ``no_operating_point`` no steady state
(:class:`~dfiglab.operating.NoOperatingPointError`); ``invalid`` the point's parameters are
rejected by :mod:`dfiglab.params` (e.g. a normal sample below zero); ``error`` anything else
(the message is kept, the point is never dropped)."""

RANDOM_BLOCK = 4096
"""Random axes are drawn in blocks of this many samples (one seeded stream per block)."""


class SweepSpecError(ValueError):
    """An invalid sweep specification; the message names the offending field."""


# --- axes ----------------------------------------------------------------------------------
def _template(base: Case, key: str, where: str) -> Any:
    """Current value of dotted ``key`` in ``base``; an unknown key raises with the
    message of :func:`dfiglab.params.with_overrides` (which lists the known keys)."""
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
    """Raise naming ``where`` if ``key = value`` is rejected by :mod:`dfiglab.params`."""
    try:
        with_overrides(base, {key: value})
    except ParameterError as exc:
        raise SweepSpecError(f"{where}: {exc}") from None


def _number(where: str, value: Any, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SweepSpecError(f"{where}: expected a number, got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise SweepSpecError(f"{where}: must be finite, got {value!r}")
    if positive and x <= 0:
        raise SweepSpecError(f"{where}: must be > 0, got {value!r}")
    return x


def _count(where: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepSpecError(f"{where}: expected an integer >= 1, got {value!r}")
    return value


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


# --- the specification --------------------------------------------------------------------
@dataclass(frozen=True)
class EmtCheck:
    """Time-domain confirmation of a sample of points with
    :func:`dfiglab.emt.simulate.simulate_case`: ``sample`` points evenly strided over the
    point index (every ``ceil(n_points / sample)``-th, starting at 0), each simulated for
    ``duration_s`` [s] from its operating point with a grid phase step of
    ``phase_step_deg`` [deg] at ``step_at_s`` [s], PLL option ``pll``
    (``"sampled"`` | ``"continuous"``). The simulator always includes R_s."""

    sample: int = 0
    duration_s: float = 1.0
    phase_step_deg: float = 2.0
    step_at_s: float = 0.1
    pll: str = "continuous"

    def stride(self, n_points: int) -> int:
        return max(1, math.ceil(n_points / self.sample)) if self.sample else 0

    def selected(self, index: int, n_points: int) -> bool:
        k = self.stride(n_points)
        return bool(k) and index % k == 0

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: ``case`` (the base case with ``overrides`` applied), the axes,
    and how they combine. Build with :func:`make_spec`, :func:`spec_from_dict` or
    :func:`load_spec`, which validate; ``base`` is a label (``"paper"`` or the case file
    as written in the spec) kept for display only."""

    case: Case
    axes: tuple[Axis, ...]
    combine: Combine = "product"
    base: str = "paper"
    overrides: tuple[tuple[str, Any], ...] = ()
    name: str = "sweep"
    description: str = ""
    emt: EmtCheck = field(default_factory=EmtCheck)
    source_text: str | None = field(default=None, compare=False, repr=False)

    @property
    def groups(self) -> tuple[tuple[int, ...], ...]:
        """Axis positions per group, in order of first appearance."""
        order: dict[Any, list[int]] = {}
        for k, ax in enumerate(self.axes):
            label = "all" if self.combine == "zip" else (ax.group or f"#axis{k}")
            order.setdefault(label, []).append(k)
        return tuple(tuple(v) for v in order.values())

    @property
    def shape(self) -> tuple[int, ...]:
        """Length of each group (the product of these is ``n_points``)."""
        return tuple(len(self.axes[g[0]]) for g in self.groups)

    @property
    def n_points(self) -> int:
        return math.prod(self.shape)

    @property
    def keys(self) -> tuple[str, ...]:
        """Dotted keys of the axes, in spec order (the parameter columns)."""
        return tuple(ax.key for ax in self.axes)

    def points(self, start: int, stop: int) -> PointChunk:
        """Points ``start <= i < stop`` as columns (one array per axis key)."""
        return self.points_at(np.arange(start, min(stop, self.n_points), dtype=np.int64))

    def points_at(self, indices: np.ndarray) -> PointChunk:
        """Points at the given indices (int array, each in [0, n_points))."""
        idx = np.asarray(indices, dtype=np.int64)
        if idx.size and (idx.min() < 0 or idx.max() >= self.n_points):
            raise IndexError(f"point index out of range [0, {self.n_points})")
        multi = np.unravel_index(idx, self.shape) if idx.size else [idx] * len(self.shape)
        cols: dict[str, np.ndarray] = {}
        for g, pos in zip(self.groups, multi, strict=True):
            for k in g:
                cols[self.axes[k].key] = self.axes[k].values_at(pos)
        return PointChunk(idx, {key: cols[key] for key in self.keys})


@dataclass(frozen=True)
class PointChunk:
    """A chunk of points: their indices and one array of values per parameter key."""

    indices: np.ndarray
    values: dict[str, np.ndarray]

    def __len__(self) -> int:
        return int(self.indices.size)

    def overrides(self, j: int) -> dict[str, Any]:
        """Dotted-key overrides of the ``j``-th point of the chunk (plain Python values)."""
        return {k: _plain(v[j]) for k, v in self.values.items()}


def _plain(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def iter_chunks(spec: SweepSpec, chunk_size: int = 256, start: int = 0,
                stop: int | None = None) -> Iterator[PointChunk]:
    """Lazily yield the points of ``spec`` in chunks of at most ``chunk_size``."""
    stop = spec.n_points if stop is None else min(stop, spec.n_points)
    for a in range(start, stop, chunk_size):
        yield spec.points(a, min(a + chunk_size, stop))


def point_case(spec: SweepSpec, overrides: Mapping[str, Any]) -> Case:
    """The case of one point: ``spec.case`` with the point's overrides (may raise
    ParameterError)."""
    return with_overrides(spec.case, overrides)


# --- building and validating ----------------------------------------------------------------
_TOP_KEYS = ("name", "description", "base", "combine", "overrides", "axes", "emt")
_EMT_KEYS = ("sample", "duration_s", "phase_step_deg", "step_at_s", "pll")
_AXIS_KEYS = ("key", "values", "range", "random", "group")
_RANGE_KEYS = ("start", "stop", "num", "scale")
_RANDOM_KEYS = ("distribution", "n", "seed", "low", "high", "mean", "std")


def _axis_from_dict(case: Case, data: Any, where: str) -> Axis:
    if not isinstance(data, Mapping):
        raise SweepSpecError(f"{where}: expected a table with key = and one of values/range/random")
    unknown = [k for k in data if k not in _AXIS_KEYS]
    if unknown:
        raise SweepSpecError(f"{where}.{unknown[0]}: unknown field (allowed: "
                             f"{', '.join(_AXIS_KEYS)})")
    key = data.get("key")
    if not isinstance(key, str) or not key:
        raise SweepSpecError(f"{where}.key: expected a dotted parameter name, got {key!r}")
    where = f"{where} ({key})"
    template = _template(case, key, where)
    group = data.get("group")
    if group is not None and not isinstance(group, str):
        raise SweepSpecError(f"{where}.group: expected a string, got {group!r}")
    kinds = [k for k in ("values", "range", "random") if k in data]
    if len(kinds) != 1:
        raise SweepSpecError(f"{where}: give exactly one of values, range, random "
                             f"(got {', '.join(kinds) or 'none'})")
    kind = kinds[0]
    if kind == "values":
        values = data["values"]
        if not isinstance(values, (list, tuple)):
            raise SweepSpecError(f"{where}.values: expected a list, got {values!r}")
        if len(values) == 0:
            raise SweepSpecError(f"{where}.values: empty axis")
        for j, v in enumerate(values):
            _check_value(case, key, v, f"{where}.values[{j}]")
        if isinstance(template, float):
            values = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v
                      for v in values]
        return ValuesAxis(key, tuple(values), group)
    if not isinstance(template, float):
        raise SweepSpecError(f"{where}.{kind}: {key} is a {type(template).__name__} "
                             f"parameter; ranges and random axes need a real-valued one "
                             f"(use values = [...])")
    sub = data[kind]
    if not isinstance(sub, Mapping):
        raise SweepSpecError(f"{where}.{kind}: expected a table, got {sub!r}")
    allowed = _RANGE_KEYS if kind == "range" else _RANDOM_KEYS
    unknown = [k for k in sub if k not in allowed]
    if unknown:
        raise SweepSpecError(f"{where}.{kind}.{unknown[0]}: unknown field (allowed: "
                             f"{', '.join(allowed)})")
    if kind == "range":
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
    # random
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
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepSpecError(f"{where}.random.seed: expected an integer >= 0, got {seed!r}")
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
    else:
        if not p["low"] < p["high"]:
            raise SweepSpecError(f"{where}.random: need low < high, got {p['low']:g}, "
                                 f"{p['high']:g}")
        if dist == "loguniform" and p["low"] <= 0:
            raise SweepSpecError(f"{where}.random.low: a loguniform distribution needs "
                                 f"low > 0, got {p['low']:g}")
        _check_value(case, key, p["low"], f"{where}.random.low")
    return RandomAxis(key, dist, n, seed, group=group, **p)


def _validate_axes(axes: Sequence[Axis], combine: str) -> None:
    seen: set[str] = set()
    for ax in axes:
        if ax.key in seen:
            raise SweepSpecError(f"axes ({ax.key}): parameter appears on two axes")
        seen.add(ax.key)
    spec_groups: dict[str, list[Axis]] = {}
    for k, ax in enumerate(axes):
        label = "all" if combine == "zip" else (ax.group or f"#axis{k}")
        spec_groups.setdefault(label, []).append(ax)
    for label, members in spec_groups.items():
        lengths = {len(a) for a in members}
        if len(lengths) > 1:
            what = "combine = \"zip\"" if combine == "zip" else f"group {label!r}"
            detail = ", ".join(f"{a.key} has {len(a)}" for a in members)
            raise SweepSpecError(f"axes: {what} zips axes of unequal lengths ({detail})")


def make_spec(axes: Sequence[Axis | Mapping[str, Any]], base: Case | str = "paper",
              overrides: Mapping[str, Any] | None = None, combine: Combine = "product",
              name: str = "sweep", description: str = "",
              base_dir: str | Path | None = None,
              emt: EmtCheck | Mapping[str, Any] | None = None) -> SweepSpec:
    """Build and validate a sweep in Python.

    Parameters
    ----------
    axes : sequence of axis objects or dicts
        Dicts take the TOML form, e.g. ``{"key": "grid.scr", "range": {"start": 2,
        "stop": 5, "num": 7}}``.
    base : Case or str
        A :class:`~dfiglab.params.Case`, ``"paper"``, or a case TOML path (relative paths
        resolve against ``base_dir``).
    overrides : mapping, optional
        Fixed dotted-key overrides applied to the base case.
    combine : {"product", "zip"}
        How groups of axes combine (axes sharing ``group`` are always zipped).
    emt : EmtCheck or mapping, optional
        Time-domain confirmation of a sample of points (default: none).

    Raises
    ------
    SweepSpecError
        Naming the offending field.
    """
    if combine not in COMBINES:
        raise SweepSpecError(f"combine: {combine!r} is not one of {', '.join(COMBINES)}")
    if isinstance(base, Case):
        base_case, label = base, base.name
    elif isinstance(base, str):
        label = base
        path = base if base in BUILTIN_CASES or base_dir is None or Path(base).is_absolute() \
            else str(Path(base_dir) / base)
        try:
            base_case = load_case(path)
        except ParameterError as exc:
            raise SweepSpecError(f"base: {exc}") from None
    else:
        raise SweepSpecError(f"base: expected \"paper\" or a case file path, got {base!r}")
    overrides = dict(overrides or {})
    try:
        case = with_overrides(base_case, overrides)
    except ParameterError as exc:
        raise SweepSpecError(f"overrides: {exc}") from None
    if not isinstance(axes, (list, tuple)):
        raise SweepSpecError(f"axes: expected a list of axis tables, got {axes!r}")
    if len(axes) == 0:
        raise SweepSpecError("axes: a sweep needs at least one axis")
    built: list[Axis] = []
    for k, ax in enumerate(axes):
        where = f"axes[{k}]"
        if isinstance(ax, (ValuesAxis, RangeAxis, RandomAxis)):
            ax = _axis_from_dict(case, ax.to_dict(), where)
        else:
            ax = _axis_from_dict(case, ax, where)
        built.append(ax)
    _validate_axes(built, combine)
    if not isinstance(name, str):
        raise SweepSpecError(f"name: expected a string, got {name!r}")
    if not isinstance(description, str):
        raise SweepSpecError(f"description: expected a string, got {description!r}")
    return SweepSpec(case, tuple(built), combine, label, tuple(overrides.items()), name,
                     description, _emt_from(emt))


def _emt_from(data: EmtCheck | Mapping[str, Any] | None) -> EmtCheck:
    if data is None:
        return EmtCheck()
    if isinstance(data, EmtCheck):
        data = data.to_dict()
    if not isinstance(data, Mapping):
        raise SweepSpecError(f"emt: expected a table, got {data!r}")
    unknown = [k for k in data if k not in _EMT_KEYS]
    if unknown:
        raise SweepSpecError(f"emt.{unknown[0]}: unknown field (allowed: {', '.join(_EMT_KEYS)})")
    sample = data.get("sample", 0)
    if isinstance(sample, bool) or not isinstance(sample, int) or sample < 0:
        raise SweepSpecError(f"emt.sample: expected an integer >= 0, got {sample!r}")
    duration = _number("emt.duration_s", data.get("duration_s", 1.0), positive=True)
    step = _number("emt.phase_step_deg", data.get("phase_step_deg", 2.0))
    at = _number("emt.step_at_s", data.get("step_at_s", 0.1))
    if not 0 <= at < duration / 2:
        raise SweepSpecError(f"emt.step_at_s: must be in [0, duration_s / 2), got {at:g}")
    pll = data.get("pll", "continuous")
    if pll not in ("sampled", "continuous"):
        raise SweepSpecError(f"emt.pll: {pll!r} is not one of sampled, continuous")
    return EmtCheck(sample, duration, step, at, pll)


def spec_from_dict(data: Mapping[str, Any], base_dir: str | Path | None = None,
                   source_text: str | None = None) -> SweepSpec:
    """Build a spec from its TOML/JSON mapping (see ``docs/sweeps.md``)."""
    if not isinstance(data, Mapping):
        raise SweepSpecError("spec: expected a table")
    unknown = [k for k in data if k not in _TOP_KEYS]
    if unknown:
        raise SweepSpecError(f"{unknown[0]}: unknown top-level key (allowed: "
                             f"{', '.join(_TOP_KEYS)})")
    if "axes" not in data:
        raise SweepSpecError("axes: missing (add [[axes]] tables)")
    overrides = data.get("overrides", {})
    if not isinstance(overrides, Mapping):
        raise SweepSpecError(f"overrides: expected a table of dotted keys, got {overrides!r}")
    base = data.get("base", "paper")
    if isinstance(base, Mapping):   # an inline case table
        try:
            base = case_from_dict(base)
        except ParameterError as exc:
            raise SweepSpecError(f"base: {exc}") from None
    spec = make_spec(data["axes"], base=base, overrides=overrides,
                     combine=data.get("combine", "product"), name=data.get("name", "sweep"),
                     description=data.get("description", ""), base_dir=base_dir,
                     emt=data.get("emt"))
    if source_text is not None:
        spec = dataclasses.replace(spec, source_text=source_text)
    return spec


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec from TOML (or ``.json``); case paths resolve against its folder."""
    p = Path(path)
    if not p.is_file():
        raise SweepSpecError(f"spec file {str(p)!r} does not exist")
    try:
        text = p.read_text(encoding="utf-8")
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except (OSError, ValueError, RecursionError) as exc:  # unreadable, not UTF-8, invalid, too deep
        raise SweepSpecError(f"spec file {str(p)!r} is not valid "
                             f"{'JSON' if p.suffix == '.json' else 'TOML'}: "
                             f"{' '.join(str(exc).split())[:120] or type(exc).__name__}") from None
    return spec_from_dict(data, base_dir=p.parent, source_text=text)


def spec_to_dict(spec: SweepSpec) -> dict[str, Any]:
    """Plain-data form of the spec, with the resolved base case (for metadata and hashing):
    ``spec_from_dict(spec_to_dict(s))`` rebuilds an equal spec."""
    return {
        "name": spec.name, "description": spec.description,
        "base": case_to_dict(spec.case), "combine": spec.combine,
        "overrides": {k: v for k, v in spec.overrides},
        "axes": [ax.to_dict() for ax in spec.axes], "emt": spec.emt.to_dict(),
    }


def spec_hash(spec: SweepSpec) -> str:
    """SHA-256 of what defines the points: the resolved case, axes and combination
    (name, description and the base's label do not count)."""
    d = spec_to_dict(spec)
    core = {"case": d["base"], "combine": d["combine"], "axes": d["axes"]}
    if spec.emt.sample:
        core["emt"] = d["emt"]
    core["case"].pop("name", None)
    return hashlib.sha256(json.dumps(core, sort_keys=True, default=str).encode()).hexdigest()


# --- per-point evaluation -------------------------------------------------------------------
RESULT_COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("status", "string", "ok | no_operating_point | invalid | error"),
    ("error", "string", "error message (null when ok)"),
    ("v_sd0_pu", "float64", "steady-state stator voltage V_sd0 [p.u.]"),
    ("i_rd0_pu", "float64", "steady-state rotor current I_rd0 [p.u.]"),
    ("i_rq0_pu", "float64", "steady-state rotor current I_rq0 [p.u.]"),
    ("gnc_stable", "bool", "GNC verdict, eq. (15)"),
    ("gnc_encirclements", "int32", "net clockwise encirclements of (-1, j0)"),
    ("gnc_open_loop_rhp_poles", "int32", "RHP poles of the loop gain"),
    ("gnc_oscillation_hz", "list<float64>", "signed alpha-beta crossing frequencies [Hz]"),
    ("n_intersections", "int32", "number of |Z_eq| = |Z_geq| intersections, both sequences"),
    ("positive_f_hz", "float64", "principal positive-sequence intersection [Hz]"),
    ("positive_phase_difference_deg", "float64", "its phase difference [deg]"),
    ("negative_f_hz", "float64", "principal negative-sequence intersection (signed) [Hz]"),
    ("negative_phase_difference_deg", "float64", "its phase difference [deg]"),
    ("margin_deg", "float64", "180 deg - positive principal phase difference [deg]"),
    ("siso_stable", "bool", "eq. (16) verdict"),
    ("eval_time_s", "float64", "wall time of this point's evaluation [s]"),
    ("emt_simulated", "bool", "true if this point was simulated (emt.sample)"),
    ("emt_stable", "bool", "time-domain verdict: no divergence and a decaying response"),
    ("emt_diverged", "bool", "the simulation diverged (bound exceeded / NaN)"),
    ("emt_growth_per_s", "float64", "growth rate of the i_r deviation envelope [1/s]"),
    ("emt_dq_hz", "float64", "dominant oscillation frequency of i_rd (control dq) [Hz]"),
    ("emt_message", "string", "simulator message or error"),
)
"""Result columns: (name, Arrow type, meaning [unit]). Undefined values are null (bool,
int) or NaN (float); see ``docs/sweeps.md``."""


def _empty_result(status: str, error: str | None) -> dict[str, Any]:
    nan = float("nan")
    return {
        "status": status, "error": error, "v_sd0_pu": nan, "i_rd0_pu": nan, "i_rq0_pu": nan,
        "gnc_stable": None, "gnc_encirclements": None, "gnc_open_loop_rhp_poles": None,
        "gnc_oscillation_hz": None, "n_intersections": None,
        "positive_f_hz": nan, "positive_phase_difference_deg": nan,
        "negative_f_hz": nan, "negative_phase_difference_deg": nan,
        "margin_deg": nan, "siso_stable": None, "eval_time_s": nan,
        "emt_simulated": None, "emt_stable": None, "emt_diverged": None,
        "emt_growth_per_s": nan, "emt_dq_hz": nan, "emt_message": None,
    }


def evaluate_case(case: Case) -> dict[str, Any]:
    """Assess one case (operating point, GNC, eq. (16) intersections) as a result row.

    Never raises for a bad point: no steady state gives status ``no_operating_point`` and
    any other exception status ``error``, each with its message.
    """
    from dfiglab.stability import assess  # heavy import kept out of spec handling

    t0 = time.perf_counter()
    try:
        a = assess(case)
    except NoOperatingPointError as exc:
        row = _empty_result("no_operating_point", str(exc))
    except Exception as exc:  # noqa: BLE001 - a point's failure is recorded, not raised
        row = _empty_result("error", f"{type(exc).__name__}: {exc}")
    else:
        row = _empty_result("ok", None)
        op = a.operating_point
        pos, neg = a.principal("positive"), a.principal("negative")
        row.update({
            "v_sd0_pu": op.v_sd0, "i_rd0_pu": op.i_rd0, "i_rq0_pu": op.i_rq0,
            "gnc_stable": bool(a.stable), "gnc_encirclements": int(a.gnc.encirclements),
            "gnc_open_loop_rhp_poles": int(a.gnc.open_loop_rhp_poles),
            "gnc_oscillation_hz": [float(f) for f in a.gnc.oscillation_hz],
            "n_intersections": len(a.intersections),
            "positive_f_hz": pos.f_hz if pos else float("nan"),
            "positive_phase_difference_deg": pos.phase_difference_deg if pos else float("nan"),
            "negative_f_hz": neg.f_hz if neg else float("nan"),
            "negative_phase_difference_deg": neg.phase_difference_deg if neg else float("nan"),
            "margin_deg": float("nan") if a.margin_deg is None else a.margin_deg,
            "siso_stable": bool(a.siso_stable),
        })
    row["eval_time_s"] = time.perf_counter() - t0
    return row


def evaluate_chunk(spec: SweepSpec, chunk: PointChunk, evaluate=evaluate_case
                   ) -> list[dict[str, Any]]:
    """Result rows for every point of ``chunk``, in order, each with ``point_index``, its
    parameter values and ``reshaping.mode`` (the effective mode) plus the result columns.

    ``evaluate`` maps a :class:`~dfiglab.params.Case` to a result dict (default
    :func:`evaluate_case`); a point whose parameters are rejected gets status ``invalid``.
    """
    rows = []
    for j in range(len(chunk)):
        ov = chunk.overrides(j)
        row: dict[str, Any] = {"point_index": int(chunk.indices[j])}
        try:
            case = point_case(spec, ov)
        except ParameterError as exc:
            res = _empty_result("invalid", str(exc))
            mode = ov.get("reshaping.mode", spec.case.reshaping.mode)
        else:
            res = evaluate(case)
            mode = case.reshaping.mode
            ov = {k: _effective(case, k, v) for k, v in ov.items()}
            if spec.emt.selected(row["point_index"], spec.n_points) and res["status"] == "ok":
                res = {**res, **emt_confirm(case, spec.emt)}
        row.update(ov)
        row["reshaping.mode"] = mode
        row.update(res)
        rows.append(row)
    return rows


def _effective(case: Case, key: str, raw: Any) -> Any:
    section, _, fname = key.partition(".")
    return getattr(getattr(case, section), fname, raw)


def emt_confirm(case: Case, check: EmtCheck) -> dict[str, Any]:
    """Simulate ``case`` (:func:`dfiglab.emt.simulate.simulate_case`) after a small grid
    phase step and read off a time-domain verdict.

    The envelope of the rotor-current deviation |i_r - mean| is measured (peak-to-peak) in
    a window of a fifth of the run just after the step and in the last fifth; the growth
    rate is ln(late / early) / (time between them) [1/s]; stable means no divergence and a
    negative growth rate. The dominant frequency is the largest FFT peak of i_rd after
    the step, above 2 Hz and outside 47-53 Hz (the stator-flux DC mode, undamped but for
    R_s, shows at f_1 in dq), taken while the deviation is below 1 p.u. (before a
    divergence blows up); control dq frame: the paper's +114 / -14 Hz pair is 64 Hz here.
    Crude: a window of ~1 s gives about 1 Hz resolution.
    """
    nan = float("nan")
    out = {"emt_simulated": True, "emt_stable": None, "emt_diverged": None,
           "emt_growth_per_s": nan, "emt_dq_hz": nan, "emt_message": None}
    try:
        from dfiglab.emt.model import SimEvent, SimOptions
        from dfiglab.emt.simulate import simulate_case
    except ImportError as exc:  # pragma: no cover - simulator missing
        out["emt_message"] = f"simulator unavailable: {exc}"
        return out
    try:
        res = simulate_case(case, check.duration_s,
                            events=(SimEvent(check.step_at_s,
                                             grid_phase_step_deg=check.phase_step_deg),),
                            options=SimOptions(pll=check.pll), raise_on_divergence=False)
    except Exception as exc:  # noqa: BLE001 - recorded with the point
        out["emt_message"] = f"{type(exc).__name__}: {exc}"
        return out
    ts = res.timeseries
    t = ts.t_s
    ird, irq = ts.column("i_rd"), ts.column("i_rq")
    dev = np.abs((ird + 1j * irq) - complex(ird[0], irq[0]))
    small = np.cumprod(dev < 1.0).astype(bool)
    after = (t >= check.step_at_s + 0.02) & small
    if after.sum() > 16:
        x = ird[after] - ird[after].mean()
        spec_ = np.abs(np.fft.rfft(x * np.hanning(x.size)))
        f = np.fft.rfftfreq(x.size, t[1] - t[0])
        band = (f > 2.0) & (np.abs(f - case.machine.f1_hz) > 3.0)
        if band.any() and np.isfinite(spec_[band]).all():
            out["emt_dq_hz"] = float(f[band][np.argmax(spec_[band])])
    out["emt_diverged"] = bool(res.diverged)
    out["emt_message"] = res.message or None
    if res.diverged:
        out["emt_stable"] = False
        return out
    w = (check.duration_s - check.step_at_s) / 5
    t1 = check.step_at_s + 0.02
    early = (t >= t1) & (t < t1 + w)
    late = t >= check.duration_s - w
    ir = ird + 1j * irq

    def ptp(m):
        return float(np.max(np.abs(ir[m] - ir[m].mean()))) if m.any() else nan

    a, b = ptp(early), ptp(late)
    if a > 0 and b > 0:
        growth = math.log(b / a) / (check.duration_s - w / 2 - (t1 + w / 2))
        out["emt_growth_per_s"] = growth
        out["emt_stable"] = bool(growth < 0)
    return out


def parameter_types(spec: SweepSpec) -> dict[str, type]:
    """Python type of every parameter column (from the base case's field)."""
    out = {key: type(_effective(spec.case, key, None)) for key in spec.keys}
    out["reshaping.mode"] = str
    return out


# --- published values (Table II and Figs. 7-8) ---------------------------------------------
def published_values() -> list[dict[str, Any]]:
    """Rows of ``dfiglab/data/published_values.csv`` (the paper's Table II and Figs. 7-8)
    as plain dicts (read by :func:`dfiglab.reproduction.published_values`)."""
    from dfiglab.reproduction import published_values as rows

    return [dataclasses.asdict(pv) for pv in rows()]


def _published_case(row: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted-key values a published row fixes, the reshaping method included."""
    from dfiglab.reproduction import PublishedValue, published_overrides

    return {**published_overrides(PublishedValue(**row), PAPER_CASE),
            "reshaping.mode": row["method"]}


def compare_published(rows: Sequence[Mapping[str, Any]], base: Case,
                      source: str | None = "Table II", rtol: float = 1e-6
                      ) -> list[dict[str, Any]]:
    """Match sweep result rows to the published rows (Table II by default) and return one
    comparison per published row: paper f/phase, dfiglab f/phase, differences.

    A sweep row matches a published row when every parameter the table fixes (P_ref,
    Q_ref, rotor frequency, leakage scale on both l_ls and l_lr, SCR, K_pPLL, method)
    equals the row's value within ``rtol``, taking values the sweep does not vary from
    ``base``. Published rows with no matching sweep row are listed with status
    ``not in sweep``.
    """
    out = []
    for pub in published_values():
        if source is not None and pub["source"] != source:
            continue
        want = _published_case(pub)
        match = None
        for r in rows:
            ok = True
            for k, v in want.items():
                have = r.get(k, _effective(base, k, None))
                if isinstance(v, str) or isinstance(have, str):
                    ok = have == v
                else:
                    ok = have is not None and math.isclose(float(have), float(v),
                                                           rel_tol=rtol, abs_tol=1e-12)
                if not ok:
                    break
            if ok:
                match = r
                break
        entry = {"method": pub["method"], "case": pub["case"], "p_ref_pu": pub["p_ref_pu"],
                 "q_ref_pu": pub["q_ref_pu"], "rotor_frequency_hz": pub["rotor_frequency_hz"],
                 "leakage_scale": pub["leakage_scale"], "scr": pub["scr"],
                 "paper_f_hz": pub["f_hz"], "paper_phase_difference_deg":
                 pub["phase_difference_deg"]}
        nan = float("nan")
        if match is None:
            entry.update(status="not in sweep", point_index=None, dfiglab_f_hz=nan,
                         dfiglab_phase_difference_deg=nan, gnc_stable=None, error=None)
        else:
            f, ph = match.get("positive_f_hz", nan), match.get("positive_phase_difference_deg",
                                                               nan)
            entry.update(status=match.get("status"), point_index=match.get("point_index"),
                         dfiglab_f_hz=f, dfiglab_phase_difference_deg=ph,
                         gnc_stable=match.get("gnc_stable"), error=match.get("error"))
        entry["difference_f_hz"] = entry["dfiglab_f_hz"] - entry["paper_f_hz"]
        entry["difference_phase_deg"] = (entry["dfiglab_phase_difference_deg"]
                                         - entry["paper_phase_difference_deg"])
        out.append(entry)
    return out
