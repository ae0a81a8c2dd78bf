"""The explicit command registry (laminate.cli): every package's commands, nested groups in the same
style, a missing module is an error, and `legs --help` loads none of the heavy libraries."""

import subprocess
import sys
import types

import pytest

from laminate import cli

TOP_LEVEL = {"solve", "check", "span", "space", "fab", "prbm", "sim", "train", "curves", "export", "play", "walk",
             "eval", "curate", "robot"}
HEAVY = ("scipy", "torch", "mujoco", "matplotlib", "ray", "shapely", "trimesh", "onnxruntime", "ezdxf")


def _commands(parser) -> dict:
    action = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


def test_registry_lists_every_package():
    assert cli.COMMAND_MODULES == ("laminate.commands", "fabrication.commands", "simulate.commands",
                                   "learn.commands", "curate.commands", "robot.commands")


def test_every_command_is_registered_and_has_help():
    parser = cli.build_parser()
    commands = _commands(parser)
    assert TOP_LEVEL <= set(commands), TOP_LEVEL - set(commands)
    assert {"export", "view", "video", "env", "obs"} <= set(_commands(commands["sim"]))
    assert {"plot"} <= set(_commands(commands["space"]))
    for name, sub in commands.items():
        assert sub.format_help().startswith(f"usage: legs {name}")


def test_a_missing_module_is_an_error():
    with pytest.raises(cli.RegistryError, match="laminate.no_such_commands is missing"):
        cli.build_parser(("laminate.commands", "laminate.no_such_commands"))
    with pytest.raises(cli.RegistryError, match="no_such_package.commands is missing"):
        cli.build_parser(("no_such_package.commands",))


def test_a_module_without_register_is_an_error():
    with pytest.raises(cli.RegistryError, match="laminate.errors has no register"):
        cli.build_parser(("laminate.errors",))


def test_a_broken_import_inside_a_module_is_not_taken_for_a_missing_module(tmp_path, monkeypatch):
    (tmp_path / "broken_commands_for_test.py").write_text("import no_such_dependency_for_test\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ModuleNotFoundError, match="no_such_dependency_for_test"):
        cli.build_parser(("broken_commands_for_test",))


def test_groups_register_like_the_top_level(monkeypatch):
    """A nested group registers its modules with the same register(sub) hook."""
    seen = []
    mod = types.ModuleType("fake_group_commands")

    def register(sub):
        seen.append(sub)
        p = sub.add_parser("hello", help="a nested command")
        p.set_defaults(func=lambda args: 0)

    mod.register = register
    monkeypatch.setitem(sys.modules, "fake_group_commands", mod)
    parser = cli._Parser(prog="legs")
    sub = parser.add_subparsers(dest="command", parser_class=cli._Parser)
    cli.add_group(sub, "grp", help="a group", modules=("fake_group_commands",))
    args = parser.parse_args(["grp", "hello"])
    assert len(seen) == 1 and args.func(args) == 0 and args._prog == "legs grp hello"
    assert parser.parse_args(["grp"]).func is not None  # `legs grp` alone prints the group's help


def test_help_loads_no_heavy_library():
    code = ("import sys; from laminate.cli import build_parser; p = build_parser(); p.format_help(); "
            f"print(sorted(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]", out


def test_legs_help_runs():
    r = subprocess.run([sys.executable, "-m", "laminate.cli", "--help"], capture_output=True, text=True)
    assert r.returncode == 0 and "solve" in r.stdout and "sim" in r.stdout
    r = subprocess.run([sys.executable, "-m", "laminate.cli", "sim"], capture_output=True, text=True)
    assert r.returncode == 2 and "export" in r.stdout
