"""Make everything a fabricator needs for four legs of one design, then look at the parts' masses.

    python examples/fabricate_leg.py [OUT_DIR]        (default: a temporary folder)

Same as `legs fab --designs DESIGNS.csv --row N --out OUT_DIR`, from Python.
"""

import sys
import tempfile
from pathlib import Path

from laminate import Design, Shape, evaluate
from laminate.mass import leg_mass_properties
from fabrication.build import build_outputs, write_outputs
from fabrication.config import FabConfig

# A known valid leg (leg-test-vectors.json, "example_with_parallel_spring").
leg = evaluate(Design(0.04, 0.04, 0.5, 0.1, 1.0),
               Shape(0.06039, 0.02004, 0.03461, 0.04566, 0.03782, -0.88251, 0.02719, 0.01083))
assert leg.valid

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="legs-fab-")) / "legs"
files, summary = build_outputs(leg, FabConfig(kerf_m=0.1e-3, spares=1))
write_outputs(files, out)
print(f"{len(files)} files in {out}; panel {summary['panel_mm'][0]:.0f} x {summary['panel_mm'][1]:.0f} mm, "
      f"{summary['copies']} legs, {summary['tabs']} support tabs, BOM {summary['bom_total_usd']:.2f} USD")
for f in files:
    print(f"  {f.path:28} {f.role}")

print("\nmass properties (leg frame, keyframe 0):")
for name, mp in leg_mass_properties(leg).items():
    print(f"  {name:6} {mp.mass_kg * 1e3:6.2f} g  com {mp.com_m * 1e3} mm")
