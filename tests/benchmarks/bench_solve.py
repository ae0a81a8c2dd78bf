"""Median wall time of one leg solve (one core) over designs of the paper's space.

Run: python tests/benchmarks/bench_solve.py [--designs N]
Prints one JSON object on its last line: median_solve_s, p90_solve_s, valid, designs.
"""

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

from laminate import Design, paper_design_space, solve  # noqa: E402


def space_designs(n: int) -> list[Design]:
    """Designs spread evenly over the paper's spanned space (shipped with the package)."""
    designs = [r.design for r in paper_design_space()]
    step = max(1, len(designs) // n)
    return designs[::step][:n]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--designs", type=int, default=24)
    args = ap.parse_args()
    designs = space_designs(args.designs)
    solve(designs[0], seed=0)  # warm up imports and caches
    times, valid = [], 0
    for i, d in enumerate(designs):
        t = time.perf_counter()
        res = solve(d, seed=0)
        times.append(time.perf_counter() - t)
        valid += res.valid
        print(f"{i + 1:3d}/{len(designs)} {[round(float(v), 3) for v in d.as_array()]} valid={res.valid} {times[-1]:.3f} s "
              f"({res.generations} generations)")
    times.sort()
    print(json.dumps({"median_solve_s": round(statistics.median(times), 4),
                      "p90_solve_s": round(times[int(0.9 * (len(times) - 1))], 4),
                      "valid": valid, "designs": len(designs)}))


if __name__ == "__main__":
    main()
