"""The true/nominal arm model from a block's parameters, with errors naming the parameter."""
from __future__ import annotations

import numpy as np

from ..robot import puma560_true


def arm_model(block, payload_mass, payload_point=None, coulomb=0.0, viscous=0.0):
    """puma560_true(...) for ``block``; a bad value raises the block's located DiagramError
    on the parameter at fault (not a bare ValueError, nor another parameter's name)."""
    kwargs = {"coulomb": coulomb, "viscous": viscous}
    if payload_point is not None:
        kwargs["payload_point"] = payload_point
    try:
        return puma560_true(payload_mass, **kwargs)
    except ValueError as exc:
        message = str(exc)
        culprit = next((name for name in ("payload_point", "coulomb", "viscous") if name in message), None)
        if culprit is None:  # "friction coefficients must be non-negative" names neither
            culprit = "coulomb" if np.any(np.asarray(coulomb, dtype=float) < 0) else "viscous"
        raise block.param_error(culprit, message) from None
