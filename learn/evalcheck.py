"""The evaluation protocol as a training-time check: `legs eval`'s episodes on a few legs and cells.

The walking check (learn.walkcheck) asks whether a leg walks on a flat floor; curation scores legs
by something stricter: the steady-state tracking score of 2 s episodes from standing, with sensor
noise, latency, the randomised servos and the rough, tilted floor, decided per cell by the
sequential test, flood-filled from cell (0, 0), kept where all four reflections are feasible. This
check runs exactly that code (curate.evaluate.evaluate_group, curate.metrics.compute_metrics) on a
fixed small set of legs and a small grid, so what picks a run's best policy is what the report
will measure. One definition of an episode's score: the check's cells are `legs eval`'s cells.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from laminate.errors import InputError

# Cells whose per-step errors the check reports (the cells of where speed is lost).
ERROR_CELLS = ((1, 0), (2, 0), (3, 0), (1, 1))


@dataclass(frozen=True)
class EvalCheck:
    """Which legs and which part of the command grid the check evaluates, and its seed."""

    designs: str = "space:4"
    max_vx_cell: int = 3  # cells i in -max..max (0.2 m/s each): up to 0.6 m/s
    max_wz_cell: int = 1  # cells j in -max..max (0.2 rad/s each)
    seed: int = 0
    num_envs: int = 128  # episodes run side by side; the cells do not depend on it (seeded per episode)

    def __post_init__(self):
        if isinstance(self.num_envs, bool) or not isinstance(self.num_envs, (int, np.integer)) or self.num_envs < 1:
            raise InputError(f"eval_check num_envs: expected a whole number >= 1, got {self.num_envs!r}")
        for name in ("max_vx_cell", "max_wz_cell", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0 or v > 50:
                raise InputError(f"eval_check {name}: expected a whole number in 0..50, got {v!r}")

    def settings(self):
        from curate.evaluate import EvalSettings
        return EvalSettings(vx_cells=(-self.max_vx_cell, self.max_vx_cell),
                            wz_cells=(-self.max_wz_cell, self.max_wz_cell), seed=self.seed,
                            num_envs=self.num_envs)


def run_eval_check(policy, pairs, check: EvalCheck = EvalCheck(), threads: int = 0) -> dict:
    """Evaluate `policy` (a curate.evaluate.Policy) on `pairs` ((design, shape) vectors) with the check's
    grid; returns a JSON-ready record: the sums of m_vx and m_wz over the legs (the curation metrics),
    per-leg metrics, the mean score of every decided cell, and the median per-step errors at ERROR_CELLS."""
    from curate.evaluate import evaluate_group
    from curate.metrics import compute_metrics

    t0 = time.perf_counter()
    cells = evaluate_group(pairs, policy, check.settings(), threads=threads)
    table, _ = compute_metrics(cells)
    m_vx, m_wz = table.column("m_vx"), table.column("m_wz")
    errors = {}
    for i, j in ERROR_CELLS:
        rows = [c for c in cells if (abs(c.vx_cell), abs(c.wz_cell)) == (i, j) and c.episodes > 0]
        vx = [c.extra["vx_error_mps"] for c in rows if math.isfinite(c.extra["vx_error_mps"])]
        wz = [c.extra["wz_error_radps"] for c in rows if math.isfinite(c.extra["wz_error_radps"])]
        errors[f"{i},{j}"] = {"cells": len(rows), "vx_error_mps": float(np.median(vx)) if vx else None,
                              "wz_error_radps": float(np.median(wz)) if wz else None}
    return {"designs": len(pairs), "sum_m_vx": round(float(m_vx.sum()), 6), "sum_m_wz": round(float(m_wz.sum()), 6),
            "m_vx": [round(float(v), 6) for v in m_vx], "m_wz": [round(float(v), 6) for v in m_wz],
            "mean_score": float(np.mean([c.score for c in cells])), "cells": len(cells),
            "feasible_cells": int(sum(c.feasible for c in cells)),
            "episodes": int(sum(c.episodes for c in cells)), "errors": errors,
            "seconds": round(time.perf_counter() - t0, 2)}


def eval_rank(record: dict) -> tuple:
    """Order of eval checks: the curation metrics summed (m_vx + m_wz over the legs), then the mean cell score."""
    return (record["sum_m_vx"] + record["sum_m_wz"], record["mean_score"])


def check_pairs(designs: str) -> list:
    """The (design, shape) vectors of the check's legs (the names `legs eval --designs` takes)."""
    from curate.evaluate import design_pairs
    return design_pairs(designs)
