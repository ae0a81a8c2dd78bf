"""Mass, centre of mass and inertia of every part of a leg, from its layer outlines and densities.

The simulator reads these (one rigid body per link plus the femur). Each body is a set of
`Slab`s: a flat polygon (a layer's outline of that part) swept through the layer's thickness
and placed in the leg frame by an affine map. Integrals are exact for polygons (Green's
theorem), so the numbers follow the real cut outlines of laminate/parts.py, holes included.

Leg frame: x, y in the sagittal plane exactly as `leg.points` (keyframe 0, knee a at the
origin); z lateral. The laminate strips stand edge-on in the sagittal plane (their 15 mm
width runs along z, their thickness lies in the sagittal plane, which is what lets the
flexures bend in that plane), so z is measured from the strips' bottom edge, the edge of
the cut laminate that lies on the sagittal reference plane z = 0: strips span
0 <= z <= spring width, their mid-plane is `LAMINATE_MID_PLANE_Z_M`. The femur plate lies
flat in the sagittal plane at `FEMUR_PLATE_Z_M` (docs/robot-and-simulation.md: 15.65 mm from the leg's
mid-plane, towards the knee servo).

Bodies (laminate/parts.py): "a-b" crank, "a-d" ground, "c-d" rocker, "b-c" coupler with the
crank's flap screwed to it, "b-e" the foot end of the same strip; "a-f" input link, "a-j"
series spring (flexible stretch and rigid tail), "a-h" parallel spring's base pad and its
flexible root up to the PRBM pivot h, "g-h" the rest of that flexible link and its tip,
"f-g" the spring's coupler; "femur" the 1.7 mm plate. Each hinge's polyester is split
between its two links. Printed parts and screws are not included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry.base import BaseGeometry

from .materials import DEFAULT_CONSTANTS, LayerStack

SPRING_WIDTH_M = DEFAULT_CONSTANTS.spring_width_m
LAMINATE_MID_PLANE_Z_M = SPRING_WIDTH_M / 2
FEMUR_PLATE_OFFSET_M = 15.65e-3  # femur plate mid-plane from the leg's mid-plane (docs/robot-and-simulation.md)
KNEE_SERVO_OFFSET_M = 28e-3  # knee servo centre from the leg's mid-plane (docs/robot-and-simulation.md)
FEMUR_PLATE_Z_M = LAMINATE_MID_PLANE_Z_M + FEMUR_PLATE_OFFSET_M
KNEE_SERVO_Z_M = LAMINATE_MID_PLANE_Z_M + KNEE_SERVO_OFFSET_M


@dataclass(frozen=True)
class MassProperties:
    """Mass (kg), centre of mass (3,) and inertia about the centre of mass (3, 3), leg-frame axes."""

    mass_kg: float
    com_m: np.ndarray
    inertia_kg_m2: np.ndarray

    def __post_init__(self):
        for name in ("com_m", "inertia_kg_m2"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def to_json(self) -> dict:
        return {"mass_kg": self.mass_kg, "com_m": self.com_m.tolist(), "inertia_kg_m2": self.inertia_kg_m2.tolist()}


@dataclass(frozen=True)
class Slab:
    """A polygon in its own (p, q) plane swept over s in [s0_m, s1_m], mapped to the leg frame.

    Leg-frame point = origin + axes @ (p, q, s); `axes` columns are the images of p, q, s.
    """

    polygon: BaseGeometry  # Polygon or MultiPolygon in (p, q), metres
    s0_m: float
    s1_m: float
    density_kg_m3: float
    origin: np.ndarray  # (3,)
    axes: np.ndarray  # (3, 3), orthonormal columns
    layer: str = ""


def _ring_moments(coords: np.ndarray) -> np.ndarray:
    """Signed [∫1, ∫p, ∫q, ∫p², ∫q², ∫pq] over the region a closed ring bounds (CCW positive)."""
    x0, y0 = coords[:-1, 0], coords[:-1, 1]
    x1, y1 = coords[1:, 0], coords[1:, 1]
    cr = x0 * y1 - x1 * y0
    a = cr.sum() / 2.0
    sx = ((x0 + x1) * cr).sum() / 6.0
    sy = ((y0 + y1) * cr).sum() / 6.0
    sxx = ((x0 * x0 + x0 * x1 + x1 * x1) * cr).sum() / 12.0
    syy = ((y0 * y0 + y0 * y1 + y1 * y1) * cr).sum() / 12.0
    sxy = ((x0 * y1 + 2 * x0 * y0 + 2 * x1 * y1 + x1 * y0) * cr).sum() / 24.0
    return np.array([a, sx, sy, sxx, syy, sxy])


def area_moments(geom: BaseGeometry) -> np.ndarray:
    """[A, ∫p, ∫q, ∫p², ∫q², ∫pq] of a (multi)polygon with holes."""
    total = np.zeros(6)
    for poly in getattr(geom, "geoms", [geom]):
        if poly.is_empty:
            continue
        poly = shapely.geometry.polygon.orient(poly, 1.0)  # exterior CCW, holes CW
        total += _ring_moments(np.asarray(poly.exterior.coords))
        for ring in poly.interiors:
            total += _ring_moments(np.asarray(ring.coords))
    return total


def slab_moments(slab: Slab) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, first moment ∫r dm (3,), second moment ∫r rᵀ dm (3, 3)) in the leg frame."""
    A, sp, sq, spp, sqq, spq = area_moments(slab.polygon)
    s0, s1, rho = slab.s0_m, slab.s1_m, slab.density_kg_m3
    t = s1 - s0
    s1m = (s1**2 - s0**2) / 2.0
    s2m = (s1**3 - s0**3) / 3.0
    m = rho * A * t
    q1 = rho * np.array([sp * t, sq * t, A * s1m])  # local ∫(p, q, s) dm
    q2 = rho * np.array([
        [spp * t, spq * t, sp * s1m],
        [spq * t, sqq * t, sq * s1m],
        [sp * s1m, sq * s1m, A * s2m],
    ])
    R, o = slab.axes, slab.origin
    first = m * o + R @ q1
    rq1 = R @ q1
    second = m * np.outer(o, o) + np.outer(o, rq1) + np.outer(rq1, o) + R @ q2 @ R.T
    return float(m), first, second


