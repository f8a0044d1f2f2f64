"""The example plugin package (examples/plugin_package) end to end, as a user runs it: its own
tests, and its block type from the command line through --plugin and a diagram's plugins:
list, with the package on PYTHONPATH (not installed: no entry point). Which code may run is the
user's choice: a diagram names installed modules only, never a file that came with it."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "examples" / "plugin_package"


def _env(*paths) -> dict:
    path = [str(ROOT / "src"), *map(str, paths)]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(path), "COLUMNS": "200"}


@pytest.fixture
def with_plugin():
    return _env(PACKAGE / "src")


def blocks(*args, env, cwd=None):
    return subprocess.run([sys.executable, "-m", "blocks", *map(str, args)], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=300)


def one_error_line(proc) -> str:
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    (line,) = proc.stderr.splitlines()
    assert line.startswith("blocks: error: ")
    return line


def test_the_example_packages_own_tests_pass(with_plugin):
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests"],
                          cwd=PACKAGE, env=with_plugin, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "10 passed" in proc.stdout


def test_plugin_option_lists_the_type_with_its_origin(with_plugin):
    proc = blocks("--plugin", "blocks_ema", "list", env=with_plugin)
    assert proc.returncode == 0, proc.stderr
    line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("ExponentialAverage "))
    assert line.endswith("exponential moving average (an example plugin) (plugin blocks_ema)")
    described = blocks("--plugin", "blocks_ema", "list", "ExponentialAverage", env=with_plugin)
    assert described.stdout.startswith("ExponentialAverage (plugin blocks_ema)\n")
    # without it, the type is unknown: nothing imports a module no one named
    assert "ExponentialAverage" not in blocks("list", env=with_plugin).stdout
    # the environment variable --plugin passes on to the processes a command starts
    listed = blocks("list", env={**with_plugin, "BLOCKS_PLUGINS": "blocks_ema"}).stdout
    assert "ExponentialAverage" in listed


def test_a_diagram_naming_the_type_runs_with_the_option_or_its_plugins_list(with_plugin, tmp_path):
    text = (PACKAGE / "smoothing.yaml").read_text()
    bare = tmp_path / "bare.yaml"
    bare.write_text(text.replace("plugins: [blocks_ema]\n", ""))
    refused = one_error_line(blocks("check", bare, env=with_plugin))
    assert "unknown block type 'ExponentialAverage'" in refused
    for args in (["--plugin", "blocks_ema", "run", bare], ["run", PACKAGE / "smoothing.yaml"]):
        proc = blocks(*args, "--out", tmp_path / "out", "--no-progress", "--set", "alpha=0.5",
                      env=with_plugin, cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert "smooth.y" in proc.stdout


def test_the_plugins_nlsys_pendulum_runs_from_its_diagram_with_a_swept_length(with_plugin, tmp_path):
    described = blocks("--plugin", "blocks_ema", "list", "Pendulum", env=with_plugin)
    assert described.stdout.startswith("Pendulum (plugin blocks_ema)\n"), described.stderr
    assert "length" in described.stdout and "m" in described.stdout
    proc = blocks("sweep", PACKAGE / "pendulum.yaml", "--grid", "length=0.4,1.2",
                  "--metric", "E=ref.y - plant.y", "--out", tmp_path / "sw", "--no-progress",
                  env=with_plugin, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = (tmp_path / "sw" / "summary.csv").read_text().splitlines()[1:]
    assert [row.split(",")[0] for row in rows] == ["0.4", "1.2"]
    assert rows[0].split(",")[1] != rows[1].split(",")[1]  # each row its own pendulum
    line = one_error_line(blocks("check", PACKAGE / "pendulum.yaml", "--set", "length=0",
                                 env=with_plugin))
    assert "plant" in line and "length" in line and "must be positive" in line


def test_a_sweep_over_the_plugins_parameter_runs_its_rows(with_plugin, tmp_path):
    proc = blocks("sweep", PACKAGE / "smoothing.yaml", "--grid", "alpha=0.1,0.9",
                  "--metric", "E=wave.y - smooth.y", "--out", tmp_path / "sw", "--no-progress",
                  env=with_plugin, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_a_plugin_that_is_not_installed_or_fails_is_one_line_naming_it(tmp_path):
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "exploding.py").write_text("raise RuntimeError('no licence\\n found')\n")
    env = _env(tmp_path / "site")
    line = one_error_line(blocks("--plugin", "no_such_plugin", "list", env=env))
    assert "plugin 'no_such_plugin' (--plugin) failed to import: ModuleNotFoundError" in line
    line = one_error_line(blocks("--plugin", "exploding", "list", env=env))
    assert line.endswith("plugin 'exploding' (--plugin) failed to import: RuntimeError: no licence found")
    diagram = tmp_path / "d.yaml"
    diagram.write_text((PACKAGE / "smoothing.yaml").read_text())
    line = one_error_line(blocks("check", diagram, env=env))  # the example is not on the path
    assert "d.yaml:7:11: plugin 'blocks_ema' (named by the diagram's plugins:) is not installed" in line
    diagram.write_text((PACKAGE / "smoothing.yaml").read_text().replace("[blocks_ema]", "[exploding]"))
    line = one_error_line(blocks("check", diagram, env=env))
    assert "plugin 'exploding' (named by the diagram's plugins:) failed to import: RuntimeError" in line


def test_a_diagram_cannot_import_a_file_that_came_with_it(tmp_path, with_plugin):
    marker = tmp_path / "ran"
    (tmp_path / "sneaky.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    diagram = tmp_path / "d.yaml"
    for plugins, message in (("[sneaky]", "plugin 'sneaky' (named by the diagram's plugins:) is not installed"),
                             ("[./sneaky.py]", "a plugin is a module name (my_blocks, pkg.blocks), never a path")):
        diagram.write_text((PACKAGE / "smoothing.yaml").read_text().replace("[blocks_ema]", plugins))
        line = one_error_line(blocks("check", diagram, env=with_plugin, cwd=tmp_path))
        assert message in line
    assert not marker.exists()
    # the user's own explicit choice may name it
    assert blocks("--plugin", "sneaky", "list", env=with_plugin, cwd=tmp_path).returncode == 0
    assert marker.exists()
