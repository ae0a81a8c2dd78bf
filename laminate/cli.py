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
    parser = build_parser()
    args = parser.parse_args(argv)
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
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
