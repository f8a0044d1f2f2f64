"""Build an FMU (FMI 2.0 or 3.0; co-simulation, model exchange or both) from a model's
variables and its C code.

The model supplies ``model.c`` (its state struct and start/outputs/step functions, see
templates/fmu_core.h; for model exchange also its evaluate/event functions, see
templates/fmu_me.h) and any sources it includes; this module adds the generated config.h, the
FMI wrapper (templates/fmi2.c or fmi3.c, one for every model), the model description,
compiles and zips.
"""
from __future__ import annotations

import hashlib
import tempfile
import uuid
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from .build import compile_library, library_suffix, platform_folder
from .model_description import (Provenance, fmi2_model_description, fmi3_build_description,
                                fmi3_model_description, generation_time)
from .package import write_fmu
from .variables import Exchange, Layout, Variable, config_header

TEMPLATES = ("fmu_core.h", "fmu_me.h", "fmi2.c", "fmi3.c")


@dataclass(frozen=True)
class FMUModel:
    """What an FMU is made of: identifier, variables, model C and its default experiment.

    identifier
        C identifier and modelIdentifier (the binary is ``<identifier>.so``).
    sources
        ``model.c`` and every file it includes (name -> text).
    step_size, stop_time
        The default experiment, s.
    units
        Further C files of ``sources`` compiled with the wrapper, each its own translation
        unit (a diagram's kernels); the wrapper includes ``model.c``.
    variable_step
        Whether any step size > 0 works (canHandleVariableCommunicationStepSize); if not,
        only whole multiples of ``step_size``.
    author, version, license
        For the model description; None: the blocks package's (its version and licence; its
        author if the package metadata names one).
    exchange
        The model-exchange interface (continuous states, derivatives, event indicators), or
        None for a co-simulation FMU only.
    co_simulation
        Whether the FMU has the co-simulation interface (model.c's model_step); False makes a
        model-exchange-only FMU.
    """

    identifier: str
    description: str
    variables: tuple[Variable, ...]
    sources: dict[str, str]
    step_size: float
    stop_time: float
    variable_step: bool = True
    units: tuple[str, ...] = ()
    author: str | None = None
    version: str | None = None
    license: str | None = None
    exchange: Exchange | None = None
    co_simulation: bool = True

    def __post_init__(self):
        if not self.identifier.isidentifier():
            raise ValueError(f"model identifier {self.identifier!r} is not a C identifier")
        if "model.c" not in self.sources:
            raise ValueError("the model's sources need a model.c")
        if not self.co_simulation and self.exchange is None:
            raise ValueError("an FMU needs an interface: co-simulation, model exchange or both")
        if self.exchange is not None:
            self.exchange.check(tuple(self.variables))


def template(name: str) -> str:
    """A C template shipped as package data (works from an installed wheel)."""
    return resources.files("blocks.fmu").joinpath("templates").joinpath(name).read_text(encoding="utf-8")


def _token(model: FMUModel, fmi_version: int) -> str:
    """A GUID / instantiation token fixed by the model's content: same sources, same token."""
    digest = hashlib.sha256()
    digest.update(f"{model.identifier}|{fmi_version}|{model.variables!r}".encode())
    if model.exchange is not None or not model.co_simulation:  # a co-simulation FMU's stays as it was
        digest.update(f"|{model.exchange!r}|{model.co_simulation}".encode())
    for name, text in sorted(model.sources.items()):
        digest.update(name.encode() + b"\0" + text.encode())
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def provenance(model: FMUModel) -> Provenance:
    """generationTool 'blocks <version>', the time (SOURCE_DATE_EPOCH if set), and the
    model's author, version and licence, by default the blocks package's."""
    from importlib import metadata

    from .. import __version__

    try:
        meta = metadata.metadata("blocks")
    except metadata.PackageNotFoundError:  # run from a source tree that was never installed
        meta = {}
    author = model.author or meta.get("Author") or meta.get("Author-email") or None
    return Provenance(generation_tool=f"blocks {__version__}", generated_at=generation_time(),
                      author=author, version=model.version or __version__,
                      license=model.license or meta.get("License") or None)


def build_fmu(model: FMUModel, path: str | Path, fmi_version: int = 2) -> Path:
    """Generate, compile (gcc) and zip ``model`` as an FMU at ``path`` (co-simulation, model
    exchange or both, as ``model`` says).

    Raises FMUBuildError (one line) when gcc is missing or fails. Returns the path.
    """
    if fmi_version not in (2, 3):
        raise ValueError(f"fmi_version must be 2 or 3, got {fmi_version!r}")
    layout = Layout(tuple(model.variables), fmi_version)
    token = _token(model, fmi_version)
    main = f"fmi{fmi_version}.c"
    sources = dict(model.sources)
    sources["config.h"] = config_header(layout, model.identifier, token, model.co_simulation,
                                        model.exchange)
    for name in ("fmu_core.h", main) + (("fmu_me.h",) if model.exchange is not None else ()):
        sources[name] = template(name)
    interfaces = dict(co_simulation=model.co_simulation, exchange=model.exchange)
    if fmi_version == 2:
        description = fmi2_model_description(layout, model.identifier, token, model.description,
                                             model.stop_time, model.step_size, [main, *model.units],
                                             model.variable_step, provenance(model), **interfaces)
    else:
        description = fmi3_model_description(layout, model.identifier, token, model.description,
                                             model.stop_time, model.step_size, model.variable_step,
                                             provenance(model), **interfaces)
        sources["buildDescription.xml"] = fmi3_build_description(model.identifier,
                                                                 [main, *model.units])
    with tempfile.TemporaryDirectory(prefix="blocks-fmu-") as tmp:
        src = Path(tmp) / "sources"
        src.mkdir()
        for name, text in sources.items():
            (src / name).write_text(text, encoding="utf-8")
        binary = Path(tmp) / "bin" / (model.identifier + library_suffix())
        compile_library(src, main, binary, tuple(model.units))
        return write_fmu(Path(path), description, binary, platform_folder(fmi_version), sources)
