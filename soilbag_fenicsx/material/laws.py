"""Point laws with the one interface the FE layer uses.

Every law declares its material point (`state.Variable`s): ``state_variables`` (here the
stress S (n, 7) and the void ratio e (n,)), ``increments`` (the generalized plane-strain
increment ``dE = [d11, d22, d12, d21, k31, k32]`` (n, 6) and the macro-spin increment dW
(n,)) and ``tangent_blocks`` (the 6x6 tangent of ``[s11, s22, s12, s21, m31, m32]`` with
respect to dE and their derivative with respect to dW). ``integrate(state, dE, dW,
tangent)`` takes the state as a dict of those names and returns a `PointUpdate` (its
``state`` the end state by the same names); ``describe_point(state, i)`` is the law's
own words for a point in a failure message. The FE layer knows nothing else of the law.

* `HypoplasticLaw`: the micro-polar (or non-polar) hypoplastic kernel of this package.
* `LinearCosseratElastic`: isotropic linear Cosserat elasticity in rate form, used to
  verify the FE layer against closed-form solutions; `LinearCosseratElastic.fluid` is the
  nearly incompressible, nearly shear-free variant (a "fluid-filled" bag).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .hypoplastic import rotate_states
from .parameters import QUARTZ_SAND, HypoplasticParameters, IntegratorSettings
from .point_update import PLANE_STRAIN_INDEX, PointUpdate, update_plane_strain
from .state import SPIN_INCREMENT, SPIN_TANGENT, STRAIN_INCREMENT, STRESS, TANGENT, VOID_RATIO


class StressVoidRatioLaw:
    """The material point of the laws here: stress and void ratio (see module docstring).
    A subclass provides ``update(S, e, dE, dW, tangent, schedule) -> PointUpdate``."""

    state_variables = (STRESS, VOID_RATIO)
    increments = (STRAIN_INCREMENT, SPIN_INCREMENT)
    tangent_blocks = (TANGENT, SPIN_TANGENT)

    def integrate(self, state: dict, dE, dW, tangent=True, schedule=None) -> PointUpdate:
        """The update from the committed ``state`` ({"stress", "void_ratio"}).
        ``schedule``: the result's ``schedule`` of an earlier update from the same state
        (a law whose update has none ignores it, and returns None)."""
        return self.update(state["stress"], state["void_ratio"], dE, dW, tangent, schedule)

    @staticmethod
    def describe_point(state: dict, i: int) -> str:
        """The committed state of point ``i`` for a failure message."""
        return f"S = {np.round(state['stress'][i], 1)}, e = {state['void_ratio'][i]:.4f}"


@dataclass(frozen=True)
class HypoplasticLaw(StressVoidRatioLaw):
    """Micro-polar hypoplasticity (Eq. 2.34-2.36) or its non-polar form (Eq. 2.44)."""

    params: HypoplasticParameters = QUARTZ_SAND
    settings: IntegratorSettings = field(default_factory=IntegratorSettings)

    @property
    def micropolar(self) -> bool:
        """True if the law needs the Cosserat rotation (the FE layer adds omega)."""
        return self.settings.polar

    def update(self, S, e, dE, dW, tangent=True, schedule=None) -> PointUpdate:
        return update_plane_strain(S, e, dE, dW, self.params, self.settings, tangent,
                                   schedule)


def _rotate(S, dW):
    out = np.empty_like(S)
    rotate_states(np.ascontiguousarray(S), np.ascontiguousarray(dW, dtype=float), out)
    return out


@dataclass(frozen=True)
class LinearCosseratElastic(StressVoidRatioLaw):
    """Isotropic linear Cosserat elasticity in objective rate form (plane strain).

    ds_ij = lam dtr(eps) delta_ij + (G + Gc) d eps_ij + (G - Gc) d eps_ji  (in-plane and 33)
    dm_3j = B dk_3j
    with the Lame constant ``lam`` (Pa), shear modulus ``G`` (Pa), Cosserat couple modulus
    ``Gc`` (Pa) and bending modulus ``B`` (N). The void ratio is carried along by Eq. 2.70.
    """

    lam: float
    G: float
    Gc: float
    B: float
    micropolar: bool = True   # False: classical continuum (Gc and B unused)

    def __post_init__(self):
        for name in ("G", "Gc", "B"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.lam + 2.0 * self.G / 3.0 > 0:
            raise ValueError(f"lam must exceed -2G/3 (positive bulk modulus), got {self.lam}")

    @classmethod
    def fluid(cls, bulk: float, shear_ratio: float = 1.0e-6, length: float = 1.0e-3,
              micropolar: bool = True):
        """Nearly incompressible, nearly shear-free law: G = shear_ratio * bulk, Gc = G,
        B = G * length^2; ``bulk`` in Pa."""
        G = shear_ratio * bulk
        return cls(lam=bulk - 2.0 * G / 3.0, G=G, Gc=G, B=G * length**2,
                   micropolar=micropolar)

    @property
    def tangent(self) -> np.ndarray:
        """Constant 6x6 matrix d[s11, s22, s12, s21, m31, m32]/d[d11, d22, d12, d21, k31, k32]."""
        lam, G, Gc = self.lam, self.G, self.Gc
        C = np.zeros((6, 6))
        C[:2, :2] = lam
        C[0, 0] += 2.0 * G
        C[1, 1] += 2.0 * G
        if not self.micropolar:
            Gc = 0.0
        C[2, 2] = C[3, 3] = G + Gc
        C[2, 3] = C[3, 2] = G - Gc
        C[4, 4] = C[5, 5] = self.B if self.micropolar else 0.0
        return C

    def update(self, S, e, dE, dW, tangent=True, schedule=None) -> PointUpdate:
        S = np.atleast_2d(S)
        dE = np.atleast_2d(dE)
        n = S.shape[0]
        dW = np.broadcast_to(np.asarray(dW, float), (n,))
        C = self.tangent
        S_new = _rotate(S, dW)
        S_new[:, PLANE_STRAIN_INDEX] += dE @ C.T
        S_new[:, 2] += self.lam * (dE[:, 0] + dE[:, 1])
        e_new = (1.0 + np.asarray(e)) * np.exp(dE[:, 0] + dE[:, 1]) - 1.0
        C_out = Cw = None
        if tangent:
            C_out = np.broadcast_to(C, (n, 6, 6)).copy()
            h = 1.0e-6
            Cw = ((_rotate(S, dW + h) - _rotate(S, dW - h)) / (2 * h))[:, PLANE_STRAIN_INDEX]
        ok = np.zeros(n, dtype=np.int64)
        return PointUpdate(S_new, e_new, C_out, Cw, ok, np.ones(n, dtype=np.int64),
                           np.zeros(n, dtype=np.int8))
