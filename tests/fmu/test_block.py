"""The FMU block: a co-simulation FMU inside a diagram, checked against the native blocks."""
from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from blocks.core.errors import DiagramError, DivergenceError, SimulationError
from blocks.core.simulator import Simulator
from blocks.io import diagram_from_text, load_diagram
from conftest import LTI_MATRICES

ROOT = Path(__file__).resolve().parents[2]
# subprocesses import this checkout's blocks, whatever the working directory
SOURCE_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
SCHEME_B, SCHEME_B_FMU = ROOT / "diagrams" / "scheme_b.yaml", ROOT / "diagrams" / "scheme_b_fmu.yaml"


@pytest.mark.slow
def test_scheme_b_with_the_plant_fmu_equals_the_native_plant_over_the_whole_run(plant_fmus):
    native = load_diagram(SCHEME_B)
    fmu = load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}"])
    assert type(fmu.blocks["plant"]).__name__ == "FMU"
    duration = native.spec.duration
    a, b = Simulator(native).run(duration), Simulator(fmu).run(duration)
    assert a.names == b.names and len(a) == len(b) == round(duration / native.T)
    for name in ("plant.q", "e_p.y", "wrist.x"):
        assert np.abs(a[name] - b[name]).max() <= 1e-9, name
    assert np.abs(a["plant.qd"] - b["plant.qd"]).max() <= 1e-9
    assert np.abs(a["plant.q"]).max() > 0.1  # the arm moved


def test_fmi3_plant_fmu_in_the_diagram_agrees_too(plant_fmus):
    native = load_diagram(SCHEME_B, ["duration=0.5"])
    fmu = load_diagram(SCHEME_B_FMU, ["duration=0.5", f"plant.path={plant_fmus[3]}"])
    a, b = Simulator(native).run(0.5), Simulator(fmu).run(0.5)
    assert np.abs(a["plant.q"] - b["plant.q"]).max() <= 1e-9


def test_cli_runs_the_fmu_diagram(plant_fmus, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "blocks", "run", str(SCHEME_B_FMU), "--duration", "0.1",
                           "--set", f"plant.path={plant_fmus[2]}", "--out", str(out)],
                          capture_output=True, text=True, cwd=tmp_path, env=SOURCE_ENV)
    assert proc.returncode == 0, proc.stderr
    from blocks.core.results import Results

    api = Simulator(load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}"])).run(0.1)
    cli = Results.load(out / "results.npz")
    np.testing.assert_array_equal(cli["plant.q"], api["plant.q"])


def test_ports_units_and_grouping_come_from_the_model_description(plant_fmus):
    for v in (2, 3):
        d = load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[v]}"])
        plant = d.blocks["plant"]
        assert {n: (p.width, p.unit) for n, p in plant.inputs.items()} == {
            "tau": (3, "N.m"), "q_init": (3, "rad"), "qd_init": (3, "rad/s")}
        assert {n: (p.width, p.unit) for n, p in plant.output_ports.items()} == {
            "q": (3, "rad"), "qd": (3, "rad/s"), "qdd": (3, "rad/s2")}


LTI_DIAGRAM = """
T: 0.01
blocks:
  u:   {{type: Inport, params: {{width: 1}}}}
  fmu: {{type: FMU, params: {{path: '{path}', x0: {{input: x_start}}}}}}
  ref: {{type: LTISystem, params: {{A: [[0.9, 0.1], [0.0, 0.8]], B: [[0.0], [1.0]], C: [[1.0, 0.0]], D: [[0.0]], domain: discrete}}}}
  x0:  {{type: Inport, params: {{width: 2}}}}
wires:
  - u.y -> fmu.u, ref.u
  - x0.y -> fmu.x_start
record: [fmu.y, ref.y, u.y]
"""


