"""Scans of a network at any bus by a shunt current injection in the network EMT: the
admittance of one side of a bus, and the 2N x 2N transfer impedance of N buses at once
(docs/scan.md, "Networks"; docs/networks.md, "Scans").

Injection. Each scanned bus gets an auxiliary Thevenin source (an R-L branch to ground,
X/R = 1, short-circuit power :data:`INJECTION_SCC_RATIO` of the bus's own) whose EMF is the
bus's load-flow voltage: it carries no current at the operating point (the load flow of the
augmented network is the original one, :func:`injection_network`), and, its impedance being
large, its tone is nearly a current injection. Nothing in the
measurement depends on that impedance: per run the injected current i_k (minus the auxiliary
branch's current) and the voltages v of the scanned buses are both measured, so

* multi-bus: ``V = Z I`` over 2N independent runs (two per bus: tones at f_1 + f and at
  f_1 - f), ``Z = V I^-1``, the transfer impedance of the network without the auxiliary
  branches (:meth:`dfiglab.network.nodal.NetworkSystem.transfer_impedance_seq`);
* one side of a bus: the current into the side's branches i_s and v, ``Y_side = I_s V^-1``
  over two runs: the side is a one-port at the bus (it meets the rest only there), so any
  excitation outside it gives its admittance (:func:`side_admittance`).

All vectors are in the sequence frame of :mod:`dfiglab.network.nodal` (channel 1 at the
stationary f_1 + f, channel 2 the conjugate at f_1 - f), fitted as in
:mod:`dfiglab.emt.network.scan`. The injection needs no new kernel term.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from dfiglab.params import ParameterError

__all__ = ["BusSide", "BusScan", "MultiBusScan", "resolve_side", "scan_bus_side",
           "scan_buses", "check_buses", "side_admittance", "injection_network", "block_responses",
           "SIDE_KEYWORDS", "INJECTION_SCC_RATIO", "MAX_SCAN_BUSES", "BLOCK_SEPARATOR"]

SIDE_KEYWORDS = ("turbines", "grid", "all")
"""``--side`` keywords (else branch names at the bus), see :func:`resolve_side`."""
INJECTION_SCC_RATIO = 0.1
"""Short-circuit power of an auxiliary injection source over the bus's own (passive network,
at f_1): its admittance is 10 % of the bus's short-circuit admittance."""
MAX_SCAN_BUSES = 8
"""Most buses of a multi-bus scan (2N runs per frequency)."""
BLOCK_SEPARATOR = "."
"""Between the row bus and the column bus of a block's part name (a bus name has no '.')."""
_PREFIX = "scan_injection"


@dataclass(frozen=True)
class BusSide:
    """One side of bus ``bus`` (index ``index``): ``branches`` the (branch index, sign)
    pairs whose currents out of the bus make the side (sign/ratio applied: +1/t when the
    branch starts at the bus, -1 when it ends there), ``name`` what the user asked,
    ``label`` the branches as ``kind.name``. ``branches == ()`` with ``name == "all"``:
    everything at the bus."""

    bus: str
    index: int
    name: str
    branches: tuple[tuple[int, float], ...]
    label: tuple[str, ...]


@dataclass(frozen=True)
class BusScan:
    """Scanned sequence-frame admittance ``y`` (n, 2, 2) [p.u. system base] of ``side`` at
    dq frequencies ``f_hz`` (n,) [Hz] from ``runs`` runs."""

    f_hz: np.ndarray
    y: np.ndarray
    side: BusSide
    runs: int

    def response(self, label: str = "EMT injection"):
        """The admittance as a dq :class:`~dfiglab.core.response.FrequencyResponse`."""
        return block_responses(self.f_hz, self.y, (self.side.bus,), "admittance", label)


@dataclass(frozen=True)
class MultiBusScan:
    """Scanned (n, 2N, 2N) sequence-frame transfer impedance ``z`` [p.u. system base] of
    ``buses`` (rows and columns interleave channels per bus, as nodal.py) at dq frequencies
    ``f_hz`` [Hz]: ``v = z i`` with i the currents injected into the buses."""

    f_hz: np.ndarray
    z: np.ndarray
    buses: tuple[str, ...]
    runs: int

    def responses(self, label: str = "EMT injection") -> dict:
        """The matrix as dq FrequencyResponses, one per bus pair (:func:`block_responses`)."""
        return block_responses(self.f_hz, self.z, self.buses, "impedance", label)


