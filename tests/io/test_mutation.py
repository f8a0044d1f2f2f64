"""Corrupted diagram files never crash the loader or the simulator with an unexpected exception.

Each shipped diagram is mutated deterministically (seeded) several hundred times, by text edits
(lines deleted, duplicated, swapped, characters changed, tabs, truncation, scalars replaced,
names changed) and by edits of the parsed structure (values replaced, keys removed or renamed).
Every variant must load and run a few steps, or raise DiagramError (DivergenceError while
running) with a one-line message — never anything else.

example_lqr.yaml (core blocks only) gets 500 variants, every other shipped diagram 80, and each
file of tests/diagrams/subsystems (nested subsystem files with parameters, and a plugin's block
type named in a ``plugins:`` list) 130 to 250, the whole diagram loaded from its top. They run
in one subprocess with a cap on its address space and a CPU-time limit per variant, so a variant that
makes a block allocate or compute without bound fails the test instead of hanging the machine.
"""
from __future__ import annotations

import random
import re
import shutil
import time
import warnings
from pathlib import Path

import pytest
import yaml

from blocks import catalog
from blocks.core import DiagramError, DivergenceError, Simulator
from blocks.io import load_diagram
from blocks.io.located_yaml import load_located
from blocks.io.spec import _plain

ROOT = Path(__file__).resolve().parents[2]
# diagrams with an FMU block need a built FMU (fmu/build/ is not in git): tests/fmu checks them
DIAGRAMS = sorted(p for p in (ROOT / "diagrams").glob("*.yaml") if "type: FMU" not in p.read_text())


def _params(names: list[str]) -> list:
    """pytest parameters of ``names``: every shipped diagram but example_lqr is the study's, and
    so is export-fmu's plant kind."""
    return [pytest.param(n, marks=[] if n in ("example_lqr.yaml", "export-fmu") else [pytest.mark.study])
            for n in names]


def _selected(request, test) -> list[str]:
    """The names ``test`` is run for in this session (without the study, not the study's):
    what the worker that serves it checks."""
    return [item.callspec.params["name"] for item in request.session.items
            if getattr(item, "function", None) is test]
STEPS = 3
MAX_BATCH = 64        # larger batches are shrunk: this test is about errors, not memory

WEIRD_VALUES = ["[1, 2]", "[[1, 2], [3]]", "'abc'", "null", "~", "1e308", "-1e308", "1" + "0" * 400,
                "-5", "0", "-0.0", ".nan", ".inf", "-.inf", "true", "{}", "[]", "''", "{a: 1}",
                "0x7fffffffffffffff", "3.5", "[.nan]", "[1e400]", "!!binary aGVsbG8=",
                "2001-12-14", "*nope", "&a [*a]", "? [1]\n", "\"\\x00\"", "[[[[[[1]]]]]]"]
WEIRD_PY = [None, True, False, 0, -1, 2.5, -1e308, 1e308, 10 ** 400, float("nan"), float("inf"),
            "abc", "", "a.b -> c.d", [], [1, 2], [[1, 2], [3, 4]], [[1], [2, 3]], {}, {"a": 1},
            [None], ["x"], [[[1.0]]], 7, 10 ** 6, "Gain", "y", "u1"]
NAMES = ["y", "u", "u1", "u2", "u3", "x", "q", "Gain", "Sum", "Constant", "Step", "LTISystem",
         "UnitDelay", "Integrator", "Mux", "Demux", "Saturation", "Sine", "Inport", "Differencer",
         "nothing", "type", "params", "every", "K", "value", "A", "sys", "T", "blocks", "wires"]
SCALAR = re.compile(r"(?<![\w.])-?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?(?![\w.])|\b[A-Za-z_]\w*\b")


