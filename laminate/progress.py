"""Progress lines: redrawn in place on a terminal, whole lines in a redirected log.

A `\\r` line is right on a terminal, but in a file or a pipe the lines run together into one; so
the carriage return is only used when the stream is a terminal.
"""

from __future__ import annotations

import sys
import time


def is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


class ProgressLine:
    """One status line on `stream` (default stderr), at most every `every_s` seconds unless final."""

    def __init__(self, stream=None, every_s: float = 1.0):
        self.stream = sys.stderr if stream is None else stream
        self.every_s = every_s
        self.tty = is_terminal(self.stream)
        self._last = -float("inf")
        self._width = 0
        self._open = False  # a terminal line without its newline yet

    def due(self) -> bool:
        """Whether a non-final update would be shown now (lets callers skip formatting it)."""
        return time.perf_counter() - self._last >= self.every_s

    def show(self, line: str, final: bool = False) -> None:
        if not final and not self.due():
            return
        self._last = time.perf_counter()
        if self.tty:
            self.stream.write("\r" + line.ljust(self._width) + ("\n" if final else ""))
            self._width, self._open = (0, False) if final else (len(line), True)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def end(self) -> None:
        """Finish a terminal line left open (e.g. before an error message or on Ctrl-C)."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open, self._width = False, 0


def eta_text(done: int, total: int, elapsed_s: float) -> str:
    """'ETA 12 s' from the rate so far ('ETA ?' before anything is done)."""
    if done <= 0 or elapsed_s <= 0:
        return "ETA ?"
    return f"ETA {max(total - done, 0) * elapsed_s / done:.0f} s"