def block_responses(f_hz, z: np.ndarray, buses, quantity: str, label: str = ""):
    """An (n, 2N, 2N) sequence-frame stack as dq FrequencyResponses of the one 2 x 2 type:
    one (no part) for a single bus, else a dict with one per bus pair, part ``row.col``
    (:data:`BLOCK_SEPARATOR`), the block Z[row, col] (docs/formats.md, "Multi-bus
    responses")."""
    from dfiglab.core.frames import sequence_to_dq
    from dfiglab.core.response import FrequencyResponse
    out = {}
    for a, ra in enumerate(buses):
        for b, cb in enumerate(buses):
            blk = sequence_to_dq(z[:, 2 * a:2 * a + 2, 2 * b:2 * b + 2])
            out[f"{ra}{BLOCK_SEPARATOR}{cb}"] = FrequencyResponse(f_hz, blk, "dq", quantity,
                                                                  label)
    return next(iter(out.values())) if len(buses) == 1 else out


# --- sides ----------------------------------------------------------------------------------

def _bus_index(nsys, bus: str, flag: str = "--bus") -> int:
    names = nsys.pu.bus_names
    if bus not in names:
        shown = ", ".join(names[:8]) + (" ..." if len(names) > 8 else "")
        raise ParameterError(f"{flag}: bus {bus!r} does not exist (buses: {shown})")
    return names.index(bus)


def _components(pu, n: int) -> list[int]:
    """Component label per bus of the network with bus ``n`` removed (n: -1)."""
    adj: dict[int, list[int]] = {k: [] for k in range(len(pu.bus_names))}
    for br in pu.branches:
        if br.b >= 0 and n not in (br.a, br.b):
            adj[br.a].append(br.b)
            adj[br.b].append(br.a)
    comp = [-1] * len(pu.bus_names)
    for start in range(len(comp)):
        if start == n or comp[start] >= 0:
            continue
        comp[start], todo = start, [start]
        while todo:
            for nb in adj[todo.pop()]:
                if comp[nb] < 0:
                    comp[nb] = start
                    todo.append(nb)
    return comp


