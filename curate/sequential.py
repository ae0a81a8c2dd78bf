"""The early-stopping test of one command cell: is the mean episode score above or below r_th?

Episode scores are bounded (the velocity-tracking reward lies in [0, weight], 0 for a fallen
robot), so the test needs no distributional assumption. It is a pair of sequential tests by
betting (Waudby-Smith & Ramdas, "Estimating means of bounded random variables by betting"):

- "feasible" wealth  K⁺ₙ = Πᵢ (1 + λ⁺ᵢ (xᵢ − r_th)),  λ⁺ᵢ in [0, c / (r_th − low)],
- "infeasible" wealth K⁻ₙ = Πᵢ (1 − λ⁻ᵢ (xᵢ − r_th)), λ⁻ᵢ in [0, c / (high − r_th)].

Each λᵢ depends only on the scores before episode i (predictable), so under "mean <= r_th" K⁺ is
a non-negative supermartingale and, by Ville's inequality, P(K⁺ ever reaches 1/α) <= α; the same
holds for K⁻ under "mean >= r_th". The test is anytime-valid: it may be looked at after every
episode and stopped whenever it decides, with the stated error probability α per side. The
bets are the growth-rate-adaptive plug-in of the paper (regularised running mean and variance).

A cell is decided early once n >= min_episodes and one wealth reaches 1/α; a cell that reaches
max_episodes undecided is decided by its plain mean (what the full mode does with 100 episodes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from laminate.errors import InputError


def tracking_threshold(weight: float = 2.0, vx_step_mps: float = 0.2, wz_step_radps: float = 0.2) -> float:
    """r_th: the tracking reward at half a cell's width off in both axes, weight·exp(−25·(Δv² + Δw²))."""
    return float(weight) * math.exp(-25.0 * ((0.5 * vx_step_mps) ** 2 + (0.5 * wz_step_radps) ** 2))


@dataclass(frozen=True)
class SequentialTest:
    """Decide "mean score > threshold" for scores in [low, high]; alpha per side; bets capped at `cap`."""

    threshold: float = tracking_threshold()
    low: float = 0.0
    high: float = 2.0
    alpha: float = 0.05
    min_episodes: int = 8
    max_episodes: int = 100
    cap: float = 0.9

    def __post_init__(self):
        for name in ("threshold", "low", "high", "alpha", "cap"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise InputError(f"sequential test {name}: expected a finite number, got {v!r}")
        if not self.low < self.threshold < self.high:
            raise InputError(f"sequential test threshold: must lie strictly inside [{self.low:g}, {self.high:g}], "
                             f"got {self.threshold:g}")
        if not 0.0 < self.alpha < 0.5:
            raise InputError(f"sequential test alpha: must be in (0, 0.5), got {self.alpha:g}")
        if not 0.0 < self.cap < 1.0:
            raise InputError(f"sequential test cap: must be in (0, 1), got {self.cap:g}")
        for name in ("min_episodes", "max_episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise InputError(f"sequential test {name}: expected a whole number >= 1, got {v!r}")
        if self.min_episodes > self.max_episodes:
            raise InputError(f"sequential test: min_episodes ({self.min_episodes}) must not exceed max_episodes "
                             f"({self.max_episodes})")
        if self.max_episodes > 100:
            raise InputError(f"sequential test max_episodes: at most 100 (the full mode's count), "
                             f"got {self.max_episodes}")

    @classmethod
    def full(cls, episodes: int = 100, threshold: float = tracking_threshold(), low: float = 0.0,
             high: float = 2.0) -> "SequentialTest":
        """No early stopping: every cell takes `episodes` episodes and is decided by its mean."""
        return cls(threshold=threshold, low=low, high=high, min_episodes=episodes, max_episodes=episodes)

    @property
    def early(self) -> bool:
        return self.min_episodes < self.max_episodes


@dataclass(frozen=True)
class Decision:
    """A cell's decision from its first `episodes` scores; `early`: by the test (not at max_episodes)."""

    episodes: int
    feasible: bool
    early: bool
    mean: float


def log_wealth(scores, test: SequentialTest) -> tuple[np.ndarray, np.ndarray]:
    """log K⁺ₙ and log K⁻ₙ after each of the scores (n = 1..len), vectorised."""
    x = np.asarray(scores, dtype=float)
    if x.ndim != 1:
        raise InputError(f"scores: expected a 1-D sequence, got shape {x.shape}")
    if x.size and (not np.all(np.isfinite(x)) or x.min() < test.low - 1e-9 or x.max() > test.high + 1e-9):
        raise InputError(f"scores: must be finite and within [{test.low:g}, {test.high:g}]")
    span = test.high - test.low
    y = np.clip((x - test.low) / span, 0.0, 1.0)  # scores on [0, 1]
    m = (test.threshold - test.low) / span
    n = y.size
    i = np.arange(1, n + 1, dtype=float)
    # regularised running mean and variance of the scores BEFORE each one (predictable)
    mean_incl = (0.5 + np.cumsum(y)) / (i + 1.0)
    mean_prev = np.concatenate([[0.5], mean_incl[:-1]])
    var_incl = (0.25 + np.cumsum((y - mean_incl) ** 2)) / (i + 1.0)
    var_prev = np.concatenate([[0.25], var_incl[:-1]])
    gap = mean_prev - m
    bet = gap / (var_prev + gap ** 2)  # growth-rate-optimal fraction for a two-point approximation
    lam_up = np.clip(bet, 0.0, test.cap / m)
    lam_down = np.clip(-bet, 0.0, test.cap / (1.0 - m))
    up = np.cumsum(np.log1p(lam_up * (y - m)))
    down = np.cumsum(np.log1p(-lam_down * (y - m)))
    return up, down


def decide(scores, test: SequentialTest) -> Decision | None:
    """The decision from the first episodes of `scores` (in episode order), or None if more are needed.

    The test looks after every episode from min_episodes on and stops at the first decision; at
    max_episodes it decides by the mean. Scores past that point are ignored.
    """
    x = np.asarray(scores, dtype=float)[: test.max_episodes]
    n = x.size
    if n < test.min_episodes:
        return None
    if test.early:
        up, down = log_wealth(x, test)
        level = math.log(1.0 / test.alpha)
        hit = np.flatnonzero(((up >= level) | (down >= level)) & (np.arange(1, n + 1) >= test.min_episodes))
        if hit.size and hit[0] + 1 < test.max_episodes:
            k = int(hit[0]) + 1
            return Decision(episodes=k, feasible=bool(up[k - 1] >= level), early=True, mean=float(x[:k].mean()))
    if n < test.max_episodes:
        return None
    mean = float(x.mean())
    return Decision(episodes=n, feasible=mean > test.threshold, early=False, mean=mean)
