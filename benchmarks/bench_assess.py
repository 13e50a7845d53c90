"""Speed of one full stability assessment (issue 3): operating point + admittance + GNC +
equivalent SISO intersections on the default grid, and the `dfiglab reproduce` command.

Run: python benchmarks/bench_assess.py
"""

import subprocess
import sys
import tempfile
import time

from timing import best_and_median

from dfiglab.params import PAPER_CASE, with_overrides
from dfiglab.stability import assess


def main() -> None:
    for kp, mode in ((1.0, "none"), (2.57, "none"), (2.57, "gz1"), (2.57, "gz2")):
        c = with_overrides(PAPER_CASE, {"pll.kp_pu": kp})
        assess(c, mode)                                   # warm the open-loop cache
        best, med = best_and_median(lambda c=c, mode=mode: assess(c, mode))
        print(f"assess K_pPLL={kp:<4} {mode:<4}: best {best * 1e3:6.2f} ms, "
              f"median {med * 1e3:6.2f} ms (goal < 5 ms)")
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "dfiglab.cli", "reproduce", "--out", d, "--force"],
                       check=True, capture_output=True)
        print(f"dfiglab reproduce: {time.perf_counter() - t0:.1f} s (goal < 30 s)")


if __name__ == "__main__":
    main()
