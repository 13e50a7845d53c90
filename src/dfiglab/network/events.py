"""Events of a network run in the time domain: the ``--event`` grammar and the
``[[event]]`` section of a network scenario file, resolved against a network into the
kernel's :class:`~dfiglab.emt.network.simulate.NetworkAction` (docs/networks.md, "Time
domain").

Grammar (one event; spaces around ``=`` allowed)::

    t=<seconds> <kind>.<name>.<what>[=<value>]

=====================================================  =====================================
``line.L2.open`` / ``line.L2.close``                   breaker of a branch (also
                                                       ``transformer``, ``filter``,
                                                       ``source``)
``line.L2.bypass`` / ``line.L2.insert``                series capacitor of a line,
                                                       transformer or source (its
                                                       ``series_compensation`` > 0)
``turbine.T1.trip``                                    the turbine leaves the network
``turbine.T1.operating.p_ref_pu=-0.5``                 any case key of that turbine (a wind
                                                       or set-point step); ``turbine.*``: all
``source.grid.phase=10``                               EMF phase step [deg], in [-360, 360]
``source.grid.voltage=0.9``                            EMF magnitude [p.u.], in (0, 2]
=====================================================  =====================================
"""

from __future__ import annotations

import math
import re

from dfiglab.params import ParameterError, parse_value

__all__ = ["parse_event", "events_from_table", "resolve_events", "GRAMMAR"]

GRAMMAR = "t=<seconds> <kind>.<name>.<what>[=<value>], e.g. 't=0.5 line.L2.open'"
_BRANCH_KINDS = ("line", "transformer", "filter", "source")
_RE = re.compile(r"^\s*t\s*=\s*(?P<t>[^\s]+)\s+(?P<kind>[a-z]+)\.(?P<name>[^.\s=]+)\."
                 r"(?P<what>[A-Za-z0-9_.]+)\s*(?:=\s*(?P<value>.+?))?\s*$")
MAX_EVENTS = 1000


def parse_event(text: str) -> tuple[float, str, str, str, object]:
    """(t_s, kind, name, what, value) of one event text; ParameterError naming the flag
    and the grammar when it does not parse."""
    if not isinstance(text, str) or len(text) > 300:
        raise ParameterError(f"--event: expected a text of at most 300 characters ({GRAMMAR})")
    m = _RE.match(text)
    if m is None:
        raise ParameterError(f"--event: {text!r} does not parse; expected {GRAMMAR}")
    try:
        t = float(m["t"])
    except ValueError:
        raise ParameterError(f"--event: time {m['t']!r} is not a number") from None
    if not (math.isfinite(t) and t >= 0):
        raise ParameterError(f"--event: time {m['t']!r} must be a finite number >= 0 [s]")
    value = None if m["value"] is None else parse_value(m["value"])
    return t, m["kind"], m["name"], m["what"], value


def events_from_table(rows) -> list[str]:
    """The ``[[event]]`` rows of a network scenario file (``t_s``, ``do``) as event texts."""
    if not isinstance(rows, list) or len(rows) > MAX_EVENTS:
        raise ParameterError(f"event: expected a list of at most {MAX_EVENTS} tables")
    out = []
    for k, row in enumerate(rows):
        if not isinstance(row, dict) or set(row) != {"t_s", "do"}:
            raise ParameterError(f"event[{k}]: expected keys t_s and do (e.g. do = "
                                 "\"line.L2.open\")")
        out.append(f"t={row['t_s']} {row['do']}")
    return out