# ---------------------------------------------------------------------- text mutations
def mutate_text(text: str, rng: random.Random) -> tuple[str, str]:
    lines = text.splitlines(keepends=True)
    op = rng.choice(["delete", "duplicate", "swap", "char", "tab", "truncate", "scalar",
                     "scalar", "scalar", "name", "name", "indent", "remove_key", "blank_value",
                     "multi"])
    if op == "multi":
        for _ in range(rng.randint(2, 4)):
            text, _ = mutate_text(text, rng)
        return text, "multi"
    i = rng.randrange(len(lines))
    if op == "delete":
        del lines[i]
    elif op == "duplicate":
        lines.insert(i, lines[i])
    elif op == "swap":
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "char":
        line = lines[i]
        pos = rng.randrange(max(len(line), 1))
        ch = rng.choice(list(":{}[],-#&*!|>'\"%@`\t .0123456789abcxyz_\\\x00\x7f\u00e9\u2028"))
        lines[i] = line[:pos] + ch + line[pos + 1:]
    elif op == "tab":
        line = lines[i]
        pos = rng.randrange(max(len(line), 1))
        lines[i] = line[:pos] + "\t" + line[pos:]
    elif op == "truncate":
        return text[: rng.randrange(len(text))], op
    elif op in ("scalar", "name"):
        matches = [m for m in SCALAR.finditer(text)]
        if op == "name":
            matches = [m for m in matches if not m.group()[0].isdigit() and m.group()[0] != "-"]
        if not matches:
            return text, op
        m = rng.choice(matches)
        new = rng.choice(WEIRD_VALUES) if op == "scalar" else rng.choice(NAMES + [m.group() + "x"])
        return text[: m.start()] + new + text[m.end():], op
    elif op == "indent":
        lines[i] = (" " * rng.choice([1, 2, 4]) + lines[i]) if rng.random() < 0.5 else lines[i].lstrip()
    elif op == "remove_key":
        # a key line and every more-indented line after it
        indent = len(lines[i]) - len(lines[i].lstrip())
        j = i + 1
        while j < len(lines) and (not lines[j].strip() or len(lines[j]) - len(lines[j].lstrip()) > indent):
            j += 1
        del lines[i:j]
    elif op == "blank_value":
        line = lines[i]
        if ":" in line:
            lines[i] = line[: line.index(":") + 1] + "\n"
    return "".join(lines), op


# ---------------------------------------------------------------------- structural mutations
def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, prefix + (i,))


def _get(node, path):
    for p in path:
        node = node[p]
    return node


def mutate_tree(data, rng: random.Random):
    data = _deep_copy(data)
    paths = [p for p in _paths(data) if p]
    path = rng.choice(paths)
    parent, key = _get(data, path[:-1]), path[-1]
    op = rng.choice(["replace", "replace", "replace", "delete", "rename", "wrap", "negate"])
    if op == "replace":
        parent[key] = _deep_copy(rng.choice(WEIRD_PY))
    elif op == "delete":
        del parent[key]
    elif op == "rename" and isinstance(parent, dict):
        parent[rng.choice(NAMES) + ("" if rng.random() < 0.5 else "2")] = parent.pop(key)
    elif op == "wrap":
        parent[key] = [parent[key]]
    elif op == "negate":
        value = parent[key]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            parent[key] = -value * rng.choice([1, 10, 1e6, 1e300])
        elif isinstance(value, str):
            parent[key] = value[::-1] if rng.random() < 0.5 else value.replace(".", ".x", 1)
    return data, op


def _deep_copy(value):
    if isinstance(value, dict):
        return {k: _deep_copy(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_deep_copy(v) for v in value]
    return value


def _dump(data) -> str:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=10 ** 6)


# ---------------------------------------------------------------------- the check
def try_variant(path: Path) -> str:
    """'ok', 'diagram' or 'diverged'; raises anything else."""
    try:
        d = load_diagram(path)
    except DiagramError as exc:
        _check_message(exc)
        return "diagram"
    spec = d.spec
    batch = spec.batch if spec.batch <= MAX_BATCH else 1
    seed = spec.seed if batch == spec.batch else 0
    try:
        sim = Simulator(d, batch=batch, seed=seed)
    except DiagramError as exc:
        _check_message(exc)
        return "diagram"
    try:
        sim.run(steps=STEPS)
    except DivergenceError as exc:
        assert exc.results is not None and len(exc.results) >= 1
        return "diverged"
    return "ok"


