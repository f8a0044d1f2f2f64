"""The `blocks` command: thin argument parsing over the package; errors become one clear line.

Exit codes: 0 success, 2 bad input (diagram, arguments, files), 1 failure while running
(divergence, a block raising).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import threading
from pathlib import Path

from .core.errors import BlocksError, DiagramError, DivergenceError, SimulationError

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class _Parser(argparse.ArgumentParser):
    #: appended to this parser's errors: the plugins that failed to load, where their absence
    #: is what the error is about (a KIND of export-fmu only a plugin gives)
    error_hint = ""

    def error(self, message):  # argparse's own errors use exit code 2 too, keep its usage line
        self.print_usage(sys.stderr)
        self.exit(EXIT_BAD_INPUT, f"blocks: error: {message}{self.error_hint}\n")


def engine_option(sp, default: str = "auto") -> None:
    """--engine: which implementation blocks with several use (the Simulator's engine)."""
    from .core.engines import engine_help, engine_names
    sp.add_argument("--engine", choices=engine_names(), default=default,
                    help=f"{engine_help()}; default {default}")


def _non_negative(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def _parser(argv: list[str]) -> argparse.ArgumentParser:
    """The parser of ``blocks ARGV``: the toolkit's commands, then the plugins' (their failures
    listed at the end of ``blocks --help``)."""
    from .plugin_commands import add_plugin_commands

    p = _Parser(prog="blocks", description="Discrete-time block diagrams: run, check, inspect.",
                formatter_class=argparse.RawDescriptionHelpFormatter)  # one line per plugin failure
    # SUPPRESS: absent unless given, so a command's parsed arguments stay its own
    p.add_argument("--plugin", dest="plugins", action="append", default=argparse.SUPPRESS,
                   metavar="MODULE",
                   help="import this installed module first: its block types join the registry "
                        "(repeatable; see the README on plugins)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def overrides(sp):
        sp.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a setting or parameter: T=0.001, duration=4, seed=3, "
                             "block.param=value, sub/block.param=value, a shared parameter "
                             "K=value (repeatable)")

    r = sub.add_parser("run", help="run a diagram and save its results")
    r.add_argument("diagram", help="diagram file (YAML)")
    overrides(r)
    r.add_argument("--out", help="output folder (default: results/<diagram name>)")
    r.add_argument("--duration", type=float, help="run length in s (default: the diagram's)")
    r.add_argument("--csv", action="store_true", help="also write results.csv")
    r.add_argument("--plot", nargs="+", metavar="SIGNAL", help="also write plot.png of these signals")
    r.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress line on stderr (default: when stderr is a terminal)")
    engine_option(r)

    c = sub.add_parser("check", help="validate a diagram and print its schedule")
    c.add_argument("diagram")
    overrides(c)

    dr = sub.add_parser("draw", help="draw a diagram's blocks and wires to SVG, PNG or PDF")
    dr.add_argument("diagram")
    dr.add_argument("-o", "--out", help="file to write, .svg, .png or .pdf (default: "
                                        "results/<diagram name>/diagram.svg)")
    dr.add_argument("--depth", type=_non_negative, metavar="N", default=0,
                    help="draw subsystems N levels open, their contents inside their boxes "
                         "(default 0: each subsystem one closed box, as Simulink opens a model)")
    overrides(dr)

    li = sub.add_parser("list", help="list block types, or describe one")
    li.add_argument("type", nargs="?")

    s = sub.add_parser("schema", help="print the JSON Schema of diagram files")
    s.add_argument("--out", help="write to this file instead of stdout")

    pl = sub.add_parser("plot", help="plot recorded signals of a results file to PNG")
    pl.add_argument("results", help="results .npz written by 'blocks run'")
    pl.add_argument("signals", nargs="+", metavar="SIGNAL")
    pl.add_argument("--out", help="PNG path (default: next to the results file)")
    pl.add_argument("--batch", type=int, help="plot only this batch row")

    an = sub.add_parser("analyze", help="linear analysis with python-control: report.md, "
                                         "analysis.json and figures")
    an.add_argument("diagram", help="diagram file (YAML)")
    overrides(an)
    an.add_argument("--out", help="output folder (default: results/<diagram name>/analysis)")
    an.add_argument("--at", type=float, default=0.0, metavar="TIME",
                    help="linearise about the state at this time of the run, s (default 0)")
    an.add_argument("--loop", metavar="SIGNAL",
                    help="the loop transfer at this signal (block.port), the loop opened there: "
                         "margins, crossovers, closed-loop poles, Bode and Nyquist plots")
    an.add_argument("--io", action="append", default=[], metavar="IN:OUT",
                    help="a closed-loop transfer from a perturbation at signal IN to signal OUT: "
                         "poles and step response measures (repeatable)")

    xc = sub.add_parser("export-c", help="write a diagram's ticks as a standalone C99 program")
    xc.add_argument("diagram", help="diagram file (YAML)")
    overrides(xc)
    xc.add_argument("-o", "--out", required=True, help="output folder (required)")
    xc.add_argument("--name", help="the C prefix (default: the diagram's name)")
    xc.add_argument("--subsystem", metavar="PATH",
                    help="only the subsystem at PATH (ctl, ctl/inner): its inputs and outputs "
                         "are the program's (default: the whole diagram)")
    # export-fmu's kinds come from the plugins too: loading them (and the toolkit's block
    # types first) is left to the one command that needs them
    _export_fmu_parser(sub, with_kinds=argv[:1] == ["export-fmu"])
    _add_sweep_parser(sub, overrides)
    problems = add_plugin_commands(sub)
    if problems:
        p.epilog = "\n".join(problems)
    return p


def _add_sweep_parser(sub, overrides) -> None:
    sw = sub.add_parser("sweep", help="run a diagram over a grid or list of configurations, batched and resumable")
    sw.add_argument("diagram", help="diagram file (YAML); its 'sweep:' section gives defaults")
    overrides(sw)
    sw.add_argument("--grid", action="append", default=[], metavar="NAME=VALUES",
                    help="an axis: nn.eta=logspace(-3,-0.5,30), seed=0:10 (range), "
                         "plant.payload_mass=0,5,10,20 (repeatable; the grid is their product)")
    sw.add_argument("--list", dest="configs", metavar="CSV",
                    help="configurations from a CSV file (header: names; one configuration per line)")
    sw.add_argument("--metric", dest="metrics", action="append", default=[], metavar="NAME=EXPR",
                    help="measure NAME = Σ‖a − b‖² over the window, EXPR 'a.port - b.port' (or "
                         "'a.port': Σ‖a‖²); repeatable; replaces the diagram's 'sweep: metrics:'")
    sw.add_argument("--out", help="sweep folder (default: results/sweep/<diagram name>)")
    sw.add_argument("--chunk", type=int, help="configurations per batch (default: 250)")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="run the batches on this Dask scheduler")
    sw.add_argument("--workers", type=int, metavar="N", help="run the batches on a local Dask cluster of N workers")
    sw.add_argument("--threads", type=int, metavar="N",
                    help="run the batches on N threads of this process (default: one per CPU where "
                         "every block's tick runs in C, at most one per batch; else 1, since numpy's "
                         "ticks hold the GIL)")
    sw.add_argument("--history", action="store_true", help="also keep every batch's recorded history")
    engine_option(sw)
    sw.add_argument("--restart", action="store_true", help="discard the folder's earlier results first")
    sw.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                    help="progress bar on stderr (default: when stderr is a terminal)")


