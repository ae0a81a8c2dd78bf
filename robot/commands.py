"""`legs robot scan | run | replay | virtual | calibrate` (thin: the work is in robot.bus, loop, log, virtual)."""

from __future__ import annotations

import json
import math
import signal
import sys

from laminate.errors import InputError

def _design(args) -> list[float]:
    """The five design values the leg options name (the same options, checks and messages as every
    leg-taking command: laminate.resolve). Nothing is solved: the runtime needs only the design vector."""
    from laminate.resolve import leg_request

    return [float(x) for x in leg_request(args).design.as_array()]


def _leg(args, contract: dict | None = None):
    """The solved leg the leg options name (laminate.resolve; exit 1 when no valid leg exists). With a
    policy's contract, a design it was trained on takes the shape listed there."""
    from laminate.resolve import leg_request, resolve_leg

    from .virtual import contract_leg

    req = leg_request(args)
    if contract is not None and req.shape is None and not req.where:
        leg = contract_leg(req.design, contract)
        if leg is not None:
            return leg
    return resolve_leg(args).leg


def safety_arguments(p) -> None:
    """The safety and timing options of every command that runs a policy on the robot."""
    p.add_argument("--soft-start", type=float, default=2.0, metavar="S", help="ramp to standing (default 2 s)")
    p.add_argument("--tilt-limit", type=float, default=45.0, metavar="DEG", help="stop beyond this tilt (default 45)")
    p.add_argument("--min-voltage", type=float, default=9.9, metavar="V",
                   help="stop below this battery voltage (default 9.9 V)")
    p.add_argument("--max-temperature", type=float, default=70.0, metavar="C",
                   help="stop above this servo temperature (default 70 C)")
    p.add_argument("--watchdog", type=float, default=0.1, metavar="S", help="servo bus watchdog (default 0.1 s)")
    p.add_argument("--max-missed-reads", type=int, default=3, metavar="N",
                   help="stop after N missed reads in a row (default 3; the ones before hold the last goals)")
    p.add_argument("--sensor-delay", type=float, default=None, metavar="S",
                   help="extra delay of the sensed terms (default: the contract's robot.sensor_delay_s, 0)")


def run_config(args, contract: dict, duration_s):
    """The loop's RunConfig from the safety options and the policy's contract."""
    from .loop import RunConfig
    from .safety import SafetyConfig

    delay = args.sensor_delay
    if delay is None:
        delay = float(contract.get("conventions", {}).get("robot", {}).get("sensor_delay_s", 0.0))
    return RunConfig(duration_s=duration_s, watchdog_s=args.watchdog, sensor_delay_s=delay,
                     safety=SafetyConfig(soft_start_s=args.soft_start, tilt_limit_rad=math.radians(args.tilt_limit),
                                         min_voltage_v=args.min_voltage, max_temperature_c=args.max_temperature,
                                         max_missed_reads=args.max_missed_reads))


def _calibration(path):
    from .bus import Calibration
    return Calibration() if path is None else Calibration.load(path)


def _port_args(p, required=True):
    p.add_argument("--port", required=required, metavar="PORT", help="serial device (e.g. /dev/ttyACM0) or a virtual robot's --link")
    p.add_argument("--baud", type=int, default=1_000_000, help="bus baud rate (default 1000000)")
    p.add_argument("--calibration", default=None, metavar="FILE", help="calibration JSON of `legs robot calibrate`")


