"""Speed of the network EMT kernel with its templates and steps pasted in at the source level
(``emt.splice.splice_calls``, as it is built) against the same kernel with numba's IR inlining
of them (``emt.splice.inline_calls``, the way it was built before), in the same process:
the farms of ``bench_network_emt.py`` (5 strings on 33 kV cables, park transformer, export
line, k = 0) simulated for ``--duration`` seconds, alternating, best of ``--repeat`` runs per
round. Prints the kernel times (``wall_s``) per farm and round and the ratio IR-inlined /
spliced (above 1: the splice is faster). Both give the same waveforms bit for bit
(tests/emt/test_network_splice.py).

``--compile spliced`` (or ``inlined``) instead times the first run of a one-turbine network
in this process: with ``NUMBA_CACHE_DIR`` set to an empty directory, the compile time.

Run: ``python benchmarks/bench_network_splice.py [--farms 5 20] [--duration 0.2]
[--repeat 3] [--rounds 3]``. No assertions (timings vary).
"""

from __future__ import annotations

import argparse
import time
import tomllib

from dfiglab.emt.network import control as C
from dfiglab.emt.network.simulate import simulate_network
from dfiglab.emt.splice import inline_calls, splice_calls
from dfiglab.network.netfile import network_from_dict
from dfiglab.network.nodal import build_network_system
from dfiglab.network.templates import farm_template

BUILDS = {"spliced": splice_calls, "IR-inlined": inline_calls}


def farm(n: int):
    strings = 5 if n % 5 == 0 else 1
    net = network_from_dict(tomllib.loads(farm_template(strings, n // strings, 0.0)))
    return build_network_system(net, {"model.include_stator_resistance": True})


def _table(build, nsys) -> dict:
    """The network kernel table built with ``build`` in place of ``splice_calls``."""
    saved = C._KERNELS, C.splice_calls
    C._KERNELS, C.splice_calls = {}, build
    try:
        simulate_network(nsys, 0.002)
        return C._KERNELS
    finally:
        C._KERNELS, C.splice_calls = saved


def _best(table: dict, nsys, duration: float, repeat: int) -> float:
    saved = C._KERNELS
    C._KERNELS = table
    try:
        return min(simulate_network(nsys, duration).wall_s for _ in range(repeat))
    finally:
        C._KERNELS = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--farms", type=int, nargs="+", default=[5, 20])
    ap.add_argument("--duration", type=float, default=0.2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--compile", choices=["spliced", "inlined"])
    a = ap.parse_args()
    if a.compile:
        nsys = farm(1)
        C.splice_calls = BUILDS["spliced" if a.compile == "spliced" else "IR-inlined"]
        t0, c0 = time.perf_counter(), time.process_time()
        simulate_network(nsys, 0.002)
        print(f"{a.compile}: first run (compile or cache load) {time.perf_counter() - t0:.1f} s "
              f"wall, {time.process_time() - c0:.1f} s cpu")
        return
    systems = {n: farm(n) for n in a.farms}
    tables = {name: _table(build, systems[a.farms[0]]) for name, build in BUILDS.items()}
    for n, nsys in systems.items():
        best = {name: [] for name in tables}
        for _ in range(a.rounds):
            for name, table in tables.items():
                best[name].append(_best(table, nsys, a.duration, a.repeat))
        for name, times in best.items():
            print(f"{n} turbines, {a.duration:g} s, {name}: "
                  + " / ".join(f"{t * 1e3:.1f}" for t in times) + " ms")
        ratio = min(best["IR-inlined"]) / min(best["spliced"])
        print(f"{n} turbines: IR-inlined / spliced = {ratio:.3f}", flush=True)


if __name__ == "__main__":
    main()
