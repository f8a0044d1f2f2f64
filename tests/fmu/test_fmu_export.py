"""The exported FMUs: contents, the three conformance gates, rebuilding from sources, build
errors and the `blocks export-fmu` command."""
from __future__ import annotations

import fnmatch
import os
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import GAIN_D, native_plant_run
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from blocks.fmu import FMUBuildError, FMUModel, build_fmu
from blocks.fmu.variables import Variable

ROOT = Path(__file__).resolve().parents[2]
SOURCE_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
# (kind, FMI version) of every FMU the gates check; the plant (co-simulation, model exchange,
# both) and the closed loop are the study's; the model-exchange test models of me_fmus.py too
ME_KINDS = ("ball", "dahlquist", "vdp", "reset", "osc")
STUDY_KINDS = ("plant", "plant_me", "plant_both", "closed_loop", "controller", "controller_delayed")
ALL = [pytest.param((kind, v), id=f"{kind}-fmi{v}",
                    marks=[pytest.mark.study] if kind in STUDY_KINDS else [])
       for kind in ("plant", "plant_me", "plant_both", "lti", "gain", "loop", "inport", "hybrid",
                    "hybrid_me", "closed_loop", "controller") + ME_KINDS
       for v in (2, 3)] + [pytest.param(("controller_delayed", 2), id="controller_delayed-fmi2",
                                        marks=[pytest.mark.study])]  # libcosim's: FMI 2 only


def exported(request, key) -> Path:
    """The session's FMU of ``key`` (kind, FMI version), from the fixture ``<kind>_fmus``
    (model exchange: ``me_fmus``)."""
    kind, version = key
    if kind in ME_KINDS:
        return request.getfixturevalue("me_fmus")[key]
    return request.getfixturevalue(f"{kind}_fmus")[version]


# ---------------------------------------------------------------------- the three gates
@pytest.mark.parametrize("key", ALL)
def test_fmpy_validation_finds_no_problems(request, key):
    assert validate_fmu(str(exported(request, key))) == []


@pytest.mark.parametrize("key", ALL)
def test_fmutool_check_reports_the_fmu_compliant(request, key):
    import fmu_manipulation_toolbox  # noqa: F401 - a declared test dependency: fail, never skip

    proc = subprocess.run([sys.executable, "-c", "import sys; from fmu_manipulation_toolbox.cli.fmutool "
                           "import fmutool; sys.argv[0] = 'fmutool'; sys.exit(fmutool())",
                           "-input", str(exported(request, key)), "-check"], capture_output=True, text=True,
                          timeout=120)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out
    assert f"This FMU seems to be compliant with FMI-{key[1]}.0." in out, out
    assert f"No semantic error against the FMI-{key[1]} standard." in out, out