def _check_message(exc: DiagramError) -> None:
    text = str(exc)
    assert text.strip(), "empty DiagramError message"
    assert "\n" not in text, f"multi-line DiagramError: {text!r}"


def variants(source: Path, n_text: int, n_tree: int):
    text = source.read_text()
    rng = random.Random(f"text:{source.name}")
    for i in range(n_text):
        new, op = mutate_text(text, rng)
        yield f"text#{i}:{op}", new
    data = _plain(load_located(text, str(source)))
    rng = random.Random(f"tree:{source.name}")
    for i in range(n_tree):
        new, op = mutate_tree(data, rng)
        yield f"tree#{i}:{op}", _dump(new)


class VariantTimeout(BaseException):  # not Exception: the core must not wrap it
    pass


def check_diagram(source: Path, workdir: Path, n_text: int, n_tree: int, seconds: float, *,
                  root: Path | None = None, entry: str | None = None) -> dict:
    """Try every distinct variant of ``source``; returns outcome counts and failures. The
    diagram loaded is ``entry`` of the folder ``root`` (default: ``source`` itself in its
    folder), so a variant of a subsystem file is tried where it is included."""
    import signal

    catalog.registry()
    # a copy of the whole folder, so 'extends' between shipped diagrams still resolves
    root = root or source.parent
    work = workdir / source.stem
    shutil.copytree(root, work)
    target = work / source.relative_to(root)
    loaded = work / entry if entry else target
    outcomes = {"ok": 0, "diagram": 0, "diverged": 0}
    failures, seen = [], set()

    def alarm(signum, frame):
        raise VariantTimeout(f"took more than {seconds} s of CPU")

    # CPU time, not wall time: a busy machine slows a variant down, not its CPU seconds
    old = signal.signal(signal.SIGPROF, alarm)
    start = time.perf_counter()
    try:
        for label, text in variants(source, n_text, n_tree):
            if text in seen:
                continue
            seen.add(text)
            target.write_text(text, encoding="utf-8", errors="surrogateescape")
            signal.setitimer(signal.ITIMER_PROF, seconds)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    outcomes[try_variant(loaded)] += 1
            except (Exception, VariantTimeout) as exc:  # noqa: BLE001 - that is the point
                failures.append(f"{label}: {type(exc).__name__}: {str(exc)[:500]}\n"
                                f"--- variant ---\n{text[:1500]}")
            finally:
                signal.setitimer(signal.ITIMER_PROF, 0)
    finally:
        signal.signal(signal.SIGPROF, old)
    return {"outcomes": outcomes, "failures": failures, "distinct": len(seen),
            "seconds": time.perf_counter() - start}


# ---------------------------------------------------------------------- the tests
# example_lqr uses only the core library: the most variants. The others (robot and NN blocks)
# get fewer each, so the whole file stays well under a minute.
COUNTS = {"example_lqr.yaml": (300, 200)}
OTHER_COUNTS = (50, 30)
MEMORY_LIMIT = 6 * 2 ** 30   # bytes of address space for the worker: a runaway allocation fails
PER_VARIANT = 10.0           # s of CPU (a variant takes milliseconds)
WORKER_CPU = 600             # s of CPU for all variants (some 19 s)


def _worker(out: str, workdir: str, names: list[str]) -> None:
    import json
    import resource

    try:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    except (ValueError, OSError):  # not supported here (macOS): run without the guard
        pass
    resource.setrlimit(resource.RLIMIT_CPU, (WORKER_CPU, WORKER_CPU))
    report = {}
    for source in (p for p in DIAGRAMS if p.name in names):
        n_text, n_tree = COUNTS.get(source.name, OTHER_COUNTS)
        report[source.name] = check_diagram(source, Path(workdir), n_text, n_tree, PER_VARIANT)
    Path(out).write_text(json.dumps(report))


