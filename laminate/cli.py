"""The `legs` command: a thin dispatcher over an explicit registry of command modules.

Every module listed in COMMAND_MODULES has `register(sub)`, which adds its commands to the
subparsers `sub`; a nested command (`legs sim ...`) is a group made with `add_group`, whose
subcommands are registered the same way (its own `register(sub)` functions, or modules it lists).
A module that is missing, or has no `register`, is an error: nothing is skipped silently.
Command modules import heavy libraries (scipy, torch, mujoco, ...) only inside their commands.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import InputError, NoValidLeg

# The packages' command modules, each with `register(subparsers)`; all of them are required.
COMMAND_MODULES = (
    "laminate.commands",
    "fabrication.commands",
    "simulate.commands",
    "learn.commands",
    "curate.commands",
    "robot.commands",
)


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main process so a command stops as on Ctrl-C (its cleanup runs, and it
    says how to resume); exit 143."""


def _on_sigterm(signum, frame):
    import os
    import signal

    if os.getpid() != _MAIN_PID:  # a forked worker: die as it would have
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        return
    raise Terminated()


_MAIN_PID = None


def resume_hint(args, command: str) -> None:
    """Record on `args` the exact command that continues this run, for the line printed if it is stopped."""
    args._resume_command = command


def resume_command(args, prog: str) -> str:
    """`prog` with the arguments it was given and --resume (once): the command that continues the run."""
    import shlex

    argv = list(getattr(args, "_argv", []))
    head = prog.split()[1:]  # the subcommand words, e.g. ['pipeline']
    rest = argv[len(head):] if argv[:len(head)] == head else argv
    return shlex.join(["legs", *head, *rest, *([] if "--resume" in rest else ["--resume"])])


class RegistryError(RuntimeError):
    """A command module of the registry is missing or has no register(sub)."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2, and remembers its command name."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.set_defaults(_prog=self.prog)

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def register_modules(sub, modules) -> None:
    """Import each module named in `modules` and call its register(sub)."""
    for name in modules:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name is not None and (name == e.name or name.startswith(e.name + ".")):
                raise RegistryError(f"command module {name} is missing ({e})") from None
            raise
        hook = getattr(module, "register", None)
        if not callable(hook):
            raise RegistryError(f"command module {name} has no register(sub) function")
        hook(sub)


def add_group(sub, name: str, help: str, description: str | None = None, modules=()):
    """A nested command `legs NAME SUBCOMMAND`; returns its subparsers (the modules listed register into
    them, and the caller may add its own). `legs NAME` alone prints the group's help, exit 2."""
    group = sub.add_parser(name, help=help, description=description or help)
    gsub = group.add_subparsers(dest=f"{name}_command", metavar="SUBCOMMAND", parser_class=type(group))
    group.set_defaults(func=lambda args: _usage(group))
    register_modules(gsub, modules)
    return gsub


def _usage(parser) -> int:
    parser.print_help()
    return 2


DISTRIBUTION = "tunable-legs"  # pyproject.toml's project name


def version() -> str:
    """The installed distribution's version, or the package's own when it runs from a source tree."""
    from importlib import metadata

    try:
        return metadata.version(DISTRIBUTION)
    except metadata.PackageNotFoundError:
        from . import __version__

        return __version__


class _VersionAction(argparse.Action):
    """`--version`: looked up only when asked (metadata reads are not free, and `legs --help` stays fast)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"legs {version()}")
        parser.exit(0)


def build_parser(modules=COMMAND_MODULES) -> argparse.ArgumentParser:
    parser = _Parser(prog="legs", description="Tunable compliant laminate legs: design, fabricate, simulate, learn, curate, run.")
    parser.add_argument("--version", action=_VersionAction, help="print the version of the tunable-legs package and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    register_modules(sub, modules)
    return parser


def main(argv=None) -> int:
    import os
    import signal

    global _MAIN_PID
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    args._argv = argv
    _MAIN_PID = os.getpid()
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: no handler
        previous = None
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    prog = getattr(args, "_prog", f"legs {args.command}")
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    except NoValidLeg as e:
        print(f"{prog}: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as e:
        term = isinstance(e, Terminated)
        start = "\n" if _is_terminal(sys.stderr) else ""  # off the progress line it interrupted
        hint = getattr(args, "_resume_command", None)
        print(f"{start}{prog}: {'terminated (SIGTERM)' if term else 'interrupted'}"
              + ("; continue with:" if hint else ""), file=sys.stderr)
        if hint:
            print(hint, file=sys.stderr)
        sys.stderr.flush()
        return 143 if term else 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _is_terminal(stream) -> bool:
    from .progress import is_terminal

    return is_terminal(stream)


if __name__ == "__main__":
    sys.exit(main())
