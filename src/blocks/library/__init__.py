"""Generic blocks: sources and signals, maths and nonlinearities, discrete-time memory and
delays, python-control LTI systems, a subsystem's ports and Python callables. Importing this
package registers them."""
from . import (arithmetic, delays, discrete, function, lti, math, nlsys, nonlinear,  # noqa: F401
               ports, signals, sources)  # (registration)
from .arithmetic import Abs, MinMax, Product
from .delays import TransportDelay
from .discrete import Differencer, Integrator, UnitDelay
from .function import Function
from .lti import LTISystem
from .nlsys import NonlinearSystem
from .math import Demux, Gain, Mux, Saturation, Sum
from .nonlinear import DeadZone, Lookup1D, Quantizer, RateLimiter, Switch
from .ports import Outport
from .signals import Clock, Noise, Pulse, Ramp, SquareWave, Table
from .sources import Constant, Inport, Sine, Step

__all__ = ["Constant", "Inport", "Outport", "Step", "Sine", "Gain", "Sum", "Mux", "Demux",
           "Saturation", "UnitDelay", "Differencer", "Integrator", "LTISystem", "NonlinearSystem",
           "Product", "Abs", "MinMax", "Switch", "DeadZone", "Quantizer", "RateLimiter",
           "Lookup1D", "Clock", "Ramp", "Pulse", "SquareWave", "Table", "Noise",
           "TransportDelay", "Function"]
