"""Cut files that are not leg layers: the robot's two body plates and the jig plate that
registers the laminated panel for the release cut.

Body plates (docs/robot-and-simulation.md: top and bottom plate, 130.5 x 30 mm, from the stiffener sheet):
outlines cut, the hip servos' footprints and the body centre engraved as placing marks. The
body data gives no hole pattern for the servos' brackets, MCU or battery, so none is cut.

Jig plate: a plate the size of the panel with press-fit holes for dowel pins at the panel's
pin positions. Cut it on the laser bed and leave it there: its holes are in the cut files'
coordinates, so the laminated panel dropped over the dowels lies exactly where its layers were
cut, and release.dxf lines up with them.
"""

from __future__ import annotations

from dataclasses import dataclass

import shapely
from shapely.geometry import Point, box

from .holes import hole_d
from .sheet import _label_rings, _rings

BODY_PLATE_M = (0.1305, 0.030)  # docs/robot-and-simulation.md
BODY_PLATE_NAMES = ("top plate", "bottom plate")
HIP_SERVO_FOOTPRINTS_M = tuple(((sx * 0.0575, sy * 0.0115), (0.034, 0.023)) for sx in (1, -1) for sy in (1, -1))
PLATE_OPERATIONS = {"ENGRAVE_LABEL": 7, "CUT_INNER": 3, "CUT_OUTER": 1}
JIG_OPERATIONS = {"ENGRAVE_LABEL": 7, "MARK_PANEL": 2, "CUT_PINS": 4}


@dataclass(frozen=True)
class PlateSheet:
    """Closed rings (metres) per operation, and the sheet's size."""

    ops: dict
    width_m: float
    height_m: float


def body_plates(cfg, label: str = "", kerf_m: float = 0.0) -> PlateSheet:
    """Both body plates side by side on one strip of the stiffener sheet, kerf compensated."""
    lx, ly = BODY_PLATE_M
    m, k2 = cfg.margin_m, kerf_m / 2
    n = len(BODY_PLATE_NAMES)
    W, H = lx + 2 * m, n * ly + (n + 1) * m
    ops = {op: [] for op in PLATE_OPERATIONS}
    for i, name in enumerate(BODY_PLATE_NAMES):
        x0, y0 = m, m + i * (ly + m)
        plate = box(x0, y0, x0 + lx, y0 + ly)
        ops["CUT_OUTER"] += _rings(plate.buffer(k2, join_style="mitre"))[0]
        cx, cy = x0 + lx / 2, y0 + ly / 2
        marks = [box(cx + px - sx / 2, cy + py - sy / 2, cx + px + sx / 2, cy + py + sy / 2).intersection(plate)
                 for (px, py), (sx, sy) in HIP_SERVO_FOOTPRINTS_M]
        marks.append(Point(cx, cy).buffer(1e-3, quad_segs=8))
        for g in marks:
            ops["ENGRAVE_LABEL"] += _rings(g)[0]
        ops["ENGRAVE_LABEL"] += _label_rings(f"{name} {label}".strip(), x0 + 2e-3, y0 + ly - 4e-3, 2.5e-3, lx / 2)
    return PlateSheet({k: tuple(v) for k, v in ops.items()}, W, H)


def jig_plate(layout, label: str = "", kerf_m: float = 0.0) -> PlateSheet:
    """The jig: press holes for the dowels at the panel's pin centres, the panel's outline marked."""
    W, H = layout.panel_size_m
    k2 = kerf_m / 2
    ops = {op: [] for op in JIG_OPERATIONS}
    ops["MARK_PANEL"] = _rings(box(0.0, 0.0, W, H))[0]  # where the panel goes: marked with the engrave setting
    holes = shapely.union_all([Point(c).buffer(hole_d("dowel_press") / 2 - k2, quad_segs=16) for c in layout.pins])
    ops["CUT_PINS"] = [r[::-1] for r in _rings(holes)[0]]
    m = layout.cfg.margin_m
    ops["ENGRAVE_LABEL"] = _label_rings(f"JIG: leave on the bed until the release cut is done {label}".strip(),
                                        m + 2e-3, (m - layout.cfg.label_height_m) / 2, layout.cfg.label_height_m,
                                        W - 2 * m - 16e-3)
    return PlateSheet({k: tuple(v) for k, v in ops.items()}, W, H)


def ring_count(sheet: PlateSheet, op: str) -> int:
    return len(sheet.ops.get(op, ()))


__all__ = ["PlateSheet", "body_plates", "jig_plate", "BODY_PLATE_M", "PLATE_OPERATIONS", "JIG_OPERATIONS",
           "ring_count"]
