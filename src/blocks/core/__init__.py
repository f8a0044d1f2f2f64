"""Core of blocks: the block contract, diagrams, the scheduler and results. Knows nothing of
robots or neural networks, nor of any engine but numpy: engines register themselves
(:mod:`blocks.core.engines`)."""
from .block import ALL_INPUTS, Block, Context
from .registry import REGISTRY, register
from . import ops
from .builder import DiagramBuilder, build
from .diagram import Diagram
from .engines import implementation
from .errors import (BlocksError, DiagramError, DivergenceError, RunStopped, RunTerminated,
                     SimulationError, SourceLocation)
from .params import REQUIRED, Param, ParamError, positive_vector
from .results import Results
from .simulator import Simulator, simulate

__all__ = ["ALL_INPUTS", "REGISTRY", "Block", "Context", "register", "Diagram", "DiagramBuilder",
           "build", "BlocksError", "DiagramError", "DivergenceError", "RunStopped", "RunTerminated",
           "SimulationError",
           "SourceLocation", "REQUIRED", "Param", "ParamError", "Results", "Simulator",
           "simulate", "implementation", "ops"]