def test_libcosimpy_runs_the_fmi2_plant_fmu_and_agrees_with_fmpy(plant_fmus):
    """A second importer (libcosim, not fmpy) loads the binary and steps it."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy import extract
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    path = str(plant_fmus[2])
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    taus = np.random.default_rng(5).normal(0, 30, (200, 3))
    q0 = [0.1, -0.2, 0.3]
    tau_refs = [vr[f"tau[{j}]"] for j in (1, 2, 3)]
    out_refs = [vr[f"{n}[{j}]"] for n in ("q", "qd", "qdd") for j in (1, 2, 3)]

    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_step_size(step_size=5_000_000)  # ns: 0.005 s
    index = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=path, instance_name="plant"))
    override, observer = CosimManipulator.create_override(), CosimObserver.create_last_value()
    execution.add_manipulator(manipulator=override)
    execution.add_observer(observer=observer)
    for j, value in enumerate(q0):
        execution.real_initial_value(slave_index=index, variable_reference=vr[f"q0[{j + 1}]"], value=value)
    cosim = []
    for tau in taus:
        override.slave_real_values(index, tau_refs, list(tau))
        assert execution.step()
        cosim.append(observer.last_real_values(index, out_refs))

    slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier="PumaPlant",
                      instanceName="fmpy")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.setReal([vr[f"q0[{j}]"] for j in (1, 2, 3)], q0)
    slave.exitInitializationMode()
    ref = []
    for k, tau in enumerate(taus):
        slave.setReal(tau_refs, list(tau))
        slave.doStep(k * 0.005, 0.005)
        ref.append(slave.getReal(out_refs))
    slave.terminate()
    slave.freeInstance()
    cosim, ref = np.array(cosim), np.array(ref)
    assert np.abs(cosim - ref).max() <= 1e-12 * (1 + np.abs(ref).max())
    assert np.abs(ref[:, :3]).max() > 0.5  # it moved


# ---------------------------------------------------------------------- contents
@pytest.mark.parametrize("version", [2, 3])
def test_archive_layout_and_model_description(plant_fmus, version):
    path = plant_fmus[version]
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    folder = "linux64" if version == 2 else "x86_64-linux"
    assert {"modelDescription.xml", f"binaries/{folder}/PumaPlant.so", f"sources/fmi{version}.c",
            "sources/fmu_core.h", "sources/config.h", "sources/model.c", "sources/puma_dynamics.c",
            "sources/puma_dynamics.h"} <= names
    assert ("sources/buildDescription.xml" in names) == (version == 3)
    md = read_model_description(str(path))
    assert md.defaultExperiment.stepSize == "0.005" or float(md.defaultExperiment.stepSize) == 0.005
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    units = {u.name for u in md.unitDefinitions}
    by_name = {v.name: v for v in md.modelVariables}
    for v in md.modelVariables:
        if v.type in ("Real", "Float64"):
            assert v.unit in units, v.name
    if version == 2:
        expected = {"tau": "input", "q": "output", "qd": "output", "qdd": "output", "payload_point": "parameter",
                    "coulomb": "parameter", "viscous": "parameter", "q0": "parameter", "qd0": "parameter"}
        for base, causality in expected.items():
            for i in (1, 2, 3):
                assert by_name[f"{base}[{i}]"].causality == causality
        assert md.variableNamingConvention == "structured"
    else:
        assert [int(d.start) for d in by_name["tau"].dimensions] == [3]
        assert by_name["time"].causality == "independent"
    assert by_name["payload_mass"].unit == "kg" and float(by_name["payload_mass"].start) == 10.0
    assert by_name["substeps"].type in ("Integer", "Int32") and int(by_name["substeps"].start) == 5
    unit_of = {"tau": "N.m", "q": "rad", "qd": "rad/s", "qdd": "rad/s2", "viscous": "N.m.s/rad"}
    for base, unit in unit_of.items():
        assert (by_name.get(base) or by_name[f"{base}[1]"]).unit == unit


def plant_fmu_run(path, taus, dt, q0, qd0=(0.0, 0.0, 0.0)):
    """q, q̇, q̈ after each step of the FMI 3 plant FMU under the torques ``taus``, (N, 9)."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slave = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(path)), modelIdentifier="PumaPlant",
                      instanceName="x")
    slave.instantiate()
    slave.enterInitializationMode(startTime=0.0)
    slave.setFloat64([vr["q0"], vr["qd0"]], [*q0, *qd0])
    slave.exitInitializationMode()
    got = []
    for k, tau in enumerate(taus):
        slave.setFloat64([vr["tau"]], list(tau))
        slave.doStep(k * dt, dt)
        got.append(slave.getFloat64([vr["q"], vr["qd"], vr["qdd"]], nValues=9))
    slave.terminate()
    slave.freeInstance()
    return np.array(got)


Q0 = [0.2, -0.4, 0.1]  # rad


@pytest.mark.parametrize("dt", [0.001, 0.005, 0.0123, 0.1])
def test_fmu_steps_like_the_native_plant_away_from_static_balance(plant_fmus, dt):
    """doStep is PumaPlant.update in C: the same state to 1e-12 (relative to its size) over 150
    steps of random torques, at the default and other step sizes (README)."""
    taus = np.random.default_rng(3).normal(0, 40, (150, 3))
    native = native_plant_run(taus, dt=dt, q0=Q0)[1:]
    got = plant_fmu_run(plant_fmus[3], taus, dt, Q0)
    assert np.abs(got - native).max() <= 1e-12 * (1 + np.abs(native).max())


