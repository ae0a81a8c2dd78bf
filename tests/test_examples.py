"""Every script in examples/ runs to completion (each is a newcomer's first contact).

Examples that a dedicated test already runs (with checks of their output) are not run twice.
"""

import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
EXAMPLES = sorted((HERE.parent / "examples").glob("*.py"))
OTHER_TESTS = "".join(p.read_text() for p in HERE.glob("test_*.py") if p.name != Path(__file__).name)
UNCOVERED = [p for p in EXAMPLES if f'"{p.name}"' not in OTHER_TESTS]


@pytest.mark.parametrize("script", UNCOVERED, ids=[p.stem for p in UNCOVERED])
def test_example_runs(script, tmp_path):
    r = subprocess.run([sys.executable, str(script), str(tmp_path)], capture_output=True, text=True,
                       timeout=900, cwd=tmp_path)
    assert r.returncode == 0, (r.stdout[-2000:], r.stderr[-3000:])
