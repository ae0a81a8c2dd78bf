"""The virtual robot: eight XC330 servos and the IMU board on a pseudo-terminal, over MuJoCo in real time.

`serve()` opens a pseudo-terminal (the slave end linked at a path), parses Protocol 2.0 instruction
packets arriving on it (robot.protocol) and answers with status packets as the real bus would:
ping, read, write, sync read, fast sync read, sync write, bulk read, bulk write, reboot, broadcast
ping. Behind the devices (robot.devices) is the MuJoCo model of the chosen design, stepped at its
2 ms physics step against the wall clock. Each servo is the simulation's position actuator:
torque on, it pulls toward its goal position with the spring constant scaled by its Position P
Gain (900 = the identified servo); torque off, the actuator is slack and only the gearbox's
back-drive friction holds the joint (TORQUE_OFF_FRICTION_NM, our estimate for a 181:1 gearbox).
Present position, velocity, current, voltage and temperature come from the simulation; the board's
gravity vector and gyro are sampled at 100 Hz; the board's ground-truth block holds the body pose
and velocity of every physics step. Bus watchdog, torque enable, EEPROM locking and hardware error
bits behave as robot.devices describes; a sustained stall at the torque limit (OVERLOAD_S) sets
the overload bit and turns torque off, as the servo's Shutdown setting does.

Mounting: servo ticks = 2048 + sign * angle / (2 pi / 4096) + offset, with the signs of
DEFAULT_SIGNS (right-side servos mirrored) and the few-tick offsets of MOUNT_OFFSET_TICKS, so that
`legs robot calibrate` has something real to find. Not simulated: the bus's byte time (answers
leave at once, after the servo's Return Delay Time) and the BNO055's fusion lag.
"""

from __future__ import annotations

import math
import os
import select
import signal
import struct
import sys
import threading
import time
import tty
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from laminate.errors import InputError

from . import protocol as P
from .control_table import (A_PER_CURRENT_UNIT, BOARD_ID, CENTRE_TICKS, GRAVITY_LSB_PER_MPS2, GROUND_TRUTH_ADDRESS,
                            GT_ANGULAR_RAD_S_PER_UNIT, GT_POSITION_M_PER_UNIT, GT_QUATERNION_PER_UNIT,
                            GT_VELOCITY_MPS_PER_UNIT, GYRO_LSB_PER_RAD_S, HW_INPUT_VOLTAGE, HW_OVERHEATING,
                            HW_OVERLOAD, RAD_PER_TICK, RAD_S_PER_VELOCITY_UNIT, SERVO_IDS, V_PER_VOLTAGE_UNIT)
from .devices import BoardDevice, ServoDevice

DEFAULT_SIGNS = (1, 1, -1, -1, 1, 1, -1, -1)  # right-side servos are mounted mirrored
MOUNT_OFFSET_TICKS = (11, -23, 7, 16, -9, 20, -14, 5)
TORQUE_OFF_FRICTION_NM = 0.15
KT_NM_PER_A = 0.42  # present current = |torque| / KT + idle (our estimate from the stall figures)
IDLE_CURRENT_A = 0.05
OVERLOAD_S = 2.0
IMU_PERIOD_S = 0.01
STANDARD_GRAVITY = 9.80665
MAX_CATCH_UP_S = 0.05


@dataclass(frozen=True)
class VirtualOptions:
    """What to simulate, including faults for tests: a missing servo, a rolled start, a dead IMU."""

    battery_v: float = 11.1
    temperature_c: float = 30.0
    missing_ids: tuple[int, ...] = ()
    start_roll_rad: float = 0.0
    imu_fault: str | None = None  # "zeros": the IMU reports all zeros (no fusion yet) with status OK
    board_id: int = BOARD_ID
    seed: int = 0

    def __post_init__(self):
        if not (6.0 <= self.battery_v <= 14.0):
            raise InputError(f"--battery-v: must be in [6, 14] V, got {self.battery_v}")
        if not (-20.0 <= self.temperature_c <= 100.0):
            raise InputError(f"--temperature-c: must be in [-20, 100] degC, got {self.temperature_c}")
        bad = [i for i in self.missing_ids if i not in SERVO_IDS and i != self.board_id]
        if bad:
            raise InputError(f"--missing: ids must be servo ids 1-8 or the board ({self.board_id}), got {bad}")
        if self.imu_fault not in (None, "zeros"):
            raise InputError(f"--imu-fault: expected 'zeros', got {self.imu_fault!r}")
        if not math.isfinite(self.start_roll_rad) or abs(self.start_roll_rad) > math.pi:
            raise InputError(f"--start-roll-deg: must be within +-180, got {math.degrees(self.start_roll_rad)}")