def resolve_side(nsys, bus: str, side: str) -> BusSide:
    """The side ``side`` of ``bus``: ``turbines`` (the branches at the bus towards parts of
    the network with turbines and no source), ``grid`` (towards parts with a source, and the
    sources at the bus), ``all`` (everything at the bus: the bus's own admittance), or
    comma-separated branch names at the bus (``name`` or ``kind.name``). A side must meet
    the rest of the network only at the bus (else it has no admittance of its own).

    Raises
    ------
    ParameterError : naming ``--bus`` or ``--side`` (an unknown bus or branch, a branch not
        at the bus, a branch given twice, a side with no branch, a loop through the bus, a
        turbine at the bus on the turbines side).
    """
    pu = nsys.pu
    n = _bus_index(nsys, bus)
    if not isinstance(side, str) or not side.strip():
        raise ParameterError(f"--side: expected one of {', '.join(SIDE_KEYWORDS)} or branch "
                             "names at the bus")
    side = side.strip()
    if side == "all":
        return BusSide(bus, n, "all", (), ())
    at = [j for j, br in enumerate(pu.branches) if n in (br.a, br.b)]
    label = {j: f"{pu.branches[j].kind}.{pu.branches[j].name}" for j in at}
    if not at:
        raise ParameterError(f"--side: bus {bus!r} has no branch")
    comp = _components(pu, n)
    far = {j: (-1 if pu.branches[j].b < 0 else
               comp[pu.branches[j].b if pu.branches[j].a == n else pu.branches[j].a])
           for j in at}
    src_comp = {comp[pu.branches[j].a] for j, _ in pu.source_emf if pu.branches[j].a != n}
    tb_comp = {comp[tm.bus] for tm in nsys.turbines if tm.bus != n}
    if side in ("turbines", "grid"):
        if side == "grid":
            chosen = [j for j in at if far[j] in src_comp or (far[j] < 0 and
                                                               pu.branches[j].kind == "source")]
        else:
            here = [tm.turbine.name for tm in nsys.turbines if tm.bus == n]
            if here:
                raise ParameterError(f"--side turbines: turbine {here[0]!r} is at bus {bus!r} "
                                     "itself (the side is measured in branches): name the "
                                     "branches (--side BRANCH[,BRANCH]) or scan --side all")
            chosen = [j for j in at if far[j] >= 0 and far[j] in tb_comp
                      and far[j] not in src_comp]
        if not chosen:
            raise ParameterError(f"--side {side}: bus {bus!r} has no branch towards the "
                                 f"{side} (branches at it: {', '.join(label.values())})")
    else:
        chosen = []
        for item in (s.strip() for s in side.split(",")):
            hits = [j for j in at if item in (label[j], pu.branches[j].name)]
            if not hits:
                known = [f"{b.kind}.{b.name}" for b in pu.branches]
                what = "does not end at" if any(item in (k, k.split(".", 1)[1])
                                                for k in known) else "is not a branch at"
                raise ParameterError(f"--side: {item!r} {what} bus {bus!r} (expected one of "
                                     f"{', '.join(SIDE_KEYWORDS)} or branches at it: "
                                     f"{', '.join(label.values())})")
            if len(hits) > 1:
                raise ParameterError(f"--side: {item!r} is ambiguous at bus {bus!r} (write "
                                     f"kind.name: {', '.join(label[j] for j in hits)})")
            if hits[0] in chosen:
                raise ParameterError(f"--side: branch {label[hits[0]]} is given twice")
            chosen.append(hits[0])
    inside = {far[j] for j in chosen if far[j] >= 0}
    for j in at:
        if j not in chosen and far[j] >= 0 and far[j] in inside:
            other = next(k for k in chosen if far[k] == far[j])
            raise ParameterError(f"--side: {label[other]} and {label[j]} lead into the same "
                                 f"part of the network (a loop through bus {bus!r}): put both "
                                 "on the side or scan --side all")
    signs = tuple((j, (1.0 / pu.branches[j].ratio) if pu.branches[j].a == n else -1.0)
                  for j in chosen)
    return BusSide(bus, n, side, signs, tuple(label[j] for j in chosen))


def side_admittance(nsys, side: BusSide, f_hz) -> np.ndarray:
    """The nodal model of what :func:`scan_bus_side` measures: the (n, 2, 2) sequence-frame
    admittance of ``side`` at its bus at dq frequencies ``f_hz`` [Hz]: the nodal admittance
    of :mod:`dfiglab.network.nodal` restricted to the side (the bus, the buses behind the
    side's branches, their elements; at the bus only the side's branches) and Kron-reduced
    onto the bus; ``all``: the inverse of the bus's driving-point impedance."""
    s = 2j * np.pi * np.atleast_1d(np.asarray(f_hz, float))
    n = side.index
    if side.name == "all":
        return np.linalg.inv(nsys.transfer_impedance_seq(s, (n,)))
    pu = nsys.pu
    y = nsys.nodal_admittance_seq(s)
    comp = _components(pu, n)
    keep_comp = {comp[pu.branches[j].b if pu.branches[j].a == n else pu.branches[j].a]
                 for j, _ in side.branches if pu.branches[j].b >= 0}
    keep = [n] + [k for k in range(len(comp)) if k != n and comp[k] in keep_comp]
    chosen = {j for j, _ in side.branches}
    w1 = pu.omega1
    # the bus row: only the side's branches (the rest of the bus's elements are not on it)
    y[:, 2 * n:2 * n + 2, :] = 0.0
    y[:, :, 2 * n:2 * n + 2] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        for ch, p in enumerate((s + 1j * w1, s - 1j * w1)):
            for j in chosen:
                br = pu.branches[j]
                yb = 1.0 / br.impedance(p)
                if br.a == n:
                    y[:, 2 * n + ch, 2 * n + ch] += yb / (br.ratio * br.ratio)
                    if br.b >= 0:
                        y[:, 2 * n + ch, 2 * br.b + ch] -= yb / br.ratio
                        y[:, 2 * br.b + ch, 2 * n + ch] -= yb / br.ratio
                else:
                    y[:, 2 * n + ch, 2 * n + ch] += yb
                    y[:, 2 * n + ch, 2 * br.a + ch] -= yb / br.ratio
                    y[:, 2 * br.a + ch, 2 * n + ch] -= yb / br.ratio
    idx = [2 * k + c for k in keep for c in (0, 1)]
    y = y[:, idx][:, :, idx]
    if len(keep) == 1:
        return y
    a, b, c, d = y[:, :2, :2], y[:, :2, 2:], y[:, 2:, 2:], y[:, 2:, :2]
    return a - b @ np.linalg.solve(c, d)


