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
    """v_x = ±0.2 m/s for 2 s from standing, flat floor, no noise: mean v_x over the last second within
    0.1 m/s of the command, body never tips."""
    from learn.play import robot_model
    from learn.runner import walk
    from simulate.designs import DesignSet

    contract = json.loads((SHIPPED_DIR / "contract.json").read_text())
    designs = DesignSet.example()
    checked = 0
    for leg, vector in zip(designs.legs, designs.vectors):
        if checked == 3:
            break
        model = robot_model(leg)
        for vx in (0.2, -0.2):
            r = walk(model, SHIPPED_DIR, vector, (vx, 0.0), duration_s=2.0)
            assert not r["tipped"], (vector, r)
            assert abs(r["mean_vx_mps"] - vx) <= 0.1, (vector, r)
        checked += 1
    assert checked == 3 and contract["observation"]["size"] == 37