def test_one_instance_per_batch_row_and_a_bound_parameter_read_at_t0(lti_fmus):
    text = LTI_DIAGRAM.format(path=lti_fmus[3]).replace("params: {width: 2}", "params: {width: 2, value: [1.0, -1.0]}")
    sim = Simulator(diagram_from_text(text), batch=3)
    inputs = np.array([[1.0], [-2.0], [0.5]])  # one input per row, so the rows differ
    sim.set_input("u.y", inputs)
    y = sim.run(steps=50)["fmu.y"][:, :, 0]
    A, B, C, D = (np.array(m) for m in LTI_MATRICES)
    for row in range(3):
        x, expected = np.array([1.0, -1.0]), []  # x0 read at t = 0
        for k in range(50):
            expected.append((C @ x + D @ inputs[row])[0])  # D u[k]: the output feeds through
            x = A @ x + B @ inputs[row]
        np.testing.assert_allclose(y[:, row], expected, rtol=0, atol=1e-14)


SINE_LTI = """
T: 0.01
blocks:
  u:   {{type: Sine, params: {{amplitude: 1.0, frequency: 3.0}}}}
  fmu: {{type: FMU, params: {{path: '{path}'}}}}
  ref: {{type: LTISystem, params: {{A: [[0.9, 0.1], [0.0, 0.8]], B: [[0.0], [1.0]], C: [[1.0, 0.0]], D: [[0.5]], domain: discrete}}}}
wires:
  - u.y -> fmu.u, ref.u
record: [fmu.y, ref.y]
"""


