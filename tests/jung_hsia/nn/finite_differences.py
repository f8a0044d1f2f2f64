"""Central finite differences shared by the NN tests."""
import numpy as np


def central_diff(fun, W, h=1e-6):
    """∂fun/∂W by central differences, one entry of W (modified in place, then restored) at a time."""
    grad = np.empty_like(W)
    for idx in np.ndindex(W.shape):
        saved = W[idx]
        W[idx] = saved + h
        fp = fun()
        W[idx] = saved - h
        fm = fun()
        W[idx] = saved
        grad[idx] = (fp - fm) / (2 * h)
    return grad
