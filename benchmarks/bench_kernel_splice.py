"""Price of sharing the rotor-side controller step (``emt/rsc_steps.py``) with the network
kernel, on the single-turbine loop: the Fig. 9 scenario (4 s simulated) with the kernel
built as it is (the step's source pasted into the sample loop, ``emt.splice.splice_calls``)
against the same kernel with numba's IR inlining of the step (``emt.jit.inline_copy``, the
way it was built before), in the same run, alternating, best of ``--repeat`` runs per round.

Prints the kernel loop times (``wall_s``) per PLL type and round and the ratio IR-inlined /
spliced (above 1: the splice is faster). Both kernels give the same waveforms bit for bit
(tests/emt/test_emt_splice.py). The hand-written loop before the sharing (commit 4d67f41)
is measured against this one in docs/simulator.md.

Run: ``.venv/bin/python benchmarks/bench_kernel_splice.py [--repeat 15] [--rounds 3]``.
No assertions (timings vary).
"""

from __future__ import annotations

import argparse

from dfiglab.emt import SimOptions, simulate_scenario
from dfiglab.emt import kernels as K
from dfiglab.emt.jit import inline_copy
from dfiglab.emt.scenarios import load_scenario
from dfiglab.emt.splice import splice_calls


def _ir_inlined(template, callees, namespace):
    for name, fn in callees.items():
        namespace[name] = inline_copy(fn)
    return template


def _kernels(build) -> dict:
    """The kernel table built with ``build`` in place of ``splice_calls``."""
    saved = K._KERNELS, K.splice_calls
    K._KERNELS, K.splice_calls = {}, build
    try:
        for pll in ("sampled", "continuous"):
            simulate_scenario(load_scenario("fig9"), options=SimOptions(pll=pll))
        return K._KERNELS
    finally:
        K._KERNELS, K.splice_calls = saved


def _best(table: dict, pll: str, repeat: int) -> float:
    saved = K._KERNELS
    K._KERNELS = table
    try:
        sc = load_scenario("fig9")
        opts = SimOptions(pll=pll)
        return min(simulate_scenario(sc, options=opts).wall_s for _ in range(repeat))
    finally:
        K._KERNELS = saved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    tables = {"spliced": _kernels(splice_calls), "IR-inlined": _kernels(_ir_inlined)}
    for pll in ("sampled", "continuous"):
        best = {name: [] for name in tables}
        for _ in range(a.rounds):
            for name, table in tables.items():
                best[name].append(_best(table, pll, a.repeat))
        for name, times in best.items():
            print(f"fig9, {pll} PLL, {name}: "
                  + " / ".join(f"{t * 1e3:.2f}" for t in times) + " ms")
        ratio = min(best["IR-inlined"]) / min(best["spliced"])
        print(f"fig9, {pll} PLL: IR-inlined / spliced = {ratio:.3f}")


if __name__ == "__main__":
    main()
