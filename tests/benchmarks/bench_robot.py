"""Robot runtime timing against the virtual robot: loop period error, inference, bus round trip per tick.

Starts `legs robot virtual` on a pseudo-terminal, runs `legs robot run --vx 0.2` on it for --duration
seconds of policy (after a 1 s soft start), and reads the tick log: period error |t_k - t_{k-1} - 10 ms|
p50/p99, bus read (one sync read of 8 servos + one board read) and sync write times, and ONNX
inference p50/p99 (in the loop, and alone over --inferences calls). The load of the machine is
printed: the virtual robot and the runtime share its cores. Goal: p99 period error <= 1 ms,
inference <= 1 ms. Last line: one JSON object.

    .venv/bin/python tests/benchmarks/bench_robot.py [--duration 10]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from robot.virtual_process import VirtualRobotProcess

DESIGN = ["0.08", "0.06", "1.2", "0.0", "1.2"]


def legs(*args, **kw):
    return subprocess.run([sys.executable, "-m", "laminate.cli", *args], capture_output=True, text=True, **kw)


def inference_alone(n: int) -> dict:
    from robot.loop import OnnxPolicy, load_contract, policy_folder

    folder = policy_folder("shipped")
    policy = OnnxPolicy(folder, load_contract(folder))
    obs = np.random.default_rng(0).uniform(-1, 1, (1, 37)).astype(np.float32)
    for _ in range(50):
        policy(obs)
    times = np.empty(n)
    for k in range(n):
        t = time.perf_counter()
        policy(obs)
        times[k] = time.perf_counter() - t
    return {"inference_alone_p50_ms": float(np.percentile(times, 50) * 1e3),
            "inference_alone_p99_ms": float(np.percentile(times, 99) * 1e3)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="seconds of policy (default 10)")
    ap.add_argument("--inferences", type=int, default=5000)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        link, log = Path(tmp) / "tty", Path(tmp) / "run.jsonl"
        with VirtualRobotProcess(DESIGN, link):
            load0 = os.getloadavg()[0]
            print(f"running {args.duration:g} s of policy at 100 Hz on the virtual robot "
                  f"(load average {load0:.2f} on {os.cpu_count()} cores) ...", file=sys.stderr, flush=True)
            r = legs("robot", "run", "--port", str(link), "--policy", "shipped", *DESIGN, "--vx", "0.2",
                     "--log", str(log), "--duration", str(args.duration), "--soft-start", "1",
                     "--max-missed-reads", "10", "--watchdog", "1.0")
            if r.returncode != 0:
                print(r.stderr, file=sys.stderr)
            if not log.exists():
                sys.exit("bench_robot: the run did not start (see above)")
            summary = json.loads(legs("robot", "replay", str(log), "--json").stdout)
    alone = inference_alone(args.inferences)
    result = {
        "period_error_p50_ms": summary["period_error_p50_ms"], "period_error_p99_ms": summary["period_error_p99_ms"],
        "period_error_max_ms": summary.get("period_error_max_ms"),
        "inference_p50_ms": summary.get("infer_p50_ms"), "inference_p99_ms": summary.get("infer_p99_ms"),
        **alone,
        "bus_read_p50_ms": summary.get("read_p50_ms"), "bus_read_p99_ms": summary.get("read_p99_ms"),
        "bus_write_p50_ms": summary.get("write_p50_ms"), "bus_write_p99_ms": summary.get("write_p99_ms"),
        "ticks": summary["ticks"], "missed_reads": summary.get("missed_reads"), "stop_reason": summary["stop_reason"],
        "mean_vx_mps": summary.get("mean_vx_mps"), "load_average_1min": [load0, os.getloadavg()[0]],
        "cores": os.cpu_count(), "goal": {"period_error_p99_ms": 1.0, "inference_ms": 1.0},
    }
    for k, v in result.items():
        if isinstance(v, float):
            print(f"{k:26s} {v:.3f}", file=sys.stderr)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
