"""Bill of materials: the items of the paper's Table 6 (prices of Dec 23rd 2024, USD, from the
paper's appendix A) with the quantities this design needs: sheet area per material as cut
(panel = parts + moats + web + margins, i.e. the supporting structure included), adhesive
films, PLA by printed mass; the robot's other items as in the paper.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass

INCH = 0.0254
FOOT = 12 * INCH


@dataclass(frozen=True)
class CatalogueItem:
    part: str
    details: str
    unit_cost_usd: float
    unit: str  # what one unit is
    stock_amount: float  # size of one unit in SI (m² of sheet, kg of filament; 1 for pieces)
    category: str


CATALOGUE = {
    "servo": CatalogueItem("Servos", "ROBOTIS XC330-T181-T", 89.90, "piece", 1.0, "Servos"),
    "mcu": CatalogueItem("MCU", "ROBOTIS OpenCM9.04-C", 23.80, "piece", 1.0, "Electronics"),
    "battery": CatalogueItem("Battery", "TATTU 11.1V 3S 450mAh 75C XT30 plug", 15.99, "piece", 1.0, "Electronics"),
    "imu": CatalogueItem("IMU", "Adafruit BNO055", 34.95, "piece", 1.0, "Electronics"),
    "fiberglass_015": CatalogueItem("Fiberglass", 'ACP Composites FSB-015-05-P 0.015" 36" x 48"', 105.45, "sheet",
                                    36 * INCH * 48 * INCH, "Structures"),
    "fiberglass_030": CatalogueItem("Fiberglass", 'ACP Composites FSB-030-05-P 0.030" 36" x 48"', 94.55, "sheet",
                                    36 * INCH * 48 * INCH, "Structures"),
    "fiberglass_063": CatalogueItem("Fiberglass", 'ACP Composites FSB-063-05-P 0.063" 36" x 48"', 138.80, "sheet",
                                    36 * INCH * 48 * INCH, "Structures"),
    "polyester": CatalogueItem("Polyester", "Grafix Dura-Lar 0.005\" 40\" x 25'", 54.10, "roll",
                               40 * INCH * 25 * FOOT, "Structures"),
    "adhesive": CatalogueItem("Adhesive", "DRYTAC MHA25328 25.5\" x 328'", 436.49, "roll",
                              25.5 * INCH * 328 * FOOT, "Structures"),
    "pla": CatalogueItem("3D printed", "Ultimaker PLA 2.85mm 750g", 58.00, "spool", 0.75, "Structures"),
    "misc": CatalogueItem("Screws, staples, wires, zip ties, friction tape, etc.", "rough estimate (paper)", 5.00,
                          "lot", 1.0, "Structures"),
}

# Which stock each fabricated layer is cut from (by the paper stack's layer names).
LAYER_STOCK = {"fiberglass_thin": "fiberglass_015", "fiberglass_thick": "fiberglass_030",
               "stiffener": "fiberglass_063", "polyester": "polyester"}
BODY_PLATES_M = (0.1305, 0.030, 2)  # platform.md: top and bottom plate, 1.7 mm fiberglass


@dataclass(frozen=True)
class BomLine:
    key: str
    item: CatalogueItem
    quantity: float  # in units of the item (fraction of a sheet/roll/spool)
    for_legs: bool
    basis: str

    @property
    def total_usd(self) -> float:
        return self.quantity * self.item.unit_cost_usd


@dataclass(frozen=True)
class Bom:
    lines: tuple
    copies: int

    @property
    def total_usd(self) -> float:
        return sum(l.total_usd for l in self.lines)

    @property
    def legs_usd(self) -> float:
        return sum(l.total_usd for l in self.lines if l.for_legs)

    @property
    def legs_share(self) -> float:
        return self.legs_usd / self.total_usd

    def by_category(self) -> dict[str, float]:
        out: dict[str, float] = {}
        for l in self.lines:
            out[l.item.category] = out.get(l.item.category, 0.0) + l.total_usd
        return out

    def csv(self) -> str:
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(["part", "details", "unit_cost_usd", "quantity", "unit", "total_usd", "category", "for_legs", "basis"])
        for l in self.lines:
            w.writerow([l.item.part, l.item.details, f"{l.item.unit_cost_usd:.2f}", f"{l.quantity:.6f}", l.item.unit,
                        f"{l.total_usd:.2f}", l.item.category, "yes" if l.for_legs else "no", l.basis])
        w.writerow(["Total", "", "", "", "", f"{self.total_usd:.2f}", "", "", ""])
        w.writerow(["Legs", f"{self.copies} legs", "", "", "", f"{self.legs_usd:.2f}", "", "yes",
                    f"{self.legs_share * 100:.2f}% of the total"])
        return out.getvalue()

    def markdown(self, title: str = "Bill of materials") -> str:
        rows = [f"# {title}", "",
                "Prices: paper Table 6 (US vendors, Dec 23rd 2024, no tax or shipping). Sheet quantities are "
                "the cut panel's area (parts, moats, support web and pin margins) as a fraction of one stock sheet.",
                "", "| part | details | unit cost | quantity | total | category | legs | basis |",
                "|---|---|---:|---:|---:|---|---|---|"]
        for l in self.lines:
            rows.append(f"| {l.item.part} | {l.item.details} | {l.item.unit_cost_usd:.2f} | {l.quantity:.4f} {l.item.unit} | "
                        f"{l.total_usd:.2f} | {l.item.category} | {'yes' if l.for_legs else ''} | {l.basis} |")
        rows.append(f"| **Total** | | | | **{self.total_usd:.2f}** | | | |")
        rows += ["", "| category | total (USD) | share |", "|---|---:|---:|"]
        for cat, v in self.by_category().items():
            rows.append(f"| {cat} | {v:.2f} | {v / self.total_usd * 100:.1f}% |")
        rows += ["", f"Legs' share ({self.copies} laminate legs with their printed parts): "
                     f"**{self.legs_usd:.2f} USD, {self.legs_share * 100:.2f}%** of the total.", ""]
        return "\n".join(rows)


def build_bom(layout, printed_mass_kg_per_leg: float) -> Bom:
    """Quantities for this design from the nested panel and the printed parts."""
    W, H = layout.panel_size_m
    panel = W * H
    copies = layout.cfg.copies
    lines = [
        BomLine("servo", CATALOGUE["servo"], 8.0, False, "2 per leg, 4 legs (robot)"),
        BomLine("mcu", CATALOGUE["mcu"], 1.0, False, "robot"),
        BomLine("battery", CATALOGUE["battery"], 1.0, False, "robot"),
        BomLine("imu", CATALOGUE["imu"], 1.0, False, "robot"),
    ]
    names = [s.name for s in layout.sheets]
    for layer, key in LAYER_STOCK.items():
        if layer not in names:
            continue
        item = CATALOGUE[key]
        area, basis = panel, f"panel {W * 1e3:.0f} x {H * 1e3:.0f} mm"
        if key == "fiberglass_063":
            lx, ly, n = BODY_PLATES_M
            m = layout.cfg.margin_m
            plates = (lx + 2 * m) * (n * ly + (n + 1) * m)
            lines.append(BomLine(key, item, panel / item.stock_amount, True, basis + " (stiffeners and femur plates)"))
            lines.append(BomLine(key + "_body", item, plates / item.stock_amount, False,
                                 f"{n} body plates {lx * 1e3:.1f} x {ly * 1e3:.0f} mm with margins"))
            continue
        lines.append(BomLine(key, item, area / item.stock_amount, True, basis))
    films = sum(1 for s in layout.sheets if s.layer.material.role == "adhesive")
    lines.append(BomLine("adhesive", CATALOGUE["adhesive"], films * panel / CATALOGUE["adhesive"].stock_amount, True,
                         f"{films} films of the panel"))
    pla = printed_mass_kg_per_leg * copies
    lines.append(BomLine("pla", CATALOGUE["pla"], pla / CATALOGUE["pla"].stock_amount, True,
                         f"{pla * 1e3:.1f} g of leg parts ({copies} legs); body parts not included"))
    lines.append(BomLine("misc", CATALOGUE["misc"], 1.0, False, "paper's estimate"))
    return Bom(tuple(lines), copies)


__all__ = ["CATALOGUE", "Bom", "BomLine", "build_bom", "LAYER_STOCK"]
