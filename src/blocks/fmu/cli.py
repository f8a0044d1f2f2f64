"""`blocks export-fmu lti`, the toolkit's own kind of FMU export: its options and the export
they ask for (the kinds' registry is :mod:`blocks.fmu.kinds`).

Bad values become DiagramError (exit code 2); a failed build is an FMUBuildError (exit 1).
"""
from __future__ import annotations

from pathlib import Path

from ..core.errors import DiagramError
from .kinds import ExportKind, register_export_kind


def add_lti_options(parser) -> None:
    """The system (``--from MODULE:ATTR`` or ``--ss A,B,C,D``), ``--dt`` and ``--name``."""
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--from", dest="reference", metavar="MODULE:ATTR",
                     help="a python-control system (or a function returning one) in MODULE")
    src.add_argument("--ss", nargs="+", metavar="A,B,C,D",
                     help="matrices A,B,C,D: '[[..]],[[..]],[[..]],[[..]]' or four args like '0.9 0.1; 0 0.8'")
    parser.add_argument("--dt", type=float, help="sample time, s (discretises a continuous system, zoh)")
    parser.add_argument("--name", default="LTISystem", help="model identifier (default LTISystem)")


def export_lti(args) -> Path:
    """Build the LTI FMU the parsed options ask for (``args.reference`` or ``args.ss``, ``dt`` in
    s, ``name``, ``fmi``, ``out``); returns its path."""
    # imported here: the kind is registered whenever `blocks export-fmu` builds its parser
    from .lti import export_lti_fmu, parse_matrix, split_matrices, system_from_reference

    try:
        if args.reference is not None:
            system = system_from_reference(args.reference)
        else:
            matrices = args.ss
            texts = split_matrices(matrices[0]) if len(matrices) == 1 else list(matrices)
            if len(texts) != 4:
                raise ValueError(f"--ss needs four matrices A,B,C,D, got {len(texts)}")
            import control

            A, B, C, D = (parse_matrix(t) for t in texts)
            system = control.ss(A, B, C, D, args.dt if args.dt is not None else True)
        return export_lti_fmu(system, args.out, dt=args.dt, fmi_version=args.fmi, name=args.name)
    except ValueError as exc:
        if isinstance(exc, DiagramError):
            raise
        raise DiagramError(f"export-fmu lti: {exc}") from None


LTI = register_export_kind(ExportKind(
    "lti", "a discrete (or discretised) state-space system as an FMU", add_lti_options, export_lti,
    out_required=True))


def add_diagram_options(parser) -> None:
    """The diagram file, ``--set`` overrides, ``--name``, ``--subsystem`` and
    ``--delay-outputs``."""
    parser.add_argument("diagram", help="diagram file (YAML): every block must have C (blocks export-c)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a setting or parameter, as for blocks run (repeatable)")
    parser.add_argument("--name", help="model identifier (default: the diagram's name)")
    parser.add_argument("--subsystem", metavar="PATH",
                        help="only the subsystem at PATH (ctl, ctl/inner): its inputs and outputs "
                             "are the FMU's (default: the whole diagram)")
    parser.add_argument("--delay-outputs", action="store_true",
                        help="show at each communication point the outputs of the step's last "
                             "tick (a one-sample delay, no direct feedthrough), for masters that "
                             "read outputs only after a step, as libcosim's")
    parser.add_argument("--kind", choices=("cs", "me", "both"), default="cs",
                        help="co-simulation (default), model exchange (a hybrid diagram's "
                             "continuous states integrated by the importer, the ticks time "
                             "events) or both in one archive")


def export_diagram(args) -> Path:
    """Build the FMU of the diagram the parsed options name (``diagram``, ``overrides``,
    ``name``, ``subsystem``, ``delay_outputs``, ``kind``, ``fmi``, ``out``); returns its path."""
    from ..io import load_diagram
    from .diagram import export_diagram_fmu

    return export_diagram_fmu(load_diagram(args.diagram, args.overrides), args.out,
                              fmi_version=args.fmi, name=args.name, subsystem=args.subsystem,
                              delay_outputs=args.delay_outputs, kind=args.kind)


DIAGRAM = register_export_kind(ExportKind(
    "diagram", "a diagram's (or one subsystem's) compiled ticks as an FMU: its Inports in, its "
               "Outports (or recorded signals) out",
    add_diagram_options, export_diagram, out_required=True))