def test_where_round_off_decides_the_fmu_and_the_native_plant_part(plant_fmus):
    """What the README states instead of 'equal at any step size': at exact static balance
    (tau = G(q0), at rest) the native arm stays put and the FMU, whose gravity differs by
    round-off, drifts by up to 1e-5 rad in 2 s (0 with a compiler and CPU whose roundings
    agree with numpy's, so only the bound is pinned); the friction has no stiction (sgn(0) = 0), so
    an imbalance of 2 N.m, below the 5 N.m Coulomb level, moves the arm 1e-3 rad in 2 s; and a
    step of h = 2 s returns OK 0.39 rad away from a 0.5 ms integration."""
    from blocks.jung_hsia.robot import puma560_true
    from blocks.jung_hsia.robot.dynamics import gravity

    balance = gravity(puma560_true(10.0, coulomb=5.0, viscous=8.0), np.array(Q0))
    taus = np.tile(balance, (400, 1))  # 2 s at 5 ms
    native = native_plant_run(taus, q0=Q0)[1:]
    fmu = plant_fmu_run(plant_fmus[3], taus, 0.005, Q0)
    assert np.abs(native[:, :3] - Q0).max() == 0.0
    # round-off drift, not a model difference: at most 1e-5 rad, and 0 where the roundings agree
    assert np.abs(fmu[:, :3] - Q0).max() < 1e-5
    creep = native_plant_run(np.tile(balance + 2.0, (400, 1)), q0=Q0)
    assert 5e-4 < np.abs(creep[:, :3] - Q0).max() < 2e-3
    tau = np.random.default_rng(1).normal(0, 30, 3)
    coarse = plant_fmu_run(plant_fmus[3], [tau], 2.0, Q0)[-1]
    fine = native_plant_run([tau] * 4000, dt=0.0005, q0=Q0)[-1]
    assert 0.35 < np.abs(coarse[:3] - fine[:3]).max() < 0.43
    assert np.abs(coarse - native_plant_run([tau], dt=2.0, q0=Q0)[-1]).max() <= 1e-12 * (1 + np.abs(coarse).max())