def check_buses(nsys, buses) -> tuple[int, ...]:
    """The indices of the distinct, existing ``buses`` of a multi-bus scan (1 to
    :data:`MAX_SCAN_BUSES`); else a ParameterError naming ``--bus``."""
    names = list(buses)
    if not 1 <= len(names) <= MAX_SCAN_BUSES:
        raise ParameterError(f"--bus: 1 to {MAX_SCAN_BUSES} buses for a multi-bus scan, got "
                             f"{len(names)}")
    idx = tuple(_bus_index(nsys, b) for b in names)
    dup = next((b for k, b in enumerate(names) if b in names[:k]), None)
    if dup is not None:
        raise ParameterError(f"--bus: bus {dup!r} is given twice")
    return idx


# --- the augmented network ------------------------------------------------------------------

def injection_network(nsys, buses: tuple[int, ...]):
    """``nsys`` with an auxiliary injection source at each bus of ``buses`` (indices),
    appended after the network's own sources (named ``scan_injection<k>``, k the bus's
    position in ``buses``): EMF = the bus's load-flow voltage, X/R = 1, short-circuit power
    :data:`INJECTION_SCC_RATIO` of the bus's (passive network at f_1).

    The auxiliary branches carry no current at the operating point, so the load flow, the
    turbines' operating points and models are the original ones and are kept (the network
    file, its per-unit branches and its source EMFs gain the sources; the passive poles gain
    each auxiliary branch's own, -R/L, for the substep rule, which needs only the largest
    magnitude). ``build_network_system`` of the augmented network file solves the same
    load flow (tests/emt/test_network_scan.py). The elements are built from the types of
    the network's own (this layer does not import :mod:`dfiglab.network`).

    Returns (the augmented NetworkSystem, the auxiliary sources' indices in
    ``pu.source_emf``)."""
    net, pu = nsys.network, nsys.pu
    w1 = pu.omega1
    z_bus = np.linalg.inv(nsys.bus_admittance_stack(np.array([1j * w1]))[0])
    taken = {e.name for e in net.sources}
    source_type, branch_type = type(net.sources[0]), type(pu.branches[0])
    sources, branches, emfs, poles = [], [], [], []
    for pos, k in enumerate(buses):
        name, extra = f"{_PREFIX}{pos}", 0
        while name in taken:                  # a user's source of that name: another one
            extra += 1
            name = f"{_PREFIX}{pos}_{extra}"
        taken.add(name)
        v = complex(nsys.loadflow.voltages[k])
        s_sc = INJECTION_SCC_RATIO * net.s_base_mva / abs(z_bus[k, k])
        sources.append(source_type(name, pu.bus_names[k], s_sc_mva=s_sc, x_over_r=1.0,
                                   voltage_pu=abs(v),
                                   angle_deg=math.degrees(math.atan2(v.imag, v.real))))
        r = x = (net.s_base_mva / s_sc) / math.sqrt(2.0)        # as per_unit_branches
        emfs.append((len(pu.branches) + pos, sources[-1].voltage_pu * complex(
            math.cos(math.radians(sources[-1].angle_deg)),
            math.sin(math.radians(sources[-1].angle_deg)))))
        branches.append(branch_type(name, "source", k, -1, r, x / w1))
        poles.append(-r / (x / w1))
    aug = replace(nsys, network=replace(net, sources=net.sources + tuple(sources)),
                  pu=replace(pu, branches=pu.branches + tuple(branches),
                             source_emf=pu.source_emf + tuple(emfs)),
                  passive_poles_per_s=np.concatenate([np.asarray(nsys.passive_poles_per_s,
                                                                 complex), poles]))
    first = len(pu.source_emf)
    return aug, tuple(range(first, first + len(buses)))


