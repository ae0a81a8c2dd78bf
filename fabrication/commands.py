"""`legs fab` (cut files, printed parts, BOM and plan for one design) and `legs prbm` (flexure check).

Both take a design as five numbers (solved with laminate.optimise.solve) or as a row of a
designs CSV (laminate.design.format_csv columns; the row's shape is used when present).
"""

from __future__ import annotations

import sys

DESIGN_HELP = "design parameters: travel_offset (m), travel_length (m), input_range (rad), k_p, k_s (N·m/rad)"


def _add_design_args(p) -> None:
    p.add_argument("design", nargs="*", type=str, metavar="D",
                   help="TRAVEL_OFFSET TRAVEL_LENGTH INPUT_RANGE KP KS (" + DESIGN_HELP + ")")
    p.add_argument("--designs", metavar="CSV", help="designs file (columns travel_offset..series_stiffness, "
                   "l_ab..l_ss, cost) instead of the five numbers")
    p.add_argument("--row", type=int, metavar="N", help="row of --designs, 0 = first data row")
    p.add_argument("--seed", type=int, default=0, help="optimiser seed when the shape must be solved (default 0)")


def resolve_leg(args, command: str):
    """The solved leg the arguments ask for, or an exit code 1 with a message when none is valid."""
    from laminate.design import Design, read_csv
    from laminate.errors import InputError
    from laminate.leg import evaluate

    if args.designs is not None:
        if args.design:
            raise InputError("give either the five design numbers or --designs CSV --row N, not both")
        if args.row is None:
            raise InputError("--row: required with --designs")
        records = read_csv(args.designs, require_shape=False)
        if not 0 <= args.row < len(records):
            raise InputError(f"--row: {args.row} is out of range; {args.designs} has rows 0..{len(records) - 1}")
        rec = records[args.row]
        if rec.shape is not None:
            leg = evaluate(rec.design, rec.shape)
            if not leg.valid:
                bad = ", ".join(c.name for c in leg.violations()) or "the linkage does not close"
                print(f"legs {command}: row {args.row} of {args.designs} is not a valid leg ({bad})", file=sys.stderr)
                return None
            return leg
        design = rec.design
    else:
        if args.row is not None:
            raise InputError("--row: only with --designs")
        if len(args.design) != 5:
            raise InputError(f"design: expected 5 numbers ({DESIGN_HELP}), got {len(args.design)}")
        design = Design(*args.design)
    from laminate.optimise import solve

    result = solve(design, seed=args.seed)
    if not result.valid:
        bad = ", ".join(c.name for c in result.leg.violations()) or "the linkage does not close"
        print(f"legs {command}: no valid leg found for design {list(design.as_dict().values())} "
              f"with seed {args.seed} (violates: {bad}); try another --seed", file=sys.stderr)
        return None
    return result.leg


def _positive_mm(name, value):
    from laminate.errors import InputError

    if value is None:
        return None
    if not value > 0:
        raise InputError(f"{name}: must be > 0 mm, got {value:g}")
    return value * 1e-3


def fab_main(args) -> int:
    from laminate.errors import InputError

    from .build import build_outputs, check_out_dir, write_outputs
    from .config import FabConfig

    check_out_dir(args.out)  # fail before any work
    cfg = FabConfig()
    changes = {}
    if args.kerf_mm is not None:
        if not args.kerf_mm >= 0:
            raise InputError(f"--kerf-mm: must be >= 0, got {args.kerf_mm:g}")
        changes["kerf_m"] = args.kerf_mm * 1e-3
    if args.sheet_mm is not None:
        changes["sheet_width_m"] = _positive_mm("--sheet-mm width", args.sheet_mm[0])
        changes["sheet_height_m"] = _positive_mm("--sheet-mm height", args.sheet_mm[1])
    if args.tab_mm is not None:
        changes["tab_width_m"] = _positive_mm("--tab-mm", args.tab_mm)
    changes["legs"], changes["spares"] = args.legs, args.spares
    cfg = FabConfig(**{**cfg.__dict__, **changes})
    leg = resolve_leg(args, "fab")
    if leg is None:
        return 1
    files, summary = build_outputs(leg, cfg, previews=not args.no_preview)
    out = write_outputs(files, args.out)
    if args.json:
        import json

        print(json.dumps(dict(summary, out=str(out), files=[f.path for f in files])))
    else:
        print(f"wrote {len(files)} files to {out}: {len(summary['layers'])} layers on a "
              f"{summary['panel_mm'][0]:.0f} x {summary['panel_mm'][1]:.0f} mm panel, {summary['copies']} legs, "
              f"BOM {summary['bom_total_usd']:.2f} USD (legs {summary['legs_share'] * 100:.1f}%)"
              + ("" if summary["prbm_ok"] else "; PRBM check flags something, see plan.md"))
    return 0


