"""blocks: discrete-time block diagrams wired in YAML, run by a small fast scheduler.

Quick start::

    import blocks
    diagram = blocks.load_diagram("diagrams/example_lqr.yaml")
    results = blocks.simulate(diagram, 5.0)
"""
from .core import *  # noqa: F401,F403
from .core import __all__ as _core_all
from . import library  # noqa: F401  (registers the generic blocks)
from . import codegen  # noqa: F401  (registers the compiled engine)

__version__ = "0.1.0"


def load_diagram(path, overrides=None):
    """Read a diagram file (YAML) and build it; see :func:`blocks.io.load_diagram`."""
    from .io.loader import load_diagram as _load

    return _load(path, overrides=overrides)


def to_control(diagram, seed=None, *, linear=None, inputs=None, outputs=None, loop=None, at=0.0,
               continuous=False):
    """The diagram as a discrete python-control system (dt = T), by default with the diagram's
    seed (as a run); between analysis points ``inputs=``/``outputs=`` or the loop transfer at
    ``loop=`` about the operating point ``at`` (s); ``continuous=True``: a purely continuous
    diagram as a continuous nlsys; see :func:`blocks.analysis.export.to_control`."""
    from .analysis.export import to_control as _to_control

    return _to_control(diagram, seed, linear=linear, inputs=inputs, outputs=outputs, loop=loop,
                       at=at, continuous=continuous)


def initial_state(diagram, seed=None):
    """The diagram's state vector after reset and initialisation, by default with the diagram's
    seed (the state a run starts from); see :func:`blocks.analysis.export.initial_state`."""
    from .analysis.export import initial_state as _initial_state

    return _initial_state(diagram, seed)


__all__ = list(_core_all) + ["load_diagram", "library", "to_control", "initial_state"]