def _check_frequencies(f_hz, f1: float) -> np.ndarray:
    from dfiglab.emt.network.scan import MAX_SCAN_FREQUENCIES
    f = np.atleast_1d(np.asarray(f_hz, float))
    if f.size > MAX_SCAN_FREQUENCIES or f.size == 0 or not np.all(np.isfinite(f)) \
            or np.any(f <= 0) or np.any(np.isclose(f, f1)) or np.unique(f).size != f.size:
        raise ParameterError(f"--freqs: 1 to {MAX_SCAN_FREQUENCIES} distinct finite dq "
                             f"frequencies > 0 and != f_1 = {f1:g} Hz")
    return f


def _check_tones(tones_per_run) -> int:
    if isinstance(tones_per_run, bool) or not isinstance(tones_per_run, int) \
            or not 1 <= tones_per_run <= 32:
        raise ParameterError(f"--tones-per-run: expected an integer in [1, 32], got "
                             f"{tones_per_run!r}")
    return tones_per_run


# --- runs -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Plan:
    """What every run of one scan shares (one object, not sequences: an executor may
    scatter a shared sequence item by item): the auxiliary sources' indices in
    ``pu.source_emf``, the measured buses, the side's (branch, sign) pairs, the auxiliary
    EMFs' tone amplitudes [p.u.], settling [s] and periods."""

    sources: tuple[int, ...]
    buses: tuple[int, ...]
    side: tuple[tuple[int, float], ...]
    emf_pu: tuple[float, ...]
    settle_s: float
    periods: int


def _injection_run(aug, options, plan: _Plan, task: tuple) -> tuple:
    """One run: ``task`` = (group g, its dq frequencies, which 0/1: tones at f_1 + f or
    f_1 - f, k: the injecting bus's position) -> (g, which, k, fitted (n, 2) [A, conj B]
    per bus voltage, per injected current, and of the side's current). Module-level with
    picklable arguments (any executor)."""
    from dfiglab.emt.network.scan import fit_lines, injection_run
    from dfiglab.emt.network.simulate import Channels
    g, group, which, k = task
    sources, buses, side = plan.sources, plan.buses, plan.side
    pu = aug.pu
    aux = [pu.source_emf[s][0] for s in sources]
    brs = sorted({*aux, *(j for j, _ in side)})
    names = [f"{pu.branches[j].kind}.{pu.branches[j].name}" for j in brs]
    channels = Channels((), tuple(pu.bus_names[b] for b in buses), tuple(names))
    r, t, m = injection_run(aug, options, channels, group, which, sources[k], plan.emf_pu[k],
                            plan.settle_s, plan.periods)

    def col(ts, name, q):
        return ts.column(f"{name}.{q}_d")[m] + 1j * ts.column(f"{name}.{q}_q")[m]

    def fit(x):
        return fit_lines(t, x, group, pu.f1_hz)

    cur = {j: col(r.branches, nm, "i") for j, nm in zip(brs, names, strict=True)}
    cv = [fit(col(r.buses, pu.bus_names[b], "v")) for b in buses]
    ci = [fit(-cur[j]) for j in aux]
    cs = fit(sum(sg * cur[j] for j, sg in side)) if side else None
    return g, which, k, cv, ci, cs


def _run_all(aug, sources, buses, side, emf, f, f1, tones_per_run, settle_s, periods,
             options, executor, inject_at) -> tuple[dict, list]:
    from dfiglab.core.executors import SerialExecutor
    from dfiglab.emt.network.scan import plan_tone_groups
    groups = plan_tone_groups(f, f1, tones_per_run)
    tasks = [(g, grp, which, k) for g, grp in enumerate(groups) for k in inject_at
             for which in (0, 1)]
    out: dict[tuple[int, int, int], tuple] = {}
    ex = SerialExecutor() if executor is None else executor
    with ex:                             # the scan owns the executor (as scan_at_source)
        plan = _Plan(tuple(sources), tuple(buses), tuple(side), tuple(emf), float(settle_s),
                     int(periods))
        for res in ex.map_unordered(_injection_run, tasks, aug, options, plan):
            if res.error is not None:
                raise ParameterError(f"scan run {res.task}: {res.error}")
            g, which, k, cv, ci, cs = res.result
            out[(g, which, k)] = (cv, ci, cs)
    return out, groups