def _export_fmu_parser(sub, with_kinds: bool) -> None:
    """``blocks export-fmu KIND``, a subcommand per kind of :func:`blocks.fmu.kinds.export_kinds`
    (without ``with_kinds``, only its line of ``blocks --help``)."""
    ex = sub.add_parser("export-fmu", help="build an FMU (FMI 2.0 or 3.0)")
    if not with_kinds:
        return
    from . import catalog
    from .fmu.kinds import export_kinds

    kinds = ex.add_subparsers(dest="fmu_kind", required=True, parser_class=_Parser)
    for kind in export_kinds().values():
        kp = kinds.add_parser(kind.name, help=kind.help + (f" (plugin {kind.plugin})" if kind.plugin else ""))
        kind.add_options(kp)
        kp.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
        kp.add_argument("-o", "--out", help="FMU path" + (" (required)" if kind.out_required else ""),
                        required=kind.out_required)
        kp.set_defaults(export_kind=kind)
    ex.error_hint = catalog.unknown_type_hint()  # a kind its plugin would have given


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser(argv)
    # known args first: a plugin command that failed to load has no options to parse the rest with
    args, unknown = parser.parse_known_args(argv)
    if getattr(args, "unavailable", None):
        print(f"blocks: error: {args.unavailable}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    toolkit = {"run": cmd_run, "check": cmd_check, "draw": cmd_draw, "list": cmd_list, "schema": cmd_schema,
               "plot": cmd_plot, "sweep": cmd_sweep, "export-fmu": cmd_export_fmu,
               "export-c": cmd_export_c, "analyze": cmd_analyze}
    try:
        _load_plugins(getattr(args, "plugins", []))
        return toolkit[args.command](args) if args.command in toolkit else args.handler(args)
    except DiagramError as exc:
        print(f"blocks: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:  # the reader of our output left: handled in entry()
        raise
    except OSError as exc:  # an output folder that cannot be made, a file that cannot be written
        print(f"blocks: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BlocksError as exc:
        print(f"blocks: error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print("blocks: interrupted", file=sys.stderr)
        return 130


def _load_plugins(modules: list[str]) -> None:
    """--plugin MODULE: import each, and name them to the processes this run starts (a sweep's
    workers) in the environment, where :func:`blocks.catalog.registry` finds them."""
    from . import catalog

    for module in modules:
        catalog.load_module(module, "--plugin")
    if modules:
        given = [m for m in os.environ.get(catalog.PLUGINS_VARIABLE, "").split(",") if m]
        os.environ[catalog.PLUGINS_VARIABLE] = ",".join(dict.fromkeys(given + modules))


def cmd_run(args) -> int:
    from .core.settings import steps_for
    from .core.simulator import Simulator
    from .io import load_diagram

    diagram = load_diagram(args.diagram, args.overrides)
    if args.duration is not None:
        steps_for(args.duration, diagram.T, what="--duration")
    elif diagram.duration is None:
        raise DiagramError("the diagram sets no 'duration'; pass --duration SECONDS")
    for sig in args.plot or ():
        if sig not in diagram.recorded:
            raise DiagramError(f"--plot: '{sig}' is not recorded; recorded: {', '.join(diagram.recorded)}")
    out = Path(args.out or Path("results") / diagram.name)
    out.mkdir(parents=True, exist_ok=True)  # before the run: a bad folder must not cost the results
    # the diagram's batch and seed, as blocks.simulate(diagram)
    sim = Simulator(diagram, engine=args.engine)
    code, results = EXIT_OK, None
    try:
        results = sim.run(args.duration, progress=args.progress)
        for d in results.divergences:  # rows of a batch that diverged while the others ran on
            print(f"blocks: {d['message']}", file=sys.stderr)
            code = EXIT_FAILURE
        if results.status == "terminated":  # a block ended the run: a normal end
            print(f"blocks: {results.meta['message']}", file=sys.stderr)
        else:
            for d in results.terminations:  # batch rows a block ended while the others ran on
                print(f"blocks: {d['message']}", file=sys.stderr)
    except (DivergenceError, SimulationError) as exc:
        results = exc.results
        print(f"blocks: {exc}", file=sys.stderr)
        code = EXIT_FAILURE
    except KeyboardInterrupt:
        results = sim.results()
        results.meta["status"] = "interrupted"
        print("blocks: interrupted; saving what was computed", file=sys.stderr)
        code = 130
    path = results.save(out / "results.npz")
    if args.csv:
        results.to_csv(out / "results.csv")
    if args.plot:
        results.plot(args.plot, out / "plot.png")
    print(f"{diagram.name}: {len(results)} steps of {diagram.T:g} s "
          f"({results.status}); results in {path}")
    for name in results.names:
        last = results[name][-1, 0] if len(results) else []
        print(f"  {name:24s} final " + " ".join(f"{v: .6g}" for v in last[:9]))
    return code


def cmd_check(args) -> int:
    from .io import load_diagram

    print(load_diagram(args.diagram, args.overrides).describe_schedule())
    return EXIT_OK


def cmd_draw(args) -> int:
    from .draw import check_path, drawing
    from .io import load_diagram

    if args.out is not None:
        check_path(args.out)  # before the work, as a bad diagram
    diagram = load_diagram(args.diagram, args.overrides)
    out = Path(args.out) if args.out else Path("results") / diagram.name / "diagram.svg"
    path = drawing(diagram, depth=args.depth).save(out)
    print(f"wrote {path}")
    return EXIT_OK


def cmd_list(args) -> int:
    from . import catalog
    from .describe import describe_type, summary_lines

    reg = catalog.registry()
    if args.type is None:
        print("\n".join(summary_lines(reg)))
        for problem in catalog.plugin_failures().values():  # the others' types are listed
            print(f"blocks: error: {problem}", file=sys.stderr)
        return EXIT_OK
    if args.type not in reg:
        raise DiagramError(f"unknown block type '{args.type}'; 'blocks list' shows them all"
                           f"{catalog.unknown_type_hint()}")
    print(describe_type(reg.get(args.type)))
    return EXIT_OK


def cmd_schema(args) -> int:
    from . import catalog
    from .io.schema import diagram_schema

    text = json.dumps(diagram_schema(catalog.registry()), indent=2)
    if args.out:
        Path(args.out).write_text(text + "\n")
    else:
        print(text)
    return EXIT_OK


def cmd_plot(args) -> int:
    from .core.results import Results

    path = Path(args.results)
    if not path.is_file():
        raise DiagramError(f"no such results file: {path}")
    try:
        res = Results.load(path)
    except Exception as exc:  # not an .npz of ours: bad zip, missing keys, pickles, ...
        raise DiagramError(f"cannot read results file {path}: {type(exc).__name__}: {exc}") from None
    for sig in args.signals:
        if sig not in res:
            raise DiagramError(f"'{sig}' is not in {path}; recorded: {', '.join(res.names)}")
        rows = res[sig].shape[1]
        if args.batch is not None and not 0 <= args.batch < rows:
            raise DiagramError(f"--batch {args.batch}: '{sig}' has batch rows 0..{rows - 1}")
    out = Path(args.out) if args.out else path.with_name(path.stem + "_" +
                                                          "_".join(s.replace(".", "-") for s in args.signals) + ".png")
    res.plot(args.signals, out, batch=args.batch)
    print(f"wrote {out}")
    return EXIT_OK


def cmd_export_c(args) -> int:
    from .codegen.export_c import export_c
    from .io import load_diagram

    program = export_c(load_diagram(args.diagram, args.overrides), args.out, args.name,
                       subsystem=args.subsystem)
    print(f"wrote {len(program.files)} files to {args.out}: {program.name}.h documents the "
          f"program; cc -std=c99 -O2 -ffp-contract=off your_main.c {' '.join(program.units)} -lm")
    return EXIT_OK


def cmd_export_fmu(args) -> int:
    path = args.export_kind.export(args)
    print(f"wrote {path}")
    return EXIT_OK


def _io_pair(text: str) -> tuple[str, str]:
    """--io IN:OUT as (IN, OUT)."""
    inp, sep, outp = text.partition(":")
    if not sep or not inp or not outp or ":" in outp:
        raise DiagramError(f"--io expects IN:OUT (two signals block.port), got {text!r}")
    return inp.strip(), outp.strip()


def cmd_analyze(args) -> int:
    from .analysis.analyze import analyze, analyze_rows, has_rows
    from .analysis.report import summary, write
    from .io import load_diagram

    diagram = load_diagram(args.diagram, args.overrides)
    out = Path(args.out or Path("results") / diagram.name / "analysis")
    points = {"loop": args.loop, "io": [_io_pair(text) for text in args.io]}
    if not has_rows(diagram):
        out.mkdir(parents=True, exist_ok=True)
        result = analyze(diagram, at=args.at, **points)
        write(result, out)
        print("\n".join(summary(result)))
        print(f"wrote {out}/report.md, analysis.json and figures")
        return EXIT_OK
    # per-row parameters or seeds: one analysis of each row's configuration, in its own folder
    for result in analyze_rows(diagram, at=args.at, **points):
        row_out = out / f"row{result['row']}"
        row_out.mkdir(parents=True, exist_ok=True)
        write(result, row_out)
        given = ", ".join(f"{k} = {v}" for k, v in result["per_row"].items())
        print(f"row {result['row']} ({given}, seed {result['seed']}):")
        print("\n".join("  " + line for line in summary(result)))
    print(f"wrote {out}/row0 ... row{diagram.batch - 1}: report.md, analysis.json and figures")
    return EXIT_OK


def cmd_sweep(args) -> int:
    import numpy as np

    from .sweep import check_threads, make_plan, run_plan
    from .sweep.axes import parse_grid_option
    from .sweep.summary import completed

    if args.chunk is not None and args.chunk < 1:
        raise DiagramError(f"--chunk must be a positive integer, got {args.chunk}")
    if args.workers is not None and args.workers < 1:
        raise DiagramError(f"--workers must be a positive integer, got {args.workers}")
    if args.workers is not None and args.scheduler is not None:
        raise DiagramError("give --scheduler ADDRESS or --workers N, not both")
    check_threads(args.threads, dask=args.workers is not None or args.scheduler is not None,
                  names=("--threads", "--scheduler/--workers"))
    plan = make_plan(args.diagram, grid=[parse_grid_option(g) for g in args.grid],
                     configs_csv=args.configs, overrides=args.overrides, chunk_size=args.chunk,
                     engine=args.engine, metrics=args.metrics or None)
    out = Path(args.out or Path("results") / "sweep" / plan.spec.name)
    result = run_plan(plan, out, scheduler=args.scheduler, workers=args.workers, threads=args.threads,
                      keep_history=args.history, restart=args.restart, progress=args.progress)
    table = result.table
    n_div = int(np.sum(~np.isnan(table["diverged_at"])))
    n_ended = int(np.sum(~np.isnan(table["terminated_at"])))
    ended = f", {n_ended} ended by a block" if n_ended else ""
    on = f" on {result.threads} threads" if result.threads and result.threads > 1 else ""
    print(f"{plan.spec.name}: {len(table)} configurations in {len(plan.chunks)} batches "
          f"({result.ran} run{on}, {result.reused} already done); {n_div} diverged{ended}; "
          f"results in {out}")
    ok = table[completed(table)]
    if len(ok):
        metric = plan.metrics.names[0]
        best = ok[np.argmin(ok[metric])]
        print(f"  lowest {metric} = {best[metric]:.6g} at "
              + ", ".join(f"{n}={best[n]}" for n in plan.names))
    return EXIT_OK


def entry() -> None:
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # `blocks list | head`: the reader left, that is not an error
        code = EXIT_OK
        sys.stdout = None
    if code == 130 and any(t.name.startswith("blocks-sweep") and t.is_alive()
                           for t in threading.enumerate()):
        # a sweep's chunks abandoned at a repeated Ctrl-C: everything finished is saved (by
        # this thread, atomically), and exiting normally would wait for them to end
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