def register(sub) -> None:
    from laminate.cli import add_group
    from laminate.resolve import add_leg_arguments

    rs = add_group(sub, "robot", help="run a policy on the robot (or the virtual robot): scan, run, replay, "
                                      "virtual, calibrate")

    p = rs.add_parser("scan", help="ping servos 1-8 and the IMU board: models, firmware, voltage")
    _port_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_scan)

    p = rs.add_parser("run", help="run a policy at 100 Hz with soft start, safety stops and a tick log")
    _port_args(p)
    p.add_argument("--policy", required=True, metavar="POLICY", help="exported policy folder or 'shipped'")
    add_leg_arguments(p)
    p.add_argument("--vx", type=float, default=None, help="forward velocity command (m/s)")
    p.add_argument("--wz", type=float, default=None, help="yaw rate command (rad/s)")
    p.add_argument("--teleop", action="store_true", help="command from the keyboard (or a gamepad with pygame)")
    p.add_argument("--log", required=True, metavar="FILE", help="tick log to write (JSON Lines)")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="seconds of policy (default: until stopped)")
    safety_arguments(p)
    p.add_argument("--no-fast-sync-read", action="store_true", help="use plain sync read only")
    p.set_defaults(func=cmd_run)

    p = rs.add_parser("replay", help="summary and plots of a tick log")
    p.add_argument("log", metavar="LOG", help="a tick log written by `legs robot run` or `legs robot virtual`")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, metavar="PNG", help="write velocity/tracking/power/timing plots")
    p.set_defaults(func=cmd_replay)

    p = rs.add_parser("virtual", help="a virtual robot on a pseudo-terminal (Protocol 2.0 over MuJoCo, real time)")
    add_leg_arguments(p)
    p.add_argument("--link", required=True, metavar="PATH", help="where to link the pseudo-terminal's device")
    p.add_argument("--policy", default=None, metavar="POLICY", help="take the leg shape from this policy's contract")
    p.add_argument("--duration", type=float, default=None, metavar="S", help="stop after S seconds")
    p.add_argument("--battery-v", type=float, default=11.1, help="battery voltage (default 11.1)")
    p.add_argument("--temperature-c", type=float, default=30.0, help="servo temperature (default 30)")
    p.add_argument("--missing", type=int, nargs="*", default=(), metavar="ID", help="ids that do not answer")
    p.add_argument("--start-roll-deg", type=float, default=0.0, help="start rolled by this angle (degrees, default 0)")
    p.add_argument("--imu-fault", choices=["zeros"], default=None, help="the IMU reports zeros")
    p.add_argument("--stats", default=None, metavar="FILE", help="write the bus counters as JSON when stopped")
    p.set_defaults(func=cmd_virtual)

    p = rs.add_parser("calibrate", help="record the standing pose: hold the robot standing, torque off")
    _port_args(p)
    add_leg_arguments(p)  # the leg whose standing pose is recorded
    p.add_argument("--out", required=True, metavar="FILE", help="calibration JSON to write")
    p.add_argument("--signs", type=int, nargs=8, default=None, metavar="S", help="8 joint signs (1 or -1)")
    p.set_defaults(func=cmd_calibrate)

    from .trial_commands import register_analysis  # `legs robot trials` and `legs robot analyse`
    register_analysis(rs)


def _open_bus(args, fast=True):
    from .bus import Bus
    return Bus(args.port, _calibration(args.calibration), baud=args.baud, fast_sync_read=fast).open()


def cmd_scan(args) -> int:
    from .bus import BusError

    bus = _open_bus(args)
    try:
        rows = bus.scan()
    except BusError as e:
        raise InputError(f"scan: {e}") from None
    finally:
        bus.close()
    if args.json:
        print(json.dumps({"port": args.port, "devices": rows, "notes": bus.notes}))
    else:
        for r in rows:
            if r["found"]:
                volts = f", {r['voltage_v']:.1f} V" if r.get("voltage_v") is not None else ""
                print(f"id {r['id']:3d} {r['device']:9s}: model {r['model_number']}, firmware {r['firmware']}{volts}")
            else:
                print(f"id {r['id']:3d} {r['device']:9s}: no answer")
        for n in bus.notes:
            print(f"note: {n}")
    return 0 if all(r["found"] for r in rows) else 1


def cmd_calibrate(args) -> int:
    import numpy as np

    from simulate.observation import q_offset

    from .bus import DEFAULT_SIGNS, BusError, Calibration

    design = _design(args)
    bus = _open_bus(args)
    try:
        bus.require_all()
        bus.torque_off_quietly()
        ticks = np.array([bus.read_item(i, "Present Position") for i in bus.cal.ids], float)
    except BusError as e:
        raise InputError(f"calibrate: {e}") from None
    finally:
        bus.close()
    standing = q_offset(design[2])[0]
    cal = Calibration.from_standing(ticks, standing, signs=tuple(args.signs or DEFAULT_SIGNS),
                                    ids=bus.cal.ids, board_id=bus.cal.board_id, imu_axes=bus.cal.imu_axes,
                                    source=f"legs robot calibrate on {args.port}")
    cal.save(args.out)
    print(f"calibration: offsets {[round(o, 1) for o in cal.offset_ticks]} ticks -> {args.out}")
    return 0


