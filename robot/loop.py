"""The 100 Hz run: read, observe, infer, act, log, with deadline scheduling and the safety stops.

Tick k starts at t0 + k / rate (absolute deadlines: no drift; a tick that overruns skips the
deadlines it missed instead of bursting). Each tick: poll the command, one bus read (servos + IMU
board), the observation with the simulator's observation code from the contract
(simulate.observation.ContractObservation), ONNX inference (onnxruntime), goals = 0.5 a +
q_offset clamped to the joint limits and the rate limit, one sync write, one log line.

Phases: after the first good read the goals are set to the present pose, torque goes on and the
bus watchdog is armed; the soft start ramps to the standing pose (the contract's initial state)
over SafetyConfig.soft_start_s; then the policy runs from zero last action for duration_s.
Every stop (duration done, SIGINT/SIGTERM, e-stop key, or a fault of robot.safety) turns the
torque off and is logged with its reason.
"""

from __future__ import annotations

import importlib.util
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from laminate.errors import InputError
from simulate.contract import CONTRACT_NAME, QUADRUPED_TASK, Contract, DelayLine

from .bus import Bus, BusError, ServoSetup
from .log import TickLog
from .safety import SafetyConfig, action_fault, clamp_goals, observation_fault, reading_fault, soft_start_goal

__all__ = ["CONTRACT_NAME", "DelayLine", "RunConfig", "Stop", "load_contract", "policy_folder", "run"]


def policy_folder(source: str) -> Path:
    """An exported policy folder (contract.json + ONNX), or 'shipped' for the package's shipped policy."""
    if source == "shipped" and not Path(source).exists():
        spec = importlib.util.find_spec("learn")  # locates the package's data without importing it
        if spec is None or not spec.submodule_search_locations:
            raise InputError("--policy shipped: the learn package is not installed; pass an exported folder")
        folder = Path(list(spec.submodule_search_locations)[0]) / "data"
    else:
        folder = Path(source)
    if not (folder / CONTRACT_NAME).is_file():
        raise InputError(f"--policy: {folder} has no {CONTRACT_NAME} (export one with `legs export RUN --out DIR`)")
    return folder


def load_contract(folder: Path) -> Contract:
    """The folder's checked contract (simulate.contract), which must be the quadruped's."""
    return Contract.load(folder).require_task(QUADRUPED_TASK)


@dataclass(frozen=True)
class RunConfig:
    """A run: policy-phase duration (None: until stopped), safety limits, watchdog, sensor delay."""

    duration_s: float | None = None
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    watchdog_s: float = 0.1
    sensor_delay_s: float = 0.0

    def __post_init__(self):
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise InputError(f"--duration: must be > 0 s, got {self.duration_s}")
        if not (0.0 <= self.sensor_delay_s <= 0.2):
            raise InputError(f"--sensor-delay: must be in [0, 0.2] s, got {self.sensor_delay_s}")


@dataclass
class Stop:
    reason: str
    kind: str  # done | signal | estop | fault