def _run_worker(tmp_path_factory, worker: str, names: list[str]) -> dict:
    """Run ``worker(out, workdir, names)`` of this module once in a subprocess of one BLAS thread (the
    worker limits memory and CPU time per variant or command itself: a runaway one must fail
    the test, not take the machine down); return the report it wrote."""
    import json
    import os
    import subprocess
    import sys

    tmp = tmp_path_factory.mktemp(worker.strip("_"))
    out = tmp / "report.json"
    code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
            f"import test_mutation; test_mutation.{worker}({str(out)!r}, {str(tmp)!r}, {names!r})")
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=1800, cwd=tmp, env=env)  # wall time: against a hang only
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.fixture(scope="module")
def report(tmp_path_factory, request):
    """The variants of every diagram the session checks, run once (see :func:`_run_worker`)."""
    return _run_worker(tmp_path_factory, "_worker", _selected(request, test_corrupted_diagrams_give_only_diagram_errors))


@pytest.mark.parametrize("name", _params([p.name for p in DIAGRAMS]))
def test_corrupted_diagrams_give_only_diagram_errors(report, name):
    _check_report(report[name], *COUNTS.get(name, OTHER_COUNTS), name)


def _check_report(r: dict, n_text: int, n_tree: int, name: str) -> None:
    failures = r["failures"]
    assert not failures, f"{len(failures)} variants of {name} raised other exceptions; first:\n" + \
        "\n\n".join(failures[:3])
    outcomes, total = r["outcomes"], r["distinct"]
    assert sum(outcomes.values()) == total
    # not vacuous: many distinct variants (small files give fewer), both outcomes frequent
    assert total > 0.6 * (n_text + n_tree), total
    assert outcomes["diagram"] > 0.3 * total, outcomes
    assert outcomes["ok"] + outcomes["diverged"] > 0.05 * total, outcomes


# ---------------------------------------------------------------------- subsystems and plugins
SUBSYSTEMS = ROOT / "tests" / "diagrams" / "subsystems"
PLUGIN_SRC = ROOT / "examples" / "plugin_package" / "src"  # the example plugin, not installed
SUBSYSTEM_COUNTS = {"top.yaml": (150, 100), "lib/controller.yaml": (120, 80), "lib/pi.yaml": (80, 50)}


def _subsystem_worker(out: str, workdir: str, names: list[str]) -> None:
    import json
    import resource
    import sys

    sys.path.insert(0, str(PLUGIN_SRC))  # installed, as far as plugins: is concerned
    try:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    except (ValueError, OSError):
        pass
    resource.setrlimit(resource.RLIMIT_CPU, (WORKER_CPU, WORKER_CPU))
    report = {name: check_diagram(SUBSYSTEMS / name, Path(workdir), *SUBSYSTEM_COUNTS[name],
                                  PER_VARIANT, root=SUBSYSTEMS, entry="top.yaml") for name in names}
    report["unchanged"] = try_variant(SUBSYSTEMS / "top.yaml")
    Path(out).write_text(json.dumps(report))


@pytest.fixture(scope="module")
def subsystem_report(tmp_path_factory):
    return _run_worker(tmp_path_factory, "_subsystem_worker", list(SUBSYSTEM_COUNTS))


@pytest.mark.parametrize("name", list(SUBSYSTEM_COUNTS))
def test_corrupted_subsystem_files_and_plugin_lists_give_only_diagram_errors(subsystem_report, name):
    _check_report(subsystem_report[name], *SUBSYSTEM_COUNTS[name], name)


def test_the_subsystem_corpus_runs_as_it_is(subsystem_report):
    assert subsystem_report["unchanged"] == "ok"