def scan_bus_side(nsys, bus: str, side: str, f_hz, amplitude_pu: float = 0.01,
                  settle_s: float = 0.3, periods: int = 10, options=None, executor=None,
                  tones_per_run: int = 1) -> BusScan:
    """Scan the admittance of one side of ``bus`` (any bus, with or without a source) by a
    shunt current injection at the bus (module docstring).

    Parameters
    ----------
    nsys : NetworkSystem (R_s kept).
    bus : the bus's name.
    side : ``turbines``, ``grid``, ``all`` or branch names at the bus (:func:`resolve_side`).
    f_hz : dq frequencies [Hz], each > 0 and != f_1.
    amplitude_pu : the bus voltage's tone [p.u.], about (the auxiliary EMF's tone is
        ``amplitude_pu (1 + 1 / INJECTION_SCC_RATIO)``).
    settle_s, periods, options, executor, tones_per_run : as
        :func:`dfiglab.emt.network.scan.scan_at_source`.
    """
    bs = resolve_side(nsys, bus, side)
    f1 = nsys.pu.f1_hz
    f = _check_frequencies(f_hz, f1)
    aug, sources = injection_network(nsys, (bs.index,))
    emf = (float(amplitude_pu) * (1.0 + 1.0 / INJECTION_SCC_RATIO),)
    out, groups = _run_all(aug, sources, (bs.index,), bs.branches, emf, f, f1,
                           _check_tones(tones_per_run), settle_s, periods, options, executor,
                           (0,))
    y_of = {}
    for g, grp in enumerate(groups):
        for n, fk in enumerate(grp):
            v = np.array([out[(g, w, 0)][0][0][n] for w in (0, 1)]).T
            i = np.array([(out[(g, w, 0)][2] if bs.branches else out[(g, w, 0)][1][0])[n]
                          for w in (0, 1)]).T
            y_of[fk] = i @ np.linalg.inv(v)
    return BusScan(f, np.array([y_of[float(x)] for x in f]), bs, len(out))


def scan_buses(nsys, buses, f_hz, amplitude_pu: float = 0.01, settle_s: float = 0.3,
               periods: int = 10, options=None, executor=None,
               tones_per_run: int = 1) -> MultiBusScan:
    """Scan the 2N x 2N transfer impedance of ``buses`` (N distinct bus names, at most
    :data:`MAX_SCAN_BUSES`): 2N runs per group of tones, one bus injecting at a time, every
    bus's voltage and every injected current measured; ``Z = V I^-1``. Arguments as
    :func:`scan_bus_side`."""
    names = list(buses)
    idx = check_buses(nsys, names)
    f1 = nsys.pu.f1_hz
    f = _check_frequencies(f_hz, f1)
    aug, sources = injection_network(nsys, idx)
    emf = tuple(float(amplitude_pu) * (1.0 + 1.0 / INJECTION_SCC_RATIO) for _ in idx)
    nb = len(idx)
    out, groups = _run_all(aug, sources, idx, (), emf, f, f1, _check_tones(tones_per_run),
                           settle_s, periods, options, executor, tuple(range(nb)))
    z_of = {}
    for g, grp in enumerate(groups):
        for n, fk in enumerate(grp):
            v = np.zeros((2 * nb, 2 * nb), complex)
            i = np.zeros((2 * nb, 2 * nb), complex)
            for k in range(nb):
                for w in (0, 1):
                    cv, ci, _ = out[(g, w, k)]
                    v[:, 2 * k + w] = np.concatenate([c[n] for c in cv])
                    i[:, 2 * k + w] = np.concatenate([c[n] for c in ci])
            z_of[fk] = v @ np.linalg.inv(i)
    return MultiBusScan(f, np.array([z_of[float(x)] for x in f]), tuple(names), len(out))