def cmd_run(args) -> int:
    from .bus import BusError, ServoSetup
    from .log import TickLog
    from .loop import load_contract, policy_folder, run
    from .teleop import FixedCommand, Keyboard, interactive, teleop_source

    design = _design(args)
    if args.teleop and (args.vx is not None or args.wz is not None):
        raise InputError("--teleop: give either --teleop or --vx/--wz, not both")
    folder = policy_folder(args.policy)
    contract = load_contract(folder)
    config = run_config(args, contract, args.duration)
    delay = config.sensor_delay_s
    setup = ServoSetup(knee_range_rad=design[2], watchdog_s=args.watchdog)
    policy = contract.policy(threads=1)
    bus = _open_bus(args, fast=not args.no_fast_sync_read)
    stop_flag: list = []
    handlers = {s: signal.signal(s, lambda n, _f: stop_flag.append(signal.Signals(n).name))
                for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            bus.require_all()
            bus.configure(setup)
        except BusError as e:
            raise InputError(f"run: {e}") from None
        if args.teleop:
            source, mode = teleop_source()
        else:
            source = FixedCommand(args.vx or 0.0, args.wz or 0.0, Keyboard() if interactive() else None)
            mode = f"fixed v_x {args.vx or 0.0:g} m/s, w_z {args.wz or 0.0:g} rad/s"
        header = {"port": args.port, "policy": str(folder), "design": design, "command_mode": mode,
                  "rate_hz": contract["control_rate_hz"], "calibration": bus.cal.to_dict(),
                  "safety": config.safety.__dict__, "watchdog_s": args.watchdog, "sensor_delay_s": delay,
                  "duration_s": args.duration, "soft_start_s": args.soft_start,
                  "observation_labels": [lab for t in contract["observation"]["terms"] for lab in t["labels"]]}
        log = TickLog(args.log, header)
        say = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
        say(f"robot: {mode}; soft start {args.soft_start:g} s; logging to {args.log}")
        try:
            result = run(bus, policy, contract, design, source, log, config, stop_flag, setup, say=say)
        finally:
            source.close()
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)
        bus.close()
    for n in result["notes"]:
        print(f"note: {n}", file=sys.stderr)
    return 0 if result["kind"] in ("done", "signal", "estop") else 1


def cmd_replay(args) -> int:
    from .log import plot, read_log, summarise

    header, ticks, stop = read_log(args.log)
    summary = summarise(header, ticks, stop)
    if args.plot:
        if not ticks:
            raise InputError("--plot: the log has no ticks")
        summary["plot"] = str(plot(header, ticks, args.plot))
    if args.json:
        print(json.dumps(summary))
        return 0
    for k, v in summary.items():
        if isinstance(v, float):
            v = f"{v:.4g}"
        elif isinstance(v, list):
            v = ", ".join(f"{x:.3g}" if isinstance(x, float) else str(x) for x in v)
        print(f"{k:24s} {v}")
    return 0


def cmd_virtual(args) -> int:
    from .virtual import VirtualOptions, VirtualRobot, serve, virtual_model

    options = VirtualOptions(battery_v=args.battery_v, temperature_c=args.temperature_c,
                             missing_ids=tuple(args.missing), start_roll_rad=math.radians(args.start_roll_deg),
                             imu_fault=args.imu_fault)
    if args.duration is not None and not args.duration > 0:
        raise InputError(f"--duration: must be > 0 s, got {args.duration}")
    from pathlib import Path
    link = Path(args.link)
    if not link.parent.is_dir() or (link.exists() and not link.is_symlink()):
        raise InputError(f"--link: {link} must be a new name (or an old link) in an existing folder")
    contract = None
    if args.policy is not None:
        from .loop import load_contract, policy_folder
        contract = load_contract(policy_folder(args.policy))
    robot = VirtualRobot(virtual_model(_leg(args, contract)), options)
    stats = serve(robot, args.link, duration_s=args.duration)
    summary = {k: v for k, v in stats.__dict__.items()}
    summary["sim_time_s"] = float(robot.data.time)
    summary["body_position_m"] = [float(x) for x in robot.data.qpos[robot.layout.root_qpos[0:3]]]
    print(json.dumps(summary), file=sys.stderr, flush=True)
    if args.stats:
        from laminate.fileio import atomic_write, ensure_writable_file
        atomic_write(ensure_writable_file(args.stats, "--stats"), json.dumps(summary) + "\n")
    return 0
