"""Evaluate a policy on every design: feasible command cells, tracking score and cost of transport.

Protocol (paper section 6.1): per design, a flood fill over command cells (i, j) (v_x = 0.2·i m/s,
w_z = 0.2·j rad/s) from (0, 0) to its four neighbours, no reflections. A cell's episodes last 2 s
from standing with the command uniform inside the cell, the training randomisation, noise and
latency, and the deterministic action. An episode's score is the weighted velocity-tracking reward
averaged over the steady state (after 1 s), 0 if it terminated; its COT is the mean positive
mechanical power / (m·g·|mean v_x|) over the steady state. A cell is feasible when its mean score
exceeds r_th; only then are its neighbours queued.

How it runs: `CellScheduler` (no env) holds every design's flood fill and the episodes of each open
cell; one batched `LocomotionEnv` per worker is kept full of (design, cell, episode) work through
the env's `episode_planner` hook, and the policy runs on the whole batch at once. Each episode's
randomisation, command and noise come from a seed of (seed, design, cell, episode index) alone,
and a cell is decided from its first episodes in index order, so results do not depend on the
batch size, the worker count, the order episodes finish in, or Ray. Early stopping
(curate.sequential) decides most cells well before the full mode's 100 episodes. The feasible cells
with v_x != 0 then refine their COTs together, once their design's flood fill is complete: those
that count in m_COT (kept: their reflections feasible too) take more episodes, the noisiest first,
until the standard error of m_COT is at most `cot_rel_error` of it. Decided cells
are appended to a journal (fsync'd) as they come; `resume=True` starts from the journal and ends
with the same `eval_cells.csv`.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterable, Sequence

import numpy as np

from laminate.errors import InputError
from laminate.fileio import atomic_write, ensure_writable_dir, read_journal

from .cells import VX_STEP_MPS, WZ_STEP_RADPS, CellResult, write_cells
from .sequential import Decision, SequentialTest, decide, tracking_threshold

JOURNAL = "eval_journal.jsonl"
CELLS = "eval_cells.csv"
EPISODES = "eval_episodes.jsonl"  # optional: every decided cell's per-episode values (record_episodes=True)
SUMMARY = "summary.json"
EXTRA_COLUMNS = ("score_std", "score_min", "falls", "mean_vx_mps", "mean_wz_radps", "vx_error_mps",
                 "wz_error_radps", "power_w", "torque_nm", "early")
_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1))


def _cell_range(name: str, value) -> tuple[int, int]:
    try:
        lo, hi = (int(v) for v in value)
        ok = all(float(v) == int(v) for v in value)
    except (TypeError, ValueError):
        ok = False
    if not ok or not lo <= 0 <= hi:
        raise InputError(f"{name}: expected two whole numbers MIN MAX with MIN <= 0 <= MAX (the flood fill starts "
                         f"at cell 0), got {value!r}")
    if hi - lo > 100:
        raise InputError(f"{name}: at most 101 cells, got {lo}..{hi}")
    return lo, hi


@dataclass(frozen=True)
class EvalSettings:
    """What decides the result (`vx_cells`..`steady_from_s`) and how it runs (`num_envs`, `chunk`)."""

    vx_cells: tuple[int, int] = (-4, 4)
    wz_cells: tuple[int, int] = (-2, 2)
    episodes: int = 100  # full mode: every cell; early stopping: never more than this either
    full: bool = False
    min_episodes: int = 6
    max_episodes: int = 100  # early stopping: a cell the test has not decided by then is decided by its mean
    alpha: float = 0.05
    agree_z: float = 2.5  # early stopping: also stop once the full mode's decision is predicted (0 = off)
    seed: int = 0
    episode_s: float = 2.0
    steady_from_s: float = 1.0
    num_envs: int = 128
    chunk: int = 4  # episodes a still-undecided cell asks for at a time after its first min_episodes
    cot_rel_error: float = 0.01  # early stopping: kept moving cells run on until m_COT's standard error is this share of it

    def __post_init__(self):
        object.__setattr__(self, "vx_cells", _cell_range("--vx-cells", self.vx_cells))
        object.__setattr__(self, "wz_cells", _cell_range("--wz-cells", self.wz_cells))
        for name, lo, hi in (("episodes", 1, 100), ("min_episodes", 1, 100), ("max_episodes", 1, 100),
                             ("num_envs", 1, 100000), ("chunk", 1, 100)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise InputError(f"--{name.replace('_', '-')}: expected a whole number in {lo}..{hi}, got {v!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InputError(f"--seed: expected a whole number >= 0, got {self.seed!r}")
        if not (isinstance(self.agree_z, (int, float)) and 0.0 <= self.agree_z <= 10.0):
            raise InputError(f"--agree-z: expected a number in [0, 10] (0 = off), got {self.agree_z!r}")
        if not (isinstance(self.alpha, (int, float)) and 0.0 < self.alpha < 0.5):
            raise InputError(f"--alpha: expected a number in (0, 0.5), got {self.alpha!r}")
        if not (isinstance(self.cot_rel_error, (int, float)) and 0.0 <= self.cot_rel_error < 1.0):
            raise InputError(f"--cot-error: expected a number in [0, 1), got {self.cot_rel_error!r}")
        if not (0.0 < self.steady_from_s < self.episode_s):
            raise InputError(f"steady_from_s: must lie in (0, episode_s = {self.episode_s:g}), got {self.steady_from_s!r}")

    def test(self, weight: float = 2.0) -> SequentialTest:
        threshold = tracking_threshold(weight, VX_STEP_MPS, WZ_STEP_RADPS)
        if self.full:
            return SequentialTest.full(self.episodes, threshold=threshold, high=weight)
        cap = min(self.max_episodes, self.episodes)
        return SequentialTest(threshold=threshold, high=weight, alpha=self.alpha,
                              min_episodes=min(self.min_episodes, cap), max_episodes=cap,
                              agree_z=float(self.agree_z), full_episodes=self.episodes)

    def result_key(self) -> dict:
        """The settings the cells depend on (checked on --resume)."""
        d = asdict(self)
        early_only = ("min_episodes", "max_episodes", "alpha", "agree_z", "cot_rel_error")  # full mode ignores them
        for k in ("num_envs", "chunk") + (early_only if self.full else ()):
            d.pop(k)
        d["vx_cells"], d["wz_cells"] = list(self.vx_cells), list(self.wz_cells)
        return d


# --- policy and designs as plain data (they travel to worker processes and Ray) -----------------

@dataclass(frozen=True)
class Policy:
    """An exported policy: its ONNX bytes and contract (design normalisation, latency, ...)."""

    onnx: bytes
    contract: dict
    source: str = ""

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.onnx).hexdigest()

    @property
    def norm_bounds(self) -> tuple[tuple, tuple]:
        d = self.contract.get("design", {})
        return tuple(d["min"]), tuple(d["max"])


def load_policy(source: str) -> Policy:
    """`shipped`, an exported policy folder, or a checkpoint / run folder (exported to a temporary folder)."""
    import tempfile

    from learn.play import policy_folder
    from learn.runner import load_contract

    src = str(source)
    path = Path(src)
    if src != "shipped" and not path.exists():
        raise InputError(f"POLICY: {src} does not exist (expected an exported policy folder, a checkpoint or 'shipped')")
    if path.is_dir() and not (path / "contract.json").exists() and not any(path.glob("*.pt")):
        raise InputError(f"POLICY: {src} is a folder without contract.json (not an exported policy or a run folder)")
    with tempfile.TemporaryDirectory() as tmp:
        folder = policy_folder(src, Path(tmp))
        contract = load_contract(folder)
        onnx_path = folder / contract["policy"]["onnx"]
        try:
            onnx = onnx_path.read_bytes()
        except OSError as e:
            raise InputError(f"POLICY: cannot read {onnx_path} ({e.strerror or e})") from None
    design = contract.get("design", {})
    if len(design.get("min", [])) != 5 or len(design.get("max", [])) != 5:
        raise InputError(f"POLICY: {src}: its contract has no design normalisation (design.min / design.max)")
    return Policy(onnx=onnx, contract=contract, source=src)


def design_pairs(spec: str) -> list[tuple[tuple, tuple]]:
    """(design vector, shape vector) of every leg of SPEC (`space`, `space:N`, a designs CSV)."""
    from simulate.designs import DesignSet

    if not str(spec).strip():
        raise InputError("--designs: empty; expected 'space', 'space:N' or a designs CSV")
    ds = DesignSet.from_spec(spec)
    pairs = [(tuple(float(x) for x in leg.design.as_array()), tuple(float(x) for x in leg.shape.as_array()))
             for leg in ds.legs]
    seen = set()
    unique = []
    for p in pairs:
        if p[0] not in seen:
            seen.add(p[0])
            unique.append(p)
    return unique


def source_fingerprint(packages: Sequence[str]) -> str:
    """sha256 of the source and data files of `packages`: what the simulated robot is made from, so a
    journal of one version of the leg model and MuJoCo robot is never continued by another."""
    import importlib.util

    h = hashlib.sha256()
    for name in packages:
        spec = importlib.util.find_spec(name)
        root = Path(next(iter(spec.submodule_search_locations)))
        for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
            h.update(str(path.relative_to(root.parent)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def episode_seeds(seed: int, design: Sequence[float], cell: tuple[int, int], episodes: np.ndarray) -> np.ndarray:
    """(k, 2) uint64 seeds (env streams, command) of episodes of (design, cell): from these values alone."""
    ints = [int(round(float(v) * 1e9)) for v in design]
    base = [int(seed), *ints, int(cell[0]) + 1000, int(cell[1]) + 1000]
    return np.array([np.random.SeedSequence(base + [int(k)]).generate_state(2, np.uint64) for k in episodes],
                    dtype=np.uint64).reshape(-1, 2)


# --- the flood fill and the episodes of open cells (no env) -------------------------------------

@dataclass
class _Cell:
    records: dict = field(default_factory=dict)  # episode index -> per-episode values
    launched: int = 0  # episode indices 0..launched-1 handed out
    wanted: int = 0  # episodes this cell asks for before it is tested (or, refining, its COT) again
    decision: Decision | None = None  # set once feasibility is decided; the cell may still refine its COT

    def contiguous(self) -> int:
        """How many of episodes 0, 1, ... have finished, without a gap."""
        n = 0
        while n in self.records:
            n += 1
        return n


class CellScheduler:
    """Every design's flood fill over command cells, and which episode to run next.

    `next_work()` hands out (design index, cell, episode index): first the episodes an open cell
    needs (its first min_episodes, then `chunk` more at a time while undecided), oldest cell first;
    when no cell needs one, a spare episode for an undecided cell (so a batch never idles while
    work remains; a cell's decision only ever uses its first episodes in index order).
    `record()` takes a finished episode and returns the cells it decided.
    """

    def __init__(self, designs: Sequence[tuple], settings: EvalSettings, test: SequentialTest,
                 done: dict | None = None, keep_episodes: bool = False):
        self.designs = [tuple(d) for d in designs]
        self.keep_episodes = keep_episodes
        self.episode_log: list = []  # (design index, cell, records tested) of decided cells, if keep_episodes
        self.settings, self.test = settings, test
        self.decided: list[dict] = [dict() for _ in self.designs]  # (i, j) -> CellResult
        self.open: dict[tuple, _Cell] = {}  # (design index, i, j) -> state
        self._order: deque = deque()  # open cells, oldest first
        self._open_keys: list[set] = [set() for _ in self.designs]  # each design's open cells
        self.episodes_run = 0
        done = done or {}
        for d, design in enumerate(self.designs):
            for c in (done.get(design) or {}).values():
                self.decided[d][c.cell] = c
            self._open_frontier(d)

    def _in_grid(self, i: int, j: int) -> bool:
        (a, b), (c, e) = self.settings.vx_cells, self.settings.wz_cells
        return a <= i <= b and c <= j <= e

    def _open_frontier(self, d: int) -> None:
        """Open (0, 0) and every undecided neighbour of a feasible cell (a fresh start or a resume)."""
        seeds = [(0, 0)] + [(i + di, j + dj) for (i, j), c in self.decided[d].items() if c.feasible
                            for di, dj in _NEIGHBOURS]
        for cell in seeds:
            self._open(d, cell)

    def _open(self, d: int, cell: tuple[int, int]) -> None:
        key = (d, *cell)
        if not self._in_grid(*cell) or cell in self.decided[d] or key in self.open:
            return
        self.open[key] = _Cell(wanted=self.test.min_episodes)
        self._open_keys[d].add(key)
        self._order.append(key)

    @property
    def finished(self) -> bool:
        return not self.open

    @property
    def designs_done(self) -> int:
        return sum(not keys for keys in self._open_keys)

    def next_work(self):
        for spare in (False, True):
            for key in self._order:
                c = self.open[key]
                limit = self.test.max_episodes if spare else c.wanted
                if c.launched < limit:
                    c.launched += 1
                    return key[0], (key[1], key[2]), c.launched - 1
        return None

    def record(self, d: int, cell: tuple[int, int], k: int, values: dict) -> list[CellResult]:
        key = (d, *cell)
        c = self.open.get(key)
        if c is None:  # a spare episode of a cell already decided
            return []
        self.episodes_run += 1
        c.records[k] = values
        n = c.contiguous()
        if n < c.wanted and n < self.test.max_episodes:
            return []
        if c.decision is not None:  # a cell refining its COT got the episodes it asked for
            return self._settle(d)
        decision = decide([c.records[e]["score"] for e in range(n)], self.test)
        if decision is None:
            c.wanted = min(max(c.wanted, n) + self.settings.chunk, self.test.max_episodes)
            return []
        c.decision, c.wanted = decision, decision.episodes
        refine = decision.feasible and cell[0] != 0 and self.test.early and self.settings.cot_rel_error > 0
        done = [] if refine else [self._close(key)]
        if decision.feasible:
            for di, dj in _NEIGHBOURS:
                self._open(d, (cell[0] + di, cell[1] + dj))
        return done + self._settle(d)

    def _close(self, key: tuple) -> CellResult:
        """Take a decided cell out of the open ones, with its row from its first `wanted` episodes."""
        c = self.open.pop(key)
        d, cell = key[0], (key[1], key[2])
        result = cell_result(self.designs[d], cell, [c.records[e] for e in range(c.wanted)], c.decision.feasible,
                             c.decision.early)
        if self.keep_episodes:
            self.episode_log.append((d, cell, [c.records[e] for e in range(c.contiguous())]))
        self._order.remove(key)
        self._open_keys[d].discard(key)
        self.decided[d][cell] = result
        return result

    def _settle(self, d: int) -> list[CellResult]:
        """Once design d's flood fill is complete and its refining cells (feasible, v_x != 0) have the
        episodes they asked for: if its m_COT (the mean COT of its kept moving cells) has a standard error
        above cot_rel_error of itself, ask the cells that contribute most for `chunk` more episodes;
        otherwise close them all. Decided from episode values alone, so resumes and batch layouts agree."""
        mine = [(key, self.open[key]) for key in sorted(self._open_keys[d])]
        if any(c.decision is None or c.contiguous() < c.wanted for _, c in mine):
            return []
        feasible = {cell for cell, r in self.decided[d].items() if r.feasible} | {(k[1], k[2]) for k, _ in mine}
        kept = lambda i, j: all(x in feasible for x in ((-i, j), (i, -j), (-i, -j)))  # noqa: E731
        counted = [(key, c) for key, c in mine if kept(key[1], key[2])]
        done = [self._close(key) for key, c in mine if not kept(key[1], key[2])]
        # cells journalled before a resume hold no episodes: their COT is final (variance 0)
        final = [r.cot for cell, r in self.decided[d].items() if cell[0] != 0 and math.isfinite(r.cot)
                 and kept(*cell)]
        while counted and all(c.contiguous() >= c.wanted for _, c in counted):  # spares may already be there
            if not self._refine(counted, final):
                return done + [self._close(key) for key, _ in counted]
        return done

    def _refine(self, counted: list, final: list) -> bool:
        """Raise `wanted` of the cells whose COT means are noisiest if m_COT is not yet precise enough;
        False when it is (or no cell may take more)."""
        mean_cot, var_of_mean = [], []
        for key, c in counted:
            x = np.array([c.records[e]["cot"] for e in range(c.wanted) if not c.records[e]["fell"]], dtype=float)
            x = x[np.isfinite(x)]
            mean_cot.append(x.mean() if x.size else math.nan)
            var_of_mean.append(x.var(ddof=1) / x.size if x.size >= 2 else math.inf)
        cots = np.array(mean_cot + final)
        m = float(np.nanmean(cots)) if np.isfinite(cots).any() else math.nan
        var_m = np.array(var_of_mean)
        budget = (self.settings.cot_rel_error * m * len(cots)) ** 2  # allowed Σ var of the cell means
        room = np.array([c.wanted < self.test.max_episodes for _, c in counted])
        if not math.isfinite(m) or var_m.sum() <= budget or not room.any():
            return False
        more = room & (var_m > budget / len(counted))
        if not more.any():
            more = room & (var_m == var_m[room].max())
        for (key, c), grow in zip(counted, more):
            if grow:
                c.wanted = min(c.wanted + self.settings.chunk, self.test.max_episodes)
        return True


def cell_result(design: tuple, cell: tuple[int, int], records: Sequence[dict], feasible: bool,
                early: bool) -> CellResult:
    """The cell's row from its episodes' values (score, cot, fell, vx, wz, errors, power, torque)."""
    def col(name):
        return np.array([r[name] for r in records], dtype=float)

    score = col("score")
    fell = col("fell") > 0
    standing = ~fell

    def mean_standing(name):
        v = col(name)[standing]
        v = v[np.isfinite(v)]
        return float(v.mean()) if v.size else math.nan

    cot = mean_standing("cot") if cell[0] != 0 else math.nan
    extra = {"score_std": float(score.std()), "score_min": float(score.min()), "falls": float(fell.sum()),
             "mean_vx_mps": mean_standing("vx"), "mean_wz_radps": mean_standing("wz"),
             "vx_error_mps": mean_standing("vx_error"), "wz_error_radps": mean_standing("wz_error"),
             "power_w": mean_standing("power"), "torque_nm": mean_standing("torque"), "early": float(early)}
    return CellResult(design=tuple(float(x) for x in design), vx_cell=int(cell[0]), wz_cell=int(cell[1]),
                      episodes=len(records), score=float(score.mean()), cot=cot, feasible=bool(feasible),
                      extra=extra)


# --- the batched evaluation of a group of designs in one env ------------------------------------

@dataclass
class LoopStats:
    policy_steps: int = 0  # env rows stepped (every row of every batch step)
    episodes: int = 0  # episodes that counted (not spare, not idle)
    wall_s: float = 0.0
    policy_s: float = 0.0
    env_s: float = 0.0

    def add(self, other: "LoopStats") -> None:
        for k in ("policy_steps", "episodes", "wall_s", "policy_s", "env_s"):
            setattr(self, k, getattr(self, k) + getattr(other, k))


def _episode_values(steady: dict, j: int, terminated: bool, weight: float, mass_kg: float, g: float) -> dict:
    vx = float(steady["vx"][j])
    power = float(steady["power"][j])
    with np.errstate(divide="ignore", invalid="ignore"):
        cot = power / (mass_kg * g * abs(vx)) if (not terminated and abs(vx) > 0) else math.nan
    return {"score": weight * float(steady["tracking"][j]), "cot": cot, "fell": float(terminated), "vx": vx,
            "wz": float(steady["wz"][j]), "vx_error": float(steady["vx_error"][j]),
            "wz_error": float(steady["wz_error"][j]), "power": power, "torque": float(steady["torque"][j])}


def evaluate_group(pairs: Sequence[tuple], policy: Policy, settings: EvalSettings, done: dict | None = None,
                   on_cells: Callable[[list], None] | None = None, progress: Callable | None = None,
                   threads: int = 0, num_envs: int | None = None, stats: LoopStats | None = None,
                   on_episodes: Callable[[list], None] | None = None) -> list:
    """Evaluate designs `pairs` ((design, shape) vectors) in one batched env; returns the decided cells
    (those from `done` excluded), handing them to `on_cells` as they are decided (and, if given,
    their per-episode values to `on_episodes` as `episode_entry` dicts)."""
    import mujoco
    import onnxruntime as ort

    from simulate.designs import DesignSet
    from simulate.env import EnvConfig, EpisodePlan, LocomotionEnv

    stats = LoopStats() if stats is None else stats
    designs = [tuple(p[0]) for p in pairs]
    config = EnvConfig(num_envs=num_envs or settings.num_envs, episode_s=settings.episode_s, threads=threads)
    weight = float(config.rewards.velocity_tracking)  # scores lie in [0, weight]
    sched = CellScheduler(designs, settings, settings.test(weight), done, keep_episodes=on_episodes is not None)
    if sched.finished:
        return []
    lo, hi = policy.norm_bounds
    ds = DesignSet.from_pairs(pairs, norm_min=lo, norm_max=hi)
    env = LocomotionEnv(ds, config, seed=settings.seed)
    env.steady_start_step = int(round(settings.steady_from_s / config.control_dt))
    masses = [float(mujoco.mj_getTotalmass(m)) for m in env.base_models]
    g = float(np.linalg.norm(env.base_models[0].opt.gravity))
    opts = ort.SessionOptions()  # one thread: a row's action then does not depend on its place in the batch
    opts.intra_op_num_threads = opts.inter_op_num_threads = 1
    session = ort.InferenceSession(policy.onnx, opts, providers=["CPUExecutionProvider"])
    n = config.num_envs
    running: list = [None] * n  # env row -> (design, cell, k) of its episode (None: idle filler)
    ended: list = [None] * n  # the same for the episode that just ended in that row
    step_vx, step_wz = VX_STEP_MPS, WZ_STEP_RADPS

    def planner(ids: np.ndarray) -> EpisodePlan:
        k = len(ids)
        dids, cmds, cells, seeds = np.zeros(k, np.int64), np.zeros((k, 2)), np.zeros((k, 2), np.int64), np.zeros(k, np.uint64)
        for r, row in enumerate(ids):
            ended[row] = running[row]
            work = sched.next_work()
            running[row] = work
            if work is None:
                continue  # idle: design 0, cell (0, 0), seed 0; its result is dropped
            d, cell, e = work
            s_env, s_cmd = episode_seeds(settings.seed, designs[d], cell, [e])[0]
            u = np.random.default_rng(int(s_cmd)).uniform(-0.5, 0.5, 2)
            dids[r], cells[r], seeds[r] = d, cell, s_env
            cmds[r] = ((cell[0] + u[0]) * step_vx, (cell[1] + u[1]) * step_wz)
        return EpisodePlan(dids, cmds, cells, seeds)

    env.episode_planner = planner
    decided_all: list = []
    t0 = time.perf_counter()
    try:
        obs, _ = env.reset(seed=settings.seed)
        while not sched.finished:
            ta = time.perf_counter()
            actions = np.clip(session.run(["action"], {"obs": obs})[0], -1.0, 1.0)
            tb = time.perf_counter()
            obs, _, terminated, _, info = env.step(actions)
            stats.policy_s += tb - ta
            stats.env_s += time.perf_counter() - tb
            stats.policy_steps += n
            ep = info["episodes"]
            new = []
            for j, row in enumerate(ep["env_ids"]):
                work = ended[row]
                if work is None:
                    continue
                d, cell, e = work
                values = _episode_values(ep["steady"], j, bool(ep["terminated"][j]), weight, masses[d], g)
                before = sched.episodes_run
                new += sched.record(d, cell, e, values)
                stats.episodes += sched.episodes_run - before
            if new:
                decided_all += new
                if sched.episode_log:
                    on_episodes([episode_entry(designs[d], cell, recs) for d, cell, recs in sched.episode_log])
                    sched.episode_log.clear()
                if on_cells is not None:
                    on_cells(new)
            if progress is not None:
                progress(sched, stats)
    finally:
        stats.wall_s += time.perf_counter() - t0
        env.close()
    return decided_all


# --- journal, workers, Ray, the whole run --------------------------------------------------------

def episode_entry(design: tuple, cell: tuple[int, int], records: Sequence[dict]) -> dict:
    """One line of eval_episodes.jsonl: a decided cell's per-episode values in episode order (the
    episodes its decision looked at), each field a list; nan (COT of a fall, standing) as null."""
    fields = records[0].keys() if records else ()
    return {"design": [float(x) for x in design], "cell": [int(cell[0]), int(cell[1])],
            **{f: [None if not math.isfinite(r[f]) else float(r[f]) for r in records] for f in fields}}


def read_episodes(path: str | Path) -> list[dict]:
    """The entries of an eval_episodes.jsonl (a torn last line dropped); null values back to nan."""
    entries, _ = read_journal(Path(path))
    out = []
    for e in entries:
        out.append({k: (v if k in ("design", "cell") else [math.nan if x is None else x for x in v])
                    for k, v in e.items()})
    return out

def _cell_to_json(c: CellResult) -> dict:
    return {"design": list(c.design), "cell": [c.vx_cell, c.wz_cell], "episodes": c.episodes, "score": c.score,
            "cot": c.cot, "feasible": c.feasible, "extra": dict(c.extra)}


def _cell_from_json(e: dict) -> CellResult:
    return CellResult(design=tuple(e["design"]), vx_cell=int(e["cell"][0]), wz_cell=int(e["cell"][1]),
                      episodes=int(e["episodes"]), score=float(e["score"]), cot=float(e["cot"]),
                      feasible=bool(e["feasible"]), extra=dict(e["extra"]))


class CellJournal:
    """Append-only JSON lines: a header (what the cells depend on), then one line per append (the cells
    decided together); each append is flushed and fsync'd; a torn last line (a kill mid-write) is
    dropped on open."""

    def __init__(self, path: Path, header: dict, resume: bool):
        self.path = path
        self.cells: list[CellResult] = []
        if path.exists() and not resume:
            raise InputError(f"--out: {path.parent} already holds an evaluation ({path.name}); add --resume to "
                             "continue it or pick a new folder")
        entries, good = read_journal(path)
        if entries and entries[0].get("kind") == "header":
            if entries[0]["settings"] != json.loads(json.dumps(header)):
                raise InputError(f"--resume: {path.parent} was evaluated with other settings, policy or designs "
                                 f"({path.name}); use the same ones or pick a new folder")
            self.cells = [_cell_from_json(c) for e in entries[1:]  # "cell": one per line, as journals once were
                          for c in (e["cells"] if e.get("kind") == "cells" else [e] if e.get("kind") == "cell" else [])]
        else:
            good = 0
        self._fh = open(path, "r+b" if path.exists() else "wb")
        self._fh.truncate(good)
        self._fh.seek(good)
        if good == 0:
            self._write([{"kind": "header", "settings": header}])

    def _write(self, entries: list[dict]) -> None:
        self._fh.write(b"".join(json.dumps(e).encode() + b"\n" for e in entries))
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def append(self, cells: Iterable[CellResult]) -> None:
        """Cells decided together (e.g. a design's refined cells) go in as one line: all or none survive."""
        cells = list(cells)
        if cells:
            self._write([{"kind": "cells", "cells": [_cell_to_json(c) for c in cells]}])
            self.cells += cells

    def close(self) -> None:
        self._fh.close()


def replay_episodes(designs: Sequence[tuple], settings: EvalSettings, entries: Iterable[dict],
                    weight: float = 2.0) -> tuple[list, int]:
    """The cells `settings` decides from recorded episodes (eval_episodes.jsonl entries of a full-mode
    run: every cell's first episodes), with no physics: an episode is the same whatever the mode, so
    this is what an evaluation with `settings` gives, as long as it asks only for recorded episodes.
    Returns the cells (design order, then decision order) and how many episodes it asked for that
    were not recorded (taken as falls, score 0: the full mode never reached that cell)."""
    data = {}
    for e in entries:
        fields = [k for k in e if k not in ("design", "cell")]
        data[(tuple(e["design"]), tuple(e["cell"]))] = [{f: float(e[f][k]) for f in fields}
                                                        for k in range(len(e["score"]))]
    fell = {"score": 0.0, "cot": math.nan, "fell": 1.0, "vx": 0.0, "wz": 0.0, "vx_error": math.nan,
            "wz_error": math.nan, "power": math.nan, "torque": math.nan}
    cells, missing = [], 0
    test = settings.test(weight)
    for design in designs:
        design = tuple(float(x) for x in design)
        sched = CellScheduler([design], settings, test)
        while not sched.finished:
            for d, cell, k in list(iter(sched.next_work, None)):
                recs = data.get((design, cell), [])
                missing += k >= len(recs)
                cells += sched.record(d, cell, k, recs[k] if k < len(recs) else fell)
    return cells, missing


class EpisodeLog:
    """eval_episodes.jsonl, appended to as cells are decided (flushed; a torn last line dropped on open)."""

    def __init__(self, path: Path):
        _, good = read_journal(path)
        self._fh = open(path, "r+b" if path.exists() else "wb")
        self._fh.truncate(good)
        self._fh.seek(good)

    def append(self, entries: list[dict]) -> None:
        self._fh.write(b"".join(json.dumps(e).encode() + b"\n" for e in entries))
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


def _group_task(args):
    """One worker's share: evaluate a group of designs, return its new cells (as JSON), loop stats,
    its designs and (if asked) the cells' per-episode entries."""
    pairs, policy, settings, done_json, threads, num_envs, keep = args
    done = {}
    for e in done_json:
        c = _cell_from_json(e)
        done.setdefault(tuple(c.design), {})[c.cell] = c
    stats = LoopStats()
    episodes: list = []
    cells = evaluate_group(pairs, policy, settings, done, threads=threads, num_envs=num_envs, stats=stats,
                           on_episodes=episodes.extend if keep else None)
    return [_cell_to_json(c) for c in cells], asdict(stats), [p[0] for p in pairs], episodes


@dataclass(frozen=True)
class EvalResult:
    cells: list  # every decided cell, in design order then (i, j)
    designs: list
    stats: LoopStats
    from_journal: int
    wall_s: float


class _Progress:
    """Designs done, cells decided, episodes/s and ETA on a laminate.progress line (redrawn every
    `every_s` on a terminal; in a log, a line per 10 % or per minute). The ETA is from decided cells
    as soon as there are some: `cells_expected` (set by the caller when it knows the flood fills'
    frontiers) is the cells the evaluation will decide in all, projected; else it is from designs done."""

    def __init__(self, total_designs: int, stream=None, every_s: float = 2.0):
        from laminate.progress import ProgressLine

        self.total = total_designs
        self.line = None if stream is None else ProgressLine(stream, every_s)
        self.t0 = time.perf_counter()
        self.designs_done = self.cells = self.episodes = 0
        self.base_designs = self.base_cells = 0
        self.cells_expected = 0

    def fraction(self) -> float:
        if self.cells_expected > 0:
            return min(self.cells / self.cells_expected, 1.0)
        return self.designs_done / max(self.total, 1)

    def show(self, final: bool = False) -> None:
        from laminate.progress import eta_seconds, format_seconds

        fraction = self.fraction()
        if self.line is None or not (final or self.line.due(fraction)):
            return
        el = max(time.perf_counter() - self.t0, 1e-9)
        done = self.designs_done
        if self.cells_expected > 0:
            new = self.cells - self.base_cells
            left = eta_seconds(new, new + max(self.cells_expected - self.cells, 0), el)
        else:
            new = done - self.base_designs
            left = eta_seconds(new, new + self.total - done, el)
        eta = "0 s" if final else "?" if left is None else format_seconds(left)
        self.line.show(f"eval: designs {done}/{self.total} | cells decided {self.cells} | "
                       f"{self.episodes / el:6.1f} episodes/s | ETA {eta}", final=final, fraction=fraction)


def evaluate(pairs: Sequence[tuple], policy: Policy, out_dir: str | Path, settings: EvalSettings = EvalSettings(),
             workers: int = 1, ray_address: str | None = None, resume: bool = False, progress_stream=sys.stderr,
             threads: int = 0, record_episodes: bool = False) -> EvalResult:
    """Evaluate every design of `pairs` into `out_dir`: eval_journal.jsonl, eval_cells.csv, summary.json;
    with `record_episodes` also eval_episodes.jsonl, the per-episode values of every cell decided in
    this run (for studying stopping rules offline; cells taken from the journal have none)."""
    pairs = [(tuple(map(float, d)), tuple(map(float, s))) for d, s in pairs]
    if not pairs:
        raise InputError("--designs: the design set is empty")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InputError(f"--workers: expected a whole number >= 1, got {workers!r}")
    out = ensure_writable_dir(out_dir)
    designs = [p[0] for p in pairs]
    header = {"result": settings.result_key(), "policy_sha256": policy.sha256,
              "legs_sha256": hashlib.sha256(json.dumps(pairs).encode()).hexdigest(),  # designs and shapes
              "model_sha256": source_fingerprint(("laminate", "simulate"))}
    journal = CellJournal(out / JOURNAL, header, resume)
    episode_log = EpisodeLog(out / EPISODES) if record_episodes else None
    from_journal = len(journal.cells)
    done: dict = {}
    for c in journal.cells:
        done.setdefault(tuple(c.design), {})[c.cell] = c
    prog = _Progress(len(pairs), progress_stream)
    stats = LoopStats()
    t0 = time.perf_counter()
    try:
        if workers == 1 and ray_address is None:
            base_done = _count_done(designs, done, settings)
            prog.designs_done = prog.base_designs = base_done
            prog.cells = prog.base_cells = from_journal

            def show(sched: CellScheduler, st: LoopStats):
                prog.designs_done = sched.designs_done
                prog.episodes = st.episodes
                prog.cells_expected = expected_cells(sched)
                prog.show()

            def on_cells(cells):
                journal.append(cells)
                prog.cells += len(cells)

            evaluate_group(pairs, policy, settings, done, on_cells=on_cells, progress=show, threads=threads,
                           stats=stats, on_episodes=episode_log.append if episode_log else None)
        else:
            _run_spread(pairs, policy, settings, done, journal, workers, ray_address, prog, stats, episode_log)
    finally:
        journal.close()
        if episode_log is not None:
            episode_log.close()
    prog.designs_done = len(pairs)
    prog.show(final=True)
    order = {d: k for k, d in enumerate(designs)}
    cells = sorted(journal.cells, key=lambda c: (order.get(tuple(c.design), len(order)), c.vx_cell, c.wz_cell))
    wall = time.perf_counter() - t0
    write_cells(out / CELLS, cells, list(EXTRA_COLUMNS))
    result = EvalResult(cells=cells, designs=designs, stats=stats, from_journal=from_journal, wall_s=wall)
    atomic_write(out / SUMMARY, json.dumps(summary(result, settings, policy), indent=1, allow_nan=False) + "\n")
    return result


def expected_cells(sched: CellScheduler) -> int:
    """The cells the evaluation will decide in all, projected: a finished design's decided cells, an
    unfinished one's decided and open cells, or the finished designs' mean if that is more."""
    counts = [len(sched.decided[d]) + len(sched._open_keys[d]) for d in range(len(sched.designs))]
    finished = [n for d, n in enumerate(counts) if not sched._open_keys[d]]
    mean = sum(finished) / len(finished) if finished else 0.0
    return int(round(sum(n if not sched._open_keys[d] else max(n, mean) for d, n in enumerate(counts))))


def _count_done(designs, done, settings) -> int:
    test = settings.test()
    return sum(CellScheduler([d], settings, test, done).finished for d in designs)


def _run_spread(pairs, policy, settings, done, journal, workers, ray_address, prog, stats, episode_log=None) -> None:
    """Designs spread over worker processes or a Ray cluster in groups; each group's cells journalled
    when it finishes."""
    cpu = os.cpu_count() or 1
    if ray_address is not None:
        try:
            import ray
        except ImportError:
            raise InputError("--ray: Ray is not installed (pip install ray)") from None
        if not ray.is_initialized():
            kw = {"include_dashboard": False, "log_to_driver": False}
            try:
                ray.init(**kw) if ray_address in ("local", "") else ray.init(address=ray_address, **kw)
            except (ConnectionError, ValueError, RuntimeError) as e:
                raise InputError(f"--ray: cannot connect to {ray_address!r} ({str(e).splitlines()[0]})") from None
        workers = max(workers, int(ray.cluster_resources().get("CPU", 1)))
    groups_n = min(len(pairs), workers * 4)
    threads = 1 if ray_address is not None else max(1, cpu // workers)
    envs = max(8, settings.num_envs // workers)  # the batch is shared out, not multiplied
    tasks = []
    for g in range(groups_n):
        gp = pairs[g::groups_n]
        gd = [_cell_to_json(c) for p in gp for c in (done.get(p[0]) or {}).values()]
        tasks.append((gp, policy, settings, gd, threads, envs, episode_log is not None))
    prog.designs_done = prog.base_designs = _count_done([p[0] for p in pairs], done, settings)
    prog.cells = len(journal.cells)

    def handle(res):
        cells_json, st, gdesigns, episodes = res
        cells = [_cell_from_json(e) for e in cells_json]
        if episode_log is not None:
            episode_log.append(episodes)
        journal.append(cells)
        stats.add(LoopStats(**st))
        prog.cells += len(cells)
        prog.episodes = stats.episodes
        prog.designs_done += sum(1 for d in gdesigns if tuple(d) not in before)
        prog.show()

    before = {p[0] for p in pairs if CellScheduler([p[0]], settings, settings.test(), done).finished}

    if ray_address is not None:
        remote = ray.remote(_group_task)
        pending = [remote.remote(t) for t in tasks]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            handle(ray.get(ready[0]))
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn")) as pool:
        for fut in as_completed([pool.submit(_group_task, t) for t in tasks]):
            handle(fut.result())


def summary(result: EvalResult, settings: EvalSettings, policy: Policy) -> dict:
    """summary.json: settings, totals, loop rates and per design the cells, episodes and metrics."""
    from .cells import by_design
    from .metrics import compute_metrics

    groups = by_design(result.cells)
    table, _ = compute_metrics(result.cells) if result.cells else (None, [])
    per = []
    for d in result.designs:
        cells = groups.get(tuple(d), {})
        feas = [c for c in cells.values() if c.feasible]
        row = {"design": list(d), "cells": len(cells), "feasible": len(feas),
               "episodes": int(sum(c.episodes for c in cells.values())),
               "max_vx_mps": max((abs(c.vx_mps) for c in feas), default=0.0),
               "max_wz_radps": max((abs(c.wz_radps) for c in feas), default=0.0)}
        if table is not None and cells:
            k = table.index_of(d)
            for m in ("m_vx", "m_wz", "m_cot"):
                v = float(table.column(m)[k])
                row[m] = v if math.isfinite(v) else None
        per.append(row)
    st = result.stats
    n_cells = len(result.cells)
    return {
        "settings": {**settings.result_key(), "num_envs": settings.num_envs, "chunk": settings.chunk},
        "policy": {"source": policy.source, "sha256": policy.sha256},
        "designs": len(result.designs), "cells": n_cells,
        "feasible_cells": sum(c.feasible for c in result.cells),
        "episodes": int(sum(c.episodes for c in result.cells)),
        "mean_episodes_per_cell": (sum(c.episodes for c in result.cells) / n_cells) if n_cells else 0.0,
        "decided_early": int(sum(c.extra.get("early", 0) > 0 for c in result.cells)),
        "from_journal": result.from_journal, "wall_s": result.wall_s,
        "loop": {"policy_steps": st.policy_steps, "episodes_run": st.episodes,
                 "policy_steps_per_s": st.policy_steps / st.wall_s if st.wall_s > 0 else 0.0,
                 "env_s": st.env_s, "policy_s": st.policy_s},
        "per_design": per,
    }


def format_summary(summary_dict: dict, limit: int = 40) -> str:
    """A short table per design for the console."""
    lines = [f"{'design (offset, length, range, k_p, k_s)':44s} {'cells':>5s} {'feas.':>5s} {'episodes':>8s} "
             f"{'max|vx|':>7s} {'m_vx':>6s} {'m_wz':>6s} {'m_COT':>6s}"]
    per = summary_dict["per_design"]

    def f(v):
        return "  -   " if v is None else f"{v:6.2f}"

    for r in per[:limit]:
        d = "(" + ", ".join(f"{x:g}" for x in r["design"]) + ")"
        lines.append(f"{d:44s} {r['cells']:5d} {r['feasible']:5d} {r['episodes']:8d} {r['max_vx_mps']:7.2f} "
                     f"{f(r.get('m_vx'))} {f(r.get('m_wz'))} {f(r.get('m_cot'))}")
    if len(per) > limit:
        lines.append(f"... {len(per) - limit} more designs in summary.json")
    s = summary_dict
    lines.append(f"{s['designs']} designs, {s['cells']} cells ({s['feasible_cells']} feasible), {s['episodes']} "
                 f"episodes ({s['mean_episodes_per_cell']:.1f} per cell), {s['wall_s']:.0f} s")
    return "\n".join(lines)
