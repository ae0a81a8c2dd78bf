"""Benchmark: all fabrication outputs for one design (goal <= 5 s) and for a design set.

    python tests/benchmarks/bench_fab.py [--repeat 3]

The design set is the valid legs of the reference test vectors (published designs and the
two examples, shapes given, no solving). Prints progress, then one JSON object on the last line.
"""

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from laminate import Design, Shape, evaluate  # noqa: E402
from fabrication.build import build_outputs, write_outputs  # noqa: E402

VECTORS = ROOT / "tests" / "data" / "leg-test-vectors.json"


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w, time.process_time() - c


def one(leg, folder):
    files, summary = build_outputs(leg)
    write_outputs(files, folder)
    return files, summary


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cases = [c for c in json.loads(VECTORS.read_text())["cases"] if c["valid"]]
    legs = [(c["name"], evaluate(Design(**c["design"]), Shape(**c["shape"]))) for c in cases]
    tmp = Path(tempfile.mkdtemp(prefix="bench-fab-"))
    one(legs[0][1], tmp / "warmup")  # imports, font cache
    walls, cpus = [], []
    for k in range(args.repeat):
        (files, summary), w, c = timed(lambda: one(legs[0][1], tmp / f"one-{k}"))
        walls.append(w)
        cpus.append(c)
        print(f"one design, run {k + 1}: {w:.2f} s wall, {c:.2f} s cpu, {len(files)} files", file=sys.stderr)
    set_wall, set_cpu, per = 0.0, 0.0, {}
    for name, leg in legs:
        (files, summary), w, c = timed(lambda: one(leg, tmp / f"set-{name}"))
        set_wall += w
        set_cpu += c
        per[name] = round(w, 3)
        print(f"{name}: {w:.2f} s, panel {summary['panel_mm']} mm", file=sys.stderr)
    print(json.dumps({
        "one_design_wall_s": round(statistics.median(walls), 3),
        "one_design_cpu_s": round(statistics.median(cpus), 3),
        "one_design_goal_s": 5.0,
        "one_design_files": len(files),
        "design_set": len(legs),
        "design_set_wall_s": round(set_wall, 3),
        "design_set_cpu_s": round(set_cpu, 3),
        "per_design_wall_s": per,
    }))


if __name__ == "__main__":
    main()
