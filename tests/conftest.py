import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).resolve().parent / "data"


@pytest.fixture(scope="session")
def test_vectors():
    return json.loads((DATA / "leg_vectors.json").read_text())["cases"]


def run_legs(*args, cwd=None, timeout=600):
    """Run the `legs` command in a subprocess, as a user would."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run([sys.executable, "-m", "laminate.cli", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=timeout)


def sigint_as_at_a_terminal():
    """Child set-up (`preexec_fn`): Ctrl-C delivered as at a terminal, even when the test run itself was
    started in the background of a non-interactive shell (which starts its children with SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def legs():
    return run_legs