def test_shipped_diagrams_exist():
    assert any(p.name == "example_lqr.yaml" for p in DIAGRAMS)
    assert sum(COUNTS.get(p.name, OTHER_COUNTS)[0] + COUNTS.get(p.name, OTHER_COUNTS)[1]
               for p in DIAGRAMS) >= 500


# ---------------------------------------------------------------------- the CLI on mutated diagrams
# Every command that takes a diagram (check, run, plot of its results, sweep, analyze, and
# export-fmu for the plant's parameters and an LTI system's matrices) on variants of the shipped
# diagrams: parameters and settings set to edge values (0, negative, huge, tiny, NaN and infinity
# as YAML and as strings, wrong types) with --set, and a few text and structure mutations. Each
# command must exit 0, 1 or 2; an error is one line 'blocks: error: ...' (exit 2) or 'blocks: ...'
# (exit 1), never a traceback. Runs are 3 ticks long, so the whole corpus takes well under a minute.
# edge values by parameter kind: most are refused (exit 2), the numbers that pass run (0 or 1)
EDGE_VALUES = {"float": ["0", "-1", "-1e300", "1e300", "1e-300", "-0.0", ".nan", "nan", ".inf",
                         "'abc'", "[]"],
               "int": ["0", "-1", "1000", "1e300", ".nan", "2.5", "true"]}
EDGE_VALUES["array"] = EDGE_VALUES["float"] + ["[0, 0, 0]", "[-1, 1e300, .nan]", "[[1e300]]"]
EDGE_VALUES["int_list"] = EDGE_VALUES["int"] + ["[0, 0]", "[-1, 1000]"]
# settings whose huge or tiny values mean a run without end (duration, batch): only these
SETTING_VALUES = {"T": ["0", "-1", ".nan", "nan", "1e300", "'abc'", "[]"],
                  "duration": ["0", "-1", ".nan", "nan", "1e-300", "'abc'"],
                  "seed": ["-1", "1e300", "nan", "[0, 1]", "'abc'", "2.5"],
                  "batch": ["0", "-1", "nan", "1e300", "2", "'abc'"]}
CLI_PARAM_VARIANTS = 10     # --set edge values per diagram
CLI_SETTING_VARIANTS = 2    # --set T, duration, seed or batch
CLI_TEXT_VARIANTS = 2       # text/structure mutants per diagram
CLI_ANALYZED = {"example_lqr.yaml": None, "ct_only.yaml": 2}  # variants analysed (None: all)
# the learning loop's analysis at the values it divides by or takes logs of
ANALYZE_SETS = {"scheme_b.yaml": [[f"nn.{p}={v}"] for p, v in (
    ("eta", "0"), ("eta", "-0.5"), ("eta", "1e300"), ("alpha", "1"), ("K_P", "0"))]}
FMU_VARIANTS = [("plant", ["--set", f"plant.{p}={v}"]) for p, v in (
    ("payload_mass", "0"), ("payload_mass", ".nan"), ("coulomb", "-1"), ("viscous", "1e300"),
    ("substeps", "0"), ("q0", "[.inf, 0, 0]"), ("payload_point", "'abc'"))] + [
    ("lti", ["--ss", a, "--dt", "0.01"]) for a in (
        "[[.nan]],[[1]],[[1]],[[0]]", "[[1e300]],[[1]],[[1]],[[0]]", "[[1]],[[1]],[[1]]",
        "[[0.5, 1]],[[1]],[[1]],[[0]]")] + [("lti", ["--ss", "[[0.5]],[[1]],[[1]],[[0]]", "--dt", "0"])]
CLI_PER_COMMAND = 30.0      # s of CPU: a command that takes more fails the test
ERROR_LINE = re.compile(r"^blocks: (error: )?\S")