def combine(slabs) -> MassProperties:
    """Mass properties of a rigid set of slabs (inertia about their common centre of mass)."""
    m, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
    for slab in slabs:
        mi, fi, si = slab_moments(slab)
        m, first, second = m + mi, first + fi, second + si
    if m <= 0:
        return MassProperties(0.0, np.zeros(3), np.zeros((3, 3)))
    com = first / m
    central = second - m * np.outer(com, com)
    inertia = np.trace(central) * np.eye(3) - central
    return MassProperties(m, com, (inertia + inertia.T) / 2.0)


def leg_mass_properties(leg, stack: LayerStack | None = None, config=None) -> dict[str, MassProperties]:
    """Mass properties of each part of a leg, keyed by link name ("a-f", ..., "b-e") and "femur".

    Positions at keyframe 0 in the leg frame (module docstring); layers and densities of the
    stack the leg was solved for (`stack`, when given, must be that one). The parallel-spring parts
    ("f-g", "g-h", "a-h") appear only when the leg has a parallel spring.
    """
    from .parts import PartsConfig, leg_parts  # parts imports mass constants

    parts = leg_parts(leg, stack, config if config is not None else PartsConfig())
    return {name: combine(slabs) for name, slabs in parts.bodies().items()}


__all__ = ["MassProperties", "Slab", "leg_mass_properties", "combine", "area_moments", "slab_moments",
           "LAMINATE_MID_PLANE_Z_M", "FEMUR_PLATE_Z_M", "KNEE_SERVO_Z_M"]
