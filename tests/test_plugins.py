"""Plugins as `blocks` finds them (entry points of installed distributions), run as the user runs
the command: in a fresh process, here with fake plugins installed in a temporary folder on
PYTHONPATH (a ``*.dist-info`` with its ``entry_points.txt``, as pip would leave it)."""
from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

ENTRY_POINTS = """\
[blocks.blocks]
broken = broken_blocks_plugin
good = good_blocks_plugin

[blocks.commands]
broken-cmd = broken_blocks_plugin.cli:add
hello = good_blocks_plugin.cli:add_hello
run = good_blocks_plugin.cli:add_run
"""

GOOD = '''\
"""A plugin as a user writes one: a block type and a kind of FMU export, registered on import."""
from pathlib import Path

from blocks.core import Block, register
from blocks.fmu.kinds import ExportKind, register_export_kind


@register
class Seven(Block):
    """y = 7."""

    summary = "the constant 7 (a test plugin)"

    def setup(self):
        self.add_output("y", 1, depends_on=(), doc="seven")

    def reset(self, ctx):
        ctx.y[...] = 7.0


def add_value(parser):
    parser.add_argument("--value", type=float, default=7.0)


def write_value(args):
    path = Path(args.out or "seven.txt")
    path.write_text(f"{args.value:g} FMI {args.fmi}")
    return path


register_export_kind(ExportKind("seven", "a file holding seven (a test plugin)", add_value, write_value))
'''

GOOD_CLI = '''\
def add_hello(subparsers):
    p = subparsers.add_parser("hello", help="greet (a test plugin)")
    p.add_argument("--name", default="world")
    p.set_defaults(handler=greet)


def greet(args):
    print(f"hello {args.name}")
    return 3


def add_run(subparsers):
    raise AssertionError("never called: 'blocks run' is the toolkit's")
'''

BROKEN_WHY = "needs libfoo 2.0, which is not installed"
BROKEN = f"plugin 'broken' (broken_blocks_plugin) failed to import: ImportError: {BROKEN_WHY}"


@pytest.fixture(scope="module")
def plugin_env(tmp_path_factory):
    """The environment of a process in which a broken plugin and a working one are installed."""
    site = tmp_path_factory.mktemp("site")
    info = site / "fake_blocks_plugins-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-blocks-plugins\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    for package, files in (("broken_blocks_plugin", {"__init__.py": f"raise ImportError({BROKEN_WHY!r})\n"}),
                           ("good_blocks_plugin", {"__init__.py": GOOD, "cli.py": GOOD_CLI})):
        (site / package).mkdir()
        for name, text in files.items():
            (site / package / name).write_text(text)
    path = [str(ROOT / "src"), str(site), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p), "COLUMNS": "200"}


def blocks(*args, env, cwd=None):
    return subprocess.run([sys.executable, "-m", "blocks", *map(str, args)], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=300)


def no_traceback(proc):
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr


def plugin_errors(proc) -> list[str]:
    """The stderr lines, each checked to be one plugin's one-line error."""
    lines = proc.stderr.splitlines()
    assert all(ln.startswith("blocks: error: plugin '") and "failed to import" in ln for ln in lines), lines
    return lines


def test_blocks_list_shows_plugin_types_origin_and_one_line_per_failing_plugin(plugin_env, tmp_path):
    proc = blocks("list", env=plugin_env)
    no_traceback(proc)
    assert proc.returncode == 0, proc.stderr  # the rest works
    lines = {ln.split()[0]: ln for ln in proc.stdout.splitlines() if ln.strip()}
    assert lines["Seven"].split(None, 1)[1] == "the constant 7 (a test plugin) (plugin good)"
    assert "plugin" not in lines["Gain"] and "plugin" not in lines["FMU"]  # the toolkit's own
    assert f"blocks: error: {BROKEN}" in plugin_errors(proc)
    described = blocks("list", "Seven", env=plugin_env)
    assert described.returncode == 0 and described.stdout.startswith("Seven (plugin good)\n")
    # and the plugin's type runs from the command line
    path = tmp_path / "seven.yaml"
    path.write_text("name: seven\nT: 0.01\nduration: 0.05\nblocks:\n  s: {type: Seven}\nwires: []\n"
                    "record: [s.y]\n")
    ran = blocks("run", path, "--out", tmp_path / "out", "--no-progress", env=plugin_env, cwd=tmp_path)
    assert ran.returncode == 0, ran.stderr
    assert "seven: 5 steps of 0.01 s (complete)" in ran.stdout and "s.y" in ran.stdout and " 7" in ran.stdout


