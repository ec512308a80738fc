"""Python entry points of the vectorized hypoplastic point update.

Two layouts of the increment are offered:

* `update`: the full increment ``D = [d11, d22, d33, d12, d21, k31, k32]`` and the 7x7
  tangent, used by the element tests (which prescribe or solve for d33);
* `update_plane_strain`: the generalized plane-strain increment of the weak form
  ``dE = [d11, d22, d12, d21, k31, k32]`` (d33 = 0) and the 6x6 tangent of the six stress
  components that enter it, ``[s11, s22, s12, s21, m31, m32]``; used by the FE layer.

Strains are dimensionless, curvatures in 1/m, stresses in Pa, couple stresses in N/m,
the macro-spin increment dW = W12 dt in rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .hypoplastic import BELOW_ED_FAR, STATUS_MESSAGES
from .integrators import SCHEDULE_LEN, update_points
from .parameters import QUARTZ_SAND, HypoplasticParameters, IntegratorSettings
from .state import STRESS, VOID_RATIO

#: Rows/columns of the 7-component layout that enter the plane-strain weak form.
PLANE_STRAIN_INDEX = np.array([0, 1, 3, 4, 5, 6], dtype=np.int64)
#: All seven.
FULL_INDEX = np.arange(7, dtype=np.int64)


@dataclass
class PointUpdate:
    """Result of a vectorized point update (n points).

    S (n, 7) stress state at the end of the increment, e (n,) void ratio,
    C (n, k, k) consistent tangent dS/dD (None if not requested), C_spin (n, k) dS/d(dW),
    status (n,) int codes of `hypoplastic.STATUS_MESSAGES`, substeps (n,) sub-steps used,
    below_e_d (n,) int8: 0, or the flag of a state denser than e_d(p) (Eq. 2.41) at which
    the increment evaluated the law with f_d = 0 (Eq. 2.40, tension cut-off on):
    `hypoplastic.BELOW_ED_NEAR_APEX` (mean pressure up to DENSE_CUTOFF_FACTOR p_cut) or
    `hypoplastic.BELOW_ED_FAR` (beyond: counted and reported by a run).
    schedule (n, `integrators.SCHEDULE_LEN`) float32: the rk23 sub-step schedule each
    point used (row [m, D_ref (7), h_1, ..., h_m]: the sub-step sizes and the increment
    they were adapted to; m = 0: none kept), to be passed back to the next
    update of the same increment (`update`), or None.
    """

    S: np.ndarray
    e: np.ndarray
    C: np.ndarray | None
    C_spin: np.ndarray | None
    status: np.ndarray
    substeps: np.ndarray
    below_e_d: np.ndarray
    schedule: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return bool(np.all(self.status == 0))

    @property
    def state(self) -> dict:
        """The end state by the names of `state.STRESS` and `state.VOID_RATIO`."""
        return {STRESS.name: self.S, VOID_RATIO.name: self.e}

    @property
    def n_below_e_d(self) -> int:
        """Number of points flagged in ``below_e_d`` (either flag)."""
        return int(np.count_nonzero(self.below_e_d))

    @property
    def n_below_e_d_far(self) -> int:
        """Number of points evaluated below e_d beyond DENSE_CUTOFF_FACTOR p_cut."""
        return int(np.count_nonzero(self.below_e_d == BELOW_ED_FAR))

    def failures(self) -> list[tuple[int, str]]:
        """(point index, message) of every failed point."""
        return [(int(i), STATUS_MESSAGES[int(self.status[i])]) for i in np.flatnonzero(self.status)]


def _as_points(a, ncols, name):
    arr = np.ascontiguousarray(np.atleast_2d(np.asarray(a, dtype=float)))
    if arr.ndim != 2 or arr.shape[1] != ncols:
        raise ValueError(f"{name} must have shape (n, {ncols}), got {np.shape(a)}")
    return arr


def update(S, e, D, dW=0.0, params: HypoplasticParameters = QUARTZ_SAND,
           settings: IntegratorSettings = IntegratorSettings(), tangent: bool = True,
           schedule: np.ndarray | None = None) -> PointUpdate:
    """Integrate Eq. 2.34-2.36 (polar) or Eq. 2.44 (non-polar) over one increment.

    S (n, 7) = [s11, s22, s33, s12, s21, m31, m32] (Pa, N/m), e (n,),
    D (n, 7) = [d11, d22, d33, d12, d21, k31, k32] (-, 1/m), dW scalar or (n,) (rad).
    ``schedule``: the ``schedule`` of an earlier update of the same increment from the
    same state (rk23): each point whose D lies within `integrators.SCHEDULE_REACH` of the
    D its schedule was adapted to follows those sub-step sizes while they meet the
    tolerance (to `integrators.SCHEDULE_SLACK` tol), so that the update is smooth in D
    there; the other points, and None, adapt their sub-steps.
    """
    return _update(S, _as_points(D, 7, "D"), e, dW, params, settings, tangent, schedule,
                   FULL_INDEX)


def _update(S, D, e, dW, params, settings, tangent, schedule, index):
    """`update` with the tangent of the components ``index`` of S and D only."""
    if params.p_cut > 0.0 and settings.scheme != "rk23":
        raise ValueError(f"p_cut (tension cut-off) needs scheme 'rk23', got {settings.scheme!r}")
    S = _as_points(S, 7, "S")
    n = S.shape[0]
    if D.shape[0] != n:
        raise ValueError(f"D has {D.shape[0]} points but S has {n}")
    e = np.ascontiguousarray(np.broadcast_to(np.asarray(e, dtype=float), (n,)))
    dW = np.ascontiguousarray(np.broadcast_to(np.asarray(dW, dtype=float), (n,)))
    k = index.size
    S_out = np.empty_like(S)
    e_out = np.empty(n)
    C = np.empty((n, k, k)) if tangent else np.empty((n, 0, 0))
    cw = np.empty((n, k)) if tangent else np.empty((n, 0))
    status = np.empty(n, dtype=np.int64)
    nsub = np.empty(n, dtype=np.int64)
    below_e_d = np.empty(n, dtype=np.int8)
    if schedule is None:
        sched = np.zeros((n, SCHEDULE_LEN), dtype=np.float32)
    else:
        if np.shape(schedule) != (n, SCHEDULE_LEN):
            raise ValueError(f"schedule must have shape ({n}, {SCHEDULE_LEN}), "
                             f"got {np.shape(schedule)}")
        sched = np.array(schedule, dtype=np.float32)
    update_points(S, e, D, dW, params.packed(), settings.packed(), tangent,
                  S_out, e_out, C, cw, status, nsub, below_e_d, sched, schedule is not None,
                  index)
    return PointUpdate(S_out, e_out, C if tangent else None, cw if tangent else None,
                       status, nsub, below_e_d, sched)


def update_plane_strain(S, e, dE, dW=0.0, params: HypoplasticParameters = QUARTZ_SAND,
                        settings: IntegratorSettings = IntegratorSettings(),
                        tangent: bool = True, schedule: np.ndarray | None = None) -> PointUpdate:
    """Plane-strain update for the FE layer: dE (n, 6) = [d11, d22, d12, d21, k31, k32].

    Returns the full 7-component end state S but the 6x6 tangent d[s11, s22, s12, s21,
    m31, m32]/d dE and the 6-vector of their derivatives with respect to dW.
    """
    dE = _as_points(dE, 6, "dE")
    D = np.zeros((dE.shape[0], 7))
    D[:, PLANE_STRAIN_INDEX] = dE
    return _update(S, D, e, dW, params, settings, tangent, schedule, PLANE_STRAIN_INDEX)