@pytest.mark.parametrize("version", [2, 3])
def test_an_lti_fmu_with_feedthrough_equals_the_native_lti_block(lti_fmus, version):
    """The exported LTI FMU declares y's dependency on u (D = 0.5): the block sets u[k], reads
    y[k] = C x[k] + D u[k], then steps, so the round trip equals the native LTISystem (it was
    D (u[k] - u[k-1]) off, 0.035 here, when y was read after the step only)."""
    fmu = Simulator(diagram_from_text(SINE_LTI.format(path=lti_fmus[version])))
    assert fmu.diagram.blocks["fmu"].output_ports["y"].depends_on == ("u",)
    res = fmu.run(steps=200)
    np.testing.assert_allclose(res["fmu.y"], res["ref.y"], rtol=0, atol=1e-13)
    assert np.abs(res["fmu.y"]).max() > 1.0
    # fmpy reads y after each step, with that step's input: its row k + 1 has D u[k]
    from fmpy import simulate_fmu

    t = np.arange(201) * 0.01
    u = np.sin(2 * np.pi * 3.0 * t)
    table = np.array(list(zip(t, u)), dtype=[("time", float), ("u", float)])
    ref = simulate_fmu(str(lti_fmus[version]), stop_time=2.0, step_size=0.01, output_interval=0.01,
                       input=table, output=["y"])["y"]
    y = res["fmu.y"][:, 0, 0]
    assert ref[0] == y[0]
    np.testing.assert_allclose(ref[1:200] - y[1:], 0.5 * (u[:199] - u[1:200]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("version", [2, 3])
def test_the_first_output_of_a_feedthrough_fmu_is_fmpys(lti_fmus, version):
    """fmpy sets the inputs at t = 0 before exitInitializationMode: row 0 is C x0 + D u(0)."""
    from fmpy import simulate_fmu

    u0 = 0.8
    table = np.array([(0.0, u0), (1.0, u0)], dtype=[("time", float), ("u", float)])
    ref = simulate_fmu(str(lti_fmus[version]), stop_time=0.05, step_size=0.01, output_interval=0.01,
                       input=table, start_values={"x0": [0.25, 0.0]} if version == 3 else {"x0[1]": 0.25}, output=["y"])
    text = (LTI_DIAGRAM.format(path=lti_fmus[version]).replace("params: {width: 2}", "params: {width: 2, value: [0.25, 0.0]}")
            .replace("params: {width: 1}", f"params: {{width: 1, value: {u0}}}"))
    res = Simulator(diagram_from_text(text)).run(steps=5)
    assert res["fmu.y"][0, 0, 0] == ref["y"][0] == 0.25 + 0.5 * u0


def test_inputs_known_at_t0_are_set_before_initialisation_ends(lti_fmus, tmp_path):
    """An output read after exitInitializationMode (here: y declared state-only, so the block
    holds it) already sees u(0), as in fmpy, which sets its inputs before leaving
    initialisation; an input that comes from the FMU's own outputs is not known then."""
    from fmpy import simulate_fmu

    with zipfile.ZipFile(lti_fmus[3]) as z:
        files = {n: z.read(n) for n in z.namelist()}
    md = files["modelDescription.xml"].decode().replace('<Output valueReference="2" dependencies="1"/>',
                                                         '<Output valueReference="2" dependencies=""/>')
    held = _write(tmp_path / "held.fmu", {**files, "modelDescription.xml": md.encode()})
    u0 = 0.8
    ref = simulate_fmu(str(held), stop_time=0.05, step_size=0.01, output_interval=0.01, output=["y"],
                       input=np.array([(0.0, u0), (1.0, u0)], dtype=[("time", float), ("u", float)]))
    text = LTI_DIAGRAM.format(path=held).replace("params: {width: 1}", f"params: {{width: 1, value: {u0}}}")
    sim = Simulator(diagram_from_text(text))
    assert sim.diagram.blocks["fmu"].output_ports["y"].depends_on == ()
    assert sim.contexts["fmu"].inputs_known_at_start == ("u",)  # x_start: a bound parameter
    assert sim.run(steps=5)["fmu.y"][0, 0, 0] == ref["y"][0] == 0.5 * u0
    loop = ("T: 0.01\nblocks:\n  fmu: {type: FMU, params: {path: '%s'}}\n  g: {type: Gain, params: {K: 0.5}}\n"
            "wires:\n  - fmu.y -> g.u\n  - g.y -> fmu.u\n" % held)
    assert Simulator(diagram_from_text(loop)).contexts["fmu"].inputs_known_at_start == ()


@pytest.mark.study  # the study's diagram, and the study's command that builds its FMU
def test_missing_fmu_names_the_command_that_builds_it(tmp_path):
    missing = tmp_path / "fmu" / "build" / "PumaPlant.fmu"
    with pytest.raises(DiagramError) as err:
        load_diagram(SCHEME_B_FMU, [f"plant.path={missing}"])
    text = str(err.value)
    assert "blocks export-fmu plant" in text and "block 'plant'" in text and "\n" not in text


def _write(path: Path, entries: dict[str, bytes]) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries.items():
            z.writestr(name, data)
    return path


def test_corrupt_and_stateless_model_exchange_fmus_are_one_line_diagram_errors(plant_fmus, tmp_path):
    import fmpy

    garbage = tmp_path / "garbage.fmu"
    garbage.write_bytes(b"not a zip at all")
    with zipfile.ZipFile(plant_fmus[2]) as z:
        files = {n: z.read(n) for n in z.namelist()}
    no_description = _write(tmp_path / "nodesc.fmu", {k: v for k, v in files.items() if k != "modelDescription.xml"})
    md = files["modelDescription.xml"].decode()
    start, end = md.index("<CoSimulation"), md.index("</CoSimulation>") + len("</CoSimulation>")
    me_only = _write(tmp_path / "me.fmu", {**files, "modelDescription.xml":
                     (md[:start] + '<ModelExchange modelIdentifier="PumaPlant"/>' + md[end:]).encode()})
    no_binary = _write(tmp_path / "nobin.fmu", {k: v for k, v in files.items() if not k.startswith("binaries/")})
    # a binary for another platform only: refused when the diagram is built, not when it runs
    other_platform = _write(tmp_path / "win.fmu", {**{k: v for k, v in files.items() if not k.startswith("binaries/")},
                                                   "binaries/win64/PumaPlant.dll": b"MZ"})
    for path, words in ((garbage, "cannot read the FMU"), (no_description, "cannot read the FMU"),
                        (me_only, "has no continuous states"), (no_binary, "no binary"),
                        (other_platform, f"no binary PumaPlant for this platform ({fmpy.platform}); it has: win64")):
        with pytest.raises(DiagramError) as err:
            load_diagram(SCHEME_B_FMU, [f"plant.path={path}"])
        assert words in str(err.value) and "\n" not in str(err.value), str(err.value)


BOUND_SUBSTEPS = """
T: 0.005
blocks:
  zero:  {{type: Constant, params: {{value: [0.0, 0.0, 0.0]}}}}
  n:     {{type: Constant, params: {{value: N_VALUE}}}}
  plant: {{type: FMU, params: {{path: '{path}', substeps: {{input: n}}}}}}
wires:
  - zero.y -> plant.tau
  - n.y -> plant.n
"""


def test_unknown_or_bad_fmu_parameters_are_located_diagram_errors(plant_fmus):
    with pytest.raises(DiagramError, match="has no parameter 'payload_mas'; its parameters: coulomb"):
        load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}", "plant.payload_mas=3"])
    with pytest.raises(DiagramError, match="parameter 'coulomb'.*needs 3 value"):
        load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}", "plant.coulomb=[1, 2]"])
    with pytest.raises(DiagramError, match=r"\{input: PORT\}"):
        load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}", "plant.q0={inputs: x}"])
    # an Integer parameter takes whole numbers that fit an Int32, never a rounded 2.5
    for bad in ("2.5", "3000000000"):
        with pytest.raises(DiagramError, match="parameter 'substeps'.*whole numbers"):
            load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}", f"plant.substeps={bad}"])
    load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}", "plant.substeps=4.0"])
    # bound to an input, the same rule holds for the value read at t = 0
    bound = BOUND_SUBSTEPS.format(path=plant_fmus[2])
    with pytest.raises(DiagramError, match="parameter 'substeps'.*input 'n' at t = 0.*whole numbers"):
        Simulator(diagram_from_text(bound.replace("N_VALUE", "2.5"))).run(steps=1)
    assert Simulator(diagram_from_text(bound.replace("N_VALUE", "4.0"))).run(steps=2).status == "complete"
    # a value the FMU itself refuses (below its min): its log message, once, when the run starts
    with pytest.raises(DiagramError, match="rejected payload_mass") as err:
        Simulator(load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}", "plant.payload_mass=-3"])).run(steps=1)
    assert str(err.value).count("FMU log:") == 1, str(err.value)


