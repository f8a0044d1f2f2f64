"""The registry of `blocks analyze`'s sections: plugins register theirs, analyze/report/figures
take every registered section that applies, in order, and a bad registration is named."""
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest

import blocks
from blocks import catalog
from blocks.analysis import sections as registry
from blocks.analysis.analyze import analyze, numbers_only
from blocks.analysis.report import markdown, summary, write

ROOT = Path(__file__).resolve().parents[2]
LQR = ROOT / "diagrams" / "example_lqr.yaml"
LOOP = ROOT / "tests" / "diagrams" / "first_order_loop.yaml"  # library blocks, no LTISystem
PAPER_SECTIONS = ["error_dynamics", "sampled_loop", "arm_loop", "eta_limit"]


@pytest.mark.study
def test_the_registry_loads_the_installed_plugins_before_it_answers(own_registry):
    """In a fresh interpreter nothing has imported the study: asking for the sections loads the
    installed plugins (the study's entry point), whose import registers the paper's sections.
    Their names are the study's, and a section registered beside them leaves them in order."""
    code = ("import sys\n"
            "from blocks.analysis.sections import sections\n"
            "assert 'blocks.jung_hsia' not in sys.modules\n"
            "print(' '.join(s.name for s in sections()))\n"
            "print(sections()[0].module)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=ROOT)
    assert out.returncode == 0, out.stderr
    names, module = out.stdout.splitlines()
    assert names.split() == PAPER_SECTIONS
    assert module == "blocks.jung_hsia.analysis.sections"
    with pytest.raises(ValueError, match="'eta_limit' is registered by blocks.jung_hsia.analysis.sections"):
        own_registry.register_section("eta_limit", applies=_has_lti_plant, compute=lambda d, c: {})
    own_registry.register_section("plant_order", applies=_has_lti_plant, compute=_plant_order)
    ct = analyze(blocks.load_diagram(ROOT / "diagrams" / "ct_only.yaml"), at=1.0, measure=False)
    assert [k for k in ct if k not in registry.RESERVED] == ["error_dynamics", "sampled_loop",
                                                             "arm_loop", "payload"]


@pytest.fixture
def own_registry(monkeypatch):
    """The registry as it is, on a copy that the test may change."""
    catalog.registry()  # the plugins register into the real one first
    monkeypatch.setattr(registry, "_SECTIONS", dict(registry._SECTIONS))
    return registry


def _has_lti_plant(diagram):
    return any(blk.type_label() == "LTISystem" for blk in diagram.blocks.values())


def _plant_order(diagram, context):
    plant = next(b for b, blk in diagram.blocks.items() if blk.type_label() == "LTISystem")
    return {"plant_order": {"block": plant, "states": context.result["linearised"]["n_states"],
                            "at": context.at, "seed": context.seed, "_plot": {"unused": [1, 2]}}}


def _plant_order_figure(result, out):
    path = Path(out) / "plant_order.txt"
    path.write_text(str(result["plant_order"]["states"]))
    return [path]


def test_a_registered_section_reaches_the_analysis_the_report_and_the_figures(own_registry, tmp_path):
    own_registry.register_section(
        "plant_order", applies=_has_lti_plant, compute=_plant_order,
        report=lambda r: ["## Plant order", "", f"{r['plant_order']['states']} states.", ""],
        summary=lambda r: [f"  plant order {r['plant_order']['states']}"], figures=_plant_order_figure)
    result = analyze(blocks.load_diagram(LQR), at=1.0, log=io.StringIO())
    assert list(result) == ["diagram", "T", "seed", "at", "linearised", "plant_order"]
    assert numbers_only(result)["plant_order"] == {"block": "plant", "states": 6, "at": 1.0, "seed": 0}
    text = markdown(result)
    assert text.index("## 1. The linearised one-step map") < text.index("## Plant order\n\n6 states.")
    assert summary(result)[1:] == ["  plant order 6"]
    files = write(result, tmp_path)
    assert files[-1] == tmp_path / "plant_order.txt" and files[-1].read_text() == "6"
    assert json.loads((tmp_path / "analysis.json").read_text())["plant_order"]["states"] == 6
    # a diagram it does not apply to is analysed without it (the paper's sections beside it:
    # test_the_registry_loads_the_installed_plugins_before_it_answers)
    loop = analyze(blocks.load_diagram(LOOP), at=1.0, measure=False)
    assert "plant_order" not in loop and "linearised" in loop


def test_bad_registrations_and_bad_sections_are_named(own_registry):
    def compute(diagram, context):
        return {"linearised": {}}

    def elsewhere(diagram, context):
        return {}

    elsewhere.__module__ = "another_package.sections"  # as another plugin registers it
    own_registry.register_section("mine", applies=lambda diagram: False, compute=elsewhere)
    with pytest.raises(ValueError, match="'mine' is registered by another_package.sections"):
        own_registry.register_section("mine", applies=_has_lti_plant, compute=compute)
    with pytest.raises(ValueError, match="'linearised' is a key of every analysis"):
        own_registry.register_section("linearised", applies=_has_lti_plant, compute=compute)
    with pytest.raises(ValueError, match="identifier"):
        own_registry.register_section("plant order", applies=_has_lti_plant, compute=compute)
    with pytest.raises(ValueError, match="report must be callable"):
        own_registry.register_section("x", applies=_has_lti_plant, compute=compute, report="lines")
    own_registry.register_section("shadow", applies=_has_lti_plant, compute=compute)
    with pytest.raises(TypeError, match=r"section 'shadow' \(.*test_sections\).*entry 'shadow'"):
        analyze(blocks.load_diagram(LQR), log=io.StringIO())

    def taken(diagram, context):
        return {"shadow": 1, "diagram": "mine"}

    own_registry.register_section("shadow", applies=_has_lti_plant, compute=taken)  # same module: replaced
    with pytest.raises(TypeError, match="returns 'diagram', which the analysis has already"):
        analyze(blocks.load_diagram(LQR), log=io.StringIO())
