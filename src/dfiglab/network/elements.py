"""Elements of a network (many turbines, many buses) and their validation.

One description serves the three methods (frequency domain, state space and, in a later
issue, the time domain): every element is a frozen dataclass in physical units as a data
sheet gives them, and :func:`per_unit_branches` turns the network into per-unit R, L, C on
the system base once, for all methods.

Per unit: system power base ``network.s_base_mva``; each bus has its base voltage
``v_base_kv`` (line-line rms), Z_b = V_b^2 / S_b. Time stays in seconds, so an inductance is
L [p.u. s] = X [p.u.] / omega_1 and a capacitance C [p.u. s] = B [p.u.] / omega_1. A turbine's
model (a :class:`~dfiglab.params.Case`) is per unit on its own rating and its bus's base
voltage; its currents enter the network scaled by S_turbine / S_base (x count).

Elements (names unique within their kind):

* :class:`Bus`;
* :class:`Line`: an R-L line or a cable (``c_uf_per_km > 0``: a pi section, C/2 at each
  end), optionally series-compensated (``series_compensation`` = X_C / X_L of the line);
* :class:`Transformer`: leakage R-L on its own rating, off-nominal ratio (``ratio`` on the
  ``from_bus`` side), optionally series-compensated like a line;
* :class:`ShuntCapacitor` (a bank, Q at 1 p.u. voltage) and :class:`HarmonicFilter` (a
  series RLC to ground tuned to ``tuned_harmonic`` x f_1 with quality factor Q);
* :class:`Source`: a Thevenin source (EMF behind R-L(-C)) with short-circuit power, X/R;
* :class:`Turbine`: a DFIG (every option of a case: PLL, reshaping, GSC ...), with its own
  case and ``count`` identical machines in parallel (an aggregate), or switched off;
* :class:`MeasuredDevice`: a device known by a measured or tabulated admittance (a scan
  file in any supported format, :mod:`dfiglab.network.measured`), ``count`` in parallel.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from dfiglab.params import Case, ParameterError

__all__ = ["Bus", "Line", "Transformer", "ShuntCapacitor", "HarmonicFilter", "Source",
           "Turbine", "MeasuredDevice", "Network", "Branch", "PerUnitNetwork", "per_unit_branches", "KINDS",
           "MAX_ELEMENTS"]

MAX_ELEMENTS = 2000
"""Most elements of one kind in a network file (bounds memory of every method)."""


@dataclass(frozen=True)
class Bus:
    """A node. ``v_base_kv``: base voltage, line-line rms [kV]."""

    name: str
    v_base_kv: float


@dataclass(frozen=True)
class Line:
    """R-L line or pi-section cable between two buses of the same base voltage.

    ``length_km`` [km] > 0; ``r_ohm_per_km``, ``x_ohm_per_km`` [Ohm/km] at f_1;
    ``c_uf_per_km`` [uF/km] (0: an overhead line without shunt capacitance);
    ``series_compensation`` k = X_C / X_L of the whole line at f_1 (0: none).
    """

    name: str
    from_bus: str
    to_bus: str
    length_km: float
    r_ohm_per_km: float
    x_ohm_per_km: float
    c_uf_per_km: float = 0.0
    series_compensation: float = 0.0


@dataclass(frozen=True)
class Transformer:
    """Two-winding transformer: leakage ``r_pu`` + j ``x_pu`` on its rating ``s_rated_mva``
    [MVA]; ``ratio`` is the off-nominal tap [p.u.] on the ``from_bus`` side (1: nominal);
    ``series_compensation`` as for a line (0: none)."""

    name: str
    from_bus: str
    to_bus: str
    s_rated_mva: float
    r_pu: float
    x_pu: float
    ratio: float = 1.0
    series_compensation: float = 0.0


@dataclass(frozen=True)
class ShuntCapacitor:
    """A capacitor bank of ``q_mvar`` [Mvar] at 1 p.u. voltage."""

    name: str
    bus: str
    q_mvar: float


@dataclass(frozen=True)
class HarmonicFilter:
    """A single-tuned filter: series R-L-C to ground giving ``q_mvar`` [Mvar] at f_1 and
    1 p.u., tuned to ``tuned_harmonic`` x f_1, quality factor X_L(h f_1) / R."""

    name: str
    bus: str
    q_mvar: float
    tuned_harmonic: float
    quality_factor: float


@dataclass(frozen=True)
class Source:
    """Thevenin source: EMF ``voltage_pu`` at ``angle_deg`` behind |Z| = S_base / S_sc with
    X/R ``x_over_r`` (inf: purely inductive) and an optional series capacitor
    (``series_compensation`` = X_C / X_L)."""

    name: str
    bus: str
    s_sc_mva: float
    x_over_r: float = math.inf
    voltage_pu: float = 1.0
    angle_deg: float = 0.0
    series_compensation: float = 0.0


@dataclass(frozen=True)
class Turbine:
    """A DFIG turbine (``count`` identical ones in parallel) at ``bus`` with its own case.

    ``case_ref`` is what the file named (a built-in case or a case file) and ``overrides``
    the dotted case keys set for this turbine; ``case`` is the result. ``in_service = false``
    removes it from every method (a turbine switched off)."""

    name: str
    bus: str
    case: Case
    count: int = 1
    in_service: bool = True
    case_ref: str = "paper"
    overrides: Mapping = field(default_factory=dict)

    @property
    def s_rated_mva(self) -> float:
        """Rating of one machine [MVA]."""
        return self.case.machine.rated_power_w / 1e6


@dataclass(frozen=True)
class MeasuredDevice:
    """A device at ``bus`` known only by its admittance in ``file`` (docs/networks.md,
    "Measured devices"); ``count`` identical ones in parallel.

    ``format`` (empty: detected) and ``frame`` (empty: as the file says; else the file must
    say the same) of the data; ``base_voltage_kv`` [kV] / ``base_power_mva`` [MVA]: the base
    of p.u. data (0: the bus's ``v_base_kv`` / the network's ``s_base_mva``; SI data are
    converted with it too). ``p_mw`` / ``q_mvar`` [MW, Mvar]: the power one device takes from
    the bus at the load flow (motor sign, as a turbine's ``operating.p_ref_pu``: a generating
    device has ``p_mw < 0``), what the user states (a file does not carry it).
    ``open_loop_rhp_poles``: RHP poles of its admittance, -1 unknown (then ``fit_poles`` must
    give a rational fit whose poles say it). ``fit_poles`` (0: none): poles of a vector fit
    of the data, which gives the closed-loop poles; ``enforce_passivity``: make that fit
    passive (a passive device only). ``block``: the bus of a multi-infeed Z-tool file.
    ``response`` is the data read [p.u. on the device's base], ``notes`` how it was read.
    """

    name: str
    bus: str
    file: str
    format: str = ""
    frame: str = ""
    base_voltage_kv: float = 0.0
    base_power_mva: float = 0.0
    count: int = 1
    in_service: bool = True
    p_mw: float = 0.0
    q_mvar: float = 0.0
    open_loop_rhp_poles: int = -1
    fit_poles: int = 0
    enforce_passivity: bool = False
    block: str = ""
    response: object = field(default=None, compare=False, repr=False)
    notes: tuple[str, ...] = field(default=(), compare=False, repr=False)


KINDS: tuple[str, ...] = ("bus", "line", "transformer", "shunt", "filter", "source", "turbine",
                          "device")
"""Element kinds, as the network file's table names and ``--set`` addresses them."""


@dataclass(frozen=True)
class Network:
    """A whole network. ``f1_hz`` [Hz] and ``s_base_mva`` [MVA] are the system's."""

    name: str
    f1_hz: float
    s_base_mva: float
    buses: tuple[Bus, ...]
    lines: tuple[Line, ...] = ()
    transformers: tuple[Transformer, ...] = ()
    shunts: tuple[ShuntCapacitor, ...] = ()
    filters: tuple[HarmonicFilter, ...] = ()
    sources: tuple[Source, ...] = ()
    turbines: tuple[Turbine, ...] = ()
    devices: tuple[MeasuredDevice, ...] = ()

    def __post_init__(self) -> None:
        validate(self)

    def elements(self, kind: str) -> tuple:
        return {"bus": self.buses, "line": self.lines, "transformer": self.transformers,
                "shunt": self.shunts, "filter": self.filters, "source": self.sources,
                "turbine": self.turbines, "device": self.devices}[kind]

    @property
    def active_turbines(self) -> tuple[Turbine, ...]:
        return tuple(t for t in self.turbines if t.in_service)

    @property
    def active_devices(self) -> tuple[MeasuredDevice, ...]:
        return tuple(d for d in self.devices if d.in_service)

    def bus_index(self) -> dict[str, int]:
        return {b.name: k for k, b in enumerate(self.buses)}


# --- validation: one line naming the element ---------------------------------------------

def _check_names(net: Network) -> None:
    for kind in KINDS:
        seen: set[str] = set()
        items = net.elements(kind)
        if len(items) > MAX_ELEMENTS:
            raise ParameterError(f"{kind}: {len(items)} elements, allowed at most {MAX_ELEMENTS}")
        for e in items:
            if not isinstance(e.name, str) or not e.name.strip() or "." in e.name \
                    or "*" in e.name or len(e.name) > 64:
                raise ParameterError(f"{kind} {e.name!r}: a name is 1-64 characters without "
                                     "'.' or '*'")
            if e.name in seen:
                raise ParameterError(f"{kind}.{e.name}: duplicate name (names are unique "
                                     f"within a kind)")
            seen.add(e.name)


def _check_buses(net: Network) -> None:
    names = net.bus_index()
    shown = ", ".join(list(names)[:8]) + (" ..." if len(names) > 8 else "")
    for kind in ("line", "transformer"):
        for e in net.elements(kind):
            for end in ("from_bus", "to_bus"):
                if getattr(e, end) not in names:
                    raise ParameterError(f"{kind}.{e.name}.{end}: bus {getattr(e, end)!r} does "
                                         f"not exist (buses: {shown})")
            if e.from_bus == e.to_bus:
                raise ParameterError(f"{kind}.{e.name}: from_bus and to_bus are the same bus "
                                     f"{e.from_bus!r}")
    for kind in ("shunt", "filter", "source", "turbine", "device"):
        for e in net.elements(kind):
            if e.bus not in names:
                raise ParameterError(f"{kind}.{e.name}.bus: bus {e.bus!r} does not exist "
                                     f"(buses: {shown})")
    base = {b.name: b.v_base_kv for b in net.buses}
    for ln in net.lines:
        if not math.isclose(base[ln.from_bus], base[ln.to_bus], rel_tol=1e-9):
            raise ParameterError(f"line.{ln.name}: joins buses of different base voltage "
                                 f"({base[ln.from_bus]:g} and {base[ln.to_bus]:g} kV); use a "
                                 "transformer")


def _check_connected(net: Network) -> None:
    """Every bus reaches a source through lines and transformers (no floating bus)."""
    if not net.sources:
        raise ParameterError("source: the network has no source (at least one Thevenin "
                             "source is needed)")
    adj: dict[str, set[str]] = {b.name: set() for b in net.buses}
    for e in (*net.lines, *net.transformers):
        adj[e.from_bus].add(e.to_bus)
        adj[e.to_bus].add(e.from_bus)
    seen = {s.bus for s in net.sources}
    todo = list(seen)
    while todo:
        for nb in adj[todo.pop()]:
            if nb not in seen:
                seen.add(nb)
                todo.append(nb)
    for b in net.buses:
        if b.name not in seen:
            raise ParameterError(f"bus.{b.name}: floating bus (no path through lines or "
                                 "transformers to a source)")


def validate(net: Network) -> None:
    """Names, bus references and connectivity; raises ParameterError naming the element."""
    _check_names(net)
    if not net.buses:
        raise ParameterError("bus: the network has no bus")
    _check_buses(net)
    both = {t.name for t in net.turbines} & {d.name for d in net.devices}
    if both:
        raise ParameterError(f"device.{sorted(both)[0]}: a turbine has this name too (devices "
                             "and turbines share one list of names in every result)")
    _check_connected(net)
    if not net.active_turbines and not net.active_devices:
        raise ParameterError("turbine: no turbine in service (and no measured device)")
    f1 = {t.case.machine.f1_hz for t in net.active_turbines}
    if f1 and f1 != {net.f1_hz}:
        raise ParameterError(f"turbine: machine.f1_hz {sorted(f1)} differs from network.f1_hz "
                             f"= {net.f1_hz:g} Hz")


# --- per unit: one list of series branches and bus shunts for every method ------------------

@dataclass(frozen=True)
class Branch:
    """A series R-L(-C) branch in p.u. on the system base: from bus ``a`` (index) to bus
    ``b`` (-1: ground, a source's or a filter's), ``r`` [p.u.], ``l`` [p.u. s],
    ``elastance`` 1/C [p.u./s] of a series capacitor (0: none), ``ratio`` t on the ``a``
    side (v_a / t drives the branch, i / t leaves bus a)."""

    name: str
    kind: str
    a: int
    b: int
    r: float
    l: float
    elastance: float = 0.0
    ratio: float = 1.0

    def impedance(self, p):
        """Stationary-frame Z(p) = R + p L + (1/C)/p [p.u.] at complex p [rad/s]."""
        z = self.r + p * self.l
        if self.elastance:
            p = np.asarray(p, complex)
            with np.errstate(divide="ignore", invalid="ignore"):
                # a capacitor is an open circuit at p = 0 exactly (inf, not inf + nan j)
                z = z + np.where(p == 0, np.inf, self.elastance / np.where(p == 0, 1, p))
        return z


@dataclass(frozen=True)
class PerUnitNetwork:
    """The network as series branches (lines, transformers, sources, filters) and shunt
    capacitance per bus ``c_bus`` [p.u. s], with the sources' EMFs [p.u., complex] per
    source branch."""

    f1_hz: float
    bus_names: tuple[str, ...]
    branches: tuple[Branch, ...]
    c_bus: tuple[float, ...]
    source_emf: tuple[tuple[int, complex], ...]     # (branch index, EMF)

    @property
    def omega1(self) -> float:
        return 2.0 * math.pi * self.f1_hz

    @property
    def has_capacitor(self) -> bool:
        return any(c > 0 for c in self.c_bus) or any(b.elastance for b in self.branches)


def _zero_impedance(kind: str, name: str, r: float, x: float) -> None:
    if r == 0.0 and x == 0.0:
        raise ParameterError(f"{kind}.{name}: zero series impedance (r and x both 0): a loop "
                             "through it has no impedance; merge its buses instead")


def per_unit_branches(net: Network) -> PerUnitNetwork:
    """Per-unit branches and bus shunts of ``net`` (the one conversion all methods use)."""
    w1 = 2.0 * math.pi * net.f1_hz
    idx = net.bus_index()
    zb = {b.name: b.v_base_kv**2 / net.s_base_mva for b in net.buses}    # Ohm
    c_bus = [0.0] * len(net.buses)
    out: list[Branch] = []
    for ln in net.lines:
        z = zb[ln.from_bus]
        r, x = ln.r_ohm_per_km * ln.length_km / z, ln.x_ohm_per_km * ln.length_km / z
        _zero_impedance("line", ln.name, r, x)
        c = ln.c_uf_per_km * 1e-6 * ln.length_km * z           # [p.u. s]
        c_bus[idx[ln.from_bus]] += 0.5 * c
        c_bus[idx[ln.to_bus]] += 0.5 * c
        out.append(Branch(ln.name, "line", idx[ln.from_bus], idx[ln.to_bus], r, x / w1,
                          ln.series_compensation * w1 * x))
    for tr in net.transformers:
        scale = net.s_base_mva / tr.s_rated_mva
        _zero_impedance("transformer", tr.name, tr.r_pu, tr.x_pu)
        x = tr.x_pu * scale
        out.append(Branch(tr.name, "transformer", idx[tr.from_bus], idx[tr.to_bus],
                          tr.r_pu * scale, x / w1, tr.series_compensation * w1 * x, tr.ratio))
    for sh in net.shunts:
        c_bus[idx[sh.bus]] += sh.q_mvar / net.s_base_mva / w1
    for fl in net.filters:
        h2 = fl.tuned_harmonic**2
        b_q = fl.q_mvar / net.s_base_mva                   # X_C - X_L = 1 / B_q at f_1
        x_c = h2 / ((h2 - 1.0) * b_q)
        x_l = x_c / h2                                     # resonance at h f_1
        r = fl.tuned_harmonic * x_l / fl.quality_factor
        out.append(Branch(fl.name, "filter", idx[fl.bus], -1, r, x_l / w1, x_c * w1))
    emf = []
    for src in net.sources:
        zmag = net.s_base_mva / src.s_sc_mva
        if math.isinf(src.x_over_r):
            r, x = 0.0, zmag
        else:
            r = zmag / math.sqrt(1.0 + src.x_over_r**2)
            x = r * src.x_over_r
        emf.append((len(out), src.voltage_pu * complex(math.cos(math.radians(src.angle_deg)),
                                                        math.sin(math.radians(src.angle_deg)))))
        out.append(Branch(src.name, "source", idx[src.bus], -1, r, x / w1,
                          src.series_compensation * w1 * x))
    return PerUnitNetwork(net.f1_hz, tuple(b.name for b in net.buses), tuple(out),
                          tuple(c_bus), tuple(emf))
