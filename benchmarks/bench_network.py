"""Speed of the network methods (issue 20) on wind farms of N turbines (up to 5 strings, 33 kV
cables, park transformer, series-compensated export line), as ratios against a baseline
measured in the same run (one single-turbine ``assess`` of the paper case with poles):

* one load flow (goal < 50 ms);
* the GNC verdict (goal: 1 s at N = 50 on 2 cores);
* the least-damped modes: block shift-and-invert Krylov over the strip
  (:mod:`dfiglab.network.sparse_modes`) against the dense QZ of the descriptor (O(n^3))
  where that is affordable, with the check: every dense eigenvalue of the strip found with
  its multiplicity, the largest relative difference (clusters compared by their means);
* the closed-loop poles seeded by those eigenvalues (Newton on the exact-delay F).

Wall and CPU (process) time are printed: on a shared machine the wall time of a run depends
on the other load, the CPU time much less.

Run: OPENBLAS_NUM_THREADS=1 python benchmarks/bench_network.py [N ...]
(default 1 5 10 20 50 100 200; one BLAS thread: OpenBLAS threads spinning on busy cores make
small dense solves 10-50x slower).
"""

import sys
import time
import tomllib

import numpy as np

from dfiglab.network.loadflow import load_flow
from dfiglab.network.netfile import apply_sets, network_from_dict, parse_set
from dfiglab.network.nodal import build_network_system
from dfiglab.network.sparse_modes import least_damped_modes
from dfiglab.network.stability import network_gnc, network_poles
from dfiglab.network.statespace import network_model, network_modes
from dfiglab.network.templates import farm_template

DENSE_MAX_STATES = 1000
"""Above this many states the dense QZ is not run (it would take minutes)."""


def farm(n: int):
    strings = min(5, n)
    data = tomllib.loads(farm_template(strings, n // strings, 0.3))
    return network_from_dict(apply_sets(data, [parse_set("turbine.*.converter.delay_model=pade")]))


def clock(fn):
    """(result, wall [s], cpu [s]) of one call."""
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def best(fn, repeat=3):
    """(wall, cpu) [s], the best of ``repeat`` calls."""
    runs = [clock(fn)[1:] for _ in range(repeat)]
    return min(r[0] for r in runs), min(r[1] for r in runs)


def baseline():
    from dfiglab.params import PAPER_CASE
    from dfiglab.stability import assess
    assess(PAPER_CASE, poles=True)                         # compile and warm the caches
    return best(lambda: assess(PAPER_CASE, poles=True), 2)


def strip_error(sparse, dense_lam):
    """Largest relative difference between the dense eigenvalues of the strip and the sparse
    ones (clusters of alike eigenvalues by their means), and whether the counts agree."""
    lo, hi, f_max = sparse.covered
    ref = dense_lam[(dense_lam.real >= lo) & (dense_lam.real <= hi)
                    & (dense_lam.imag >= -1e-6 * np.abs(dense_lam))
                    & (dense_lam.imag <= 2 * np.pi * f_max)]

    def clusters(lam):
        out = []
        for z in sorted(lam, key=lambda v: (v.real, v.imag)):
            for c in out:
                if abs(c[0] / c[1] - z) <= 1e-6 * abs(z):
                    c[0] += z
                    c[1] += 1
                    break
            else:
                out.append([z, 1])
        return [(s / k, k) for s, k in out]

    got, want = clusters(sparse.strip), clusters(ref)
    err = max((min(abs(g - z) for g, _ in got) / abs(z) for z, _ in want), default=0.0)
    same = sorted(k for _, k in got) == sorted(k for _, k in want)
    return err, same, ref.size


def one(n: int) -> dict:
    net = farm(n)
    lf_wall, lf_cpu = best(lambda: load_flow(net), 3)
    nsys = build_network_system(net)
    g, gnc_wall, gnc_cpu = clock(lambda: network_gnc(nsys))
    model = network_model(nsys)
    ld, sp_wall, sp_cpu = clock(lambda: least_damped_modes(model, method="sparse"))
    ps, pol_wall, pol_cpu = clock(lambda: network_poles(nsys, g.closed_loop_rhp_poles,
                                                        seeds=ld))
    row = {"n": n, "states": len(model.names), "lf_ms": 1e3 * lf_wall, "gnc": (gnc_wall, gnc_cpu),
           "rhp": g.closed_loop_rhp_poles, "ss_rhp": ld.rhp_count, "poles_rhp": ps.rhp_count,
           "sparse": (sp_wall, sp_cpu), "shifts": len(ld.shifts), "poles": (pol_wall, pol_cpu),
           "dense": None, "err": None}
    if len(model.names) <= DENSE_MAX_STATES:
        md, d_wall, d_cpu = clock(lambda: network_modes(model))
        err, same, count = strip_error(ld, md.eigenvalues)
        row.update(dense=(d_wall, d_cpu), err=err, same=same, count=count)
    return row


def main(ns=(1, 5, 10, 20, 50, 100, 200)) -> None:
    b_wall, b_cpu = baseline()
    print(f"baseline: one single-turbine assess (paper case, poles) {b_wall:.3f} s wall, "
          f"{b_cpu:.3f} s cpu; below: wall s / cpu s (cpu x baseline)")
    print("    N  states  load flow  GNC verdict (RHP)          modes sparse (shifts)        "
          "modes dense QZ          sparse vs dense (strip)     poles seeded (RHP)")
    for n in ns:
        r = one(n)

        def t(x):
            return f"{x[0]:6.2f} / {x[1]:6.2f} (x{x[1] / b_cpu:5.1f})"

        dense = "-" if r["dense"] is None else t(r["dense"])
        check = "-" if r["err"] is None else (f"{r['err']:.1e} rel, {r['count']} eig, "
                                              + ("counts equal" if r["same"] else "COUNTS DIFFER"))
        print(f"{r['n']:5d} {r['states']:7d} {r['lf_ms']:7.1f} ms  {t(r['gnc'])} ({r['rhp']})  "
              f"{t(r['sparse'])} ({r['shifts']})  {dense:>26}  {check:>28}  "
              f"{t(r['poles'])} ({r['poles_rhp']}, state space {r['ss_rhp']})", flush=True)
    print("goals: load flow < 50 ms; GNC verdict and least-damped modes < 1 s at N = 50 "
          "(2 cores)")


if __name__ == "__main__":
    main(tuple(int(a) for a in sys.argv[1:]) or (1, 5, 10, 20, 50, 100, 200))
