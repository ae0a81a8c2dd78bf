"""PRBM check of a leg's flexible links (and hinges) before anything is cut.

For each flexible link: its PRBM torsion stiffness k = γ·K_Θ·E·I/l, the worst torque T it
carries over the stroke (parallel spring: the largest PRBM joint torque |τ_h|; series spring:
the torque the knee servo can push through it), the pseudo-rigid angle Θ = T/k, the root
bending moment and stress, and the safety factor against the layer's flexural strength.

Root moment: the load is a force F perpendicular to the pseudo-rigid link, applied at r_F
from the PRBM pivot (r_F = γ·l plus any rigid extension beyond the flexible end; for the
series spring the rigid tail L_J), so F = T/r_F and the moment at the clamped root, (1-γ)·l
behind the pivot, is M = F·((1-γ)·l·cos Θ + r_F). For Θ -> 0 and no extension, M = T/γ.
Stress σ = 6·M/(w·t²).

The polyester hinges are checked too: bending strain ε = t·φ/(2·L) over the free length L
for the largest fold φ over the stroke.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from .errors import InputError
from .materials import LayerStack, paper_stack
from .prbm import root_bending_stress, torsion_stiffness

SERVO_MAX_TORQUE_NM = 0.577189  # platform.md: identified max output torque of the XC330-T181-T


@dataclass(frozen=True)
class PrbmLimits:
    min_safety_factor: float = 1.5  # against the layer's flexural strength (fiberglass is brittle)
    max_pseudo_rigid_angle_rad: float = math.radians(64.3)  # Howell: γ = 0.85 holds up to about here
    max_parallel_joint_torque_nm: float = 0.1  # the paper's flexure-yield constraint
    servo_torque_nm: float = SERVO_MAX_TORQUE_NM
    hinge_strain_limit: float = 0.03  # polyester bending strain at the fold

    def __post_init__(self):
        for name, v in asdict(self).items():
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"prbm limits: {name} must be a positive number, got {v}")


@dataclass(frozen=True)
class FlexureCheck:
    name: str  # parallel_spring | series_spring
    layer: str
    material: str
    length_m: float
    width_m: float
    thickness_m: float
    extension_m: float  # rigid extension between the flexible end and where the load acts
    stiffness_nm_per_rad: float
    worst_torque_nm: float
    load_case: str
    pseudo_rigid_angle_rad: float
    root_moment_nm: float
    root_stress_pa: float
    flexural_strength_pa: float
    safety_factor: float
    flags: tuple = ()

    @property
    def ok(self) -> bool:
        return not self.flags


@dataclass(frozen=True)
class HingeCheck:
    part: str
    joint: str
    fold_min_rad: float
    fold_max_rad: float
    free_length_m: float
    strain: float
    flags: tuple = ()

    @property
    def ok(self) -> bool:
        return not self.flags


@dataclass(frozen=True)
class PrbmReport:
    flexures: tuple
    hinges: tuple
    limits: PrbmLimits

    @property
    def ok(self) -> bool:
        return all(f.ok for f in self.flexures) and all(h.ok for h in self.hinges)

    def to_json(self) -> dict:
        return {
            "ok": self.ok,
            "limits": asdict(self.limits),
            "flexures": [dict(asdict(f), ok=f.ok, flags=list(f.flags)) for f in self.flexures],
            "hinges": [dict(asdict(h), ok=h.ok, flags=list(h.flags)) for h in self.hinges],
        }

    def table(self) -> str:
        """Plain-text report, one line per flexible link and hinge, flags spelled out."""
        rows = [f"{'flexible link':16} {'l mm':>6} {'t mm':>5} {'k Nm/rad':>9} {'T Nm':>7} {'Θ deg':>6} "
                f"{'σ MPa':>7} {'SF':>5}  status"]
        for f in self.flexures:
            rows.append(f"{f.name:16} {f.length_m * 1e3:6.2f} {f.thickness_m * 1e3:5.2f} {f.stiffness_nm_per_rad:9.4f} "
                        f"{f.worst_torque_nm:7.4f} {math.degrees(f.pseudo_rigid_angle_rad):6.1f} "
                        f"{f.root_stress_pa / 1e6:7.1f} {f.safety_factor:5.2f}  "
                        f"{'ok' if f.ok else 'FLAG: ' + '; '.join(f.flags)}")
        if self.hinges:
            rows.append("")
            rows.append(f"{'hinge':16} {'fold deg':>13} {'free mm':>8} {'strain %':>9}  status")
            for h in self.hinges:
                rows.append(f"{h.part + ' ' + h.joint:16} {math.degrees(h.fold_min_rad):6.1f}..{math.degrees(h.fold_max_rad):5.1f} "
                            f"{h.free_length_m * 1e3:8.2f} {h.strain * 100:9.2f}  {'ok' if h.ok else 'FLAG: ' + '; '.join(h.flags)}")
        rows.append("")
        rows.append("all within limits" if self.ok else "FLAGGED: see the lines above")
        return "\n".join(rows)


def root_moment(torque_nm, length_m, angle_rad, gamma, extension_m=0.0):
    """Moment at the root of a flexible link whose PRBM pivot carries `torque_nm` (module docstring)."""
    r_f = gamma * length_m + extension_m
    return abs(torque_nm) * ((1.0 - gamma) * length_m * math.cos(angle_rad) + r_f) / r_f


def check_flexure(name, layer, torque_nm, load_case, length_m, width_m, limits: PrbmLimits, gamma, k_theta,
                  extension_m=0.0, extra_flags=()) -> FlexureCheck:
    E = layer.material.youngs_modulus_pa
    t = layer.thickness_m
    k = float(torsion_stiffness(length_m, width_m, t, E, gamma, k_theta))
    theta = abs(torque_nm) / k
    m = root_moment(torque_nm, length_m, theta, gamma, extension_m)
    sigma = float(root_bending_stress(m, width_m, t))
    strength = layer.material.flexural_strength_pa
    sf = strength / sigma if sigma > 0 else math.inf
    flags = list(extra_flags)
    if sf < limits.min_safety_factor:
        flags.append(f"safety factor {sf:.2f} < {limits.min_safety_factor:g}")
    if theta > limits.max_pseudo_rigid_angle_rad:
        flags.append(f"pseudo-rigid angle {math.degrees(theta):.0f}° > {math.degrees(limits.max_pseudo_rigid_angle_rad):.0f}° "
                     "(PRBM no longer accurate)")
    return FlexureCheck(name, layer.name, layer.material.name, float(length_m), float(width_m), float(t),
                        float(extension_m), k, float(abs(torque_nm)), load_case, float(theta), float(m), sigma,
                        float(strength), float(sf), tuple(flags))


def check_leg(leg, stack: LayerStack | None = None, limits: PrbmLimits = PrbmLimits(), parts=None) -> PrbmReport:
    """PRBM check of every flexible link of `leg` (and its hinges, from `parts` or built here)."""
    stack = stack if stack is not None else paper_stack()
    C = leg.constants
    flexures = []
    if parts is None:
        from .parts import PartsConfig, leg_parts

        try:
            parts = leg_parts(leg, stack, PartsConfig(hinge_strain_limit=limits.hinge_strain_limit))
        except InputError:
            parts = None
    if leg.has_parallel_spring:
        tau = float(np.max(np.abs(leg.parallel_joint_torque)))
        ext = 0.0
        if parts is not None:
            j = dict(parts.parts[1].joints)
            ext = j["g"][0] - j["flex_end"][0]
        extra = []
        if tau >= limits.max_parallel_joint_torque_nm:
            extra.append(f"PRBM joint torque {tau:.3f} N·m >= {limits.max_parallel_joint_torque_nm:g} N·m")
        flexures.append(check_flexure("parallel_spring", stack.layer(stack.thin_spring_layer), tau,
                                      "largest PRBM joint torque over the stroke", leg.shape.l_ps,
                                      C.spring_width_m, limits, C.prbm_gamma, C.prbm_k_theta, ext, extra))
    flexures.append(check_flexure("series_spring", stack.layer(stack.thick_spring_layer), limits.servo_torque_nm,
                                  f"knee servo torque {limits.servo_torque_nm:g} N·m through the spring",
                                  leg.shape.l_ss, C.spring_width_m, limits, C.prbm_gamma, C.prbm_k_theta, C.l_j_m))
    hinges = []
    if parts is not None:
        t_p = stack.layer(stack.hinge_layer).thickness_m
        for part in parts.parts:
            for h in part.hinges:
                fold = max(abs(h.fold_min_rad), abs(h.fold_max_rad))
                strain = t_p * fold / (2.0 * h.free_length_m)
                flags = (f"strain {strain * 100:.1f}% > {limits.hinge_strain_limit * 100:g}%",) \
                    if strain > limits.hinge_strain_limit * (1 + 1e-9) else ()
                hinges.append(HingeCheck(part.name, h.joint, h.fold_min_rad, h.fold_max_rad, h.free_length_m,
                                         float(strain), flags))
    return PrbmReport(tuple(flexures), tuple(hinges), limits)


__all__ = ["PrbmLimits", "FlexureCheck", "HingeCheck", "PrbmReport", "check_leg", "check_flexure", "root_moment",
           "SERVO_MAX_TORQUE_NM"]
