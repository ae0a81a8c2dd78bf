"""`legs sim ...`: export, view and video of the robot model (registered by laminate.cli).

Every subcommand takes the leg the same way: five design numbers (TRAVEL_OFFSET TRAVEL_LENGTH
INPUT_RANGE KP KS, SI) whose shape is solved with laminate.optimise.solve, optionally with
`--shape` (8 numbers, skip solving), or `--designs FILE.csv --row N` (a designs file row).

More `legs sim` subcommands (the training environment's) register themselves by listing a
module with a `register_sim(simsub)` function in SIM_COMMAND_MODULES below.
"""

from __future__ import annotations

import importlib
import sys

from laminate.errors import InputError

# Modules adding `legs sim` subcommands: each has register_sim(simsub). Missing ones are skipped.
SIM_COMMAND_MODULES = ("simulate.commands", "simulate.env_commands")


def register(sub) -> None:
    sim = sub.add_parser("sim", help="MuJoCo robot model: export, view, video (and the environment)",
                         description="MuJoCo model of the robot compiled from the leg geometry.")
    simsub = sim.add_subparsers(dest="sim_command", metavar="SIM_COMMAND", parser_class=type(sim))
    sim.set_defaults(func=lambda args: (sim.print_help(), 2)[1])
    for name in SIM_COMMAND_MODULES:
        try:
            module = sys.modules[__name__] if name == __name__ else importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name == name:
                continue
            raise
        module.register_sim(simsub)


def register_sim(simsub) -> None:
    p = simsub.add_parser("export", help="write the robot as MJCF (plain MuJoCo loads it)",
                          description="Compile the robot for one leg design and write MJCF XML.")
    _leg_arguments(p)
    p.add_argument("--out", required=True, help="output .xml file")
    p.set_defaults(func=_export)

    p = simsub.add_parser("view", help="interactive viewer with a scripted trot (needs a display)")
    _leg_arguments(p)
    _gait_arguments(p)
    p.add_argument("--seconds", type=float, default=None, help="close after this long (default: never)")
    p.set_defaults(func=_view)

    p = simsub.add_parser("video", help="render a scripted trot offscreen to an MP4 (EGL or OSMesa)")
    _leg_arguments(p)
    _gait_arguments(p)
    p.add_argument("--out", required=True, help="output .mp4 file")
    p.add_argument("--seconds", type=float, default=4.0)
    p.add_argument("--fps", type=int, default=30)
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.set_defaults(func=_video)


def _leg_arguments(p) -> None:
    p.add_argument("design", nargs="*", type=str, metavar="D",
                   help="TRAVEL_OFFSET TRAVEL_LENGTH INPUT_RANGE KP KS (m, m, rad, N·m/rad, N·m/rad)")
    p.add_argument("--shape", nargs=8, metavar="X", help="the 8 shape variables (skip solving)")
    p.add_argument("--designs", metavar="CSV", help="read the leg from a designs file instead")
    p.add_argument("--row", type=int, default=0, help="row of --designs (0 = first data row)")
    p.add_argument("--seed", type=int, default=0, help="seed of the shape solve")
    p.add_argument("--terrain", choices=("hfield", "plane"), default="hfield", help="floor (default hfield)")
    p.add_argument("--allow-invalid", action="store_true", help="build legs that violate a constraint")


def _gait_arguments(p) -> None:
    p.add_argument("--gait-hz", type=float, default=2.0, help="trot frequency")
    p.add_argument("--hip-amplitude", type=float, default=0.3, help="hip swing (rad)")