@pytest.mark.slow
@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_compile_rebuilds_the_binary_from_sources(plant_fmus, tmp_path, version):
    """`fmpy compile` (cmake) rebuilds the binary from sources/ alone, warnings as errors."""
    from fmpy import simulate_fmu

    copy = tmp_path / f"rebuilt{version}.fmu"
    with zipfile.ZipFile(plant_fmus[version]) as src, zipfile.ZipFile(copy, "w") as dst:
        for name in src.namelist():
            if not name.startswith("binaries/"):
                dst.writestr(name, src.read(name))
    proc = subprocess.run([sys.executable, "-m", "fmpy", "compile", "--all-warnings", "--warning-as-error",
                           str(copy)], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    with zipfile.ZipFile(copy) as z:
        assert any(n.startswith("binaries/") and n.endswith(".so") for n in z.namelist())
    if version == 2:  # an input table: FMI 2 scalar names, FMI 3 one array column
        tau = np.array([(0.0, 5.0, -3.0, 2.0), (1.0, 5.0, -3.0, 2.0)],
                       dtype=[("time", float), ("tau[1]", float), ("tau[2]", float), ("tau[3]", float)])
    else:
        tau = np.array([(0.0, [5.0, -3.0, 2.0]), (1.0, [5.0, -3.0, 2.0])],
                       dtype=[("time", float), ("tau", float, (3,))])
    runs = [simulate_fmu(str(p), stop_time=0.1, step_size=0.005, output_interval=0.005, input=tau,
                         output=["q[1]" if version == 2 else "q"]) for p in (plant_fmus[version], copy)]
    np.testing.assert_array_equal(runs[0][runs[0].dtype.names[1]], runs[1][runs[1].dtype.names[1]])


def test_templates_are_package_data():
    """C templates ship in the wheel: every file in templates/ matches the package-data globs."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    globs = config["tool"]["setuptools"]["package-data"]["blocks"]
    templates = sorted((ROOT / "src" / "blocks" / "fmu" / "templates").iterdir())
    assert templates
    for t in templates:
        rel = t.relative_to(ROOT / "src" / "blocks").as_posix()
        assert any(fnmatch.fnmatch(rel, g) for g in globs), rel


# ---------------------------------------------------------------------- build errors
def broken_model(source: str) -> FMUModel:
    return FMUModel(identifier="Broken", description="", step_size=0.1, stop_time=1.0,
                    variables=(Variable("u", "input", unit="1", start=(0.0,)),), sources={"model.c": source})


def test_a_failing_compile_is_one_line_with_the_compiler_message(tmp_path):
    with pytest.raises(FMUBuildError) as err:
        build_fmu(broken_model("this is not C;\n"), tmp_path / "x.fmu")
    text = str(err.value)
    assert "\n" not in text and "gcc failed on fmi2.c" in text and "error" in text
    assert not (tmp_path / "x.fmu").exists()


@pytest.mark.parametrize("cc", [None, "gcc -march=native -mtune=native"])
def test_the_fmu_is_built_portably(tmp_path, monkeypatch, cc):
    """An FMU is shipped to other machines: its binary gets the portable flags only, never the
    compiled engine's -march=native (even where the compiler would take it, or $CC asks)."""
    from blocks.codegen.build import CFLAGS
    from blocks.fmu import build as fmu_build

    commands = []
    real_run = subprocess.run

    def recording_run(cmd, *args, **kwargs):
        commands.append(cmd)
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(fmu_build.subprocess, "run", recording_run)
    if cc is None:
        monkeypatch.delenv("CC", raising=False)  # gcc, with no flags of the caller's
    else:
        monkeypatch.setenv("CC", cc)
    (tmp_path / "model.c").write_text("double twice(double v) { return 2.0 * v; }\n")
    fmu_build.compile_library(tmp_path, "model.c", tmp_path / "out" / "model.so")
    (cmd,) = commands
    assert (tmp_path / "out" / "model.so").exists()
    assert all(f in cmd for f in CFLAGS)
    assert not [w for w in cmd if w.startswith(("-march", "-mtune", "-mcpu"))]


def test_missing_gcc_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-gcc"))
    with pytest.raises(FMUBuildError, match="no-such-gcc.* was not found on PATH"):
        build_fmu(broken_model(""), tmp_path / "x.fmu")


# ---------------------------------------------------------------------- the command
def test_export_fmu_command(tmp_path, monkeypatch, capsys):
    from blocks.cli import main

    monkeypatch.chdir(tmp_path)
    assert main(["export-fmu", "lti", "--ss", "[[0.5]],[[1.0]],[[2.0]],[[0.0]]", "--dt", "0.1",
                 "--fmi", "3", "-o", "a.fmu"]) == 0
    md = read_model_description(str(tmp_path / "a.fmu"))
    assert md.fmiVersion == "3.0" and float(md.defaultExperiment.stepSize) == 0.1
    (tmp_path / "mysystems_fmu_test.py").write_text("import control\nplant = control.tf([1.0], [1.0, 1.0])\n"
                                                       "label = 'not a system'\n")
    assert main(["export-fmu", "lti", "--from", "mysystems_fmu_test:plant", "--dt", "0.05", "-o", "b.fmu"]) == 0
    assert validate_fmu(str(tmp_path / "b.fmu")) == []
    capsys.readouterr()
    for bad in (["lti", "--ss", "1", "2", "3", "--dt", "0.1", "-o", "c.fmu"],         # three matrices
                ["lti", "--from", "mysystems_fmu_test:nothing", "--dt", "0.1", "-o", "c.fmu"],
                ["lti", "--from", "mysystems_fmu_test:label", "--dt", "0.1", "-o", "c.fmu"],  # not a system
                ["lti", "--ss", "[[1, 2]],[[1]],[[1]],[[0]]", "--dt", "0.1", "-o", "c.fmu"]):  # A not square
        assert main(["export-fmu", *bad]) == 2, bad
        err = capsys.readouterr().err
        assert err.startswith("blocks: error:") and err.count("\n") == 1, err
    assert not (tmp_path / "c.fmu").exists()


@pytest.mark.study  # the study's kind of FMU
def test_export_plant_from_the_installed_command_default_path_and_set(tmp_path):
    """The `blocks` command in a fresh process (templates found as package data)."""
    proc = subprocess.run([sys.executable, "-m", "blocks", "export-fmu", "plant", "--fmi", "3", "--set",
                           "plant.payload_mass=2.5"], capture_output=True, text=True, cwd=tmp_path,
                          env=SOURCE_ENV, timeout=300)
    assert proc.returncode == 0, proc.stderr
    md = read_model_description(str(tmp_path / "fmu" / "build" / "PumaPlant-fmi3.fmu"))
    assert float(next(v for v in md.modelVariables if v.name == "payload_mass").start) == 2.5


def test_fmu_readme_example_runs_and_matches_the_native_plant(plant_fmus, tmp_path, monkeypatch):
    """The fmpy example in fmu/README.md, run as written (from a project folder with the FMU)."""
    text = (ROOT / "fmu" / "README.md").read_text()
    code = text.split("```python\n", 1)[1].split("```", 1)[0]
    (tmp_path / "fmu" / "build").mkdir(parents=True)
    (tmp_path / "fmu" / "build" / "PumaPlant.fmu").write_bytes(plant_fmus[2].read_bytes())
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(code, "fmu/README.md", "exec"), scope)
    result = scope["result"]
    native = native_plant_run([[20.0, 60.0, 10.0]] * 200, payload_mass=2.0)
    got = np.array([result["q[1]"][-1], result["q[2]"][-1], result["q[3]"][-1]])
    assert result["time"][-1] == pytest.approx(1.0)
    assert np.abs(got - native[-1, :3]).max() <= 1e-12


