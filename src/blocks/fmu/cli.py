"""What `blocks export-fmu` does, apart from argument parsing: command-line values to exports.

Bad values become DiagramError (exit code 2); a failed build is an FMUBuildError (exit 1).
"""
from __future__ import annotations

from pathlib import Path

from ..core.errors import DiagramError, SourceLocation
from .lti import export_lti_fmu, parse_matrix, split_matrices, system_from_reference
from ..jung_hsia.plant_fmu import PARAMETERS, export_plant_fmu


def plant_overrides(overrides: list[str]) -> dict:
    """``plant.payload_mass=5`` (or ``payload_mass=5``) -> {"payload_mass": 5.0}; values YAML."""
    import yaml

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


def export(kind: str, *, fmi_version: int, out: str | None, overrides=(), reference=None,
           matrices=None, dt=None, name="LTISystem") -> Path:
    """Build the FMU `blocks export-fmu KIND ...` asks for; returns its path."""
    if kind == "plant":
        return export_plant_fmu(out, fmi_version=fmi_version, **plant_overrides(list(overrides)))
    try:
        if reference is not None:
            system = system_from_reference(reference)
        else:
            texts = split_matrices(matrices[0]) if len(matrices) == 1 else list(matrices)
            if len(texts) != 4:
                raise ValueError(f"--ss needs four matrices A,B,C,D, got {len(texts)}")
            import control

            A, B, C, D = (parse_matrix(t) for t in texts)
            system = control.ss(A, B, C, D, dt if dt is not None else True)
        return export_lti_fmu(system, out, dt=dt, fmi_version=fmi_version, name=name)
    except ValueError as exc:
        if isinstance(exc, DiagramError):
            raise
        raise DiagramError(f"export-fmu lti: {exc}") from None