def prbm_main(args) -> int:
    import json
    import math

    from laminate.prbm_check import PrbmLimits, check_leg

    limits = PrbmLimits(**{k: v for k, v in {
        "min_safety_factor": args.min_safety,
        "max_pseudo_rigid_angle_rad": None if args.max_angle_deg is None else math.radians(args.max_angle_deg),
        "servo_torque_nm": args.servo_torque,
    }.items() if v is not None})
    stack = None
    if args.fiberglass_strength_mpa is not None:
        from dataclasses import replace

        from laminate.materials import paper_stack

        base = paper_stack()
        fg = replace(base.core[0].material, flexural_strength_pa=args.fiberglass_strength_mpa * 1e6)
        stack = replace(base, core=tuple(replace(l, material=fg) if l.material.name == "fiberglass" else l
                                         for l in base.core),
                        stiffener=replace(base.stiffener, material=fg))
    leg = resolve_leg(args, "prbm")
    if leg is None:
        return 1
    report = check_leg(leg, stack, limits)
    if args.json:
        print(json.dumps(dict(report.to_json(), design=leg.design.as_dict(), shape=leg.shape.as_dict())))
    else:
        print(report.table())
    return 0


def register(sub) -> None:
    p = sub.add_parser("fab", help="cut files, printed parts, BOM and plan for one design",
                       description="Write everything needed to make the legs of one design into --out DIR: one DXF, "
                                   "SVG and PNG per layer, release.dxf, printed parts (STL, 3MF), bom.csv, bom.md, "
                                   "plan.md and manifest.json.")
    _add_design_args(p)
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; never left half-written)")
    p.add_argument("--kerf-mm", type=float, default=None, help="laser kerf in mm (default 0.1)")
    p.add_argument("--sheet-mm", type=float, nargs=2, default=None, metavar=("W", "H"),
                   help="usable sheet in mm (default the Epilog Fusion M2 40 bed, 1016 x 711)")
    p.add_argument("--tab-mm", type=float, default=None, help="support tab width in mm (default 1.0)")
    p.add_argument("--legs", type=int, default=4, help="legs to nest (default 4)")
    p.add_argument("--spares", type=int, default=0, help="extra legs on the same panel (default 0)")
    p.add_argument("--no-preview", action="store_true", help="skip the PNG previews")
    p.add_argument("--json", action="store_true", help="print a JSON summary instead of one line")
    p.set_defaults(func=fab_main)

    q = sub.add_parser("prbm", help="PRBM stiffness, stress and safety factor of the flexible links",
                       description="Check each flexible link of a design: PRBM stiffness, root bending stress at the "
                                   "worst load over the stroke, safety factor, pseudo-rigid angle, with flags.")
    _add_design_args(q)
    q.add_argument("--json", action="store_true", help="JSON output")
    q.add_argument("--min-safety", type=float, default=None, help="flag safety factors below this (default 1.5)")
    q.add_argument("--max-angle-deg", type=float, default=None, help="flag pseudo-rigid angles above this (default 64.3)")
    q.add_argument("--servo-torque", type=float, default=None, help="knee servo torque through the series spring, N·m "
                   "(default 0.577, the identified max output)")
    q.add_argument("--fiberglass-strength-mpa", type=float, default=None, help="fiberglass flexural strength "
                   "(default 310 MPa, crosswise)")
    q.set_defaults(func=prbm_main)
