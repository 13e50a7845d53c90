"""Speed of the network EMT (issue 23, section 3): a farm of N turbines (5 strings on 33 kV
cables, park transformer, export line, k = 0) simulated for T seconds, as a ratio to N runs
of the single-turbine simulator of the same duration (the paper case), and against real
time (goal: a 20-turbine farm within 10x real time on 2 cores).

Run: python benchmarks/bench_network_emt.py [N T] ...   (default: 50 4; each pair N T)
The kernels are compiled (and cached) before timing; the wall times are those of the
kernel calls (``wall_s`` of each result).
"""

import sys
import tomllib

from dfiglab.emt import simulate_case
from dfiglab.emt.network.assembly import stable_substeps
from dfiglab.emt.network.simulate import simulate_network
from dfiglab.network.netfile import network_from_dict
from dfiglab.network.nodal import build_network_system
from dfiglab.network.templates import farm_template
from dfiglab.params import PAPER_CASE, with_overrides


def one(n: int, duration_s: float) -> dict:
    strings = 5 if n % 5 == 0 else 1
    net = network_from_dict(tomllib.loads(farm_template(strings, n // strings, 0.0)))
    nsys = build_network_system(net, {"model.include_stator_resistance": True})
    simulate_network(nsys, 0.01)                                 # compile / load the cache
    farm = simulate_network(nsys, duration_s)
    case = with_overrides(PAPER_CASE, {"grid.scr": 3.0})
    simulate_case(case, 0.01)
    single = simulate_case(case, duration_s)
    sub = stable_substeps(nsys, case.converter.sample_time_s, 2)
    return {"n": n, "t": duration_s, "farm_s": farm.wall_s, "single_s": single.wall_s,
            "ratio": farm.wall_s / (n * single.wall_s), "substeps": sub,
            "ratio_per_substep": farm.wall_s / (n * single.wall_s) * 2 / sub,
            "x_realtime": farm.wall_s / duration_s, "diverged": farm.diverged}


def main(argv: list[str]) -> None:
    pairs = [(int(argv[k]), float(argv[k + 1])) for k in range(0, len(argv) - 1, 2)] or [(50, 4.0)]
    print("| N | simulated | farm wall | N single runs | ratio | RK4 substeps (single: 2) | "
          "ratio per substep | wall / simulated |")
    print("|---|---|---|---|---|---|---|---|")
    for n, t in pairs:
        r = one(n, t)
        print(f"| {r['n']} | {r['t']:g} s | {r['farm_s']:.2f} s | {r['n'] * r['single_s']:.2f} s "
              f"| {r['ratio']:.1f} | {r['substeps']} | {r['ratio_per_substep']:.1f} | "
              f"{r['x_realtime']:.1f}x{' (diverged)' if r['diverged'] else ''} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
