"""Central-difference Jacobian of a SNES residual, for comparisons with the assembled one."""

import numpy as np


def central_difference_jacobian(snes, x, b, x0, step):
    """Dense dF/dx at x0 by central differences; ``step(j)`` is the step of entry j."""
    n = x0.size
    Jfd = np.zeros((n, n))
    for j in range(n):
        h = step(j)
        for sgn in (1, -1):
            xp = x0.copy()
            xp[j] += sgn * h
            x.setArray(xp)
            snes.computeFunction(x, b)
            Jfd[:, j] += sgn * b.getArray() / (2 * h)
    return Jfd
