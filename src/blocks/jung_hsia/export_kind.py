"""`blocks export-fmu plant`: the plant FMU (:mod:`.plant_fmu`) as a kind of the toolkit's
export command, registered when the study is imported.

Light on purpose: `blocks` imports the study to build its parser, and the FMU build code is
only imported when a plant FMU is exported.
"""
from __future__ import annotations

from pathlib import Path

from blocks.core.errors import DiagramError, SourceLocation
from blocks.fmu.kinds import ExportKind, register_export_kind


def add_plant_options(parser) -> None:
    """``--set plant.PARAM=VALUE``, repeatable: the parameters' start values."""
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="plant.PARAM=VALUE",
                        help="start value of a plant parameter, e.g. plant.payload_mass=5 (repeatable)")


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
    """Build the plant FMU the parsed options ask for (``overrides``, ``fmi``, ``out``: default
    fmu/build/PumaPlant[-fmi3].fmu); returns its path."""
    from .plant_fmu import export_plant_fmu

    return export_plant_fmu(args.out, fmi_version=args.fmi, **plant_overrides(list(args.overrides)))


PLANT = register_export_kind(ExportKind(
    "plant", "the PumaPlant FMU (default fmu/build/PumaPlant[-fmi3].fmu)", add_plant_options,
    export_plant, builds=(("PumaPlant.fmu", "blocks export-fmu plant"),
                          ("PumaPlant-fmi3.fmu", "blocks export-fmu plant --fmi 3"))))