def run(bus: Bus, policy, contract: dict, design, source, log: TickLog, config: RunConfig,
        stop_flag: list, setup: ServoSetup, say=print) -> dict:
    """Configure, soft start, run the policy; always ends with torque off and a stop line in the log."""
    from simulate.observation import ContractObservation, gravity_direction

    rate = float(contract["control_rate_hz"])
    period = 1.0 / rate
    builder = ContractObservation(contract, design)
    labels = builder.spec.labels
    q_offset = builder.q_offset[0]
    scale = float(contract["action"]["scale"])
    lower, upper = setup.joint_limits_rad()
    max_step = config.safety.max_goal_rate_rad_s * period
    soft_ticks = int(round(config.safety.soft_start_s * rate))
    policy_ticks = None if config.duration_s is None else int(round(config.duration_s * rate))
    delay = DelayLine(config.sensor_delay_s, period)
    stop: Stop | None = None
    t0 = time.monotonic()
    k = 0
    torque = False
    try:
        try:
            first = None
            for _ in range(3):
                try:
                    first = bus.read()
                    break
                except BusError as e:
                    last_error = str(e)
            if first is None:
                raise BusError(f"no good first read ({last_error})")
            fault = reading_fault(first, config.safety)
            if fault:
                raise BusError(fault)
            goal = first.position_rad.copy()
            start_pose = goal.copy()
            bus.write_goals(goal)
            bus.torque(True)
            torque = True
            bus.set_watchdog(config.watchdog_s)
            bus.patience(setup=False)
        except BusError as e:
            stop = Stop(str(e), "fault")
        missed = 0
        t0 = time.monotonic()
        while stop is None:
            deadline = t0 + k * period
            now = time.monotonic()
            if deadline - now > 0:
                time.sleep(deadline - now)
            elif now - deadline > period:  # overran: skip the missed deadlines, keep the grid
                k = int(math.ceil((now - t0) / period))
                deadline = t0 + k * period
                wait = deadline - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            t_start = time.monotonic()
            if stop_flag:
                stop = Stop(f"stopped by {stop_flag[0]}", "signal")
                break
            vx, wz, estop = source.poll()
            if estop:
                stop = Stop("e-stop key", "estop")
                break
            try:
                r = bus.read()
                missed = 0
            except BusError as e:  # hold the last goals (keeps the watchdog fed); stop after too many in a row
                missed += 1
                if missed >= config.safety.max_missed_reads:
                    stop = Stop(f"{e} ({missed} in a row)" if missed > 1 else str(e), "fault")
                    break
                try:
                    bus.write_goals(goal)
                except BusError:
                    pass
                log.tick({"tick": k, "phase": "policy" if k >= soft_ticks else "soft_start", "t_s": t_start - t0,
                          "deadline_s": deadline - t0, "missed_read": str(e), "command": [vx, wz], "goal_rad": goal})
                k += 1
                continue
            fault = reading_fault(r, config.safety)
            if fault:
                stop = Stop(fault, "fault")
                break
            frame = delay(np.concatenate([r.position_rad, r.velocity_rad_s, gravity_direction(r.gravity_mps2),
                                          r.gyro_rad_s]))
            in_policy = k >= soft_ticks
            obs = builder.build((vx, wz), frame[0:8], frame[8:16], frame[16:19], frame[19:22])
            fault = observation_fault(obs, labels, frame[16:19], config.safety)
            if fault:
                stop = Stop(fault, "fault")
                break
            infer_s, action = None, None
            if in_policy:
                ti = time.perf_counter()
                action = policy(obs)[0]  # clipped to [-1, 1]
                infer_s = time.perf_counter() - ti
                fault = action_fault(action)
                if fault:
                    stop = Stop(fault, "fault")
                    break
                goal = clamp_goals(scale * action + q_offset, goal, lower, upper, max_step)
                builder.last_action = action.astype(float)[None, :]
            else:
                goal = np.clip(soft_start_goal(start_pose, q_offset, k * period, config.safety.soft_start_s),
                               lower, upper)
            try:
                write_s = bus.write_goals(goal)
            except BusError as e:
                stop = Stop(str(e), "fault")
                break
            log.tick({"tick": k, "phase": "policy" if in_policy else "soft_start", "t_s": t_start - t0,
                      "deadline_s": deadline - t0, "read_s": r.read_s, "infer_s": infer_s, "write_s": write_s,
                      "command": [vx, wz], "obs": obs[0] if in_policy else None, "action": action,
                      "goal_rad": goal, "position_rad": r.position_rad, "velocity_rad_s": r.velocity_rad_s,
                      "current_a": r.current_a, "voltage_v": r.voltage_v, "temperature_c": r.temperature_c,
                      "hardware_error": r.hardware_error, "gravity_mps2": r.gravity_mps2, "gyro_rad_s": r.gyro_rad_s,
                      "ground_truth": r.ground_truth})
            k += 1
            if policy_ticks is not None and k >= soft_ticks + policy_ticks:
                stop = Stop(f"done: {config.duration_s:g} s of policy", "done")
    except KeyboardInterrupt:
        stop = Stop("stopped by SIGINT", "signal")
    finally:
        stop = stop or Stop("stopped (exception)", "fault")
        bus.patience(setup=True)
        failed = bus.torque_off_quietly() if torque or stop.kind != "fault" else []
        if failed:
            stop.reason += f" (torque off failed: {failed[0]})"
        log.stop(stop.reason, stop.kind, time.monotonic() - t0)
        log.close()
    say(f"robot: stopped after {log.ticks} ticks: {stop.reason}")
    return {"reason": stop.reason, "kind": stop.kind, "ticks": log.ticks, "notes": list(bus.notes)}
