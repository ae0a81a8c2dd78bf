"""`legs eval` speed and early-stopping agreement, in one run.

Run: python tests/benchmarks/bench_eval.py [--early 40] [--full 20] [--envs 128] [--out /tmp/bench_eval]

1. Raw env stepping rate: the same batched LocomotionEnv (same designs, batch size and episode
   length) stepped with fixed actions, no policy, no scheduler.
2. Early stopping (the default) on `--early` designs spread over the shipped space (space:N):
   wall time, policy steps/s of the evaluation loop, mean episodes per cell; the whole shipped
   space's time is extrapolated from it (409 / N times the wall time, compile included).
3. Full mode (100 episodes per cell) on the first `--full` of those designs; agreement of the
   cell decisions (over every cell either mode evaluated; a cell only one mode reached counts as
   infeasible in the other) and each design's metrics m_vx, m_wz, m_COT (curate.metrics) within 5 %.

Both evaluations journal into --out (--full-out), so a rerun with the same folders continues where a
killed one stopped; each finished evaluation leaves bench_timing.json (wall and CPU seconds, loop
rates, the raw env rate measured just before it) in its folder, and a rerun reports those rather than
the seconds of a replay from the journal. The last line is one JSON object.
"""

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from curate.cells import by_design
from curate.evaluate import EvalSettings, design_pairs, evaluate, load_policy
from curate.metrics import compute_metrics

SPACE_SIZE = 409


def raw_env_rate(pairs, policy, settings, steps: int = 200) -> float:
    """Policy steps/s of the bare env on these designs (fixed standing actions, autoreset on)."""
    from simulate.designs import DesignSet
    from simulate.env import EnvConfig, LocomotionEnv

    lo, hi = policy.norm_bounds
    ds = DesignSet.from_pairs(pairs, norm_min=lo, norm_max=hi)
    env = LocomotionEnv(ds, EnvConfig(num_envs=settings.num_envs, episode_s=settings.episode_s), seed=0)
    env.reset(seed=0)
    actions = np.zeros((settings.num_envs, 8), dtype=np.float32)
    for _ in range(5):
        env.step(actions)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.step(actions)
    rate = steps * settings.num_envs / (time.perf_counter() - t0)
    env.close()
    return rate


def timed_evaluate(pairs, policy, out: Path, settings, raw_rate: float) -> tuple:
    """evaluate() with its timing, or the timing recorded when this folder's evaluation was computed."""
    record = out / "bench_timing.json"
    known = json.loads(record.read_text()) if record.exists() else None
    t0, c0 = time.perf_counter(), time.process_time()
    res = evaluate(pairs, policy, out, settings, resume=True)
    st = res.stats
    timing = {"wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
              "loop_policy_steps": st.policy_steps, "loop_s": st.wall_s, "policy_s": st.policy_s,
              "raw_env_policy_steps_per_s": raw_rate, "from_journal": res.from_journal}
    if known is not None and res.from_journal == len(res.cells):
        timing = {**known, "replayed_from_journal": True}
    elif res.from_journal == 0:
        out.mkdir(parents=True, exist_ok=True)
        record.write_text(json.dumps(timing))
    return res, timing