@dataclass
class BusStats:
    """Counters of the virtual bus (printed when it stops)."""

    packets: int = 0
    answered: int = 0
    crc_errors: int = 0
    physics_steps: int = 0
    skipped_steps: int = 0
    watchdog_stops: int = 0
    by_instruction: dict = field(default_factory=dict)


class VirtualRobot:
    """The devices over one MuJoCo model; `step()` advances physics, `handle()` answers a packet."""

    def __init__(self, model, options: VirtualOptions = VirtualOptions()):
        import mujoco

        from simulate.layout import RobotLayout

        self.mujoco, self.model, self.options = mujoco, model, options
        self.data = mujoco.MjData(model)
        self.layout = lay = RobotLayout.from_model(model)
        self.act = lay.actuator_ids
        self.dof = lay.joint_qvel
        self.kp_nominal = model.actuator_gainprm[self.act, 0].copy()
        self.friction_nominal = model.dof_frictionloss[self.dof].copy()
        self.max_torque = model.actuator_forcerange[self.act, 1].copy()
        self.signs = np.asarray(DEFAULT_SIGNS, float)
        self.offsets = np.asarray(MOUNT_OFFSET_TICKS, float)
        mujoco.mj_resetDataKeyframe(model, self.data, lay.home_key)
        if options.start_roll_rad:
            q = self.data.qpos[lay.root_qpos[3:7]].copy()
            r = np.array([math.cos(options.start_roll_rad / 2), math.sin(options.start_roll_rad / 2), 0.0, 0.0])
            mujoco.mju_mulQuat(q, q, r)
            self.data.qpos[lay.root_qpos[3:7]] = q
            self.data.qpos[lay.root_qpos[2]] += 0.03
        mujoco.mj_forward(model, self.data)
        self.servos = {i: ServoDevice(i) for i in SERVO_IDS if i not in options.missing_ids}
        self.board = BoardDevice(options.board_id) if options.board_id not in options.missing_ids else None
        self.devices = dict(self.servos)
        if self.board is not None:
            self.devices[self.board.id] = self.board
        self.stats = BusStats()
        self.paused = False  # serve() answers but does not step physics while True
        self.parser = P.Parser()
        self._stall_s = np.zeros(8)
        self._next_imu_s = 0.0
        self._samples = 0
        self._sensor = {n: np.asarray(lay.sensor[n]) for n in ("body_pos", "body_quat", "body_velocimeter", "body_gyro")}
        self._dirty = True
        self._stale = True
        self._torque_mask = np.zeros(8, dtype=bool)
        for s in self.servos.values():
            s.set("Present Input Voltage", round(options.battery_v / V_PER_VOLTAGE_UNIT))
            s.set("Present Temperature", round(options.temperature_c))
        self.refresh()
        for s in self.servos.values():
            s.set("Goal Position", s.get("Present Position"))
        self.sample_imu()

    # -- physics -----------------------------------------------------------------------------------
    def joint_index(self, dxl_id: int) -> int:
        return dxl_id - 1

    def ticks_to_angle(self, k: int, ticks: float) -> float:
        return (ticks - CENTRE_TICKS - self.offsets[k]) * RAD_PER_TICK / self.signs[k]

    def angle_to_ticks(self, k: int, angle: float) -> int:
        return int(round(CENTRE_TICKS + self.offsets[k] + self.signs[k] * angle / RAD_PER_TICK))

    def apply_servos(self) -> None:
        """Goal positions, torque and gains of the servo tables into the model."""
        m, d = self.model, self.data
        self._torque_mask = np.array([i in self.servos and self.servos[i].torque_on for i in SERVO_IDS])
        for i, s in self.servos.items():
            k = self.joint_index(i)
            a, j = self.act[k], self.dof[k]
            if s.torque_on:
                kp = self.kp_nominal[k] * s.get("Position P Gain") / 900.0
                m.actuator_gainprm[a, 0] = kp
                m.actuator_biasprm[a, 1] = -kp
                m.dof_frictionloss[j] = self.friction_nominal[k]
                d.ctrl[a] = self.ticks_to_angle(k, s.get("Goal Position"))
            else:
                m.actuator_gainprm[a, 0] = 0.0
                m.actuator_biasprm[a, 1] = 0.0
                m.dof_frictionloss[j] = TORQUE_OFF_FRICTION_NM
        for i in self.options.missing_ids:  # an unpowered (absent) servo is a slack joint too
            if i in SERVO_IDS:
                k = self.joint_index(i)
                m.actuator_gainprm[self.act[k], 0] = m.actuator_biasprm[self.act[k], 1] = 0.0
                m.dof_frictionloss[self.dof[k]] = TORQUE_OFF_FRICTION_NM

    def step(self, now_s: float) -> None:
        """One physics step (servo settings re-applied only after a write), overload accounting, the
        IMU at 100 Hz and the bus watchdogs every 10 ms; present values are refreshed lazily, when a
        packet is about to be answered (`refresh()`)."""
        if self._dirty:
            self.apply_servos()
            self._dirty = False
        self.mujoco.mj_step(self.model, self.data)
        self.stats.physics_steps += 1
        self._stale = True
        dt = self.model.opt.timestep
        tau = np.abs(self.data.actuator_force[self.act])
        stalled = self._torque_mask & (tau >= 0.999 * self.max_torque)
        self._stall_s = np.where(stalled, self._stall_s + dt, 0.0)
        if (self._stall_s > OVERLOAD_S).any():
            self.refresh()
        if self.data.time >= self._next_imu_s:
            self._next_imu_s += IMU_PERIOD_S
            self.sample_imu()
            for s in self.servos.values():
                if s.watchdog_expired(now_s):
                    self.stats.watchdog_stops += 1
                    self._dirty = True

    def refresh(self) -> None:
        """Present values and hardware error bits of every servo, and the ground truth, from the simulation."""
        if not self._stale:
            return
        self._stale = False
        d, lay = self.data, self.layout
        q = d.qpos[lay.joint_qpos]
        qd = d.qvel[lay.joint_qvel]
        tau = d.actuator_force[self.act]
        ticks = np.rint(CENTRE_TICKS + self.offsets + self.signs * q / RAD_PER_TICK).astype(int)
        vel = np.rint(self.signs * qd / RAD_S_PER_VELOCITY_UNIT).astype(int)
        amps = (np.abs(tau) / KT_NM_PER_A + IDLE_CURRENT_A) * np.where(tau * self.signs >= 0, 1.0, -1.0)
        cur = np.rint(amps / A_PER_CURRENT_UNIT).astype(int)
        moving = (np.abs(qd) > 0.05).astype(int)
        tick_ms = int(d.time * 1000) % 32768
        for i, s in self.servos.items():
            k = self.joint_index(i)
            mem = s.mem
            struct.pack_into("<hii", mem, 126, int(cur[k]), int(vel[k]), int(ticks[k]))
            struct.pack_into("<HB", mem, 120, tick_ms, int(moving[k]))
            error = mem[70]
            if self._stall_s[k] > OVERLOAD_S:
                error |= HW_OVERLOAD
            if mem[146] > mem[31]:
                error |= HW_OVERHEATING
            volts = mem[144] | (mem[145] << 8)
            if not s.get("Min Voltage Limit") <= volts <= s.get("Max Voltage Limit"):
                error |= HW_INPUT_VOLTAGE
            mem[70] = error
            if error & mem[63] and mem[64]:
                mem[64] = 0  # Shutdown: torque off on the errors it names
                self._dirty = True
        if self.board is not None:
            self.write_ground_truth()

    def write_ground_truth(self) -> None:
        """The ground-truth block (one struct write at GROUND_TRUTH_ADDRESS): sensordata is that of the
        last step's start, so the pose comes from qpos and the velocities from the body's sensors."""
        lay, d, s = self.layout, self.data, self.data.sensordata
        pos = d.qpos[lay.root_qpos[0:3]]
        quat = d.qpos[lay.root_qpos[3:7]]
        vel, gyro = s[self._sensor["body_velocimeter"]], s[self._sensor["body_gyro"]]
        values = np.concatenate([pos / GT_POSITION_M_PER_UNIT, quat / GT_QUATERNION_PER_UNIT,
                                 vel / GT_VELOCITY_MPS_PER_UNIT, gyro / GT_ANGULAR_RAD_S_PER_UNIT])
        ints = np.clip(np.rint(values), -2 ** 31, 2 ** 31 - 1).astype(np.int64).tolist()
        struct.pack_into("<B3xI3i4i3i3i", self.board.mem, GROUND_TRUTH_ADDRESS, 1,
                         int(d.time * 1e6) & 0xFFFFFFFF, *ints)

    def sample_imu(self) -> None:
        """A BNO055 sample: gravity output (+9.81 along body-up when level) and gyro, in body axes."""
        if self.board is None:
            return
        from simulate.observation import rotate_into_body

        s = self.data.sensordata
        g = np.asarray(self.model.opt.gravity, float)
        up_body = -rotate_into_body(s[self._sensor["body_quat"]], g / np.linalg.norm(g))
        gravity = up_body * STANDARD_GRAVITY
        gyro = s[self._sensor["body_gyro"]]
        if self.options.imu_fault == "zeros":
            gravity, gyro = np.zeros(3), np.zeros(3)
        b = self.board
        self._samples += 1
        b.set("IMU Calibration Status", 0xFC)  # sys 3, gyro 3, accel 3, mag 0 (IMU mode has no magnetometer)
        b.set("Sample Counter", self._samples)
        b.set("Sample Time", int(self.data.time * 1e6) & 0xFFFFFFFF)
        for axis, gv, wv in zip("XYZ", gravity, gyro):
            b.set(f"Gravity {axis}", int(np.clip(round(gv * GRAVITY_LSB_PER_MPS2), -32768, 32767)))
            b.set(f"Gyro {axis}", int(np.clip(round(wv * GYRO_LSB_PER_RAD_S), -32768, 32767)))

    # -- packets -----------------------------------------------------------------------------------
    def feed(self, data: bytes, now_s: float) -> list[tuple[float, bytes]]:
        """Bytes from the host -> the answers to send, each after its return delay (s)."""
        out = []
        before = self.parser.crc_errors
        self.refresh()
        for pkt in self.parser.feed(data):
            self._dirty = True
            self.stats.packets += 1
            name = P.INSTRUCTION_NAMES.get(pkt.instruction, hex(pkt.instruction))
            self.stats.by_instruction[name] = self.stats.by_instruction.get(name, 0) + 1
            out.extend(self.handle(pkt, now_s))
        new_errors = self.parser.crc_errors - before
        if new_errors:
            self.stats.crc_errors += new_errors
            if self.board is not None:
                self.board.set("Packet Error Count", min(self.stats.crc_errors, 0xFFFF))
            for dxl_id in self.parser.corrupt_ids[-new_errors:]:
                dev = self.devices.get(dxl_id)
                if dev is not None and dev.status_return_level() >= 2:  # only a unicast packet gets an answer
                    out.append((self._delay(dev), P.status(dxl_id, P.ERR_CRC | dev.alert())))
        del self.parser.corrupt_ids[:]
        self.stats.answered += len(out)
        return out

    def _delay(self, dev) -> float:
        return dev.get("Return Delay Time") * 2e-6

    def _answer(self, dev, error: int, data: bytes = b"", kind: str = "read") -> list[tuple[float, bytes]]:
        level = dev.status_return_level()
        if kind == "ping" or level >= 2 or (kind == "read" and level >= 1):
            return [(self._delay(dev), P.status(dev.id, error, data))]
        return []

    def handle(self, pkt: P.Packet, now_s: float) -> list[tuple[float, bytes]]:
        inst, prm = pkt.instruction, pkt.params
        if pkt.id == P.BROADCAST_ID:
            return self._broadcast(inst, prm, now_s)
        dev = self.devices.get(pkt.id)
        if dev is None:
            return []
        dev.last_instruction_s = now_s
        if inst == P.PING:
            return self._answer(dev, dev.alert(), dev.table["Model Number"].encode(dev.get("Model Number"))
                                + bytes([dev.get("Firmware Version")]), "ping")
        if inst == P.READ:
            if len(prm) != 4:
                return self._answer(dev, P.ERR_DATA_LENGTH)
            address, length = P.parse_address_length(prm)
            error, data = dev.read(address, length)
            return self._answer(dev, error, data)
        if inst == P.WRITE:
            if len(prm) < 3:
                return self._answer(dev, P.ERR_DATA_LENGTH, kind="write")
            address = prm[0] | (prm[1] << 8)
            return self._answer(dev, dev.write(address, prm[2:]), kind="write")
        if inst == P.REBOOT and isinstance(dev, ServoDevice):
            dev.reboot()
            return self._answer(dev, 0, kind="write")
        return self._answer(dev, P.ERR_INSTRUCTION, kind="write")

    def _broadcast(self, inst: int, prm: bytes, now_s: float) -> list[tuple[float, bytes]]:
        out = []
        if inst == P.PING:
            for dev in sorted(self.devices.values(), key=lambda d: d.id):
                dev.last_instruction_s = now_s
                out.append((self._delay(dev), P.status(dev.id, dev.alert(), dev.table["Model Number"].encode(
                    dev.get("Model Number")) + bytes([dev.get("Firmware Version")]))))
            return out
        if inst in (P.SYNC_READ, P.FAST_SYNC_READ) and len(prm) >= 4:
            address, length = P.parse_address_length(prm)
            records = []
            for dxl_id in prm[4:]:
                dev = self.devices.get(dxl_id)
                if dev is None:
                    if inst == P.FAST_SYNC_READ:
                        return []  # the chain of answers breaks at a missing device
                    continue
                dev.last_instruction_s = now_s
                error, data = dev.read(address, length)
                if len(data) != length:
                    data = bytes(length)
                records.append((self._delay(dev), error, dxl_id, data))
            if inst == P.SYNC_READ:
                return [(delay, P.status(i, e, d)) for delay, e, i, d in records]
            if records:
                return [(records[0][0], P.fast_status([(e, i, d) for _, e, i, d in records]))]
            return []
        if inst == P.SYNC_WRITE and len(prm) >= 4:
            address, length = P.parse_address_length(prm)
            body = prm[4:]
            for k in range(0, len(body) - length, length + 1):
                dev = self.devices.get(body[k])
                if dev is not None:
                    dev.last_instruction_s = now_s
                    dev.write(address, body[k + 1:k + 1 + length])
            return []
        if inst == P.BULK_READ:
            for k in range(0, len(prm) - 4, 5):
                dev = self.devices.get(prm[k])
                if dev is None:
                    continue
                dev.last_instruction_s = now_s
                address, length = P.parse_address_length(prm[k + 1:k + 5])
                error, data = dev.read(address, length)
                out.append((self._delay(dev), P.status(dev.id, error, data)))
            return out
        if inst == P.BULK_WRITE:
            k = 0
            while k + 5 <= len(prm):
                address, length = P.parse_address_length(prm[k + 1:k + 5])
                dev = self.devices.get(prm[k])
                if dev is not None:
                    dev.last_instruction_s = now_s
                    dev.write(address, prm[k + 5:k + 5 + length])
                k += 5 + length
            return []
        if inst == P.WRITE and len(prm) >= 3:
            for dev in self.devices.values():
                dev.last_instruction_s = now_s
                dev.write(prm[0] | (prm[1] << 8), prm[2:])
        return []


