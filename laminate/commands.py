"""`legs solve`, `legs check`, `legs span`, `legs space plot`: thin wrappers over the library."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from .design import DESIGN_FIELDS
from .errors import InputError


def _design_args(p) -> None:
    p.add_argument("travel_offset", metavar="TRAVEL_OFFSET", help="hip to retracted foot l_oe' (m)")
    p.add_argument("travel_length", metavar="TRAVEL_LENGTH", help="foot stroke l_ee' (m)")
    p.add_argument("input_range", metavar="INPUT_RANGE", help="knee rotation for the full stroke (rad)")
    p.add_argument("parallel_stiffness", metavar="KP", help="parallel stiffness k_p (N·m/rad, 0 = none)")
    p.add_argument("series_stiffness", metavar="KS", help="series stiffness k_s (N·m/rad)")


def design_from_args(args):
    from .design import Design

    return Design(*(getattr(args, name) for name in DESIGN_FIELDS))


def register(sub) -> None:
    p = sub.add_parser("solve", help="find a leg shape for five design parameters and draw it")
    _design_args(p)
    p.add_argument("--seed", type=int, default=0, help="random seed of the optimiser (default 0)")
    p.add_argument("--attempts", type=int, default=3, help="optimisations tried before giving up (default 3)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    p.add_argument("--out", default=".", help="folder for leg.png and leg.json (default: current folder)")
    p.set_defaults(func=cmd_solve)

    p = sub.add_parser("check", help="evaluate the legs of a designs CSV without optimising")
    p.add_argument("file", metavar="FILE.csv")
    p.add_argument("--json", action="store_true", help="print a JSON list, one object per row")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("span", help="span the design space (Algorithm 1) into DIR/designs.csv")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--resume", action="store_true", help="continue a killed run in DIR")
    p.add_argument("--ray", metavar="ADDRESS", default=None, help="run on a Ray cluster ('local' starts one here)")
    p.add_argument("--max-optimisations", type=int, default=None, metavar="N", help="budget of optimisations")
    p.add_argument("--max-attempts", type=int, default=3, help="tries per design before giving up (0: unlimited)")
    p.add_argument("--origin", type=float, nargs=5, default=None, metavar="D", help="d0 (default: the paper's)")
    p.add_argument("--step", type=float, nargs=5, default=None, metavar="S", help="s_D (default: the paper's)")
    p.add_argument("--upper", type=float, nargs=5, default=None, metavar="D", help="upper corner of the region")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_span)

    space = sub.add_parser("space", help="design-space tools")
    ssub = space.add_subparsers(dest="space_command", metavar="SUBCOMMAND", parser_class=sub._parser_class)
    p = ssub.add_parser("plot", help="the paper's Fig. 5: 2-D histograms of a design set")
    p.add_argument("file", metavar="DESIGNS.csv")
    p.add_argument("--out", required=True, metavar="FILE.png")
    p.set_defaults(func=cmd_space_plot)
    space.set_defaults(func=lambda args: _usage(space))


def _usage(parser) -> int:
    parser.print_help()
    return 2


def _solve_design(design, seed: int, attempts: int):
    from .optimise import solve

    if attempts < 1:
        raise InputError(f"--attempts: must be >= 1, got {attempts}")
    best = None
    for k in range(attempts):
        res = solve(design, seed=seed + k, start=best.shape if best is not None else None)
        if best is None or res.valid or res.leg.cost < best.leg.cost:
            best = res
        if res.valid:
            break
    return best


def cmd_solve(args) -> int:
    from .drawing import save_png
    from .fileio import atomic_write, ensure_writable_dir
    from .report import leg_report

    design = design_from_args(args)
    out = ensure_writable_dir(args.out)
    res = _solve_design(design, args.seed, args.attempts)
    leg = res.leg
    payload = leg.to_json()
    save_png(leg, out / "leg.png")
    atomic_write(out / "leg.json", json.dumps(payload, indent=1))
    if args.json:
        print(json.dumps(payload))
    else:
        print(leg_report(leg))
        print(f"\ndrawing: {out / 'leg.png'}")
    return 0 if leg.valid else 1


def cmd_check(args) -> int:
    from .design import read_csv
    from .leg import evaluate
    from .report import leg_report

    records = read_csv(args.file, require_shape=True)
    legs = [evaluate(r.design, r.shape) for r in records]
    if args.json:
        print(json.dumps([leg.to_json() for leg in legs]))
    else:
        for i, leg in enumerate(legs, start=1):
            print(f"=== row {i} ===")
            print(leg_report(leg))
        n_ok = sum(leg.valid for leg in legs)
        print(f"\n{n_ok} of {len(legs)} legs valid")
    return 0


def cmd_span(args) -> int:
    from .span import SpanConfig, span

    kw = {"max_attempts": args.max_attempts, "seed": args.seed}
    if args.origin:
        kw["origin"] = tuple(args.origin)
    if args.step:
        kw["step"] = tuple(args.step)
    if args.upper:
        kw["upper"] = tuple(args.upper)
    res = span(args.out, SpanConfig(**kw), workers=args.workers, resume=args.resume,
               max_optimisations=args.max_optimisations, ray_address=args.ray)
    print(f"{res.valid} valid designs from {res.optimisations} optimisations "
          f"({res.from_journal} from the journal), {res.given_up} given up, {res.pending} pending, "
          f"{res.wall_s:.1f} s -> {Path(args.out) / 'designs.csv'}")
    return 0


def cmd_space_plot(args) -> int:
    from .design import read_csv
    from .fileio import ensure_writable_file
    from .spaceplot import save_space_plot

    records = read_csv(args.file, require_shape=False)
    out = ensure_writable_file(args.out)
    save_space_plot([r.design for r in records], out)
    print(f"{len(records)} designs -> {out}", file=sys.stderr)
    return 0
