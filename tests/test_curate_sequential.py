"""The early-stopping test (curate.sequential) on synthetic episode scores of known mean."""

import numpy as np
import pytest

from curate.sequential import SequentialTest, decide, log_wealth, tracking_threshold
from laminate.errors import InputError

TH = tracking_threshold()


def scores(mean, n, rng, spread=0.3):
    return np.clip(rng.normal(mean, spread, n), 0.0, 2.0)


def test_threshold_is_the_tracking_reward_half_a_cell_off():
    assert TH == pytest.approx(2 * np.exp(-25 * (0.1 ** 2 + 0.1 ** 2)))
    assert TH == pytest.approx(1.2131, abs=1e-4)


def test_clear_cells_decide_early_and_right():
    rng = np.random.default_rng(1)
    test = SequentialTest()
    for mean, feasible in ((0.3, False), (0.7, False), (1.8, True), (1.95, True)):
        for _ in range(20):
            d = decide(scores(mean, 100, rng, 0.1), test)
            assert d.feasible is feasible and d.early
            assert test.min_episodes <= d.episodes <= 30


def test_decides_like_the_full_mean():
    """Over cells of many known means, the early decision matches the 100-episode mean's."""
    rng = np.random.default_rng(2)
    test = SequentialTest()
    means = rng.uniform(0.3, 1.9, 600)
    agree, used = 0, []
    for m in means:
        x = scores(m, 100, rng)
        d = decide(x, test)
        agree += d.feasible == (x.mean() > TH)
        used.append(d.episodes)
        assert d.episodes <= 100
        assert d.mean == pytest.approx(x[:d.episodes].mean())
    assert agree / len(means) >= 0.98
    assert np.mean(used) < 60  # fewer than the full mode's 100 on average


def test_error_rate_at_the_threshold_is_at_most_alpha():
    """A cell whose true mean sits exactly at r_th is called feasible at most alpha of the time
    (anytime-valid: however late the test stops), here with two-point scores 0 or 2."""
    rng = np.random.default_rng(3)
    test = SequentialTest(alpha=0.05, max_episodes=100)
    p = TH / 2.0
    wrong = 0
    runs = 2000
    for _ in range(runs):
        x = 2.0 * (rng.random(100) < p)
        up, _ = log_wealth(x, test)
        wrong += bool((up >= np.log(1 / test.alpha)).any())
    assert wrong / runs <= test.alpha + 3 * np.sqrt(test.alpha / runs)


def test_needs_min_episodes_and_stops_by_the_mean_at_max():
    test = SequentialTest(min_episodes=8, max_episodes=40)
    assert decide([2.0] * 7, test) is None  # clear, but too few
    d = decide([2.0] * 8, test)
    assert d is not None and d.feasible and d.episodes == 8
    near = [TH + 0.01, TH - 0.0] * 20  # undecidable in 40: decided by the mean at 40
    d = decide(near, test)
    assert d.episodes == 40 and not d.early and d.feasible == (np.mean(near) > TH)
    assert decide(near[:39], test) is None


def test_full_mode_uses_every_episode():
    test = SequentialTest.full(100)
    x = np.full(100, 1.9)
    assert decide(x[:99], test) is None
    d = decide(x, test)
    assert d.episodes == 100 and d.feasible and not d.early


def test_later_scores_do_not_change_an_early_decision():
    rng = np.random.default_rng(4)
    test = SequentialTest()
    x = scores(1.8, 100, rng, 0.1)
    d = decide(x, test)
    assert decide(x[:d.episodes], test) == d
    assert decide(x[:d.episodes + 5], test) == d


@pytest.mark.parametrize("kw", [{"max_episodes": 101}, {"min_episodes": 0}, {"alpha": 0.0}, {"alpha": 0.7},
                                {"threshold": 2.5}, {"min_episodes": 50, "max_episodes": 40}, {"cap": 1.0}])
def test_bad_settings_are_input_errors(kw):
    with pytest.raises(InputError):
        SequentialTest(**kw)


def test_scores_outside_the_bound_are_rejected():
    with pytest.raises(InputError, match=r"within \[0, 2\]"):
        decide([0.5] * 7 + [2.5], SequentialTest())
    with pytest.raises(InputError):
        decide([np.nan] * 10, SequentialTest())
