"""plan.md: the fabrication steps, machines, time estimates (paper appendix A) and warnings."""

from __future__ import annotations

import math

from .files import operation_rgb
from .holes import HOLE_TABLE
from .sheet import OPERATIONS, RELEASE_OPERATIONS

FUME_WARNING = (
    "> **WARNING - fiberglass fumes.** Laser cutting fiberglass (G10/FR4, glass fibre in epoxy) gives off "
    "hazardous fumes and fine glass dust. Many shops forbid it on their CO2 lasers without dedicated fume "
    "extraction and filtration. Cut the fiberglass layers only where this is explicitly allowed, with the "
    "extraction running, and never leave the laser unattended.")

# Appendix A of the paper.
TIMES_H = {"cut four legs of one design": 2.0, "assemble four legs": 2.0, "swap all four legs": 0.5,
           "print the robot's printed parts": 6.0}


def _stack_section(stack) -> list[str]:
    L = ["## Material stack", "",
         f"Cut from {stack.describe()}. These thicknesses are the ones the leg model, the PRBM springs, the hinge "
         "gaps and the masses were computed with, and the stock the BOM orders; a sheet of another thickness "
         "changes the springs by the cube of the ratio. Choose another stack with `--stack` (and solve the leg "
         "for it).", "", "| # | layer | material | thickness | stock |", "|---|---|---|---:|---|"]
    for i, lay in enumerate(stack.core + (stack.stiffener,), start=1):
        stock = f"{lay.stock.name}: {lay.stock.vendor_part}" if lay.stock else "(none given)"
        L.append(f"| {i} | {lay.name} | {lay.material.name} | {lay.thickness_m * 1e3:.3f} mm | {stock} |")
    return L + [""]


def _flexure_section(prbm, accepted: bool, loads_given: bool) -> list[str]:
    L = ["## Flexure check (PRBM)", "",
         "The case that counts for the series spring is " +
         ("its peak moment in the walking simulation (`--loads`, written by `legs sim loads`)." if loads_given else
          "the walking-load estimate (no `--loads` given; `legs sim loads` simulates the real one).") +
         " The servo-stall row is information: what a blocked foot could put through the spring.", "",
         "```", prbm.table(), "```", ""]
    if not prbm.ok:
        L += ["**Flags**" + (" (accepted with `--accept-flags`):" if accepted else ":"), ""]
        L += [f"- {line}" for line in prbm.flag_lines()]
        L.append("")
    return L


def _holes_section(printed, layout) -> list[str]:
    L = ["## Hole sizes", "", "Every printed hole is sized by its purpose from one table (printed holes come out "
         "0.1 to 0.2 mm small on FDM printers; ream a clearance hole with a 2.4 mm drill if a screw binds):", "",
         "| purpose | for | Ø mm | made by | why |", "|---|---|---:|---|---|"]
    for h in HOLE_TABLE.values():
        L.append(f"| {h.purpose} | {h.fastener} | {h.diameter_m * 1e3:.2f} | {h.process} | {h.why} |")
    L += ["", "| printed part | hole | purpose | Ø mm | count |", "|---|---|---|---:|---:|"]
    for p in printed:
        for what, key, n in p.holes:
            L.append(f"| {p.name} | {what} | {HOLE_TABLE[key].purpose} | {HOLE_TABLE[key].diameter_m * 1e3:.2f} | {n} |")
    d = layout.parts.config.screw_hole_d_m * 1e3
    L += ["", f"Laminate screw holes are laser cut Ø{d:.2f} mm (M2 clearance); the alignment pin holes "
          f"Ø{layout.cfg.pin_diameter_m * 1e3:g} mm (a close slip fit on Ø{layout.cfg.pin_diameter_m * 1e3:g} mm "
          "dowels).", ""]
    return L