def test_export_does_not_depend_on_the_locale_encoding(tmp_path):
    """The templates hold UTF-8 (fmu_core.h's comments): read and written as UTF-8 under an
    ASCII locale too (as on a Windows code page), never with the locale's encoding."""
    templates = ROOT / "src" / "blocks" / "fmu" / "templates"
    assert any(not t.read_bytes().isascii() for t in templates.iterdir())  # else this tests nothing
    env = {**SOURCE_ENV, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}
    proc = subprocess.run([sys.executable, "-m", "blocks", "export-fmu", "lti", "--ss", "[[0.5]],[[1.0]],[[2.0]],[[0.0]]",
                           "--dt", "0.1", "-o", "p.fmu"], capture_output=True, text=True, cwd=tmp_path, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert validate_fmu(str(tmp_path / "p.fmu")) == []


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_the_fmu_file_gets_the_mode_of_any_other_file_under_the_umask(tmp_path, umask):
    from blocks.fmu.package import write_fmu

    binary = tmp_path / "m.so"
    binary.write_bytes(b"binary")
    old = os.umask(umask)
    try:
        path = write_fmu(tmp_path / "m.fmu", "<fmiModelDescription/>", binary, "linux64", {"m.c": ""})
        (tmp_path / "other.txt").write_text("any other output")
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == (tmp_path / "other.txt").stat().st_mode & 0o777 == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.fmu", "m.so", "other.txt"]  # no .part left


@pytest.mark.parametrize("version", [2, 3])
def test_the_model_description_says_what_made_it_when_and_under_which_licence(tmp_path, monkeypatch, version):
    """generationTool names blocks and its version; generationDateAndTime is the build's UTC
    time, SOURCE_DATE_EPOCH's if set, so that two builds of the same sources are the same bytes."""
    import datetime as dt

    import control

    import blocks
    from blocks.fmu import export_lti_fmu
    from blocks.fmu.lti import lti_model

    system = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.1)
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1766376000")
    paths = [export_lti_fmu(system, tmp_path / f"a{i}.fmu", fmi_version=version) for i in (1, 2)]
    assert paths[0].read_bytes() == paths[1].read_bytes()
    md = read_model_description(str(paths[0]))
    assert md.generationTool == f"blocks {blocks.__version__}" and "example.invalid" not in md.generationTool
    assert md.generationDateAndTime == "2025-12-22T04:00:00Z"
    assert (md.version, md.license, md.author) == (blocks.__version__, "MIT", None)  # pyproject names no author
    with zipfile.ZipFile(paths[0]) as z:
        assert {i.date_time for i in z.infolist()} == {(2025, 12, 22, 4, 0, 0)}
    model = lti_model(system)
    own = FMUModel(**{**model.__dict__, "author": "A. Modeller", "version": "2.1", "license": "BSD-2-Clause"})
    md = read_model_description(str(build_fmu(own, tmp_path / "own.fmu", version)))
    assert (md.author, md.version, md.license) == ("A. Modeller", "2.1", "BSD-2-Clause")
    monkeypatch.delenv("SOURCE_DATE_EPOCH")
    before = dt.datetime.now(dt.timezone.utc).replace(microsecond=0)
    md = read_model_description(str(export_lti_fmu(system, tmp_path / "now.fmu", fmi_version=version)))
    made = dt.datetime.strptime(md.generationDateAndTime, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=dt.timezone.utc)
    assert before <= made <= dt.datetime.now(dt.timezone.utc)


