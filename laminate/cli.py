"""The `legs` command: a thin dispatcher; each package registers its own subcommands."""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import InputError

# Packages that contribute subcommands, each with a `register(subparsers)` function.
COMMAND_MODULES = (
    "laminate.commands",
    "fabrication.commands",
    "simulate.commands",
    "learn.commands",
    "curate.commands",
    "robot.commands",
)


class _Parser(argparse.ArgumentParser):
    """argparse that reports usage errors in one line with exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="legs", description="Tunable compliant laminate legs: design, fabricate, simulate, learn, curate, run.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as e:
            if e.name == name:
                continue
            raise
        module.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"legs {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"legs {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
