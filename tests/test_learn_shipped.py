"""The shipped policy (learn/data): loads, runs, and walks as the issue demands, when it is present."""

import json

import numpy as np
import pytest

from learn.export import SHIPPED_DIR, ExportedPolicy, shipped_available

pytestmark = pytest.mark.skipif(not shipped_available(), reason=f"no shipped policy in {SHIPPED_DIR} yet")


def test_shipped_policy_loads_and_runs(tmp_path):
    from laminate.cli import main
    assert main(["export", "shipped", "--out", str(tmp_path)]) == 0
    policy = ExportedPolicy(tmp_path)
    obs = np.random.default_rng(0).uniform(-1, 1, size=(4, policy.obs_dim)).astype(np.float32)
    out = policy.act(obs)
    assert out.shape == (4, 8) and np.isfinite(out).all() and (np.abs(out) <= 1).all()


def test_shipped_policy_walks_three_designs():
    """On the designs it was trained on (its contract lists them; shapes from the shipped space):
    v_x = ±0.2 m/s for 2 s from standing, flat floor, no noise; mean v_x over the last second within
    0.1 m/s of the command, body never tips; at least three designs."""
    from learn.walkcheck import WalkCheck, check_walking, format_table, training_legs

    contract = json.loads((SHIPPED_DIR / "contract.json").read_text())
    assert contract["observation"]["size"] == 37
    results = check_walking(SHIPPED_DIR, training_legs(contract), WalkCheck(0.2, 2.0, 0.1))
    assert sum(r["walks"] for r in results) >= 3, format_table(results, WalkCheck())