def contract_leg(design, contract: dict):
    """The leg of `design` with the shape a policy's contract lists for it (its training set), or None."""
    from laminate.design import Shape
    from laminate.leg import evaluate

    vec = np.asarray(design.as_array(), dtype=float)
    d = (contract or {}).get("design", {})
    for v, s in zip(d.get("set", []), d.get("shapes", []) or []):
        if np.allclose(v, vec, atol=1e-9):
            return evaluate(design, Shape.from_sequence(list(s)))
    return None


def virtual_model(leg):
    """The MuJoCo model the virtual robot simulates: the design's robot on a flat floor."""
    from simulate.model import RobotConfig, compile_robot
    from simulate.terrain import TerrainConfig

    return compile_robot(leg, RobotConfig(terrain=TerrainConfig(kind="plane", roughness_m=0.0)))


def open_pty(link: str | Path) -> tuple[int, int, str]:
    """A raw pseudo-terminal pair; the slave's device path is symlinked (atomically) at `link`."""
    link = Path(link)
    if link.exists() and not link.is_symlink():
        raise InputError(f"--link: {link} exists and is not a symlink; choose another path")
    if not link.parent.is_dir():
        raise InputError(f"--link: folder {link.parent} does not exist")
    master, slave = os.openpty()
    tty.setraw(slave)
    os.set_blocking(master, False)
    name = os.ttyname(slave)
    tmp = link.with_name(f".{link.name}.{os.getpid()}.tmp")
    if tmp.is_symlink():
        tmp.unlink()
    os.symlink(name, tmp)
    os.replace(tmp, link)
    return master, slave, name