def _run_cli(argv: list[str]) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of `blocks ARGV` in this process; an exception escaping the
    CLI is returned as exit code -1 with its traceback as stderr."""
    import contextlib
    import io
    import traceback

    from blocks.cli import main

    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():
            warnings.simplefilter("default")  # a warning is shown to the user: it shows here too
            code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code if isinstance(exc.code, int) else 2
    except Exception:  # noqa: BLE001 - a traceback is what this test looks for
        return -1, out.getvalue(), err.getvalue() + traceback.format_exc()
    return code, out.getvalue(), err.getvalue()


def cli_problem(argv: list[str], code: int, err: str) -> str | None:
    """What is wrong with one command's outcome, or None."""
    lines = [line for line in err.splitlines() if line.strip()]
    if code not in (0, 1, 2):
        return f"exit code {code}"
    if "Traceback" in err or any(re.search(r"\w+Warning: ", line) for line in lines):
        return "a traceback or warning on stderr"
    errors = [line for line in lines if line.startswith("blocks: error:")]
    if code == 2 and not (len(errors) == 1 and lines[-1] == errors[0]):
        return "exit code 2 without exactly one final 'blocks: error:' line"
    if code == 1 and not any(ERROR_LINE.match(line) for line in lines):
        return "exit code 1 without a 'blocks: ...' line"
    return None


def _param_overrides(diagram_path: Path, rng: random.Random) -> list[list[str]]:
    """--set lists, each one numeric parameter (or setting) of the diagram at an edge value:
    distinct pairs, the parameters spread over the diagram's blocks."""
    d = load_diagram(diagram_path)
    pairs = [(f"{b}.{p}", v) for b, blk in d.blocks.items() for p, spec in blk.param_specs().items()
             if spec.kind in EDGE_VALUES for v in EDGE_VALUES[spec.kind]]
    settings = [(k, v) for k, values in SETTING_VALUES.items() for v in values]
    chosen = rng.sample(pairs, min(CLI_PARAM_VARIANTS, len(pairs))) + rng.sample(settings, CLI_SETTING_VARIANTS)
    return [["--set", f"{k}={v}"] for k, v in chosen]


def _cli_variants(source: Path, work: Path):
    """(label, diagram file, --set list) of the CLI corpus for one shipped diagram."""
    rng = random.Random(f"cli:{source.name}")
    target = work / source.name
    for sets in _param_overrides(source, rng):
        yield f"set {sets[1]}", target, sets
    taken = 0
    for label, text in variants(source, 40, 40):
        if taken == CLI_TEXT_VARIANTS:
            break
        if label.startswith("text" if taken == 0 else "tree"):
            path = work / f"mutant{taken}_{source.name}"
            path.write_text(text, encoding="utf-8", errors="surrogateescape")
            taken += 1
            yield label, path, []


class _Tally:
    """Runs CLI commands, each with a CPU-time limit, and counts exit codes and failures."""

    def __init__(self, seconds: float):
        self.seconds, self.codes, self.failures, self.commands = seconds, {0: 0, 1: 0, 2: 0}, [], 0

    def __call__(self, label: str, argv: list[str]) -> int:
        import signal

        def alarm(signum, frame):
            raise VariantTimeout(f"took more than {self.seconds} s of CPU")

        self.commands += 1
        # CPU time, not wall time: a busy machine slows a command down, not its CPU seconds
        old = signal.signal(signal.SIGPROF, alarm)
        signal.setitimer(signal.ITIMER_PROF, self.seconds)
        try:
            code, _, err = _run_cli(argv)
        except VariantTimeout as exc:
            code, err = -1, str(exc)
        finally:
            signal.setitimer(signal.ITIMER_PROF, 0)
            signal.signal(signal.SIGPROF, old)
        problem = cli_problem(argv, code, err)
        if problem:
            self.failures.append(f"{label}: blocks {' '.join(argv)}: {problem}\n{err[-1500:]}")
        else:
            self.codes[code] += 1
        return code

    def report(self, start: float) -> dict:
        return {"codes": self.codes, "failures": self.failures, "commands": self.commands,
                "seconds": time.perf_counter() - start}


