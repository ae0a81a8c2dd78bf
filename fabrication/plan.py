"""plan.md: the fabrication steps, machines, time estimates (paper appendix A) and warnings."""

from __future__ import annotations

import math

from .sheet import OPERATIONS

FUME_WARNING = (
    "> **WARNING - fiberglass fumes.** Laser cutting fiberglass (G10/FR4, glass fibre in epoxy) gives off "
    "hazardous fumes and fine glass dust. Many shops forbid it on their CO2 lasers without dedicated fume "
    "extraction and filtration. Cut the fiberglass layers only where this is explicitly allowed, with the "
    "extraction running, and never leave the laser unattended.")

# Appendix A of the paper.
TIMES_H = {"cut four legs of one design": 2.0, "assemble four legs": 2.0, "swap all four legs": 0.5,
           "print the robot's printed parts": 6.0}


def plan_markdown(leg, layout, bom, printed, prbm, files, label: str) -> str:
    cfg = layout.cfg
    W, H = layout.panel_size_m
    copies = cfg.copies
    L = [f"# Fabrication plan: {label}", "", FUME_WARNING, "",
         f"Design {label}: {cfg.legs} legs" + (f" + {cfg.spares} spare(s)" if cfg.spares else "") +
         f" of one design, nested on one {W * 1e3:.0f} x {H * 1e3:.0f} mm panel (sheet "
         f"{cfg.sheet_width_m * 1e3:.0f} x {cfg.sheet_height_m * 1e3:.0f} mm). Kerf compensated for "
         f"{cfg.kerf_m * 1e3:g} mm; all cut files are in millimetres.", "",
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
          "2. **Laser cut** every layer file `NN_<layer>.dxf` (or the `.svg`). Run the operations in this "
          "order (one DXF layer and colour each):", ""]
    for op, aci in OPERATIONS.items():
        L.append(f"   - `{op}` (colour {aci})")
    L += ["", "   | # | layer | material | thickness | cut length |", "   |---|---|---|---:|---:|"]
    for s in layout.sheets:
        L.append(f"   | {s.index + 1} | {s.name} | {s.layer.material.name} | {s.layer.thickness_m * 1e3:.3g} mm | "
                 f"{s.cut_length_m():.2f} m |")
    L += ["", "3. **Weed** each layer before stacking: every scrap piece (the moat round each part, hinge gaps, "
          "windows where a layer has no material, holes) is bounded by a closed cut and must come out now; "
          "the parts stay on their support tabs. Nothing may be left under an adhesive film.", "",
          "4. **Stack and laminate**: put the layers on the alignment pins in order 1 (bottom) to "
          f"{len(layout.sheets)} (top); the tick notches along the top edge step one place per layer and the "
          "odd pin only fits one way. Laminate with heat and pressure.", "",
          f"5. **Release cut** `release.dxf` on the laminated panel (align on the pin holes): it cuts out all "
          f"{len(layout.release_ops['RELEASE'])} support tabs through the stack and frees the parts.", "",
          "6. **Assemble** each leg: fold the hinges (table below; every hinge folds towards the thin "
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
          "## Flexure check (PRBM)", "", "```", prbm.table(), "```", "",
          "## Cost", "", f"Total {bom.total_usd:.2f} USD; the legs' share {bom.legs_usd:.2f} USD "
          f"({bom.legs_share * 100:.2f}%), see `bom.md`.", ""]
    return "\n".join(L)


__all__ = ["plan_markdown", "FUME_WARNING", "TIMES_H"]
