"""Linear analysis of diagrams with python-control: diagrams as python-control systems
(``to_control``, ``initial_state``) and the linearisation of the scheduler's one-step map, for
any diagram; further sections of ``blocks analyze`` are registered by the packages that know
the diagrams they apply to (:mod:`.sections`; the Jung & Hsia study registers the paper's).
The maths here returns numbers; ``report`` and ``figures`` turn them into files."""
from .export import initial_state, to_control

__all__ = ["to_control", "initial_state"]