def check_cli(source: Path, workdir: Path, seconds: float) -> dict:
    """Every command of the CLI corpus for ``source``; returns the commands run, their exit
    codes and the failures."""
    from blocks.core.results import Results

    work = workdir / f"cli_{source.stem}"
    shutil.copytree(source.parent, work)
    short = f"duration={3 * load_diagram(source).T!r}"
    analyzed = CLI_ANALYZED.get(source.name, 0)
    command, start = _Tally(seconds), time.perf_counter()
    for i, (label, path, sets) in enumerate(_cli_variants(source, work)):
        out = work / f"out{i}"
        command(label, ["check", str(path), *sets])
        command(label, ["run", str(path), "--set", short, *sets, "--out", str(out / "run"),
                        "--no-progress"])
        results = out / "run" / "results.npz"
        if results.is_file():
            first = Results.load(results).names[:1]
            if first:
                command(label, ["plot", str(results), first[0], "--out", str(out / "plot.png")])
        command(label, ["sweep", str(path), "--grid", "seed=0:2", "--set", short, *sets,
                        "--threads", "1", "--out", str(out / "sweep"), "--no-progress"])
        if analyzed is None or i < analyzed:
            command(label, ["analyze", str(path), "--set", short, *sets, "--out",
                            str(out / "analysis")])
    for i, sets in enumerate(ANALYZE_SETS.get(source.name, [])):
        command(f"analyze {sets}", ["analyze", str(work / source.name), "--set", short,
                                    *[a for s in sets for a in ("--set", s)],
                                    "--out", str(work / f"analysis{i}")])
    return command.report(start)


def check_fmu_cli(workdir: Path, seconds: float, kind: str) -> dict:
    """export-fmu ``kind`` (lti or plant) with edge values."""
    command, start = _Tally(seconds), time.perf_counter()
    for i, (variant_kind, args) in enumerate(FMU_VARIANTS):
        if variant_kind == kind:
            command(kind, ["export-fmu", kind, *args, "--out", str(workdir / f"fmu{i}.fmu")])
    return command.report(start)


def _cli_worker(out: str, workdir: str, names: list[str]) -> None:
    import json
    import resource

    try:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    except (ValueError, OSError):
        pass
    resource.setrlimit(resource.RLIMIT_CPU, (WORKER_CPU, WORKER_CPU))
    import matplotlib

    matplotlib.use("Agg")
    report = {source.name: check_cli(source, Path(workdir), CLI_PER_COMMAND) for source in DIAGRAMS
              if source.name in names}
    for name, kind in (("export-fmu", "lti"), ("export-fmu-plant", "plant")):
        if name in names:
            report[name] = check_fmu_cli(Path(workdir), CLI_PER_COMMAND, kind)
    Path(out).write_text(json.dumps(report))


@pytest.fixture(scope="module")
def cli_report(tmp_path_factory, request):
    """The CLI corpus of the diagrams the session checks, run once (see :func:`_run_worker`)."""
    return _run_worker(tmp_path_factory, "_cli_worker",
                       _selected(request, test_every_command_on_mutated_diagrams_exits_0_1_or_2_with_one_line))


# export-fmu: the toolkit's lti kind; export-fmu-plant: the study's plant kind
@pytest.mark.parametrize("name", _params([p.name for p in DIAGRAMS] + ["export-fmu", "export-fmu-plant"]))
def test_every_command_on_mutated_diagrams_exits_0_1_or_2_with_one_line(cli_report, name):
    r = cli_report[name]
    assert not r["failures"], f"{len(r['failures'])} commands failed; first:\n" + \
        "\n\n".join(r["failures"][:3])
    assert sum(r["codes"].values()) == r["commands"]
    # not vacuous: the edge values are refused (2) and some still run (0)
    assert r["codes"]["2"] > 0 and r["codes"]["0"] > 0, r["codes"]
