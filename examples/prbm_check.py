"""Check a design's flexible links before cutting: PRBM stiffness, root stress, safety factor.

    python examples/prbm_check.py

Same as `legs prbm 0.04 0.04 0.5 0.1 1.0` (which solves the shape first).
"""

from laminate import Design, Shape, evaluate
from laminate.prbm_check import PrbmLimits, check_leg

leg = evaluate(Design(0.04, 0.04, 0.5, 0.1, 1.0),
               Shape(0.06039, 0.02004, 0.03461, 0.04566, 0.03782, -0.88251, 0.02719, 0.01083))
print(check_leg(leg).table())

# The series spring is flagged at the servo's full 0.58 N·m (foot blocked). What torque does it take?
for torque in (0.4, 0.3, 0.2):
    ser = check_leg(leg, limits=PrbmLimits(servo_torque_nm=torque)).flexures[-1]
    print(f"series spring at {torque} N·m: stress {ser.root_stress_pa / 1e6:.0f} MPa, "
          f"safety factor {ser.safety_factor:.2f} {'ok' if ser.ok else 'FLAG'}")
