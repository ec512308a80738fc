"""The state of a law at the quadrature points: one object owns it.

`MaterialPoints` keeps, for every state variable the law declares
(``law.state_variables``, `soilbag_fenicsx.material.state.Variable`), the committed array
(the end of the last converged increment) and the trial array (the last successful
evaluation at a Newton iterate), and the increment [dE, dW] of the last commit. It
evaluates the law (`update`), and commits or reverts the trial state. Output and
checkpoint read the state through the declared names, so a law with other internal
variables needs no change here. Arrays hold the owned quadrature points in the order of
`quadrature.QuadratureRule`: (n,) for a one-component variable, (n, size) otherwise.
"""

from __future__ import annotations

import numpy as np


def _shaped(values, n: int, size: int) -> np.ndarray:
    """A new (n,) or (n, size) float array of ``values``: n * size entries in point order,
    or a scalar or one row broadcast to every point."""
    shape = (n, size) if size > 1 else (n,)
    arr = np.asarray(values, dtype=float)
    if arr.size == n * size:
        return arr.reshape(shape).copy()
    return np.array(np.broadcast_to(arr, shape))


class MaterialPoints:
    """Committed and trial state of ``law`` at ``n`` points.

    law      a law with ``state_variables``, ``integrate(state, dE, dW, tangent)`` and
             ``describe_point(state, i)`` (`soilbag_fenicsx.material.laws`)
    n        number of points
    initial  {name: array or scalar} of the initial state; a variable left out starts at
             its declared ``initial`` value
    reuse_schedule
             pass the sub-step schedule of the law's first successful update of an
             increment (and after it of the last) back to the next update of the same
             increment (`material.point_update.update`): the update is then smooth in the
             Newton iterate while the schedule meets the tolerance, so Newton converges
             as on a smooth residual instead of meeting the jumps of a schedule that
             re-adapts at every iterate. Forgotten at commit and revert.
    """

    def __init__(self, law, n: int, initial: dict, reuse_schedule: bool = True):
        self.law = law
        self.variables = {v.name: v for v in law.state_variables}
        unknown = set(initial) - set(self.variables)
        if unknown:
            raise ValueError(f"{sorted(unknown)} are not state variables of the law "
                             f"(it declares {sorted(self.variables)})")
        self.n = n
        self.committed = {name: _shaped(initial.get(name, v.initial), n, v.size)
                          for name, v in self.variables.items()}
        self.trial = {k: a.copy() for k, a in self.committed.items()}
        self.last_increment = None   # [dE, dW] (n, 7) of the last committed increment
        self._trial_increment = None
        self.reuse_schedule = reuse_schedule
        self._schedule = None   # the law's sub-step schedule within the increment

    def update(self, increment, tangent):
        """Evaluate the law from the committed state for the increment [dE, dW] (n, 7):
        dE (n, 6) and dW (n,); on success the end state becomes the trial state. Returns
        the law's result (its ``ok``, ``failures()``, tangent blocks)."""
        res = self.law.integrate(self.committed, np.ascontiguousarray(increment[:, :6]),
                                 np.ascontiguousarray(increment[:, 6]), tangent=tangent,
                                 schedule=self._schedule)
        if res.ok:
            self.trial = res.state
            self._trial_increment = increment
            if self.reuse_schedule:
                self._schedule = res.schedule
        return res

    def failure_message(self, res, increment, rank: int) -> str:
        """The first failed point of ``res`` in the law's words, with its increment (the
        points of MPI rank ``rank``)."""
        fails = res.failures()
        i, msg = fails[0]
        return (f"{msg} at quadrature point {i} (rank {rank}, {len(fails)} points failed; "
                f"{self.law.describe_point(self.committed, i)}, increment = {increment[i]})")

    def commit(self):
        """The trial state becomes the committed state."""
        self.committed = {k: np.array(a, dtype=float, copy=True) for k, a in self.trial.items()}
        self.last_increment = self._trial_increment
        self._schedule = None

    def revert(self):
        """Forget the trial state (the next update starts from the committed one)."""
        self.trial = {k: a.copy() for k, a in self.committed.items()}
        self._trial_increment = None
        self._schedule = None

    # ----- checkpoint --------------------------------------------------------------------
    def arrays(self) -> dict:
        """The committed state and the last increment as (n, k) arrays by name."""
        out = {name: a.reshape(self.n, -1) for name, a in self.committed.items()}
        if self.last_increment is not None:
            out["last_increment"] = self.last_increment
        return out

    def load(self, arrays: dict) -> None:
        """Set the committed state from `arrays` (as given by `arrays`); trial = committed."""
        missing = [name for name in self.variables if name not in arrays]
        if missing:
            raise ValueError(f"the saved state lacks the law's variables {missing}")
        self.committed = {name: _shaped(arrays[name], self.n, v.size)
                          for name, v in self.variables.items()}
        inc = arrays.get("last_increment")
        self.last_increment = None if inc is None else np.array(inc, dtype=float)
        self.revert()