DISCARD_DIAGRAM = """
T: 0.005
blocks:
  tau:   {{type: Step, params: {{time: 0.02, before: [0.0, 0.0, 0.0], after: [1.0e30, 1.0e30, 1.0e30]}}}}
  plant: {{type: FMU, params: {{path: '{path}'}}}}
wires:
  - tau.y -> plant.tau
record: [plant.q]
"""


def test_a_discarded_step_stops_the_run_naming_block_time_and_fmu_message(plant_fmus):
    for v in (2, 3):
        sim = Simulator(diagram_from_text(DISCARD_DIAGRAM.format(path=plant_fmus[v])))
        with pytest.raises(DivergenceError) as err:
            sim.run(0.1)
        exc = err.value
        assert exc.block == "plant" and exc.time == pytest.approx(0.02)
        assert "overflowed in RK4 substep" in str(exc) and "t = 0.02 s" in str(exc)
        assert len(exc.results) == 5 and exc.results.status == "diverged"  # ticks 0..4 kept
        assert np.all(np.isfinite(exc.results["plant.q"]))


def test_an_fmu_error_is_a_simulation_error_with_the_fmu_message(lti_fmus):
    text = LTI_DIAGRAM.format(path=lti_fmus[2]).replace("T: 0.01", "T: 0.005")  # not the FMU's dt
    sim = Simulator(diagram_from_text(text))
    with pytest.raises(SimulationError) as err:
        sim.run(steps=10)
    assert err.value.block == "fmu" and err.value.time == 0.0
    assert "not a whole number of samples" in str(err.value)
    assert len(err.value.results) == 1


def test_the_fmu_diagram_validates_against_the_schema(plant_fmus):
    """What tests/io does for every other shipped diagram (they have no FMU to build)."""
    import jsonschema

    from blocks import catalog
    from blocks.io.located_yaml import load_located
    from blocks.io.schema import diagram_schema
    from blocks.io.spec import _plain

    validator = jsonschema.Draft202012Validator(diagram_schema(catalog.registry()))
    data = _plain(load_located(SCHEME_B_FMU.read_text(), str(SCHEME_B_FMU)))
    assert [e.message for e in validator.iter_errors(data)] == []
    data["blocks"]["plant"]["type"] = "PumaPlant"  # FMU parameters are open only for FMU blocks
    assert list(validator.iter_errors(data))
    load_diagram(SCHEME_B_FMU, [f"plant.path={plant_fmus[2]}"])