def _number(value, key: str, lo: float, hi: float, lo_open: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value > hi or value < lo or (lo_open and value == lo):
        rng = f"({lo:g}, {hi:g}]" if lo_open else f"[{lo:g}, {hi:g}]"
        raise ParameterError(f"--event: {key}={value!r} is out of range, allowed {rng}")
    return float(value)


def resolve_events(texts, nsys) -> list:
    """The kernel actions of event texts on the network of ``nsys``, sorted by time; an
    unknown element, action or value is refused by name."""
    from dfiglab.emt.network.simulate import NetworkAction
    if len(texts) > MAX_EVENTS:
        raise ParameterError(f"--event: {len(texts)} events, at most {MAX_EVENTS}")
    pu = nsys.pu
    branch = {(b.kind, b.name): j for j, b in enumerate(pu.branches)}
    turbine = {tm.turbine.name: k for k, tm in enumerate(nsys.turbines)}
    source = {pu.branches[j].name: s for s, (j, _) in enumerate(pu.source_emf)}
    out = []
    parsed = sorted((parse_event(text) + (text,) for text in texts), key=lambda e: e[0])
    case_sets: dict[str, dict] = {}
    for t, kind, name, what, value, text in parsed:
        key = f"{kind}.{name}.{what}"
        if kind == "turbine":
            names = list(turbine) if name == "*" else [name]
            for nm in names:
                if nm not in turbine:
                    raise ParameterError(f"--event: turbine {nm!r} is not in service or does "
                                         f"not exist (turbines: {', '.join(list(turbine)[:8])})")
                if what == "trip" and value is None:
                    out.append(NetworkAction(t, "turbine", turbine[nm], "trip", None, text))
                elif value is None:
                    raise ParameterError(f"--event: {key}: expected trip or a case key with "
                                         "a value (e.g. operating.p_ref_pu=-0.5)")
                else:
                    case_sets.setdefault(nm, {})[what] = value
                    out.append(NetworkAction(t, "turbine", turbine[nm], "set",
                                             _set_point(nsys, case_sets, nm, t), text))
        elif kind == "source" and what in ("phase", "voltage"):
            if name not in source:
                raise ParameterError(f"--event: source {name!r} does not exist")
            if what == "phase":
                out.append(NetworkAction(t, "source", source[name], "phase_step_deg",
                                         _number(value, key, -360, 360), text))
            else:
                out.append(NetworkAction(t, "source", source[name], "voltage_pu",
                                         _number(value, key, 0, 2, lo_open=True), text))
        elif kind in _BRANCH_KINDS:
            if (kind, name) not in branch:
                raise ParameterError(f"--event: {kind} {name!r} does not exist")
            allowed = ("open", "close") + (("bypass", "insert") if kind != "filter" else ())
            if what not in allowed or value is not None:
                raise ParameterError(f"--event: {key}: allowed {kind}.{name}."
                                     f"{{{', '.join(allowed)}}}")
            if what in ("bypass", "insert") and not pu.branches[branch[(kind, name)]].elastance:
                raise ParameterError(f"--event: {key}: {kind}.{name} has no series capacitor "
                                     "(series_compensation = 0)")
            out.append(NetworkAction(t, "branch", branch[(kind, name)], what, None, text))
        else:
            raise ParameterError(f"--event: {kind!r} is not an element kind with events "
                                 f"(allowed: {', '.join(_BRANCH_KINDS)}, turbine)")
    return sorted(out, key=lambda a: a.t_s)


def _set_point(nsys, case_sets: dict, name: str, t: float):
    """(case, operating point, bus voltage) of turbine ``name`` after the case keys set so
    far: the load flow of the network with every turbine's new case (as the single-turbine
    simulator takes the operating point of the new case on its grid); the other turbines
    keep their references (their controllers do not see the change)."""
    from dataclasses import replace

    from dfiglab.network.loadflow import load_flow
    from dfiglab.params import with_overrides
    net = nsys.network
    try:
        turbines = tuple(replace(tb, case=with_overrides(tb.case, case_sets[tb.name]))
                         if tb.name in case_sets else tb for tb in net.turbines)
        lf = load_flow(replace(net, turbines=turbines))
    except ParameterError as exc:
        raise ParameterError(f"--event at t = {t:g} s: turbine.{name}: {exc}") from None
    tb = next(tb for tb in turbines if tb.name == name)
    return tb.case, lf.turbine_ops[name], lf.voltage(tb.bus)
