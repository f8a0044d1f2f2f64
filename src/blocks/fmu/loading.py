"""The FMU block's file: where it is, its model description (FMI 2 or 3), the interface to run,
a binary for this platform, and what the model description says of the ports (variable groups,
direct feedthrough). Read once, when the block is set up; every problem is a parameter error of
the block naming the file."""
from __future__ import annotations

import zipfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .ports import Group, group_variables

if TYPE_CHECKING:
    from .block import FMU


def resolve_fmu_path(path: str, diagram_file: str | None) -> Path:
    """A relative ``path`` is relative to the folder of the diagram file that gives it (never
    searched for elsewhere: the FMU's binary runs in this process); an absolute one, or one
    from Python code or ``--set`` (no diagram file), is used as it is."""
    p = Path(path).expanduser()
    if p.is_absolute() or diagram_file is None or not Path(diagram_file).is_file():
        return p
    return Path(diagram_file).resolve().parent / p


def read_model_description(block: FMU) -> tuple[Any, int, str]:
    """The model description of ``block.fmu_path``, checked for the block: an FMI 2 or 3 file
    with the interface ``block.interface`` asks for and a binary of it for this platform.

    Returns
    -------
    tuple
        (fmpy's model description, the FMI major version 2 or 3, the interface to run:
        ``co_simulation`` or ``model_exchange``). Every problem is the block's parameter error
        on ``path`` (or ``interface``), naming the file.
    """
    from fmpy import read_model_description as read

    path = block.fmu_path
    if not path.is_file():
        from .kinds import build_command
        command = build_command(path.name)
        hint = f"; build it with `{command}` (in the project folder)" if command else ""
        raise block.param_error("path", f"no FMU file {path}{hint}")
    try:
        md = read(str(path), validate=False)
    except Exception as exc:  # not a zip, no/invalid modelDescription.xml, ...
        raise block.param_error("path", f"cannot read the FMU {path}: {type(exc).__name__}: "
                                        f"{' '.join(str(exc).split())[:300]}") from None
    from .exchange import MODEL_EXCHANGE, choose_interface, unsupported

    fmi_version = int(str(md.fmiVersion)[0])
    if fmi_version not in (2, 3):
        raise block.param_error("path", f"{path.name} is FMI {md.fmiVersion}; the FMU block runs FMI 2 and 3")
    try:
        run_interface = choose_interface(md, block.interface, path.name)
    except ValueError as exc:
        raise block.param_error("interface" if block.interface != "auto" else "path", str(exc)) from None
    exchanging = run_interface == MODEL_EXCHANGE
    if exchanging and unsupported(md, path.name):
        raise block.param_error("path", unsupported(md, path.name))
    import fmpy

    identifier = (md.modelExchange if exchanging else md.coSimulation).modelIdentifier
    with zipfile.ZipFile(path) as z:
        platforms = sorted({n.split("/")[1] for n in z.namelist()
                            if n.startswith("binaries/") and n.count("/") == 2 and Path(n).stem == identifier})
    if not platforms:
        raise block.param_error("path", f"{path.name} has no binary {identifier} for any platform")
    here = fmpy.platform if fmi_version == 2 else fmpy.platform_tuple
    if here not in platforms:
        raise block.param_error("path", f"{path.name} has no binary {identifier} for this platform "
                                        f"({here}); it has: {', '.join(platforms)}")
    return md, fmi_version, run_interface


def output_dependencies(md, groups: dict[str, Group]) -> dict[str, tuple[str, ...]]:
    """Output group -> the input groups it depends on within a step (direct feedthrough), from
    ModelStructure: FMI 2 <Outputs><Unknown dependencies>, FMI 3 <Output dependencies>. An
    output whose dependencies attribute is absent depends on every input (FMI 2 §3.4.8, FMI 3
    §2.4.8: no attribute means all knowns); dependencies="" declares none."""
    group_of = {}
    for g in groups.values():
        for v in md.modelVariables:
            if v.name == g.name or (v.name.startswith(g.name + "[") and v.name.endswith("]")):
                group_of[v.name] = g
    inputs = tuple(g.name for g in groups.values() if g.causality == "input")
    listed = {u.variable.name: u.dependencies for u in md.outputs}
    feeds: dict[str, set[str]] = {g.name: set() for g in groups.values() if g.causality == "output"}
    for name, group in group_of.items():
        if group.causality != "output":
            continue
        deps = listed.get(name)
        if deps is None:  # absent (or the output not listed): it depends on all inputs
            feeds[group.name].update(inputs)
        else:
            feeds[group.name].update(group_of[v.name].name for v in deps
                                     if v.name in group_of and group_of[v.name].causality == "input")
    return {name: tuple(i for i in inputs if i in deps) for name, deps in feeds.items()}


def group_variables_or_error(block: FMU) -> tuple[dict[str, Group], dict[str, str]]:
    """:func:`~blocks.fmu.ports.group_variables` of the block's model description, its
    ValueError the block's parameter error on ``path``, naming the file."""
    try:
        return group_variables(block.md)
    except ValueError as exc:
        raise block.param_error("path", f"{block.fmu_path.name}: {exc}") from None