def test_fmu_paths_are_relative_to_the_diagram_file_or_the_working_folder(plant_fmus, tmp_path,
                                                                           monkeypatch):
    """A relative path is the diagram's folder joined with it, never searched for in the
    folders above (a diagram would load whichever binary it found there)."""
    from blocks.fmu.block import resolve_fmu_path

    project = tmp_path / "project"
    (project / "fmu" / "build").mkdir(parents=True)
    (project / "diagrams" / "deep").mkdir(parents=True)
    fmu = project / "fmu" / "build" / "PumaPlant.fmu"
    fmu.write_bytes(plant_fmus[2].read_bytes())
    diagram = project / "diagrams" / "deep" / "d.yaml"
    diagram.write_text("T: 1\n")
    assert resolve_fmu_path("../../fmu/build/PumaPlant.fmu", str(diagram)).resolve() == fmu.resolve()
    assert resolve_fmu_path("fmu/build/PumaPlant.fmu", str(diagram)) == diagram.parent / "fmu/build/PumaPlant.fmu"
    text = ("T: 0.005\nblocks:\n  plant: {type: FMU, params: {path: fmu/build/PumaPlant.fmu}}\n"
            "  tau: {type: Constant, params: {value: [0.0, 0.0, 0.0]}}\nwires:\n  - tau.y -> plant.tau\n")
    diagram.write_text(text)
    with pytest.raises(DiagramError, match="no FMU file .*deep/fmu/build/PumaPlant.fmu"):
        load_diagram(diagram)  # the project's fmu/build/ two folders up is not searched
    diagram.write_text(text.replace("fmu/build", "../../fmu/build"))
    assert load_diagram(diagram).blocks["plant"].fmu_path.resolve() == fmu.resolve()
    monkeypatch.chdir(project)  # a path given with --set is relative to the working folder
    d = load_diagram(SCHEME_B_FMU, ["plant.path=fmu/build/PumaPlant.fmu"])
    assert d.blocks["plant"].fmu_path.resolve() == fmu.resolve()


def test_in_a_batch_a_discarding_row_is_frozen_and_the_others_go_on(plant_fmus):
    text = """
T: 0.005
blocks:
  tau:   {type: Inport, params: {width: 3}}
  plant: {type: FMU, params: {path: '%s'}}
wires:
  - tau.y -> plant.tau
record: [plant.q]
""" % plant_fmus[2]
    sim = Simulator(diagram_from_text(text), batch=2)
    sim.set_input("tau.y", [[5.0, 20.0, 1.0], [1e30, 1e30, 1e30]])
    res = sim.run(0.05)
    assert [d["row"] for d in res.divergences] == [1] and res.divergences[0]["block"] == "plant"
    single = Simulator(diagram_from_text(text))
    single.set_input("tau.y", [[5.0, 20.0, 1.0]])
    np.testing.assert_array_equal(res["plant.q"][:, 0], single.run(0.05)["plant.q"][:, 0])


# an FMU with an Integer output beside a Real one: y = 1.5, count = 7 (set at initialisation)
COUNTER_C = """
typedef struct { double unused; } ModelState;
static int model_start(ModelState *s, double f[], const int n[], char *why, size_t len) {
    (void)s; (void)f; (void)why; (void)len;
    ((int *)n)[SLOT_count] = 7;
    return 0;
}
static void model_outputs(ModelState *s, double f[]) { (void)s; f[SLOT_y] = 1.5; }
static int model_step(ModelState *s, double f[], const int n[], double h, double *reached,
                      char *why, size_t len) {
    (void)s; (void)f; (void)n; (void)why; (void)len;
    *reached = h;
    return STEP_DONE;
}
"""


@pytest.mark.parametrize("version", [2, 3])
def test_integer_outputs_are_read_as_integers(tmp_path, version):
    from blocks.fmu.export import FMUModel, build_fmu
    from blocks.fmu.variables import Variable

    model = FMUModel(identifier="Counter", description="", step_size=0.1, stop_time=1.0,
                     variables=(Variable("y", "output", unit="1"), Variable("count", "output", type="Int32")),
                     sources={"model.c": COUNTER_C})
    path = build_fmu(model, tmp_path / "counter.fmu", version)
    d = diagram_from_text(f"T: 0.1\nblocks:\n  f: {{type: FMU, params: {{path: '{path}'}}}}\n"
                          "record: [f.y, f.count]\n")
    res = Simulator(d).run(steps=3)
    np.testing.assert_array_equal(res["f.y"][:, 0, 0], [1.5] * 3)
    np.testing.assert_array_equal(res["f.count"][:, 0, 0], [7] * 3)


