"""The real-world analysis of the paper (section 7): trial logs + motion capture -> Table 5 and Fig. 9.

Per trial (a 2 s run from standing at one command, `legs robot trials`):

- **Alignment.** The trial log carries the wall-clock time of its first tick (UTC); a Motive
  export carries its capture start (local time of the capture PC; `utc_offset_h` says which zone,
  default this machine's). That gives a coarse offset, good to the clocks' agreement. When the
  log holds the IMU gyro, the offset is refined by matching the gyro with the angular velocity
  from motion capture (both in the body frame) over lags within ±`max_clock_error_s`, choosing
  the lag of the highest summed correlation. A trial whose steady-state window the take does not
  cover (at least `min_coverage` of its ticks with a mocap velocity) is an error.
- **Velocities.** Body-frame v_x and w_z from motion capture (robot.mocap), sampled at the
  log's ticks; steady state from `steady_from_s` (1 s) to the end; means over it.
- **Velocity reward.** As in simulation: the mean over steady-state ticks of
  exp(−25·((v_x − v_x^cmd)² + (w_z − w_z^cmd)²)) (simulate.rewards.velocity_tracking); a trial
  the runtime stopped early (a fall, a fault) scores 0, as a terminated episode does.
- **Power and COT.** Two powers, averaged over steady state: electrical, Σ_servos |I|·V from the
  servos' Present Current (measured at the power input) and Present Input Voltage; and mechanical,
  Σ_joints max(τ·q̇, 0) with τ = k_t·sign(I)·max(|I| − I_idle, 0) from the current and q̇ from
  Present Velocity (the paper's "servo current and joint velocity"; k_t and I_idle are the ones the
  virtual robot uses to turn torque into current, robot.virtual). COT = P̄ / (m·g·|v̄_x|), left out
  (NaN) for v_x^cmd = 0 as in the evaluation's m_COT. Table 5 and Fig. 9 use the mechanical COT by
  default (`cot_power`), the one the simulation computes; trials.csv has both.

Per command: the mean over its trials. Table 5 per design (as the paper): the command with the
highest mean |v̄_x|, the one with the highest mean |w̄_z| and the one with the lowest mean COT,
each with |v^cmd|. Fig. 9: velocity reward and COT averaged over all commands with the same v_x^cmd,
real next to simulation (the `legs eval` cells of the same design at the same v_x cells, averaged
over the w_z cells the trials used).
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Sequence

import numpy as np

from laminate.errors import InputError
from laminate.fileio import atomic_write
from simulate.rewards import positive_power, velocity_tracking

from .mocap import BodyVelocity, MocapTrack, RigidBodyAxes, body_velocity
from .virtual import IDLE_CURRENT_A, KT_NM_PER_A
from .trials import MANIFEST as MANIFEST_NAME, read_manifest

G_MPS2 = 9.81
VX_CELL_MPS = 0.2  # the evaluation's command cells (eval_cells.csv: vx_cell, wz_cell)
WZ_CELL_RADPS = 0.2
DESIGN_COLUMNS = ("travel_offset", "travel_length", "input_range", "parallel_stiffness", "series_stiffness")


@dataclass(frozen=True)
class AnalysisSettings:
    """How trials are analysed (see the module docstring)."""

    steady_from_s: float = 1.0
    max_clock_error_s: float = 1.0
    min_coverage: float = 0.5
    utc_offset_h: float | None = None
    axes: RigidBodyAxes = RigidBodyAxes()
    refine_with_gyro: bool = True
    cot_power: str = "mechanical"  # or "electrical": which power Table 5 and Fig. 9's COT use
    torque_constant_nm_per_a: float = KT_NM_PER_A
    idle_current_a: float = IDLE_CURRENT_A

    def __post_init__(self):
        if self.cot_power not in ("mechanical", "electrical"):
            raise InputError(f"--cot-power: must be mechanical or electrical, got {self.cot_power!r}")
        if not (self.steady_from_s >= 0 and math.isfinite(self.steady_from_s)):
            raise InputError(f"--steady-from: must be >= 0 s, got {self.steady_from_s}")
        if not (self.max_clock_error_s >= 0 and math.isfinite(self.max_clock_error_s)):
            raise InputError(f"--max-clock-error: must be >= 0 s, got {self.max_clock_error_s}")
        if not 0 < self.min_coverage <= 1:
            raise InputError(f"--min-coverage: must be in (0, 1], got {self.min_coverage}")


@dataclass(frozen=True)
class TrialData:
    """What the analysis needs of one trial's log (robot.log provides it; tests may build it directly).

    time_s: tick times from the trial's first tick; start_wall_s: that tick's wall time (UTC epoch);
    current_a, voltage_v: (N, 8) per servo; gyro_radps (N, 3) body frame or None; truth_* the
    virtual robot's ground-truth body velocity at the ticks, or None; completed: False when the
    runtime stopped the trial early (its stop reason in `stop_reason`).
    """

    name: str
    design: tuple[float, ...]
    command: tuple[float, float]
    repeat: int
    start_wall_s: float
    time_s: np.ndarray
    current_a: np.ndarray
    voltage_v: np.ndarray
    gyro_radps: np.ndarray | None = None
    velocity_rad_s: np.ndarray | None = None  # (N, 8) joint velocities, for the mechanical power
    truth_linear_mps: np.ndarray | None = None
    truth_angular_radps: np.ndarray | None = None
    truth_pose: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (time_s, position (N,3), quat wxyz)
    completed: bool = True
    stop_reason: str = ""
    policy: str = ""
    mass_kg: float | None = None

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1]) if self.time_s.size else 0.0


@dataclass(frozen=True)
class TrialResult:
    """One trial's numbers (SI units)."""

    name: str
    design: tuple[float, ...]
    vx_cmd: float
    wz_cmd: float
    repeat: int
    vx_mean: float
    wz_mean: float
    reward: float
    power_w: float  # electrical
    mech_power_w: float
    cot: float  # with the power AnalysisSettings.cot_power names
    cot_electrical: float
    cot_mechanical: float
    completed: bool
    velocity_source: str  # the mocap file, or "ground truth"
    offset_s: float  # mocap time = trial time + offset
    coverage: float
    truth_vx_mean: float = math.nan
    truth_wz_mean: float = math.nan


