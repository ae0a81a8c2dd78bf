"""Progress lines redraw in place only on a terminal; a log or a pipe gets whole lines."""

import io
import os
import subprocess
import sys

from laminate.progress import ProgressLine, eta_text

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_whole_lines_off_a_terminal_and_redrawn_on_one():
    log = io.StringIO()
    p = ProgressLine(log, every_s=0.0)
    p.show("step 1/2")
    p.show("step 2/2", final=True)
    assert log.getvalue() == "step 1/2\nstep 2/2\n"

    tty = _Terminal()
    p = ProgressLine(tty, every_s=0.0)
    p.show("step 10/20")
    p.show("step 9/20")  # a shorter line blanks what is left of the longer one
    p.end()
    assert tty.getvalue() == "\rstep 10/20\rstep 9/20 \n"


def test_lines_are_rate_limited_but_the_final_one_always_shows():
    log = io.StringIO()
    p = ProgressLine(log, every_s=3600.0)
    p.show("first")  # the first is due at once
    p.show("skipped")
    p.show("last", final=True)
    assert log.getvalue() == "first\nlast\n"


def test_eta():
    assert eta_text(0, 10, 5.0) == "ETA ?"
    assert eta_text(5, 10, 5.0) == "ETA 5 s"


def test_sim_env_progress_through_a_pipe_has_no_carriage_returns():
    r = subprocess.run([sys.executable, "-m", "laminate.cli", "sim", "env", "--envs", "2", "--seconds", "0.2"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "step 20/20" in r.stderr and "\r" not in r.stderr
