"""Homogeneous element tests driven straight on the hypoplastic point kernel (chapter 2).

Axes: x2 is the axial (vertical) direction, x1 the in-plane lateral one, x3 out of plane.
Each test prescribes a loading strain increment per step and solves, by Newton on the
consistent tangent of the kernel, for the free strain components that keep the stated
stress components at their targets:

================  ==========================  ===========================================
test              prescribed                  solved for (condition)
================  ==========================  ===========================================
``isotropic``     d11 = d22 = d33 = -d        -
``oedometer``     d22 = -d, d11 = d33 = 0     -
``triaxial``      d22 = -d                    d11, d33 (s11 = s33 = -p0), drained
``biaxial``       d22 = -d, d33 = 0           d11 (s11 = -p0), plane strain
``simple_shear``  du1/dx2 = d, d11 = d33 = 0  d22 (s22 = -p0); polar: omega (s12 = s21)
================  ==========================  ===========================================

``strain`` is the total loading strain, positive in compression (axial shortening; the
shear strain gamma for simple shear). All tests start from the isotropic state
s11 = s22 = s33 = -p0 (Pa) and void ratio e0, without couple stresses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .material import QUARTZ_SAND, STATUS_MESSAGES, HypoplasticParameters, IntegratorSettings
from .material.point_update import update

TESTS = ("isotropic", "oedometer", "triaxial", "biaxial", "simple_shear")


@dataclass(frozen=True)
class _Control:
    """D = d * load + A @ x, spin = d * spin_load; conditions S[rows] = targets."""

    load: np.ndarray        # (7,) increment per unit loading strain
    spin_load: float        # macro spin per unit loading strain
    A: np.ndarray           # (7, m) how the unknowns enter D
    rows: np.ndarray        # (m,) stress components held fixed
    guess: np.ndarray | None = None   # first Newton guess of the unknowns per unit strain


def _control(test: str, polar: bool) -> _Control:
    z = np.zeros
    if test == "isotropic":
        return _Control(np.array([-1, -1, -1, 0, 0, 0, 0.0]), 0.0, z((7, 0)), z(0, int))
    if test == "oedometer":
        return _Control(np.array([0, -1, 0, 0, 0, 0, 0.0]), 0.0, z((7, 0)), z(0, int))
    if test == "triaxial":
        A = z((7, 2))
        A[0, 0] = A[2, 1] = 1.0
        return _Control(np.array([0, -1, 0, 0, 0, 0, 0.0]), 0.0, A, np.array([0, 2]))
    if test == "biaxial":
        A = z((7, 1))
        A[0, 0] = 1.0
        return _Control(np.array([0, -1, 0, 0, 0, 0, 0.0]), 0.0, A, np.array([0]))
    if test == "simple_shear":
        # u1 = gamma x2: du1/dx2 = gamma, spin W12 = gamma/2. Cosserat strains
        # d12 = du1/dx2 + omega, d21 = du2/dx1 - omega (Eq. 2.13).
        if polar:
            A = z((7, 2))
            A[1, 0] = 1.0
            A[3, 1], A[4, 1] = 1.0, -1.0
            # omega = -gamma/2 makes the Cosserat strain symmetric: the exact first step
            return _Control(np.array([0, 0, 0, 1, 0, 0, 0.0]), 0.5, A, np.array([1, 3]),
                            np.array([0.0, -0.5]))
        A = z((7, 1))
        A[1, 0] = 1.0
        return _Control(np.array([0, 0, 0, 0.5, 0.5, 0, 0.0]), 0.5, A, np.array([1]))
    raise ValueError(f"test must be one of {TESTS}, got {test!r}")


@dataclass
class ElementTestRecord:
    """History of an element test (n_steps + 1 rows; row 0 is the initial state).

    strain   loading strain (axial shortening or shear strain gamma), positive
    S        (n, 7) [s11, s22, s33, s12, s21, m31, m32] in Pa (N/m for m)
    e        void ratio
    eps_v    volumetric strain (sum of logarithmic increments, negative = compaction)
    phi_m    mobilized friction angle in degrees, sin(phi_m) = (s_max - s_min)/(s_max + s_min)
             of the principal values of the symmetric part of sigma (compression magnitudes)
    iterations  Newton iterations of the mixed control per step
    """

    test: str
    polar: bool
    strain: np.ndarray
    S: np.ndarray
    e: np.ndarray
    eps_v: np.ndarray
    phi_m: np.ndarray
    iterations: np.ndarray

    @property
    def peak_phi_m(self) -> float:
        return float(np.max(self.phi_m))

    @property
    def p(self) -> np.ndarray:
        """Mean pressure -tr(sigma)/3 (Pa)."""
        return -(self.S[:, 0] + self.S[:, 1] + self.S[:, 2]) / 3.0

    def as_table(self) -> tuple[list[str], np.ndarray]:
        cols = ["strain", "s11", "s22", "s33", "s12", "s21", "m31", "m32", "e", "eps_v", "phi_m"]
        data = np.column_stack([self.strain, self.S, self.e, self.eps_v, self.phi_m])
        return cols, data


def mobilized_friction_angle(S) -> np.ndarray:
    """phi_m (degrees) from the principal values of sym(sigma) and s33, see the record."""
    S = np.atleast_2d(S)
    s11, s22, s33 = S[:, 0], S[:, 1], S[:, 2]
    s12 = 0.5 * (S[:, 3] + S[:, 4])
    c = 0.5 * (s11 + s22)
    r = np.sqrt((0.5 * (s11 - s22)) ** 2 + s12**2)
    principal = np.column_stack([c - r, c + r, s33])
    smax = -principal.min(axis=1)   # largest compression
    smin = -principal.max(axis=1)   # smallest compression
    return np.degrees(np.arcsin((smax - smin) / (smax + smin)))


class ElementTestError(RuntimeError):
    """The kernel or the mixed-control Newton failed; the record so far is attached."""

    def __init__(self, message: str, record: ElementTestRecord):
        super().__init__(message)
        self.record = record


def run(test: str, e0: float, p0: float, strain: float, steps: int = 200,
        params: HypoplasticParameters = QUARTZ_SAND, polar: bool = False,
        scheme: str = "rk23", settings: IntegratorSettings | None = None,
        newton_tol: float = 1.0e-10, newton_maxit: int = 25) -> ElementTestRecord:
    """Run a homogeneous element test (see module docstring for the tests).

    e0      initial void ratio, must satisfy e_d <= e0 <= e_i at p0 (Eq. 2.41)
    p0      initial isotropic pressure (Pa, > 0) and the confining stress of the test
    strain  total loading strain (> 0), applied in ``steps`` equal increments
    settings  integrator settings; by default IntegratorSettings(scheme=scheme, polar=polar)
    newton_tol  relative tolerance of the mixed-control stress conditions (w.r.t. p0)
    """
    if test not in TESTS:
        raise ValueError(f"test must be one of {TESTS}, got {test!r}")
    if not (isinstance(p0, (int, float)) and p0 > 0 and math.isfinite(p0)):
        raise ValueError(f"p0 must be a positive pressure in Pa, got {p0!r}")
    upper = math.inf if test == "simple_shear" else 1.0
    if not (isinstance(strain, (int, float)) and 0 < strain < upper):
        raise ValueError(f"strain must lie in (0, {upper}) for {test}, got {strain!r}")
    if int(steps) < 1:
        raise ValueError(f"steps must be >= 1, got {steps!r}")
    ei, _, ed = params.limit_void_ratios(-3.0 * p0)
    if not (ed <= e0 <= ei):
        raise ValueError(f"e0 = {e0} is outside [e_d, e_i] = [{ed:.4f}, {ei:.4f}] at p0 = {p0} Pa")
    if settings is None:
        settings = IntegratorSettings(scheme=scheme, polar=polar)
    elif settings.polar != polar:
        raise ValueError("settings.polar must agree with polar")

    ctl = _control(test, polar)
    m = ctl.A.shape[1]
    d = strain / steps
    S = np.zeros((steps + 1, 7))
    S[0, :3] = -p0
    e = np.empty(steps + 1)
    e[0] = e0
    eps_v = np.zeros(steps + 1)
    iters = np.zeros(steps + 1, dtype=int)
    x = np.zeros(m) if ctl.guess is None else ctl.guess * d
    targets = S[0, ctl.rows] if m else np.zeros(0)
    if test == "simple_shear" and polar:
        targets = np.array([-p0, 0.0])   # s22 = -p0 and s12 - s21 = 0
    def failed(k, message):
        rec = _record(test, polar, d, S[: k + 1], e[: k + 1], eps_v[: k + 1], iters[: k + 1])
        return ElementTestError(f"step {k + 1}: {message}", rec)

    for k in range(steps):
        for it in range(newton_maxit + 1):
            D = d * ctl.load + ctl.A @ x
            res = update(S[k], e[k], D, d * ctl.spin_load, params, settings, tangent=m > 0)
            if not res.ok:
                raise failed(k, STATUS_MESSAGES[int(res.status[0])])
            if m == 0:
                break
            Send = res.S[0]
            r = _conditions(Send, ctl, test, polar) - targets
            if np.max(np.abs(r)) <= newton_tol * p0:
                break
            J = _conditions_jacobian(res.C[0], ctl, test, polar)
            try:
                x = x - np.linalg.solve(J, r)
            except np.linalg.LinAlgError:
                raise failed(k, "singular tangent of the mixed control") from None
        else:
            raise failed(k, "mixed-control Newton did not converge")
        S[k + 1] = res.S[0]
        e[k + 1] = res.e[0]
        eps_v[k + 1] = eps_v[k] + D[0] + D[1] + D[2]
        iters[k + 1] = it
    return _record(test, polar, d, S, e, eps_v, iters)


def _conditions(S, ctl, test, polar):
    if test == "simple_shear" and polar:
        return np.array([S[1], S[3] - S[4]])
    return S[ctl.rows]


def _conditions_jacobian(C, ctl, test, polar):
    CA = C @ ctl.A
    if test == "simple_shear" and polar:
        return np.vstack([CA[1], CA[3] - CA[4]])
    return CA[ctl.rows]


def _record(test, polar, d, S, e, eps_v, iters) -> ElementTestRecord:
    strain = d * np.arange(S.shape[0])
    return ElementTestRecord(test, polar, strain, S, e, eps_v, mobilized_friction_angle(S), iters)
