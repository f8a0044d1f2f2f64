"""The study's commands as plugins of `blocks`: ``blocks reproduce`` (the ``blocks.commands``
entry point) and ``blocks export-fmu plant`` (a kind the study registers when it loads)."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from blocks.cli import main
from blocks.jung_hsia.experiments import paper

ROOT = Path(__file__).resolve().parents[2]


def parsed(argv):
    from blocks.cli import _parser

    return vars(_parser(argv).parse_args(argv))


def test_reproduce_has_the_options_it_had_in_the_toolkit():
    from blocks.jung_hsia.cli import run_reproduce

    assert parsed(["reproduce"]) == {"command": "reproduce", "out": "results/reproduce", "diagrams": None,
                                     "progress": None, "engine": paper.ENGINE, "handler": run_reproduce}
    given = parsed(["reproduce", "--out", "o", "--diagrams", "d", "--no-progress", "--engine", "numpy"])
    assert (given["out"], given["diagrams"], given["progress"], given["engine"]) == ("o", "d", False, "numpy")
    assert parsed(["reproduce", "--progress"])["progress"] is True


def test_reproduce_runs_through_the_plugin_with_its_exit_code_and_one_line_errors(tmp_path):
    """From a fresh process (the entry point as installed): a folder without the paper's
    diagrams is bad input, exit code 2, one line."""
    proc = subprocess.run([sys.executable, "-m", "blocks", "reproduce", "--diagrams", str(tmp_path),
                           "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr == ("blocks: error: cannot find the diagrams folder (with scheme_a.yaml); run from "
                           "the repository or pass --diagrams\n")


def test_reproduce_finds_the_shipped_diagrams_from_any_folder(tmp_path, monkeypatch):
    from blocks.jung_hsia.experiments.reproduce import find_diagrams

    monkeypatch.chdir(tmp_path)
    assert find_diagrams() == ROOT / "diagrams"


def test_the_plant_kind_is_the_studys_and_parses_its_overrides(capsys, tmp_path):
    from blocks.fmu.kinds import export_kinds
    from blocks.jung_hsia.export_kind import PLANT, export_plant, plant_overrides

    kinds = export_kinds()
    assert list(kinds) == ["diagram", "lti", "plant"] and kinds["plant"] is PLANT
    assert (PLANT.plugin, kinds["lti"].plugin, kinds["diagram"].plugin) == ("jung_hsia", None, None)
    assert plant_overrides(["plant.payload_mass=5", "q0=[0, 1, 2]"]) == {"payload_mass": 5, "q0": [0, 1, 2]}
    args = parsed(["export-fmu", "plant", "--set", "plant.substeps=2", "--fmi", "3", "-o", "p.fmu"])
    assert args["export_kind"].export is export_plant
    assert (args["overrides"], args["fmi"], args["out"]) == (["plant.substeps=2"], 3, "p.fmu")
    assert parsed(["export-fmu", "plant"])["out"] is None  # the default path is the plant FMU's
    assert main(["export-fmu", "plant", "--set", "plant.payload_mass", "-o", "x.fmu"]) == 2
    assert "--set takes plant.PARAM=VALUE with PARAM one of payload_mass" in capsys.readouterr().err
    for bad in ("plant.payload_mass=-1", "plant.mass=1", "plant.payload_mass={per_row: [1, 2]}"):  # one FMU, one value
        assert main(["export-fmu", "plant", "--set", bad, "-o", str(tmp_path / "c.fmu")]) == 2, bad
        err = capsys.readouterr().err
        assert err.startswith("blocks: error:") and err.count("\n") == 1, err
    assert not (tmp_path / "c.fmu").exists()


def blocks(*args):
    return subprocess.run([sys.executable, "-m", "blocks", *args], capture_output=True, text=True,
                          env={**os.environ, "COLUMNS": "200"}, timeout=300)


def test_blocks_list_and_export_fmu_name_the_study_as_the_origin_of_its_types_and_kind():
    listed = blocks("list")
    assert listed.returncode == 0 and listed.stderr == "", listed.stderr
    lines = {ln.split()[0]: ln for ln in listed.stdout.splitlines()}
    study = {"PumaPlant", "ComputedTorque", "CircleTrajectory", "CompositeTrajectory", "JointQuinticTrajectory",
             "JointSineTrajectory", "WristPosition", "NNPrefilter", "NNTorqueCompensator"}
    assert {name for name, ln in lines.items() if ln.endswith(" (plugin jung_hsia)")} == study
    helped = blocks("export-fmu", "--help")
    assert ("plant the PumaPlant FMU (default fmu/build/PumaPlant[-me|-both][-fmi3].fmu) (plugin jung_hsia)"
            in [" ".join(ln.split()) for ln in helped.stdout.splitlines()]), helped.stdout  # any column


def test_blocks_help_imports_the_command_not_the_experiments_or_the_plant_fmu(modules_blocks_help_imports):
    loaded = modules_blocks_help_imports
    assert "blocks.jung_hsia.cli" in loaded
    for heavy in ("blocks.jung_hsia.experiments.reproduce", "blocks.jung_hsia.experiments.runs",
                  "blocks.jung_hsia.plant_fmu"):
        assert heavy not in loaded, heavy