EXTRA_VARIABLES = """
    <Float32 name="gain32" valueReference="100" causality="input" variability="continuous" start="1.5"/>
    <Int8 name="mode" valueReference="101" causality="input" variability="discrete" start="3"/>
    <Boolean name="ready" valueReference="102" causality="output" variability="discrete"/>
    <UInt64 name="n64" valueReference="103" causality="parameter" variability="fixed" start="7"/>
"""


def test_ports_of_types_the_block_cannot_carry_keep_their_start_values_unless_wired(lti_fmus, tmp_path):
    """Like the Reference FMU 'Feedthrough': Float32, Int8, Boolean and UInt64 variables beside
    the Float64 ones. The FMU runs (its other ports as without them); only a wire to one of
    them, or a value for one, is refused, naming its type."""
    with zipfile.ZipFile(lti_fmus[3]) as z:
        files = {n: z.read(n) for n in z.namelist()}
    md = files["modelDescription.xml"].decode().replace("  </ModelVariables>", EXTRA_VARIABLES + "  </ModelVariables>")
    md = md.replace("  </ModelStructure>", '    <Output valueReference="102"/>\n  </ModelStructure>')
    extra = _write(tmp_path / "extra.fmu", {**files, "modelDescription.xml": md.encode()})
    results = []
    for path in (lti_fmus[3], extra):
        d = diagram_from_text(LTI_DIAGRAM.format(path=path))
        assert set(d.blocks["fmu"].inputs) == {"u", "x_start"} and set(d.blocks["fmu"].output_ports) == {"y"}
        sim = Simulator(d)
        sim.set_input("u.y", [[1.0]])
        results.append(sim.run(steps=20)["fmu.y"])
    np.testing.assert_array_equal(results[0], results[1])
    wired = LTI_DIAGRAM.format(path=extra).replace("u.y -> fmu.u, ref.u", "u.y -> fmu.u, ref.u, fmu.mode")
    with pytest.raises(DiagramError, match="extra.fmu: input 'mode' is of type Int8; the FMU block carries "
                                           "Real/Float64 and Integer/Int32 ports only") as err:
        diagram_from_text(wired)
    assert err.value.block == "fmu" and err.value.port == "mode" and "\n" not in str(err.value)
    read = LTI_DIAGRAM.format(path=extra).replace("record: [fmu.y, ref.y, u.y]", "record: [fmu.ready]")
    with pytest.raises(DiagramError, match="output 'ready' is of type Boolean"):
        diagram_from_text(read)
    with pytest.raises(DiagramError, match="parameter 'n64'.*is of type UInt64; the FMU block sets"):
        diagram_from_text(LTI_DIAGRAM.format(path=extra).replace("x0: {input: x_start}", "x0: {input: x_start}, n64: 3"))


def test_an_fmu_without_co_simulation_is_named_for_what_it_is(lti_fmus, tmp_path):
    """Like the Reference FMU 'Clocks', which has only FMI 3 ScheduledExecution."""
    with zipfile.ZipFile(lti_fmus[3]) as z:
        files = {n: z.read(n) for n in z.namelist()}
    md = files["modelDescription.xml"].decode()
    start = md.index("<CoSimulation")
    end = md.index("/>", start) + 2
    scheduled = _write(tmp_path / "clocks.fmu", {**files, "modelDescription.xml":
                       (md[:start] + '<ScheduledExecution modelIdentifier="LTISystem"/>' + md[end:]).encode()})
    with pytest.raises(DiagramError, match="is a scheduled-execution-only FMU; the FMU block runs "
                                           "co-simulation and model-exchange FMUs") as err:
        diagram_from_text(f"T: 0.01\nblocks:\n  f: {{type: FMU, params: {{path: '{scheduled}'}}}}\n")
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("damage", ["guid", "binary"])
def test_a_failed_instantiation_leaves_no_extracted_folder(lti_fmus, tmp_path, monkeypatch, damage):
    import tempfile

    with zipfile.ZipFile(lti_fmus[2]) as z:
        files = {n: z.read(n) for n in z.namelist()}
    if damage == "guid":
        md = files["modelDescription.xml"].decode()
        guid = read_guid(md)
        files["modelDescription.xml"] = md.replace(guid, guid[:-2] + "0}").encode()
    else:
        binary = next(n for n in files if n.startswith("binaries/"))
        files[binary] = b"\x7fELF not really a shared library"
    broken = _write(tmp_path / f"broken-{damage}.fmu", files)
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    d = diagram_from_text(f"T: 0.01\nblocks:\n  u: {{type: Constant, params: {{value: [0.0]}}}}\n"
                          f"  f: {{type: FMU, params: {{path: '{broken}'}}}}\nwires:\n  - u.y -> f.u\n")
    cwd = os.getcwd()
    with pytest.raises(DiagramError, match="cannot instantiate"):
        Simulator(d, batch=2)
    assert list(temp.iterdir()) == []
    assert os.getcwd() == cwd  # fmpy changes to binaries/ to load it, and stays there if that fails


