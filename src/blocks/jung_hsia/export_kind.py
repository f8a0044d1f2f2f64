"""`blocks export-fmu plant`: the plant FMU (:mod:`.plant_fmu`) as a kind of the toolkit's
export command, registered when the study is imported.

Light on purpose: `blocks` imports the study to build its parser, and the FMU build code is
only imported when a plant FMU is exported.
"""
from __future__ import annotations

from pathlib import Path

from blocks.core.errors import DiagramError, SourceLocation
from blocks.fmu.kinds import ExportKind, register_export_kind


#: the FMU's interfaces (plant_fmu.KINDS, which this light module does not import)
KINDS = ("cs", "me", "both")


def add_plant_options(parser) -> None:
    """``--set plant.PARAM=VALUE``, repeatable: the parameters' start values; ``--kind``: the
    interfaces (co-simulation, model exchange or both)."""
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="plant.PARAM=VALUE",
                        help="start value of a plant parameter, e.g. plant.payload_mass=5 (repeatable)")
    parser.add_argument("--kind", choices=KINDS, default="cs",
                        help="cs: co-simulation (its RK4 step; default), me: model exchange (states "
                             "q, qd; the importer integrates), both: one archive with both")


def plant_overrides(overrides: list[str]) -> dict:
    """``plant.payload_mass=5`` (or ``payload_mass=5``) -> {"payload_mass": 5.0}; values YAML."""
    import yaml

    from .plant_fmu import PARAMETERS

    params = {}
    for text in overrides:
        where = SourceLocation(f"--set {text}")
        key, sep, raw = text.partition("=")
        name = key.strip().removeprefix("plant.")
        if not sep or name not in PARAMETERS:
            raise DiagramError(f"--set takes plant.PARAM=VALUE with PARAM one of {', '.join(PARAMETERS)}",
                               location=where)
        try:
            params[name] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise DiagramError(f"cannot read the value {raw!r}", location=where) from None
    return params


def export_plant(args) -> Path:
    """Build the plant FMU the parsed options ask for (``overrides``, ``kind``, ``fmi``,
    ``out``: default fmu/build/PumaPlant[-me|-both][-fmi3].fmu); returns its path."""
    from .plant_fmu import export_plant_fmu

    params = plant_overrides(list(args.overrides))
    kind = getattr(args, "kind", "cs")
    if kind == "me" and "substeps" in params:
        raise DiagramError("--kind me: a model-exchange FMU has no substeps (its importer "
                           "integrates); leave out --set plant.substeps",
                           location=SourceLocation("--set plant.substeps"))
    return export_plant_fmu(args.out, fmi_version=args.fmi, kind=kind, **params)


def default_file(kind: str, fmi_version: int) -> str:
    """The name of the file `blocks export-fmu plant` writes in fmu/build/ by default:
    PumaPlant[-me|-both][-fmi3].fmu."""
    return ("PumaPlant" + ("" if kind == "cs" else f"-{kind}")
            + ("-fmi3" if fmi_version == 3 else "") + ".fmu")


def build_command(kind: str, fmi_version: int) -> str:
    """The command that builds :func:`default_file` of ``kind`` and ``fmi_version``."""
    return ("blocks export-fmu plant" + ("" if kind == "cs" else f" --kind {kind}")
            + (" --fmi 3" if fmi_version == 3 else ""))


PLANT = register_export_kind(ExportKind(
    "plant", "the PumaPlant FMU (default fmu/build/PumaPlant[-me|-both][-fmi3].fmu)",
    add_plant_options, export_plant,
    builds=tuple((default_file(k, v), build_command(k, v)) for k in KINDS for v in (2, 3))))
