"""The tunable laminate leg: design parameters, shape, kinematics, PRBM springs, optimiser and spanning."""

from .design import DESIGN_FIELDS, SHAPE_FIELDS, Design, LegRecord, Shape, paper_design_space, read_csv
from .errors import InputError
from .leg import ConstraintCheck, Leg, evaluate
from .materials import DEFAULT_CONSTANTS, LayerStack, LegConstants, Material, paper_stack
from .optimise import OptimiserSettings, SolveResult, solve

__all__ = [
    "DESIGN_FIELDS", "SHAPE_FIELDS", "Design", "Shape", "LegRecord", "read_csv", "paper_design_space", "InputError",
    "Leg", "ConstraintCheck", "evaluate", "LegConstants", "LayerStack", "Material", "paper_stack",
    "DEFAULT_CONSTANTS", "OptimiserSettings", "SolveResult", "solve",
]