def read_guid(model_description: str) -> str:
    start = model_description.index('guid="') + len('guid="')
    return model_description[start:model_description.index('"', start)]


def test_an_fmu_with_structural_parameters_runs_at_its_default_sizes(lti_fmus, tmp_path):
    """Like the Reference FMU 'StateSpace', whose array sizes are structural parameters with
    start values: the block runs it at those sizes, and says so if asked to change one."""
    with zipfile.ZipFile(lti_fmus[3]) as z:
        files = {n: z.read(n) for n in z.namelist()}
    md = files["modelDescription.xml"].decode()
    md = md.replace("  <ModelVariables>\n", '  <ModelVariables>\n    <UInt64 name="n" valueReference="50" '
                    'causality="structuralParameter" variability="fixed" start="2"/>\n', 1)
    assert md.count('<Dimension start="2"/>') == 1  # x0's
    md = md.replace('<Dimension start="2"/>', '<Dimension valueReference="50"/>')
    sized = _write(tmp_path / "sized.fmu", {**files, "modelDescription.xml": md.encode()})
    results = []
    for path in (lti_fmus[3], sized):
        d = diagram_from_text(LTI_DIAGRAM.format(path=path))
        assert d.blocks["fmu"].inputs["x_start"].width == 2
        sim = Simulator(d)
        sim.set_input("u.y", [[1.0]])
        results.append(sim.run(steps=20)["fmu.y"])
    np.testing.assert_array_equal(results[0], results[1])
    with pytest.raises(DiagramError, match=r"parameter 'n'.*sized.fmu: 'n' is a structural parameter "
                                           r"\(it sets array sizes\): the FMU block runs the FMU at its "
                                           r"default sizes \(n = 2\)"):
        diagram_from_text(LTI_DIAGRAM.format(path=sized).replace("x0: {input: x_start}", "x0: {input: x_start}, n: 3"))


def test_two_fmus_in_a_loop_run_as_before(plant_fmus):
    """Setting the inputs known at t = 0 adds no initial-condition loop: two plant FMUs that
    drive each other (neither input is known before the other has initialised) run, as the
    same two FMUs stepped by hand with fmpy."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    starts = {"a": [0.1, -0.2, 0.3], "b": [-0.3, 0.2, 0.1]}
    gains = {"a": -30.0, "b": 50.0}  # tau_a = -30 q_b, tau_b = 50 q_a
    text = f"""
T: 0.005
blocks:
  a:  {{type: FMU, params: {{path: '{plant_fmus[2]}', q0: {starts["a"]}}}}}
  b:  {{type: FMU, params: {{path: '{plant_fmus[3]}', q0: {starts["b"]}}}}}
  ga: {{type: Gain, params: {{K: {gains["b"]}}}}}
  gb: {{type: Gain, params: {{K: {gains["a"]}}}}}
wires:
  - a.q -> ga.u
  - ga.y -> b.tau
  - b.q -> gb.u
  - gb.y -> a.tau