def serve(robot: VirtualRobot, link: str | Path, duration_s: float | None = None, log=None,
          stop: list | None = None) -> BusStats:
    """Run the virtual robot on a pseudo-terminal at `link` until SIGINT/SIGTERM or `duration_s`.

    Physics follows the wall clock in 2 ms steps (at most MAX_CATCH_UP_S behind; beyond that the
    lost time is skipped and counted); packets are answered between steps, as they arrive."""
    master, slave, name = open_pty(link)
    stop = [] if stop is None else stop  # append to it (another thread) to stop
    main = threading.current_thread() is threading.main_thread()
    old = {s: signal.signal(s, lambda *_: stop.append(1)) for s in (signal.SIGINT, signal.SIGTERM)} if main else {}
    dt = float(robot.model.opt.timestep)
    say = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    say(f"virtual robot: {len(robot.servos)} servos and {'the' if robot.board else 'no'} IMU board on {name}, "
        f"linked at {link} (Ctrl-C stops)")
    t0 = time.monotonic()
    steps = 0
    try:
        while not stop:
            now = time.monotonic()
            if duration_s is not None and now - t0 >= duration_s:
                break
            due = int((now - t0) / dt) - steps
            if robot.paused:  # frozen state (tests): answer packets, keep the clock
                steps += max(due, 0)
                due = 0
            if due * dt > MAX_CATCH_UP_S:  # too far behind (machine busy): skip, do not burst
                skip = due - 1
                robot.stats.skipped_steps += skip
                steps += skip
                due = 1
            if due > 0:  # one step, then look at the port again: answers never wait for a catch-up
                robot.step(t0 + steps * dt)
                steps += 1
                wait = 0.0
            else:
                wait = max(t0 + (steps + 1) * dt - time.monotonic(), 0.0)
            try:
                ready, _, _ = select.select([master], [], [], wait)
            except InterruptedError:
                continue
            if not ready:
                continue
            try:
                chunk = os.read(master, 4096)
            except (BlockingIOError, InterruptedError):
                continue
            if not chunk:
                continue
            for delay, answer in robot.feed(chunk, time.monotonic()):
                if delay > 0:
                    time.sleep(delay)
                try:
                    os.write(master, answer)
                except BlockingIOError:
                    pass  # nobody reads: the answer is lost, as on a bus
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        try:
            if Path(link).is_symlink() and os.readlink(link) == name:
                Path(link).unlink()
        except OSError:
            pass
        os.close(master)
        os.close(slave)
    return robot.stats


class VirtualRobotProcess:
    """`legs robot virtual` in a child process (examples, tests, benchmarks); a context manager.

    `link` is its port once started; `stop()` sends SIGTERM and returns its bus counters (--stats)."""

    def __init__(self, design, link: str | Path, *extra: str, stats: str | Path | None = None,
                 timeout_s: float = 120.0):
        import subprocess

        self.link = Path(link)
        self.stats = Path(stats) if stats is not None else self.link.with_name(self.link.name + "-stats.json")
        args = [sys.executable, "-m", "laminate.cli", "robot", "virtual", *map(str, design), "--link",
                str(self.link), "--stats", str(self.stats), *map(str, extra)]
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        t = time.monotonic()
        while not self.link.exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f"the virtual robot exited: {self.proc.stderr.read().strip()}")
            if time.monotonic() - t > timeout_s:
                self.stop()
                raise RuntimeError(f"the virtual robot did not link its port in {timeout_s:g} s")
            time.sleep(0.05)

    def stop(self) -> dict:
        import json
        import subprocess

        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return json.loads(self.stats.read_text()) if self.stats.exists() else {}

    def __enter__(self) -> "VirtualRobotProcess":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
