"""Linear analysis of diagrams with python-control: diagrams as python-control systems
(``to_control``, ``initial_state``), linearisation of the scheduler's one-step map, the ideal
error dynamics of eq. 5, the sampled computed-torque loop, and the learning loop's η limit.
The maths here returns numbers; ``report`` and ``figures`` turn them into files."""
from .export import initial_state, to_control

__all__ = ["to_control", "initial_state"]
