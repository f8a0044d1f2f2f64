"""Generic blocks: sources, maths, discrete-time memory and python-control LTI systems.
Importing this package registers them."""
from . import discrete, lti, math, sources  # noqa: F401  (registration)
from .discrete import Differencer, Integrator, UnitDelay
from .lti import LTISystem
from .nonlinear import NonlinearSystem
from .math import Demux, Gain, Mux, Saturation, Sum
from .sources import Constant, Inport, Sine, Step

__all__ = ["Constant", "Inport", "Step", "Sine", "Gain", "Sum", "Mux", "Demux", "Saturation",
           "UnitDelay", "Differencer", "Integrator", "LTISystem", "NonlinearSystem"]
