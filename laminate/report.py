"""Readable text reports of a leg for the terminal."""

from __future__ import annotations

from .leg import Leg
from .prbm import root_bending_stress

SERVO_MAX_TORQUE_NM = 0.577189  # identified XC330 output torque limit (platform.md)


def leg_report(leg: Leg) -> str:
    d, s, c = leg.design, leg.shape, leg.constants
    lines = ["design:"]
    lines += [f"  {k:<20s} {v:10.4f}" for k, v in d.as_dict().items()]
    lines.append("shape:")
    lines += [f"  {k:<20s} {v * (1 if k == 'crank_offset' else 1e3):10.3f} {'rad' if k == 'crank_offset' else 'mm'}"
              for k, v in s.as_dict().items()]
    if not leg.closes:
        lines.append("the main or spring four-bar cannot be assembled at every keyframe: no valid leg")
        return "\n".join(lines)
    lines.append(f"cost (total link length): {leg.link_length_cost * 1e3:.1f} mm")
    lines.append(f"{'constraint':<34s} {'value':>11s}  {'limit':<16s} ok")
    for ch in leg.checks:
        mark = "yes" if ch.ok else f"NO (off by {ch.excess():.4g})"
        lines.append(f"  {ch.name:<32s} {ch.value:11.5f}  {ch.limit:<16s} {mark}")
    lines.append("springs (PRBM):")
    fiberglass = c.stack.layer(c.stack.thick_spring_layer).material.strength_pa(lengthwise=True)
    if leg.has_parallel_spring:
        tau = float(abs(leg.parallel_joint_torque).max())
        sigma = float(root_bending_stress(tau, c.spring_width_m, c.t_thin_m))
        lines.append(f"  parallel flexible link: k = {leg.parallel_spring_stiffness:.4f} N·m/rad, "
                     f"effective k_p = {leg.effective_parallel_stiffness:.4f} N·m/rad, "
                     f"root stress {sigma / 1e6:.0f} MPa at {tau:.3f} N·m (flexural strength {fiberglass / 1e6:.0f} MPa)")
    else:
        lines.append("  no parallel spring (k_p = 0)")
    sigma = float(root_bending_stress(SERVO_MAX_TORQUE_NM, c.spring_width_m, c.t_thick_m))
    lines.append(f"  series flexible link:   k_s = {leg.series_spring_stiffness:.4f} N·m/rad, "
                 f"root stress {sigma / 1e6:.0f} MPa at the servo's {SERVO_MAX_TORQUE_NM:.3f} N·m")
    lines.append("result: VALID leg" if leg.valid else
                 "result: no valid leg — not met: " + ", ".join(f"{ch.name} (by {ch.excess():.4g})" for ch in leg.violations()))
    return "\n".join(lines)