def plan_markdown(leg, layout, bom, printed, prbm, files, label: str, accepted: bool = False,
                  loads_given: bool = False) -> str:
    cfg = layout.cfg
    W, H = layout.panel_size_m
    copies = cfg.copies
    pins = layout.pins
    L = [f"# Fabrication plan: {label}", "", FUME_WARNING, "",
         f"Design {label}: {cfg.legs} legs" + (f" + {cfg.spares} spare(s)" if cfg.spares else "") +
         f" of one design, nested on one {W * 1e3:.0f} x {H * 1e3:.0f} mm panel (sheet "
         f"{cfg.sheet_width_m * 1e3:.0f} x {cfg.sheet_height_m * 1e3:.0f} mm). Kerf compensated for "
         f"{cfg.kerf_m * 1e3:g} mm; all cut files are in millimetres.", ""]
    if not prbm.ok:
        L += [("> **Flexure check flags accepted (`--accept-flags`)**: " if accepted else "> **Flexure check flags**: ")
              + " / ".join(prbm.flag_lines()), ""]
    L += _stack_section(layout.parts.stack)
    L += [
         "## Machines", "",
         "- Laser: Epilog Fusion M2 40 CO2 (bed 1016 x 711 mm; check your unit's manual). Set power and speed "
         "per material from a test cut on scrap; the files carry geometry only.",
         "- Printer: Ultimaker 3, PLA 2.85 mm (any FDM printer works; STL and 3MF are in mm).",
         "- Heat press or laminator for the heat-activated adhesive (use the adhesive's datasheet).", "",
         "## Files", "", "| file | role |", "|---|---|"]
    L += [f"| `{f.path}` | {f.role} |" for f in files]
    L += ["", "## Steps", "",
          "1. **Print** the parts (one set per leg):", ""]
    for p in printed:
        L.append(f"   - `{p.name}` x {copies}: {p.description}; {p.volume_m3 * 1e9:.0f} mm³, {p.mass_kg * 1e3:.1f} g PLA")
    L += ["", "   The knee bracket, knee horn adapter and foot follow this design's angles; print them per design.", "",
          f"2. **Jig plate** (registration for the release cut): fix a {cfg.jig_thickness_m * 1e3:g} mm plywood, "
          f"MDF or acrylic plate of at least {W * 1e3 + 10:.0f} x {H * 1e3 + 10:.0f} mm on the laser bed and cut "
          f"`jig.dxf`. Leave the plate where it is until the release cut is done. Press {len(pins)} Ø"
          f"{cfg.pin_diameter_m * 1e3:g} x {cfg.dowel_length_m * 1e3:g} mm dowel pins into its "
          f"Ø{HOLE_TABLE['dowel_press'].diameter_m * 1e3:.2f} mm holes at " +
          ", ".join(f"({x * 1e3:.1f}, {y * 1e3:.1f})" for x, y in pins) + " mm (panel corner = file origin).", "",
          "3. **Laser cut** every layer file `NN_<layer>.dxf` (or the `.svg`; its colours are the DXF's) and "
          "`body_plates.dxf` on the stiffener sheet. **Lay every fiberglass sheet with its lengthwise (warp) "
          "direction, as the supplier marks it, along the files' x axis**: every strip is nested along x, and the "
          "flexure check counts on the sheet's lengthwise flexural strength. Run the operations in this order (one "
          "DXF layer and colour each):", ""]
    for op, aci in OPERATIONS.items():
        L.append(f"   - `{op}` (colour {aci}, RGB {operation_rgb(aci)})")
    L += ["", "   | # | layer | material | thickness | cut length |", "   |---|---|---|---:|---:|"]
    for s in layout.sheets:
        L.append(f"   | {s.index + 1} | {s.name} | {s.layer.material.name} | {s.layer.thickness_m * 1e3:.3g} mm | "
                 f"{s.cut_length_m():.2f} m |")
    L += ["", "4. **Weed** each layer before stacking: every scrap piece (the moat round each part, hinge gaps, "
          "windows where a layer has no material, holes) is bounded by a closed cut and must come out now; "
          "the parts stay on their support tabs. Nothing may be left under an adhesive film.", "",
          "5. **Stack and laminate**: put the layers over the dowels in order 1 (bottom) to "
          f"{len(layout.sheets)} (top); the tick notches along the top edge step one place per layer and the "
          "odd pin only fits one way. Tack the stack together with heat-resistant tape, lift it off the dowels and "
          "laminate it with heat and pressure (the jig stays on the laser bed).", "",
          f"6. **Release cut**: drop the laminated panel back over the dowels of the jig (its pin holes register it "
          f"to the cut files' coordinates) and cut `release.dxf`, operation `RELEASE` only: it cuts all "
          f"{len(layout.release_ops['RELEASE'])} support tabs through the stack and frees the parts. Leave "
          f"`PINS` (colour {RELEASE_OPERATIONS['PINS']}) off while the steel dowels are in: it traces the pin holes "
          "to check the alignment with the laser's pointer.", "",
          "7. **Assemble** each leg: fold the hinges (table below; every hinge folds towards the thin "
          "fiberglass side), screw the crank flap onto the coupler, the series spring's tail onto the crank, "
          "the spring pad and knee bracket onto the ground link, the input link to the knee horn adapter, the "
          "femur to the hip adapter, the foot cap onto the foot; friction tape on the foot.", "",
          "   | part | hinge | fold at rest | fold range | gap (thin side) | gap (stiffener side) |",
          "   |---|---|---:|---:|---:|---:|"]
    for part in layout.parts.parts:
        for h in part.hinges:
            gaps = dict(h.gaps_m)
            L.append(f"   | {part.name} | {h.joint} | {math.degrees(h.fold_rest_rad):.0f}° | {math.degrees(h.fold_min_rad):.0f}..{math.degrees(h.fold_max_rad):.0f}° | "
                     f"{gaps.get(layout.parts.stack.thin_spring_layer, 0) * 1e3:.2f} mm | "
                     f"{gaps.get(layout.parts.stack.stiffener.name, 0) * 1e3:.2f} mm |")
    screws = sum(len(p.holes) for p in layout.parts.parts if p.frame != "leg") // 2 + 9
    L += ["", f"   Hardware per leg: about {screws} M2 screws (6 to 8 mm) and nuts; M2 self-tapping screws into "
          "the printed parts.", "",
          "## Time estimates (paper, appendix A)", "", "| task | hours |", "|---|---:|"]
    L += [f"| {k} | {v:g} |" for k, v in TIMES_H.items()]
    total_cut = sum(s.cut_length_m() for s in layout.sheets)
    L += ["", f"This panel's layers total {total_cut:.1f} m of cut path plus "
              f"{sum(len(s.ops['ENGRAVE_LABEL']) for s in layout.sheets)} label strokes.", "",
          ] + _flexure_section(prbm, accepted, loads_given) + _holes_section(printed, layout) + [
          "## Body plates", "", "`body_plates.dxf`: the robot's top and bottom plate (130.5 x 30 mm, from the "
          f"{layout.parts.stack.stiffener.thickness_m * 1e3:.3g} mm stiffener sheet) with the hip servos' footprints "
          "and the body centre engraved. The platform data gives no hole pattern for the servo brackets, MCU and "
          "battery: mark and drill them from your parts.", "",
          "## Cost", "", f"Total {bom.total_usd:.2f} USD; the legs' share {bom.legs_usd:.2f} USD "
          f"({bom.legs_share * 100:.2f}%), see `bom.md`.", ""]
    return "\n".join(L)


__all__ = ["plan_markdown", "FUME_WARNING", "TIMES_H"]