record: [a.q, b.q]
"""
    sim = Simulator(diagram_from_text(text))
    assert sim.contexts["a"].inputs_known_at_start == () == sim.contexts["b"].inputs_known_at_start
    res = sim.run(steps=200)
    md = read_model_description(str(plant_fmus[3]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    slaves = {}
    for name in "ab":
        slaves[name] = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(plant_fmus[3])),
                                 modelIdentifier="PumaPlant", instanceName=name)
        slaves[name].instantiate()
        slaves[name].enterInitializationMode(startTime=0.0)
        slaves[name].setFloat64([vr["q0"]], starts[name])
        slaves[name].exitInitializationMode()
    q = {name: [] for name in "ab"}
    for k in range(200):
        now = {name: np.array(s.getFloat64([vr["q"]], nValues=3)) for name, s in slaves.items()}
        for name in "ab":
            q[name].append(now[name])
        for name, other in (("a", "b"), ("b", "a")):
            slaves[name].setFloat64([vr["tau"]], list(gains[name] * now[other]))
            slaves[name].doStep(k * 0.005, 0.005)
    for name in "ab":
        np.testing.assert_allclose(res[f"{name}.q"][:, 0], np.array(q[name]), rtol=0, atol=1e-12)
        slaves[name].terminate()
        slaves[name].freeInstance()
    assert np.abs(res["a.q"][-1] - res["a.q"][0]).max() > 0.01  # they moved


UNWIRED_DIAGRAM = """
T: 0.01
blocks:
  fmu: {{type: FMU, params: {{path: '{path}', x0: [0.25, 0.0]{start}}}}}
record: [fmu.y]
"""


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("u_start", [None, 0.8])
def test_an_unwired_fmu_input_keeps_its_start_value_as_in_fmpy(lti_fmus, version, u_start):
    """FMI lets an input nobody sets keep its start value (the model description's, or the
    diagram's ``start:``): the run equals fmpy's with that input not given."""
    from fmpy import simulate_fmu

    starts = {"x0": [0.25, 0.0]} if version == 3 else {"x0[1]": 0.25, "x0[2]": 0.0}
    if u_start is not None:
        starts["u"] = u_start
    ref = simulate_fmu(str(lti_fmus[version]), stop_time=0.3, step_size=0.01, output_interval=0.01,
                       start_values=starts, output=["y"])
    start = "" if u_start is None else f", start: {{u: {u_start}}}"
    d = diagram_from_text(UNWIRED_DIAGRAM.format(path=lti_fmus[version], start=start))
    assert "u" not in d.blocks["fmu"].inputs and d.blocks["fmu"].output_ports["y"].depends_on == ()
    res = Simulator(d).run(steps=31)
    np.testing.assert_array_equal(res["fmu.y"][:, 0, 0], ref["y"])
    u = 0.0 if u_start is None else u_start
    assert res["fmu.y"][0, 0, 0] == 0.25 + 0.5 * u and res["fmu.y"][1, 0, 0] != res["fmu.y"][0, 0, 0]


def test_an_fmu_block_inside_a_subsystem_runs_as_the_native_lti_block(lti_fmus, tmp_path):
    """Its name there is 'sub/fmu': the '/' must not reach the extraction folder's name."""
    (tmp_path / "sub.yaml").write_text(
        f"blocks:\n  u: {{type: Inport, params: {{width: 1}}}}\n"
        f"  fmu: {{type: FMU, params: {{path: '{lti_fmus[2]}'}}}}\n  y: {{type: Outport}}\n"
        f"wires: [u.y -> fmu.u, fmu.y -> y.u]\n")
    (tmp_path / "top.yaml").write_text(
        "T: 0.01\nblocks:\n  u: {type: Sine, params: {amplitude: 1.0, frequency: 3.0}}\n"
        "  sub: {type: Subsystem, params: {diagram: sub.yaml}}\n"
        "  ref: {type: LTISystem, params: {A: [[0.9, 0.1], [0.0, 0.8]], B: [[0.0], [1.0]], "
        "C: [[1.0, 0.0]], D: [[0.5]], domain: discrete}}\n"
        "wires: [u.y -> sub.u, u.y -> ref.u]\nrecord: [sub.y, ref.y]\n")
    res = Simulator(load_diagram(tmp_path / "top.yaml")).run(steps=100)
    assert np.abs(res["ref.y"]).max() > 1.0
    np.testing.assert_allclose(res["sub/fmu.y"], res["ref.y"], rtol=0, atol=1e-13)
