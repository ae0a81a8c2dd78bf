"""Materials and the layer stack of the laminate (default: the paper's stack).

The leg model reads its thicknesses from a `LegConstants`, which is built from a
`LayerStack`, so a user who changes the stack changes the model consistently.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .errors import InputError


@dataclass(frozen=True)
class Material:
    name: str
    density_kg_m3: float
    youngs_modulus_pa: float  # value the PRBM uses (calibrated for fiberglass)
    flexural_strength_pa: float
    role: str = "structure"  # structure | hinge | adhesive

    def __post_init__(self):
        for attr in ("density_kg_m3", "youngs_modulus_pa", "flexural_strength_pa"):
            if not getattr(self, attr) > 0:
                raise InputError(f"material {self.name}: {attr} must be > 0, got {getattr(self, attr)}")


FIBERGLASS = Material("fiberglass", 1820.0, 10.3e9, 310e6)  # G10/FR4, crosswise strength (conservative)
POLYESTER = Material("polyester", 1390.0, 4.9e9, 98e6, role="hinge")  # Dura-Lar, stress at 5 % strain
ADHESIVE = Material("adhesive", 1000.0, 1e6, 1e6, role="adhesive")


@dataclass(frozen=True)
class Layer:
    name: str
    material: Material
    thickness_m: float

    def __post_init__(self):
        if not self.thickness_m > 0:
            raise InputError(f"layer {self.name}: thickness_m must be > 0, got {self.thickness_m}")


@dataclass(frozen=True)
class LayerStack:
    """Core laminate bottom to top, plus the stiffener sheet for rigid links and femur."""

    core: tuple[Layer, ...]
    stiffener: Layer
    thin_spring_layer: str = "fiberglass_thin"  # parallel-spring flexible link
    thick_spring_layer: str = "fiberglass_thick"  # series-spring flexible link
    hinge_layer: str = "polyester"

    def layer(self, name: str) -> Layer:
        for lay in self.core + (self.stiffener,):
            if lay.name == name:
                return lay
        raise InputError(f"layer: unknown name {name!r}; stack has {', '.join(self.names)}")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(lay.name for lay in self.core) + (self.stiffener.name,)

    @property
    def core_thickness_m(self) -> float:
        return sum(lay.thickness_m for lay in self.core)


def paper_stack() -> LayerStack:
    return LayerStack(
        core=(
            Layer("fiberglass_thin", FIBERGLASS, 0.45e-3),
            Layer("adhesive_1", ADHESIVE, 0.015e-3),
            Layer("polyester", POLYESTER, 0.1e-3),
            Layer("adhesive_2", ADHESIVE, 0.015e-3),
            Layer("fiberglass_thick", FIBERGLASS, 0.72e-3),
        ),
        stiffener=Layer("stiffener", FIBERGLASS, 1.7e-3),
    )


@dataclass(frozen=True)
class LegConstants:
    """Fixed numbers of the leg model (leg-model.md), SI."""

    t_thin_m: float = 0.45e-3
    t_thick_m: float = 0.72e-3
    laminate_thickness_m: float = 1.3e-3  # h
    l_af_m: float = 20e-3
    l_ai_m: float = 15e-3
    l_j_m: float = 10e-3
    spring_width_m: float = 15e-3
    prbm_gamma: float = 0.85
    prbm_k_theta: float = 2.65
    youngs_modulus_pa: float = 10.3e9
    keyframes: int = 11

    @classmethod
    def from_stack(cls, stack: LayerStack, **overrides) -> "LegConstants":
        thin = stack.layer(stack.thin_spring_layer)
        thick = stack.layer(stack.thick_spring_layer)
        base = cls(
            t_thin_m=thin.thickness_m,
            t_thick_m=thick.thickness_m,
            laminate_thickness_m=stack.core_thickness_m,
            youngs_modulus_pa=thick.material.youngs_modulus_pa,
        )
        return replace(base, **overrides)


DEFAULT_CONSTANTS = LegConstants()
