"""Constants of the micro-polar hypoplastic model and settings of the point integrator.

The ten constants of thesis section 2.3.3 (Huang & Bauer 2003 quartz sand as the named
default) are validated on construction and packed into a flat float array for the Numba
kernels, which know nothing of Python objects.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass

import numpy as np

#: Positions in the packed parameter array passed to the kernels.
(P_PHIC, P_HS, P_N, P_EI0, P_ED0, P_EC0, P_ALPHA, P_BETA, P_D50, P_AM, P_HI, P_SINPHI, P_PRMIN,
 P_PCUT) = range(14)
N_PARAMS = 14

HI_OPTIONS = ("thesis", "consistent")


def _require(ok: bool, name: str, message: str) -> None:
    if not ok:
        raise ValueError(f"{name} {message}")


@dataclass(frozen=True)
class HypoplasticParameters:
    """The ten constants of the micro-polar hypoplastic model (thesis section 2.3.3).

    Units: ``phi_c`` in degrees, ``h_s`` in Pa, ``d50`` in m; the others are dimensionless.

    ``hi`` selects the factor h_i of Eq. 2.39:

    * ``"thesis"``: Eq. 2.39 as printed, with (3 + sin phi_c);
    * ``"consistent"``: h_i = 3 a_iso^2 + 1 - sqrt(3) a_iso f_d(e_i) with
      a_iso = sqrt(8/3) sin phi_c / (3 - sin phi_c), i.e. (3 - sin phi_c), which makes
      isotropic compression from e = e_i follow Eq. 2.41 exactly (von Wolffersdorff 1996).

    ``p_min`` (Pa) is a numerical floor, not a constant of the thesis: the barotropy factor
    (-tr(sigma)/h_s)^(1-n) of f_s (Eq. 2.39) is evaluated at a mean pressure of at least
    p_min, which keeps the stiffness finite in nearly stress-free zones (e.g. where a
    soilbag corner leaves the platen). The default 0 is the law exactly as written.

    ``p_cut`` (Pa) is a tension cut-off, also not a constant of the thesis. A cohesionless
    granular material carries no tension, and the rate equations are singular at zero
    stress. With ``p_cut`` > 0, a point whose integration would reach a mean pressure
    below p_cut is put at the apex state sigma = -p_cut 1, mu = 0 (stress-free up to
    p_cut) and stays there while the increment keeps pulling it apart; under compressive
    loading it follows the law again from the apex. The void ratio always follows
    Eq. 2.70. Only the ``rk23`` integrator implements it. The default 0 keeps the law as
    written: reaching tension is the failure status TENSION.
    """

    phi_c: float = 30.0
    h_s: float = 190.0e6
    n: float = 0.4
    e_i0: float = 1.20
    e_d0: float = 0.51
    e_c0: float = 0.82
    alpha: float = 0.11
    beta: float = 1.05
    d50: float = 0.5e-3
    a_m: float = 1.0
    hi: str = "thesis"
    p_min: float = 0.0
    p_cut: float = 0.0

    def __post_init__(self) -> None:
        for name in ("phi_c", "h_s", "n", "e_i0", "e_d0", "e_c0", "alpha", "beta", "d50", "a_m",
                     "p_min", "p_cut"):
            value = getattr(self, name)
            _require(isinstance(value, (int, float)) and math.isfinite(value), name,
                     f"must be a finite number, got {value!r}")
        _require(0.0 < self.phi_c < 90.0, "phi_c", f"must lie in (0, 90) degrees, got {self.phi_c}")
        _require(self.h_s > 0.0, "h_s", f"must be > 0 (Pa), got {self.h_s}")
        _require(0.0 < self.n < 1.0, "n", f"must lie in (0, 1), got {self.n}")
        _require(self.e_d0 > 0.0, "e_d0", f"must be > 0, got {self.e_d0}")
        _require(self.e_d0 < self.e_c0, "e_c0", f"must be > e_d0 = {self.e_d0}, got {self.e_c0}")
        _require(self.e_c0 < self.e_i0, "e_i0", f"must be > e_c0 = {self.e_c0}, got {self.e_i0}")
        _require(0.0 < self.alpha < 0.5, "alpha", f"must lie in (0, 0.5), got {self.alpha}")
        _require(self.beta > 1.0, "beta", f"must be > 1, got {self.beta}")
        _require(self.d50 > 0.0, "d50", f"must be > 0 (m), got {self.d50}")
        _require(self.a_m > 0.0, "a_m", f"must be > 0, got {self.a_m}")
        _require(self.hi in HI_OPTIONS, "hi", f"must be one of {HI_OPTIONS}, got {self.hi!r}")
        _require(self.p_min >= 0.0, "p_min", f"must be >= 0 (Pa), got {self.p_min}")
        _require(self.p_cut >= 0.0, "p_cut", f"must be >= 0 (Pa), got {self.p_cut}")

    @property
    def h_i(self) -> float:
        """Factor h_i of Eq. 2.39 (dimensionless), according to the ``hi`` option."""
        s = math.sin(math.radians(self.phi_c))
        fd_i = ((self.e_i0 - self.e_d0) / (self.e_c0 - self.e_d0)) ** self.alpha
        denom = 3.0 + s if self.hi == "thesis" else 3.0 - s
        return 8.0 * s * s / denom**2 + 1.0 - 2.0 * math.sqrt(2.0) * s / denom * fd_i

    def packed(self) -> np.ndarray:
        """Flat float64 array for the kernels (angle in radians, h_i and sin(phi_c) precomputed)."""
        p = np.empty(N_PARAMS)
        p[P_PHIC] = math.radians(self.phi_c)
        p[P_HS], p[P_N] = self.h_s, self.n
        p[P_EI0], p[P_ED0], p[P_EC0] = self.e_i0, self.e_d0, self.e_c0
        p[P_ALPHA], p[P_BETA] = self.alpha, self.beta
        p[P_D50], p[P_AM] = self.d50, self.a_m
        p[P_HI] = self.h_i
        p[P_SINPHI] = math.sin(p[P_PHIC])
        p[P_PRMIN] = 3.0 * self.p_min / self.h_s
        p[P_PCUT] = self.p_cut
        return p

    def limit_void_ratios(self, trace_sigma):
        """(e_i, e_c, e_d) at the stress trace sigma_kk < 0 (Pa), Eq. 2.41."""
        g = np.exp(-((-np.asarray(trace_sigma, dtype=float) / self.h_s) ** self.n))
        return self.e_i0 * g, self.e_c0 * g, self.e_d0 * g

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict, preset: str = "quartz_sand") -> HypoplasticParameters:
        """The constants of the named ``preset`` (a key of `PRESETS`) with those given in
        ``values`` (field names of this class, units as in the class docstring) put in
        their place; validated as on construction. A ValueError names an unknown preset
        or key, or the first invalid constant."""
        if preset not in PRESETS:
            raise ValueError(f"preset must be one of {list(PRESETS)}, got {preset!r}")
        known = [f.name for f in dataclasses.fields(cls)]
        unknown = [k for k in values if k not in known]
        if unknown:
            raise ValueError(f"{unknown[0]} is not a constant of the law; allowed: {known}")
        return dataclasses.replace(PRESETS[preset], **values)


#: Quartz sand of Huang & Bauer (2003), thesis section 2.3.3.
QUARTZ_SAND = HypoplasticParameters()

#: Karlsruhe sand, the eight constants of the von Wolffersdorff (1996) law as listed for
#: it in the hypoplasticity example of the Tochnog manual (docs/material.md); d50 and
#: a_m are not part of that set and keep the values of the quartz sand.
KARLSRUHE_SAND = HypoplasticParameters(phi_c=30.0, h_s=5800.0e6, n=0.28, e_i0=1.00,
                                       e_d0=0.53, e_c0=0.84, alpha=0.13, beta=1.05)

#: Named parameter sets (``material.preset`` of a scene file).
PRESETS = {"quartz_sand": QUARTZ_SAND, "karlsruhe_sand": KARLSRUHE_SAND}

SCHEMES = ("rk23", "theta")
SCHEME_CODE = {"rk23": 0, "theta": 1}

#: Positions in the packed integrator settings array.
I_SCHEME, I_TOL, I_THETA, I_EPS_TOL, I_NITER, I_EPS_TIME, I_MAX_SUB, I_POLAR, I_ATOL = range(9)
N_SETTINGS = 9


@dataclass(frozen=True)
class IntegratorSettings:
    """Settings of the point integrator.

    scheme   ``"rk23"``: adaptive embedded Bogacki-Shampine 3(2) with relative error
             control ``tol`` on the stress (default, chosen from benchmarks/accuracy);
             ``"theta"``: the thesis generalized theta method with fixed-point iteration
             and sub-stepping by halving (Eq. 2.70-2.74, Fig. 2.5).
    tol      relative local error tolerance of ``rk23`` (dimensionless).
    atol     absolute stress scale of the ``rk23`` error control (Pa): the local error is
             measured against max(||S||, atol), so that states near zero stress (where
             the law is singular) are not driven to ever smaller sub-steps.
    theta, eps_tol, niter, eps_time
             parameters of the theta method (Eq. 2.72-2.74): implicitness, fixed-point
             tolerance, iterations before halving, smallest sub-step as a fraction of the
             increment.
    max_substeps
             hard cap on sub-steps per increment (both schemes); more is a failure.
    polar    ``True``: micro-polar model (Eq. 2.34-2.36); ``False``: non-polar (Eq. 2.44).
    """

    scheme: str = "rk23"
    tol: float = 1.0e-4
    atol: float = 100.0
    theta: float = 0.5
    eps_tol: float = 1.0e-8
    niter: int = 20
    eps_time: float = 1.0e-4
    max_substeps: int = 2000
    polar: bool = True

    def __post_init__(self) -> None:
        _require(self.scheme in SCHEMES, "scheme", f"must be one of {SCHEMES}, got {self.scheme!r}")
        _require(0.0 < self.tol < 1.0, "tol", f"must lie in (0, 1), got {self.tol}")
        _require(self.atol >= 0.0, "atol", f"must be >= 0 (Pa), got {self.atol}")
        _require(0.0 <= self.theta <= 1.0, "theta", f"must lie in [0, 1], got {self.theta}")
        _require(0.0 < self.eps_tol < 1.0, "eps_tol", f"must lie in (0, 1), got {self.eps_tol}")
        _require(int(self.niter) >= 1, "niter", f"must be >= 1, got {self.niter}")
        _require(0.0 < self.eps_time < 1.0, "eps_time", f"must lie in (0, 1), got {self.eps_time}")
        _require(int(self.max_substeps) >= 1, "max_substeps", f"must be >= 1, got {self.max_substeps}")

    def packed(self) -> np.ndarray:
        s = np.empty(N_SETTINGS)
        s[I_SCHEME] = SCHEME_CODE[self.scheme]
        s[I_TOL], s[I_THETA], s[I_EPS_TOL] = self.tol, self.theta, self.eps_tol
        s[I_NITER], s[I_EPS_TIME] = self.niter, self.eps_time
        s[I_MAX_SUB] = self.max_substeps
        s[I_POLAR] = 1.0 if self.polar else 0.0
        s[I_ATOL] = self.atol
        return s
