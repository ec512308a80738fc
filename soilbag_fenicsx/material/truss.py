"""Elastic-ideally plastic bag (truss) law, thesis Eq. 4.8 and 4.10; no dolfinx here.

In plane strain with unit depth the bag force per metre is T = sigma_bag * t with

    eps = (L - L_free) / L_free                       (engineering strain, Eq. 4.8)
    sigma_bag = min(max(E (eps - eps_p), 0), sigma_limit)   (no compression, Eq. 4.10)
    t = t0 L_free / L  if the cross section is updated (incompressible membrane,
                        thesis section 4.2), else t = t0 (the analytical models)

where L is the current length of the bag (piece), L_free its stress-free length and eps_p
the plastic strain (history, grows only while sigma_bag sits at sigma_limit). E is the
plane-strain modulus of the thesis (Eq. 4.9). The same function evaluates numpy arrays and
UFL expressions: pass the matching ``maximum`` and ``minimum``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BagParameters:
    """Bag constants of the thesis (section 4.2): E = 533 MPa, t = 0.3 mm, 70 MPa."""

    E: float = 533.0e6            # Pa, plane-strain modulus
    t: float = 0.3e-3             # m, initial thickness
    sigma_limit: float = 70.0e6   # Pa
    update_section: bool = True   # incompressible cross-section update (FE model)

    def __post_init__(self):
        for name in ("E", "t", "sigma_limit"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")

    @property
    def T_limit(self) -> float:
        """Limit force per metre depth (N/m), Eq. 4.10 with the initial thickness."""
        return self.sigma_limit * self.t

    def stress(self, L, L_free, eps_p, maximum=np.maximum, minimum=np.minimum):
        """sigma_bag (Pa) at length L (m)."""
        elastic = self.elastic_stress(L, L_free, eps_p, maximum)
        return minimum(elastic, self.sigma_limit + 0.0 * elastic)

    def elastic_stress(self, L, L_free, eps_p, maximum=np.maximum):
        """sigma_bag (Pa) at length L (m) on the elastic branch, E (eps - eps_p) >= 0,
        without the limit. With the updated section the tension of the capped law,
        sigma_limit t0 L_free / L beyond the yield strain, falls as the piece stretches:
        T(L) has two branches below its peak (elastic, and yielded and stretched further),
        and a solver of a piece that has not yielded is to stay on the first."""
        trial = self.E * ((L - L_free) / L_free - eps_p)
        return maximum(trial, 0.0 * trial)

    def thickness(self, L, L_free):
        return self.t * L_free / L if self.update_section else self.t + 0.0 * L

    def tension(self, L, L_free, eps_p, maximum=np.maximum, minimum=np.minimum):
        """T = sigma_bag t (N/m)."""
        return self.stress(L, L_free, eps_p, maximum, minimum) * self.thickness(L, L_free)

    def free_length(self, L, T):
        """Stress-free length that gives the tension T (N/m, elastic) at length L (m)."""
        s = T / (self.E * self.t)
        return L * (1.0 - s) if self.update_section else L / (1.0 + s)

    def plastic_strain(self, L, L_free, eps_p):
        """History update after a converged increment: eps_p grows when the trial stress
        exceeds sigma_limit (elastic-ideally plastic), never decreases."""
        eps = (L - L_free) / L_free
        return np.maximum(eps_p, eps - self.sigma_limit / self.E)