TRIAL_COLUMNS = ("name", "vx_cmd", "wz_cmd", "repeat", "vx_mean", "wz_mean", "reward", "power_w", "mech_power_w",
                 "cot", "cot_electrical", "cot_mechanical",
                 "completed", "velocity_source", "offset_s", "coverage", "truth_vx_mean", "truth_wz_mean")


# --- alignment ------------------------------------------------------------------------------

def _wall_span(seconds: float) -> str:
    from datetime import datetime, timezone

    return datetime.fromtimestamp(seconds, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3] + " UTC"


def _sample(vel: BodyVelocity, t_query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear and angular velocity (len(t), 3) interpolated at mocap times t_query; NaN outside or in gaps."""
    t = vel.time_s
    ok = np.all(np.isfinite(vel.linear_mps), axis=1) & np.all(np.isfinite(vel.angular_radps), axis=1)
    lin = np.full(t_query.shape + (3,), np.nan)
    ang = np.full(t_query.shape + (3,), np.nan)
    if ok.sum() < 2:
        return lin, ang
    j = np.searchsorted(t, t_query)
    inside = (j > 0) & (j < t.size)
    j = np.clip(j, 1, t.size - 1)
    both = inside & ok[j - 1] & ok[j]
    w = (t_query - t[j - 1]) / (t[j] - t[j - 1])
    for src, dst in ((vel.linear_mps, lin), (vel.angular_radps, ang)):
        val = src[j - 1] * (1 - w)[..., None] + src[j] * w[..., None]
        dst[both] = val[both]
    return lin, ang


def _gyro_lag(trial: TrialData, vel: BodyVelocity, offset0: float, span_s: float) -> float:
    """The offset within offset0 ± span_s where the log's gyro best matches the mocap angular velocity."""
    gyro = np.asarray(trial.gyro_radps, dtype=float)
    if span_s <= 0 or np.nanstd(gyro, axis=0).max() < 0.05:
        return offset0  # a robot standing still carries no timing information
    step = 0.5 / max(1.0, 1.0 / np.median(np.diff(vel.time_s)))  # half a mocap frame
    lags = offset0 + np.arange(-span_s, span_s + step / 2, step)
    _, ang = _sample(vel, trial.time_s[None, :] + lags[:, None])  # (L, N, 3)
    ok = np.all(np.isfinite(ang), axis=2) & np.all(np.isfinite(gyro), axis=1)[None, :]
    n = ok.sum(axis=1)
    g = np.where(ok[..., None], gyro[None], 0.0)
    a = np.where(ok[..., None], ang, 0.0)
    mean_g = g.sum(axis=1) / np.maximum(n, 1)[:, None]
    mean_a = a.sum(axis=1) / np.maximum(n, 1)[:, None]
    dg = np.where(ok[..., None], g - mean_g[:, None], 0.0)
    da = np.where(ok[..., None], a - mean_a[:, None], 0.0)
    cov = (dg * da).sum(axis=1)
    sd = np.sqrt((dg ** 2).sum(axis=1) * (da ** 2).sum(axis=1))
    score = np.where(sd > 0, cov / np.where(sd > 0, sd, 1.0), 0.0).sum(axis=1)
    score = np.where(n >= 0.5 * trial.time_s.size, score, -np.inf)
    if not np.isfinite(score).any():
        return offset0
    return float(lags[int(np.argmax(score))])


def align(trial: TrialData, track: MocapTrack, vel: BodyVelocity, settings: AnalysisSettings) -> float:
    """Offset (s) with mocap time = trial time + offset; InputError when they do not overlap in time."""
    start = track.start_epoch_s()
    if start is None:
        raise InputError(f"{track.source}: the export has no Capture Start Time, so trials cannot be placed in it")
    offset0 = trial.start_wall_s - start
    offset = offset0
    if settings.refine_with_gyro and trial.gyro_radps is not None:
        offset = _gyro_lag(trial, vel, offset0, settings.max_clock_error_s)
    return offset


def _overlap_s(trial: TrialData, track: MocapTrack, margin_s: float) -> float:
    start = track.start_epoch_s()
    if start is None:
        return -math.inf
    a0, a1 = trial.start_wall_s, trial.start_wall_s + trial.duration_s
    b0, b1 = start + track.time_s[0] - margin_s, start + track.time_s[-1] + margin_s
    return min(a1, b1) - max(a0, b0)


def pick_track(trial: TrialData, tracks: Sequence[MocapTrack], margin_s: float) -> MocapTrack:
    """The take that overlaps the trial most in wall-clock time; InputError naming both spans if none does."""
    if not tracks:
        raise InputError("no motion capture given (--mocap) and the trial logs hold no ground truth")
    over = [_overlap_s(trial, t, margin_s) for t in tracks]
    best = int(np.argmax(over))
    if over[best] <= 0:
        takes = "; ".join(f"{t.source} {_wall_span(t.start_epoch_s() + t.time_s[0])} to "
                          f"{_wall_span(t.start_epoch_s() + t.time_s[-1])}" for t in tracks
                          if t.start_epoch_s() is not None) or "no take has a Capture Start Time"
        raise InputError(f"trial {trial.name} ({_wall_span(trial.start_wall_s)} to "
                         f"{_wall_span(trial.start_wall_s + trial.duration_s)}) and the motion capture do not "
                         f"overlap in time (takes: {takes}); check --mocap and --mocap-utc-offset")
    return tracks[best]


# --- per trial --------------------------------------------------------------------------------

def analyse_trial(trial: TrialData, tracks: Sequence[MocapTrack], mass_kg: float,
                  settings: AnalysisSettings = AnalysisSettings(), _velocities: dict | None = None) -> TrialResult:
    """Steady-state means, velocity reward, power and COT of one trial (see the module docstring)."""
    t = trial.time_s
    steady = t >= settings.steady_from_s - 1e-9
    if not steady.any():
        raise InputError(f"trial {trial.name}: lasts {trial.duration_s:.2f} s, no ticks after the steady-state "
                         f"start {settings.steady_from_s} s")
    truth_vx = truth_wz = math.nan
    if trial.truth_linear_mps is not None:
        truth_vx = float(np.nanmean(trial.truth_linear_mps[steady, 0]))
        truth_wz = float(np.nanmean(trial.truth_angular_radps[steady, 2]))
    if tracks:
        track = pick_track(trial, tracks, settings.max_clock_error_s)
        cache = _velocities if _velocities is not None else {}
        vel = cache.get(id(track))
        if vel is None:
            vel = cache[id(track)] = body_velocity(track, settings.axes)
        offset = align(trial, track, vel, settings)
        lin, ang = _sample(vel, t + offset)
        source = track.source
    elif trial.truth_linear_mps is not None:
        lin, ang, offset, source = trial.truth_linear_mps, trial.truth_angular_radps, 0.0, "ground truth"
    else:
        raise InputError(f"trial {trial.name}: no motion capture given (--mocap) and the log holds no ground truth")
    vx, wz = lin[:, 0], ang[:, 2]
    have = np.isfinite(vx) & np.isfinite(wz)
    coverage = float(have[steady].mean())
    if coverage < settings.min_coverage:
        raise InputError(f"trial {trial.name}: motion capture covers {100 * coverage:.0f}% of its steady state "
                         f"(at least {100 * settings.min_coverage:.0f}% needed) in {source} (offset "
                         f"{offset:+.3f} s): the log and the take do not overlap in time, or the body was occluded")
    use = steady & have
    vx_mean, wz_mean = float(vx[use].mean()), float(wz[use].mean())
    command = np.broadcast_to(np.asarray(trial.command, dtype=float), (int(use.sum()), 2))
    reward = float(velocity_tracking(vx[use], wz[use], command).mean()) if trial.completed else 0.0
    current = np.asarray(trial.current_a, dtype=float)
    power_w = float(np.nanmean(np.sum(np.abs(current) * np.asarray(trial.voltage_v, dtype=float), axis=1)[steady]))
    mech_power_w = math.nan
    if trial.velocity_rad_s is not None:
        torque = settings.torque_constant_nm_per_a * np.sign(current) * np.maximum(np.abs(current)
                                                                                   - settings.idle_current_a, 0.0)
        mech_power_w = float(np.nanmean(positive_power(torque[steady], np.asarray(trial.velocity_rad_s)[steady])))
    cot_e = cot_m = math.nan
    if trial.command[0] != 0 and abs(vx_mean) > 0:
        cot_e = power_w / (mass_kg * G_MPS2 * abs(vx_mean))
        cot_m = mech_power_w / (mass_kg * G_MPS2 * abs(vx_mean))
    cot = cot_m if settings.cot_power == "mechanical" else cot_e
    return TrialResult(name=trial.name, design=tuple(trial.design), vx_cmd=float(trial.command[0]),
                       wz_cmd=float(trial.command[1]), repeat=trial.repeat, vx_mean=vx_mean, wz_mean=wz_mean,
                       reward=reward, power_w=power_w, mech_power_w=mech_power_w, cot=cot, cot_electrical=cot_e,
                       cot_mechanical=cot_m, completed=trial.completed, velocity_source=source,
                       offset_s=float(offset), coverage=coverage, truth_vx_mean=truth_vx, truth_wz_mean=truth_wz)


# --- per command, Table 5, Fig. 9 ---------------------------------------------------------------

@dataclass(frozen=True)
class CommandResult:
    design: tuple[float, ...]
    vx_cmd: float
    wz_cmd: float
    trials: int
    abs_vx: float  # mean over trials of |v̄_x|
    abs_wz: float
    reward: float
    cot: float  # mean over trials with a COT (NaN when none)


def per_command(results: Sequence[TrialResult]) -> list[CommandResult]:
    """Means over the trials of each (design, command)."""
    groups: dict[tuple, list[TrialResult]] = {}
    for r in results:
        groups.setdefault((r.design, round(r.vx_cmd, 6), round(r.wz_cmd, 6)), []).append(r)
    out = []
    for (design, vx, wz), rs in groups.items():
        cots = [r.cot for r in rs if math.isfinite(r.cot)]
        out.append(CommandResult(design=design, vx_cmd=vx, wz_cmd=wz, trials=len(rs),
                                 abs_vx=float(np.mean([abs(r.vx_mean) for r in rs])),
                                 abs_wz=float(np.mean([abs(r.wz_mean) for r in rs])),
                                 reward=float(np.mean([r.reward for r in rs])),
                                 cot=float(np.mean(cots)) if cots else math.nan))
    return sorted(out, key=lambda c: (c.design, c.vx_cmd, c.wz_cmd))


@dataclass(frozen=True)
class Table5Row:
    design: tuple[float, ...]
    label: str
    vx_max: float
    vx_max_cmd: tuple[float, float]  # |v_x^cmd|, |w_z^cmd|
    wz_max: float
    wz_max_cmd: tuple[float, float]
    cot_min: float
    cot_min_cmd: tuple[float, float]


def table5(commands: Sequence[CommandResult], labels: dict | None = None) -> list[Table5Row]:
    """Per design: highest mean |v̄_x|, highest mean |w̄_z|, lowest mean COT, each with its |command|."""
    by: dict[tuple, list[CommandResult]] = {}
    for c in commands:
        by.setdefault(c.design, []).append(c)
    rows = []
    for design, cs in by.items():
        def cmd(c):
            return (abs(c.vx_cmd), abs(c.wz_cmd))

        best_vx = max(cs, key=lambda c: c.abs_vx)
        best_wz = max(cs, key=lambda c: c.abs_wz)
        with_cot = [c for c in cs if math.isfinite(c.cot)]
        low = min(with_cot, key=lambda c: c.cot) if with_cot else None
        rows.append(Table5Row(design=design, label=(labels or {}).get(design, design_label(design)),
                              vx_max=best_vx.abs_vx, vx_max_cmd=cmd(best_vx), wz_max=best_wz.abs_wz,
                              wz_max_cmd=cmd(best_wz), cot_min=low.cot if low else math.nan,
                              cot_min_cmd=cmd(low) if low else (math.nan, math.nan)))
    return rows


def design_label(design: Sequence[float]) -> str:
    return "d(" + ", ".join(f"{v:.4g}" for v in design) + ")"


@dataclass(frozen=True)
class Fig9Point:
    design: tuple[float, ...]
    vx_cmd: float
    real_reward: float
    real_cot: float
    real_commands: int
    sim_reward: float = math.nan
    sim_cot: float = math.nan
    sim_cells: int = 0


def read_sim_cells(path: str | Path) -> list[dict]:
    """Rows of a `legs eval` eval_cells.csv as dicts (design tuple, vx_cell, wz_cell, score, cot).

    Read with plain csv (robot does not import curate); the columns are the file's documented first
    columns: the five design fields, vx_cell, wz_cell, episodes, score, cot, feasible.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise InputError(f"--sim: cannot read {path} ({e.strerror or e})") from None
    reader = csv.DictReader(io.StringIO(text))
    need = DESIGN_COLUMNS + ("vx_cell", "wz_cell", "score", "cot")
    missing = [c for c in need if c not in (reader.fieldnames or [])]
    if missing:
        raise InputError(f"--sim: {path} is not an eval_cells.csv (missing column(s) {', '.join(missing)})")
    rows = []
    for line, r in enumerate(reader, start=2):
        try:
            rows.append({"design": tuple(float(r[c]) for c in DESIGN_COLUMNS), "vx_cell": int(float(r["vx_cell"])),
                         "wz_cell": int(float(r["wz_cell"])), "score": float(r["score"]), "cot": float(r["cot"])})
        except (TypeError, ValueError):
            raise InputError(f"--sim: {path}: line {line}: unreadable number") from None
    return rows


def _same_design(a, b) -> bool:
    return bool(np.allclose(np.asarray(a, float), np.asarray(b, float), rtol=1e-6, atol=1e-12))


def fig9(commands: Sequence[CommandResult], sim_rows: Sequence[dict] | None = None) -> list[Fig9Point]:
    """Velocity reward and COT per commanded v_x, averaged over the w_z commands; simulation alongside."""
    points = []
    by: dict[tuple, list[CommandResult]] = {}
    for c in commands:
        by.setdefault((c.design, c.vx_cmd), []).append(c)
    for (design, vx), cs in sorted(by.items()):
        cots = [c.cot for c in cs if math.isfinite(c.cot)]
        p = Fig9Point(design=design, vx_cmd=vx, real_reward=float(np.mean([c.reward for c in cs])),
                      real_cot=float(np.mean(cots)) if cots else math.nan, real_commands=len(cs))
        if sim_rows:
            i = int(round(vx / VX_CELL_MPS))
            wz_cells = {int(round(c.wz_cmd / WZ_CELL_RADPS)) for c in cs}
            hit = [r for r in sim_rows if r["vx_cell"] == i and r["wz_cell"] in wz_cells
                   and _same_design(r["design"], design)]
            sim_cots = [r["cot"] for r in hit if math.isfinite(r["cot"])]
            if hit:
                p = replace(p, sim_reward=float(np.mean([r["score"] for r in hit])),
                            sim_cot=float(np.mean(sim_cots)) if sim_cots and i != 0 else math.nan,
                            sim_cells=len(hit))
        points.append(p)
    return points


# --- outputs ------------------------------------------------------------------------------------

def _fmt(v) -> str:
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, (int, str)):
        return str(v)
    return "nan" if not math.isfinite(v) else f"{v:.6g}"


def _csv(header: Sequence[str], rows: Sequence[Sequence]) -> str:
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow([_fmt(v) for v in r])
    return out.getvalue()


def trials_csv(results: Sequence[TrialResult]) -> str:
    return _csv(DESIGN_COLUMNS + TRIAL_COLUMNS,
                [list(r.design) + [getattr(r, c) for c in TRIAL_COLUMNS] for r in results])


PER_COMMAND_FILE = "real_per_command.csv"  # what `legs curate --real DIR` reads (its REAL_COLUMNS first)


def commands_csv(commands: Sequence[CommandResult]) -> str:
    """Per command: the design, vx_cmd_mps, wz_cmd_radps, velocity_reward, cot, then trials and mean |v̄|."""
    header = DESIGN_COLUMNS + ("vx_cmd_mps", "wz_cmd_radps", "velocity_reward", "cot", "trials", "abs_vx_mps",
                               "abs_wz_radps")
    return _csv(header, [list(c.design) + [c.vx_cmd, c.wz_cmd, c.reward, c.cot, c.trials, c.abs_vx, c.abs_wz]
                         for c in commands])


def table5_csv(rows: Sequence[Table5Row]) -> str:
    cols = ("label",) + DESIGN_COLUMNS + ("vx_max_mps", "vx_max_cmd_vx", "vx_max_cmd_wz", "wz_max_radps",
                                          "wz_max_cmd_vx", "wz_max_cmd_wz", "cot_min", "cot_min_cmd_vx",
                                          "cot_min_cmd_wz")
    return _csv(cols, [[r.label, *r.design, r.vx_max, *r.vx_max_cmd, r.wz_max, *r.wz_max_cmd, r.cot_min,
                        *r.cot_min_cmd] for r in rows])


def table5_markdown(rows: Sequence[Table5Row]) -> str:
    def cell(v, cmd):
        return f"{_fmt(v) if not math.isfinite(v) else f'{v:.2f}'}, [{cmd[0]:.1f}, {cmd[1]:.1f}]" \
            if math.isfinite(cmd[0]) else "–"

    lines = ["| design | \\|v̄x\\|max (m/s), \\|v cmd\\| | \\|w̄z\\|max (rad/s), \\|v cmd\\| | COT min, \\|v cmd\\| |",
             "|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.label} | {cell(r.vx_max, r.vx_max_cmd)} | {cell(r.wz_max, r.wz_max_cmd)} | "
                     f"{cell(r.cot_min, r.cot_min_cmd)} |")
    return "\n".join(lines) + "\n"


def fig9_csv(points: Sequence[Fig9Point], labels: dict) -> str:
    cols = ("vx_cmd", "real_reward", "real_cot", "real_commands", "sim_reward", "sim_cot", "sim_cells")
    return _csv(("label",) + DESIGN_COLUMNS + cols,
                [[labels.get(p.design, design_label(p.design)), *p.design] + [getattr(p, c) for c in cols]
                 for p in points])


def fig9_png(points: Sequence[Fig9Point], labels: dict, path: Path) -> Path:
    """Two panels (velocity reward, COT) against v_x^cmd; solid real, dashed simulation, one colour per design."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    designs = list(dict.fromkeys(p.design for p in points))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for k, d in enumerate(designs):
        ps = [p for p in points if p.design == d]
        x = np.array([p.vx_cmd for p in ps])
        c = colours[k % len(colours)]
        name = labels.get(d, design_label(d))
        for ax, real, sim in ((axes[0], "real_reward", "sim_reward"), (axes[1], "real_cot", "sim_cot")):
            ax.plot(x, [getattr(p, real) for p in ps], "o-", color=c, label=f"{name} real")
            ys = np.array([getattr(p, sim) for p in ps])
            if np.isfinite(ys).any():
                ax.plot(x, ys, "s--", color=c, alpha=0.7, label=f"{name} sim")
    axes[0].set_ylabel("velocity reward")
    axes[1].set_ylabel("COT")
    for ax in axes:
        ax.set_xlabel("commanded v_x (m/s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Velocity reward and COT per commanded v_x (real: solid, simulation: dashed)", fontsize=9)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    return atomic_write(path, buf.getvalue())


@dataclass(frozen=True)
class Analysis:
    trials: list
    commands: list
    table5: list
    fig9: list
    labels: dict = field(default_factory=dict)


def analyse(trials: Sequence[TrialData], tracks: Sequence[MocapTrack], sim_rows: Sequence[dict] | None,
            masses_kg: dict, settings: AnalysisSettings = AnalysisSettings(), labels: dict | None = None,
            progress=None) -> Analysis:
    """Every trial, the per-command means, Table 5 and Fig. 9 (masses_kg: design -> robot mass)."""
    cache: dict = {}
    results = []
    for k, tr in enumerate(trials):
        results.append(analyse_trial(tr, tracks, masses_kg[tuple(tr.design)], settings, cache))
        if progress:
            progress(k + 1, len(trials))
    commands = per_command(results)
    labels = dict(labels or {})
    return Analysis(trials=results, commands=commands, table5=table5(commands, labels), fig9=fig9(commands, sim_rows),
                    labels=labels)


REPORT_FILE = "real_world.json"


def write_outputs(result: Analysis, out: Path, sources: dict) -> dict:
    """trials.csv, real_per_command.csv, table5.csv/.md, fig9.csv/.png and real_world.json."""
    out = Path(out)
    files = {
        "trials_csv": atomic_write(out / "trials.csv", trials_csv(result.trials)),
        "per_command_csv": atomic_write(out / PER_COMMAND_FILE, commands_csv(result.commands)),
        "table5_csv": atomic_write(out / "table5.csv", table5_csv(result.table5)),
        "table5_md": atomic_write(out / "table5.md", table5_markdown(result.table5)),
        "fig9_csv": atomic_write(out / "fig9.csv", fig9_csv(result.fig9, result.labels)),
        "fig9_png": fig9_png(result.fig9, result.labels, out / "fig9.png"),
    }

    def num(v):
        return None if not math.isfinite(v) else float(v)

    report = {
        "format": 1,
        "what": "real-world trials (paper section 7): Table 5 and Fig. 9",
        "sources": sources,
        "files": {k: p.name for k, p in files.items()},
        "table5": [{"label": r.label, "design": list(r.design), "vx_max_mps": num(r.vx_max),
                    "vx_max_cmd": list(r.vx_max_cmd), "wz_max_radps": num(r.wz_max), "wz_max_cmd": list(r.wz_max_cmd),
                    "cot_min": num(r.cot_min), "cot_min_cmd": [num(v) for v in r.cot_min_cmd]} for r in result.table5],
        "fig9": [{"label": result.labels.get(p.design, design_label(p.design)), "design": list(p.design),
                  "vx_cmd": p.vx_cmd, "real_reward": num(p.real_reward), "real_cot": num(p.real_cot),
                  "sim_reward": num(p.sim_reward), "sim_cot": num(p.sim_cot), "sim_cells": p.sim_cells}
                 for p in result.fig9],
        "trials": len(result.trials),
    }
    atomic_write(out / REPORT_FILE, json.dumps(report, indent=1) + "\n")
    return {k: str(p) for k, p in files.items()} | {"report": str(out / REPORT_FILE)}


# --- reading trial folders ------------------------------------------------------------------------

def _rows(ticks: list[dict], key: str, width: int) -> np.ndarray:
    out = np.full((len(ticks), width), np.nan)
    for i, t in enumerate(ticks):
        v = t.get(key)
        if v is not None:
            out[i] = [np.nan if x is None else x for x in v]
    return out


def trial_from_log(path: Path, entry: dict, manifest: dict) -> TrialData | None:
    """One trial of a `legs robot trials` folder as TrialData (None when it never reached the policy phase)."""
    from .log import read_log

    header, ticks, stop = read_log(path)
    policy = [t for t in ticks if t.get("phase") == "policy" and not t.get("missed_read")]  # missed: no readings
    if not policy:
        return None
    t_log = np.array([t["t_s"] for t in policy], dtype=float)
    # wall time of the loop's t = 0: the log's own when it has one, else the manifest's stamp taken
    # just before the run started (the bus set-up before t = 0 makes it early by a few ms to ~0.1 s)
    wall0 = header.get("t0_wall_s", header.get("start_wall_s", entry.get("run_wall_s")))
    if wall0 is None:
        raise InputError(f"{path}: no wall-clock start (neither the log header nor {MANIFEST_NAME} has one)")
    truth = [t.get("ground_truth") for t in policy]
    has_truth = all(g is not None for g in truth)
    lin = ang = pose = None
    if has_truth:
        lin = np.array([g["velocity_mps"] for g in truth], dtype=float)
        ang = np.array([g["angular_velocity_rad_s"] for g in truth], dtype=float)
        pose = (np.array([g["time_s"] for g in truth], dtype=float), np.array([g["position_m"] for g in truth], float),
                np.array([g["quat_wxyz"] for g in truth], dtype=float))
    completed = bool(entry.get("completed", stop.get("kind") == "done")) and stop.get("kind") == "done"
    return TrialData(name=entry.get("name", path.stem), design=tuple(float(v) for v in manifest["design"]),
                     command=(float(entry["vx"]), float(entry["wz"])), repeat=int(entry.get("repeat", 1)),
                     start_wall_s=float(wall0) + float(t_log[0]), time_s=t_log - t_log[0],
                     current_a=_rows(policy, "current_a", 8), voltage_v=_rows(policy, "voltage_v", 8),
                     gyro_radps=_rows(policy, "gyro_rad_s", 3), velocity_rad_s=_rows(policy, "velocity_rad_s", 8),
                     truth_linear_mps=lin, truth_angular_radps=ang,
                     truth_pose=pose, completed=completed, stop_reason=str(stop.get("reason", "")),
                     policy=str(manifest.get("policy", "")), mass_kg=manifest.get("mass_kg"))



def trial_folders(root: str | Path) -> list[Path]:
    """`root` itself when it holds a trials manifest, else every folder below it that does."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(f"DIR: {root} is not a folder")
    if (root / MANIFEST_NAME).is_file():
        return [root]
    found = sorted(p.parent for p in root.rglob(MANIFEST_NAME))
    if not found:
        raise InputError(f"DIR: no {MANIFEST_NAME} in {root} or below (folders written by `legs robot trials --out`)")
    return found


def load_trials(root: str | Path, say=None) -> tuple[list[TrialData], dict, dict]:
    """Every analysable trial under `root`: (trials, labels per design, manifests per folder)."""
    trials, labels, manifests = [], {}, {}
    for folder in trial_folders(root):
        manifest = read_manifest(folder)
        manifests[str(folder)] = manifest
        design = tuple(float(v) for v in manifest["design"])
        labels.setdefault(design, manifest.get("label") or design_label(design))
        for entry in manifest.get("trials", []):
            tr = trial_from_log(folder / entry["log"], entry, manifest)
            if tr is None:
                if say:
                    say(f"analyse: {folder / entry['log']}: stopped before the policy ran "
                        f"({entry.get('stop_reason', '')}); left out")
                continue
            trials.append(tr)
    if not trials:
        raise InputError(f"DIR: {root} holds no trial that reached the policy phase")
    return trials, labels, manifests


def design_mass_kg(design: Sequence[float]) -> float | None:
    """The simulated robot's mass for a design of the shipped space (None when the design is not in it)."""
    from laminate.design import find_record, paper_design_space
    from laminate.leg import evaluate

    rec = find_record(paper_design_space(), design)
    if rec is None or rec.shape is None:
        return None
    from simulate.model import parts_mass_kg

    return float(parts_mass_kg(evaluate(rec.design, rec.shape)))