def agreement(early_cells, full_cells) -> dict:
    """Cell-decision agreement and per-design metric differences between two evaluations."""
    e, f = by_design(early_cells), by_design(full_cells)
    same = total = 0
    for d in f:
        cells = set(e.get(d, {})) | set(f[d])
        for c in cells:
            a = e.get(d, {}).get(c)
            b = f[d].get(c)
            total += 1
            same += (a is not None and a.feasible) == (b is not None and b.feasible)
    te, _ = compute_metrics([c for c in early_cells if tuple(c.design) in f])
    tf, _ = compute_metrics(full_cells)
    worst = {}
    within = 0
    for k, d in enumerate(tf.designs):
        ke = te.index_of(d)
        ok = True
        for m in ("m_vx", "m_wz", "m_cot"):
            a, b = float(te.column(m)[ke]), float(tf.column(m)[k])
            if math.isnan(a) and math.isnan(b):
                rel = 0.0
            elif math.isnan(a) or math.isnan(b):
                rel = math.inf
            else:
                rel = abs(a - b) / max(abs(b), 1e-12) if b != 0 else (0.0 if a == 0 else math.inf)
            worst[m] = max(worst.get(m, 0.0), rel)
            ok &= rel <= 0.05
        within += ok
    return {"cells_compared": total, "cells_same": same, "agreement": same / max(total, 1),
            "designs_compared": len(tf), "designs_metrics_within_5pct": within,
            "max_rel_diff": {m: (v if math.isfinite(v) else None) for m, v in worst.items()}}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--early", type=int, default=40, help="designs evaluated with early stopping (space:N)")
    ap.add_argument("--full", type=int, default=20, help="of those, designs also evaluated in full mode")
    ap.add_argument("--envs", type=int, default=128)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="/tmp/bench_eval")
    ap.add_argument("--full-out", default=None, help="folder of the full-mode evaluation (default OUT/full)")
    args = ap.parse_args()
    if not 1 <= args.full <= args.early:
        ap.error("--full must be in 1..--early")

    policy = load_policy("shipped")
    pairs = design_pairs(f"space:{args.early}")
    early = EvalSettings(num_envs=args.envs, seed=args.seed)
    full = EvalSettings(num_envs=args.envs, seed=args.seed, full=True)
    out = Path(args.out)

    raw_before = raw_env_rate(pairs[:8], policy, early)
    print(f"raw env: {raw_before:.0f} policy steps/s ({args.envs} envs)", file=sys.stderr, flush=True)

    res_e, t_early = timed_evaluate(pairs, policy, out / "early", early, raw_before)
    early_s, early_cpu_s = t_early["wall_s"], t_early["cpu_s"]
    n_cells = len(res_e.cells)
    episodes = sum(c.episodes for c in res_e.cells)
    print(f"early stopping: {args.early} designs, {n_cells} cells, {episodes} episodes in {early_s:.0f} s",
          file=sys.stderr, flush=True)

    full_out = Path(args.full_out) if args.full_out else out / "full"
    res_f, t_full = timed_evaluate(pairs[:args.full], policy, full_out, full, raw_before)
    full_s = t_full["wall_s"]
    raw_after = raw_env_rate(pairs[:8], policy, early)
    agree = agreement(res_e.cells, res_f.cells)
    result = {
        "machine": "2-core CPU shared with other engineers' test runs (timings vary with their load)",
        "num_envs": args.envs,
        "raw_env_policy_steps_per_s": {"this_run": [raw_before, raw_after],
                                       "before_the_early_evaluation": t_early["raw_env_policy_steps_per_s"]},
        "eval_loop_policy_steps_per_s": t_early["loop_policy_steps"] / max(t_early["loop_s"], 1e-9),
        "eval_loop_policy_share_of_time": t_early["policy_s"] / max(t_early["loop_s"], 1e-9),
        "early": {"designs": args.early, "cells": n_cells, "episodes": episodes,
                  "mean_episodes_per_cell": episodes / max(n_cells, 1),
                  "decided_early": int(sum(c.extra.get("early", 0) > 0 for c in res_e.cells)),
                  "wall_s": early_s, "cpu_s": early_cpu_s, "timing": t_early},
        "full": {"designs": args.full, "cells": len(res_f.cells),
                 "episodes": sum(c.episodes for c in res_f.cells), "wall_s": full_s, "timing": t_full},
        "agreement": agree,
        "whole_space_s": early_s / args.early * SPACE_SIZE,
        "whole_space_how": f"extrapolated from {args.early} designs (space:{args.early}) x {SPACE_SIZE}/{args.early}",
        "whole_space_cpu_s_over_2_cores": early_cpu_s / args.early * SPACE_SIZE / 2,
        "whole_space_goal_s": 3600,
    }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