def test_a_diagram_naming_an_unknown_type_names_the_failing_plugin(plugin_env, tmp_path):
    path = tmp_path / "uses_broken.yaml"
    path.write_text("name: uses_broken\nT: 0.01\nduration: 1\nblocks:\n"
                    "  src: {type: Constant, params: {value: [1.0]}}\n"
                    "  mystery: {type: BrokenGain}\n"
                    "wires: [src.y -> mystery.u]\n")
    for command in ("check", "run"):
        proc = blocks(command, path, env=plugin_env, cwd=tmp_path)
        no_traceback(proc)
        assert proc.returncode == 2, proc.stderr
        (line,) = proc.stderr.splitlines()
        assert line.startswith("blocks: error: ") and "unknown block type 'BrokenGain'" in line, line
        assert f"plugin 'broken' (broken_blocks_plugin) failed to import: ImportError: {BROKEN_WHY}" in line
        assert "uses_broken.yaml:6:" in line, line  # where the type is named
    unknown = blocks("list", "BrokenGain", env=plugin_env)
    assert unknown.returncode == 2 and len(unknown.stderr.splitlines()) == 1
    assert "plugin 'broken'" in unknown.stderr


def test_a_failing_plugin_command_is_one_line_and_the_other_commands_work(plugin_env):
    helped = blocks("--help", env=plugin_env)
    no_traceback(helped)
    assert helped.returncode == 0, helped.stderr
    text = helped.stdout.splitlines()
    problem = ("plugin command 'broken-cmd' (broken_blocks_plugin.cli:add) failed to import: "
               f"ImportError: {BROKEN_WHY}")
    assert problem in text, helped.stdout  # one line of its own
    assert ("plugin command 'run' (good_blocks_plugin.cli:add_run) is not added: 'blocks run' exists already"
            in text)
    for name in ("hello", "broken-cmd", "run", "export-fmu"):
        assert any(ln.split()[:1] == [name] for ln in text), name
    for argv in (["broken-cmd"], ["broken-cmd", "--out", "x", "more"], ["broken-cmd", "--help"]):
        proc = blocks(*argv, env=plugin_env)
        no_traceback(proc)
        assert proc.returncode == 2 and proc.stderr.splitlines() == [f"blocks: error: {problem}"], proc.stderr
    # the working plugin's command: its options, its handler's exit code
    hello = blocks("hello", "--name", "plugins", env=plugin_env)
    assert (hello.returncode, hello.stdout) == (3, "hello plugins\n"), hello.stderr
    bad = blocks("hello", "--nmae", "x", env=plugin_env)
    assert bad.returncode == 2 and bad.stderr.splitlines()[-1] == "blocks: error: unrecognized arguments: --nmae x"
    # the toolkit's own commands are untouched by the broken plugin
    assert blocks("schema", env=plugin_env).returncode == 0


def test_export_fmu_lists_its_kinds_runs_a_plugins_and_names_the_failing_plugin(plugin_env, tmp_path):
    helped = blocks("export-fmu", "--help", env=plugin_env)
    assert helped.returncode == 0, helped.stderr
    kinds = {ln.split()[0]: ln for ln in helped.stdout.splitlines() if ln.startswith("    ")}
    assert {"lti", "seven"} <= set(kinds), helped.stdout
    assert kinds["seven"].endswith("a file holding seven (a test plugin) (plugin good)")
    assert "plugin" not in kinds["lti"]
    usage = blocks("export-fmu", "seven", "--help", env=plugin_env).stdout
    assert "--value VALUE" in usage and "--fmi {2,3}" in usage and "-o OUT" in usage
    wrote = blocks("export-fmu", "seven", "--value", "8", "--fmi", "3", "-o", "x.txt", env=plugin_env, cwd=tmp_path)
    assert (wrote.returncode, wrote.stdout) == (0, "wrote x.txt\n"), wrote.stderr
    assert (tmp_path / "x.txt").read_text() == "8 FMI 3"
    proc = blocks("export-fmu", "robot", env=plugin_env)
    no_traceback(proc)
    assert proc.returncode == 2
    line = proc.stderr.splitlines()[-1]
    assert "invalid choice: 'robot'" in line and BROKEN in line, line


def test_the_installed_entry_points_are_pyprojects():
    """The plugins' entry points as this environment's metadata has them (which is what `blocks`
    reads) are the ones pyproject.toml declares: after a change there, `pip install -e .`."""
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["entry-points"]
    for group, points in declared.items():
        installed = {ep.name: ep.value for ep in metadata.entry_points(group=group)
                     if ep.dist is not None and ep.dist.name == "blocks"}
        assert installed == points, (f"entry points of {group!r} installed: {installed}, in pyproject.toml: "
                                     f"{points}; reinstall with `pip install -e .`")


def test_blocks_help_loads_neither_the_fmu_export_nor_the_block_types(modules_blocks_help_imports):
    """What `blocks --help` (any command but export-fmu) imports to build its parser: the
    plugins' command modules, not the FMU export (the kinds) nor the block types."""
    loaded = modules_blocks_help_imports
    assert "blocks.plugin_commands" in loaded
    for heavy in ("blocks.fmu.export", "blocks.fmu.model_description", "blocks.fmu.block", "blocks.fmu.lti",
                  "blocks.io"):
        assert heavy not in loaded, heavy