def test_an_lti_fmu_of_whole_samples_declares_its_fixed_internal_step(lti_fmus, plant_fmus):
    md = read_model_description(str(lti_fmus[3]))
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md.coSimulation.fixedInternalStepSize) == 0.01
    assert read_model_description(str(plant_fmus[3])).coSimulation.fixedInternalStepSize is None


@pytest.mark.parametrize("version", [2, 3])
def test_a_pure_gain_exports_as_an_lti_fmu_and_runs_as_y_equals_d_u(gain_fmus, version):
    """No state (n = 0): no x0; the gates run on it with the others (test_fmpy_validation...)."""
    from blocks.core.simulator import Simulator
    from blocks.io import diagram_from_text

    md = read_model_description(str(gain_fmus[version]))
    assert "x0" not in {v.name for v in md.modelVariables} and "x0[1]" not in {v.name for v in md.modelVariables}
    d = diagram_from_text(f"T: 0.01\nblocks:\n  u: {{type: Sine, params: {{amplitude: [1.0, 0.5], frequency: 2.0}}}}\n"
                          f"  f: {{type: FMU, params: {{path: '{gain_fmus[version]}'}}}}\nwires:\n  - u.y -> f.u\n"
                          "record: [u.y, f.y]\n")
    res = Simulator(d).run(steps=50)
    np.testing.assert_allclose(res["f.y"][:, 0, :], res["u.y"][:, 0, :] @ np.array(GAIN_D).T, rtol=0, atol=1e-15)
    assert np.abs(res["f.y"]).max() > 1.0


def test_fmu_readme_csv_for_the_fmi3_fmu_drives_it_and_the_fmi2_style_does_not(plant_fmus, tmp_path, capsys):
    """The CSV in fmu/README.md, read by fmpy's read_csv, gives the FMI 3 plant its torque; the
    same torque in FMI 2 columns is ignored with a warning only (zero torque)."""
    from fmpy import simulate_fmu
    from fmpy.util import read_csv

    text = (ROOT / "fmu" / "README.md").read_text()
    (tmp_path / "tau.csv").write_text(text.split("```csv\n", 1)[1].split("```", 1)[0])
    (tmp_path / "tau2.csv").write_text('"time","tau[1]","tau[2]","tau[3]"\n0.0,20,60,10\n1.0,20,60,10\n')
    finals = {}
    for name in ("tau.csv", "tau2.csv"):
        res = simulate_fmu(str(plant_fmus[3]), stop_time=1.0, step_size=0.005, output_interval=0.005,
                           input=read_csv(tmp_path / name), output=["q"])
        finals[name] = np.array(res["q"][-1])
    assert 'Warning: missing input for variable "tau"' in capsys.readouterr().out
    for name, tau in (("tau.csv", [20.0, 60.0, 10.0]), ("tau2.csv", [0.0, 0.0, 0.0])):
        native = native_plant_run([tau] * 200)
        assert np.abs(finals[name] - native[-1, :3]).max() <= 1e-12, name