def leg_from_args(args):
    """The Leg the arguments name (InputError with a one-line reason otherwise)."""
    from laminate.design import Design, Shape, read_csv
    from laminate.leg import evaluate

    if args.designs:
        if args.design or args.shape:
            raise InputError("give either design numbers or --designs, not both")
        records = read_csv(args.designs)
        if not 0 <= args.row < len(records):
            raise InputError(f"--row: {args.designs} has rows 0..{len(records) - 1}, got {args.row}")
        rec = records[args.row]
        return evaluate(rec.design, rec.shape)
    if len(args.design) != 5:
        raise InputError(f"design: expected 5 numbers TRAVEL_OFFSET TRAVEL_LENGTH INPUT_RANGE KP KS, "
                         f"got {len(args.design)}")
    design = Design.from_sequence(args.design)
    if args.shape:
        return evaluate(design, Shape.from_sequence(args.shape))
    from laminate.optimise import solve

    res = solve(design, seed=args.seed)
    if not res.valid and not args.allow_invalid:
        failed = ", ".join(c.name for c in res.leg.violations()) or "the linkage does not close"
        raise InputError(f"design: no valid leg shape found (best shape violates {failed}); "
                         f"try another --seed, --shape, or --allow-invalid")
    return res.leg


def _readable(path) -> None:
    """Give a finished output the usual permissions (atomic writes start as 0600 temp files)."""
    import os

    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


def no_backend_message(errors: dict) -> str:
    detail = "; ".join(f"{k}: {v}" for k, v in errors.items())
    return (f"no offscreen OpenGL backend works here ({detail}). Install libegl1 (EGL) or libosmesa6 "
            f"(OSMesa), or set MUJOCO_GL to one that works")


def _config(args):
    from .model import RobotConfig
    from .terrain import TerrainConfig

    return RobotConfig(terrain=TerrainConfig(kind=args.terrain), require_valid=not args.allow_invalid)


def _gait(args):
    from .viewer import Gait

    return Gait(frequency_hz=args.gait_hz, hip_amplitude_rad=args.hip_amplitude)


def _export(args) -> int:
    from laminate.fileio import atomic_write, ensure_writable_file

    out = ensure_writable_file(args.out)
    leg = leg_from_args(args)
    import mujoco

    from .model import export_xml, total_mass_kg

    xml = export_xml(leg, _config(args))
    model = mujoco.MjModel.from_xml_string(xml)  # what a plain MuJoCo user will load
    atomic_write(out, xml)
    _readable(out)
    print(f"wrote {out}: nq {model.nq}, nv {model.nv}, nu {model.nu}, nsensordata {model.nsensordata}, "
          f"mass {total_mass_kg(model):.4f} kg")
    return 0


def _view(args) -> int:
    leg = leg_from_args(args)
    from .model import compile_robot
    from .viewer import RenderUnavailable, view

    model = compile_robot(leg, _config(args))
    try:
        view(model, _gait(args), seconds=args.seconds)
    except RenderUnavailable as e:
        print(f"legs sim view: {e}", file=sys.stderr)
        return 1
    return 0


def _video(args) -> int:
    from laminate.fileio import ensure_writable_file

    out = ensure_writable_file(args.out)
    if out.suffix.lower() != ".mp4":
        raise InputError(f"--out: expected a .mp4 file name, got {out.name}")
    for name in ("seconds", "fps", "width", "height"):
        if not getattr(args, name) > 0:
            raise InputError(f"--{name}: must be > 0, got {getattr(args, name)}")
    leg = leg_from_args(args)
    gait = _gait(args)
    from .viewer import RenderUnavailable, legs_to_json, probe_backend, render_video_isolated

    # Probe OpenGL before importing mujoco here: a bad MUJOCO_GL makes that import fail.
    backend, errors = probe_backend()
    try:
        if backend is None:
            raise RenderUnavailable(no_backend_message(errors))
        from .model import build_spec

        build_spec(leg, _config(args))  # bad legs or config fail here, before any rendering
        path, backend = render_video_isolated(legs_to_json([leg] * 4), out, args.seconds, args.fps,
                                              args.width, args.height, gait, args.terrain, backend=backend)
    except RenderUnavailable as e:
        print(f"legs sim video: {e}", file=sys.stderr)
        return 1
    _readable(path)
    print(f"wrote {path} ({args.seconds:g} s at {args.fps} fps, {args.width}x{args.height}, {backend})")
    return 0
