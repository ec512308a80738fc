"""β-distributed random initial void ratio (thesis section 4.2.4, Eq. 4.40-4.47).

No dolfinx here: the distribution, its density and cumulative curves (Fig. 4.38) and the
inverse-CDF sampling of a whole global array; `soilbag_fenicsx.fem.random_field` maps the
draws onto mesh cells.

Density (Eq. 4.42), for a <= e <= b (0 outside)::

    f(e) = (e - a)^(p-1) (b - e)^(q-1) / [B(p, q) (b - a)^(p+q-1)]

with B(p, q) the β-function (Eq. 4.44) and, for the mean e_m and the variance s = d^2
(Eq. 4.43)::

    p = (e_m - a)/(b - a) [(e_m - a)(b - e_m)/s - 1],
    q = (b - e_m)/(b - a) [(e_m - a)(b - e_m)/s - 1],

so p, q > 0 requires a < e_m < b and s < (e_m - a)(b - e_m). This is the β(p, q)
distribution scaled to [a, b] (`scipy.stats.beta(p, q, loc=a, scale=b - a)`), whose mean
and variance are exactly e_m and s. Sampling (Eq. 4.46-4.47): a uniform x in [0, 1) is
mapped to e = F^-1(x), with F the cumulative distribution of Eq. 4.45.

Bounds: the thesis takes a = e_d0 and b = e_i0, the limit void ratios at zero pressure
(the pressure dependence of Eq. 2.41 is ignored for the bounds). Under the initial
pressure the limits e_d, e_i of Eq. 2.41 are slightly lower; e.g. e_i(10 kPa) = 1.1999
for quartz sand, far above any draw of the thesis case.

What "d = 1.3 %" means: the thesis gives a mean e_m0 = 0.6 and "a standard deviation of
1.3 %", and states that the initial field then lies between 0.5812 and 0.6205. We read
1.3 % as relative to the mean (a coefficient of variation): d = 0.013 e_m = 0.0078. For
quartz sand (a = 0.51, b = 1.20) this gives p = 115.6, q = 770.9; the median extremes of
100 draws are 0.582 and 0.621, the thesis range. The absolute reading d = 0.013 gives
0.571-0.636 already for 100 draws and wider for more, so it does not fit the stated range.
(With the number of cells of a fine mesh, ~10^4, even d = 0.0078 gives 0.573-0.632: the
thesis range fits ~100 independent values, which the thesis does not explain.)
`BetaVoidRatio.from_relative_std` builds the distribution from this reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from .parameters import QUARTZ_SAND, HypoplasticParameters


@dataclass(frozen=True)
class BetaVoidRatio:
    """β-distribution of the void ratio on [a, b] with mean e_m and standard deviation d
    (all dimensionless void ratios; Eq. 4.42-4.44). Raises ValueError naming the
    parameter if d <= 0, if e_m is not inside (a, b), or if s = d^2 >= (e_m - a)(b - e_m)
    (then p or q of Eq. 4.43 would not be positive)."""

    e_m: float
    d: float
    a: float = QUARTZ_SAND.e_d0
    b: float = QUARTZ_SAND.e_i0

    def __post_init__(self) -> None:
        for name in ("e_m", "d", "a", "b"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        if not self.a < self.b:
            raise ValueError(f"b must be > a = {self.a}, got {self.b}")
        if not self.a < self.e_m < self.b:
            raise ValueError(f"e_m must lie in (a, b) = ({self.a}, {self.b}), got {self.e_m}")
        if not self.d > 0:
            raise ValueError(f"d must be > 0 (standard deviation), got {self.d}")
        s_max = (self.e_m - self.a) * (self.b - self.e_m)
        if not self.s < s_max:
            raise ValueError(f"d: the variance s = d^2 = {self.s:.6g} must be < (e_m - a)"
                             f"(b - e_m) = {s_max:.6g} (Eq. 4.43: p, q > 0), got d = {self.d}")

    @classmethod
    def from_parameters(cls, e_m: float, d: float,
                        params: HypoplasticParameters = QUARTZ_SAND) -> BetaVoidRatio:
        """Bounds a = e_d0, b = e_i0 of ``params`` (zero-pressure limits, section 4.2.4)."""
        return cls(e_m, d, params.e_d0, params.e_i0)

    @classmethod
    def from_relative_std(cls, e_m: float, relative_std: float,
                          params: HypoplasticParameters = QUARTZ_SAND) -> BetaVoidRatio:
        """d = relative_std * e_m: the reading of the thesis's "standard deviation of
        1.3 %" (relative_std = 0.013, see the module docstring)."""
        return cls.from_parameters(e_m, relative_std * e_m, params)

    @property
    def s(self) -> float:
        """Variance s = d^2 (Eq. 4.43)."""
        return self.d * self.d

    @property
    def pq(self) -> tuple[float, float]:
        """Shape parameters (p, q) of Eq. 4.43."""
        a, b, m = self.a, self.b, self.e_m
        k = (m - a) * (b - m) / self.s - 1.0
        return (m - a) / (b - a) * k, (b - m) / (b - a) * k

    @property
    def frozen(self):
        """The scipy.stats frozen β distribution on [a, b]."""
        p, q = self.pq
        return stats.beta(p, q, loc=self.a, scale=self.b - self.a)

    def pdf(self, e):
        """Density f(e) of Eq. 4.42 (0 outside [a, b])."""
        return self.frozen.pdf(e)

    def cdf(self, e):
        """Cumulative distribution F(e) of Eq. 4.45."""
        return self.frozen.cdf(e)

    def ppf(self, x):
        """Inverse F^-1(x) (Eq. 4.47) of uniform values x in [0, 1]."""
        return self.frozen.ppf(x)

    def sample(self, n: int, seed: int) -> np.ndarray:
        """n void ratios by the transformation method (Eq. 4.46-4.47): x uniform in [0, 1)
        from numpy's PCG64 generator seeded with ``seed``, e = F^-1(x). Value i depends
        on (seed, i) only: the first k values of sample(n, seed) are sample(k, seed)."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise ValueError(f"n must be a non-negative integer, got {n!r}")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        x = np.random.default_rng(int(seed)).random(int(n))
        return self.ppf(x)
