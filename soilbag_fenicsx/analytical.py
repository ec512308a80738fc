"""Closed-form soilbag models of thesis section 4.1 (no finite elements).

Two plane-strain models of a single soilbag compressed between frictionless rigid
platens by a vertical displacement ``u2``:

* ``matsuoka_liu``: the rectangular section of Matsuoka & Liu (2006), Eq. 4.1-4.28;
* ``semicircle``: a flat middle part of width ``B*`` closed by two lateral
  semicircles of diameter ``H``, Eq. 4.29-4.39, with the initial states A, B, C
  of section 4.1.2 given by ``semicircle_initial_state``.

Both share the same ingredients, implemented once here:

* constant volume of the filling (Eq. 4.3 / Eq. 4.29-4.31);
* an elastic-ideally plastic bag, ``sigma_bag = E dL/L0`` up to ``sigma_limit``
  (Eq. 4.8, 4.10), afterwards ``sigma_bag = sigma_limit`` and ``T = T_limit``
  (continued loading, Eq. 4.27-4.28);
* horizontal equilibrium ``sigma_h H = 2 T`` (Eq. 4.14 / 4.35) and a constant
  stress ratio ``K = sigma_v / sigma_h`` (Eq. 4.20-4.21);
* a flow state where ``dL/L0 = sigma_limit / E``, which is a quadratic equation
  in ``u2`` for both sections (Eq. 4.11-4.12 / Eq. 4.34), solved in closed form.

The models differ only in the section geometry and in the vertical equilibrium:
M&L has ``sigma_v = p_v + 2T/B`` (Eq. 4.15-4.16), the semicircle model has
``sigma_v = p_v`` (Eq. 4.36-4.37).

Units are SI throughout: lengths in m, stresses and pressures in Pa, forces in N
per metre depth (the thesis' unit depth ``l = 1``).  The compression pressure
``p_v`` is reported as a positive number, as in chapter 4 of the thesis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "E_BAG",
    "T_BAG",
    "SIGMA_LIMIT",
    "PHI_C",
    "SoilbagResponse",
    "FlowState",
    "SemicircleInitialState",
    "stress_ratio",
    "critical_friction_angle",
    "force_ratio",
    "matsuoka_liu",
    "matsuoka_liu_flow",
    "semicircle",
    "semicircle_flow",
    "semicircle_initial_state",
]

#: Thesis defaults (section 4.1.1): bag modulus E [Pa] (plane strain, Eq. 4.9),
#: bag thickness t [m], bag limit tensile stress [Pa], critical friction angle [deg].
E_BAG = 533e6
T_BAG = 0.3e-3
SIGMA_LIMIT = 70e6
PHI_C = 30.0


# --------------------------------------------------------------------------- validation


def _describe(value) -> str:
    a = np.asarray(value, dtype=float)
    if a.size == 1:
        return f"{a.item():g}"
    return f"array with min {a.min():g}, max {a.max():g}"


def _require(ok, name: str, rule: str, value) -> None:
    """Raise ``ValueError('<name> must be <rule> (got ...)')`` unless ``ok`` holds."""
    if not bool(np.all(ok)):
        raise ValueError(f"{name} must be {rule} (got {_describe(value)})")


def _positive(name: str, value) -> float:
    """A finite, strictly positive scalar parameter."""
    value = float(value)
    _require(math.isfinite(value) and value > 0.0, name, "finite and > 0", value)
    return value


def _displacement(u2, H0: float) -> np.ndarray:
    """Vertical displacement(s) ``0 <= u2 < H0`` as a float array."""
    u2 = np.asarray(u2, dtype=float)
    _require(np.isfinite(u2), "u2", "finite", u2)
    _require(u2 >= 0.0, "u2", ">= 0", u2)
    _require(u2 < H0, "u2", f"< H0 = {H0:g} m (the bag would be flattened)", u2)
    return u2


def _resolve_K(K, phi_c) -> float:
    """Stress ratio from ``K`` or from ``phi_c`` [deg] via Eq. 4.21 (default 30 deg)."""
    if K is not None and phi_c is not None:
        raise ValueError("K and phi_c: give at most one of them (K is computed from phi_c)")
    if K is None:
        return stress_ratio(PHI_C if phi_c is None else phi_c)
    K = float(K)
    _require(math.isfinite(K) and K >= 1.0, "K", ">= 1 (sigma_v >= sigma_h)", K)
    return K


# --------------------------------------------------------------------------- soil and bag


def stress_ratio(phi_c: float = PHI_C) -> float:
    """Limit stress ratio ``K = sigma_v/sigma_h = (1 + sin phi_c)/(1 - sin phi_c)``, Eq. 4.21.

    ``phi_c`` is the critical friction angle in degrees, ``0 <= phi_c < 90``.
    ``stress_ratio(30) == 3`` (up to rounding).
    """
    phi_c = float(phi_c)
    _require(0.0 <= phi_c < 90.0, "phi_c", "in [0, 90) degrees", phi_c)
    s = math.sin(math.radians(phi_c))
    return (1.0 + s) / (1.0 - s)


def critical_friction_angle(K: float) -> float:
    """Inverse of Eq. 4.21: ``phi_c = asin((K - 1)/(K + 1))`` in degrees, for ``K >= 1``."""
    K = _resolve_K(K, None)
    return math.degrees(math.asin((K - 1.0) / (K + 1.0)))


def force_ratio(B_over_H, K: float):
    """Normalised vertical force ``F_v / T = 2 (K B/H - 1)`` of the M&L model, Eq. 4.24.

    ``B_over_H`` (current width over current height, > 0) may be an array; ``K >= 1``.
    """
    K = _resolve_K(K, None)
    r = np.asarray(B_over_H, dtype=float)
    _require(np.isfinite(r) & (r > 0.0), "B_over_H", "finite and > 0", r)
    out = 2.0 * (K * r - 1.0)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class _Bag:
    """Elastic-ideally plastic wrapping bag of unit depth (Eq. 4.8, 4.10)."""

    E: float
    t: float
    sigma_limit: float

    def __post_init__(self):
        for name in ("E", "t", "sigma_limit"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))

    @property
    def strain_flow(self) -> float:
        """``(dL/L0)_flow = sigma_limit / E``, Eq. 4.10."""
        return self.sigma_limit / self.E

    def stress(self, strain):
        """``sigma_bag = E dL/L0`` (Eq. 4.8) capped at ``sigma_limit`` (Eq. 4.10).

        A bag cannot carry compression; the cap at 0 never acts in the admitted
        geometries (``dL >= 0`` there) and is kept only as a guard.
        """
        return np.clip(self.E * strain, 0.0, self.sigma_limit)


# --------------------------------------------------------------------------- sections


@dataclass(frozen=True)
class _Rectangle:
    """M&L rectangular section ``B0 x H0`` (Eq. 4.1-4.7), ``B0 >= H0``."""

    B0: float
    H0: float

    @property
    def L0(self) -> float:  # Eq. 4.1
        return 2.0 * (self.B0 + self.H0)

    def width(self, u2):  # Eq. 4.4
        return self.B0 * self.H0 / (self.H0 - u2)

    def perimeter(self, u2):  # Eq. 4.5
        return 2.0 * (self.H0 - u2 + self.B0 * self.H0 / (self.H0 - u2))

    def delta_perimeter(self, u2):  # Eq. 4.6
        return 2.0 * u2 * (self.B0 - self.H0 + u2) / (self.H0 - u2)

    def flow_quadratic(self, strain: float):
        """``a u2^2 + b u2 + c = 0`` equivalent to ``Delta L / L0 = strain`` (Eq. 4.11)."""
        return 2.0, 2.0 * (self.B0 - self.H0) + strain * self.L0, -strain * self.L0 * self.H0

    @staticmethod
    def contact_pressure(sigma_v, T, B):
        """Vertical equilibrium ``sigma_v B = p_v B + 2T`` (Eq. 4.15-4.16)."""
        return sigma_v - 2.0 * T / B


@dataclass(frozen=True)
class _Semicircle:
    """Flat part ``B0* x H0`` with lateral semicircles of diameter ``H0`` (Eq. 4.29-4.34)."""

    B0: float  # B0*, the flat width
    H0: float

    @property
    def L0(self) -> float:  # Eq. 4.29
        return 2.0 * self.B0 + math.pi * self.H0

    def width(self, u2):  # Eq. 4.31
        return (4.0 * self.B0 * self.H0 + 2.0 * math.pi * self.H0 * u2 - math.pi * u2**2) / (
            4.0 * (self.H0 - u2)
        )

    def perimeter(self, u2):  # Eq. 4.32
        H0, B0 = self.H0, self.B0
        return (4.0 * B0 * H0 - 2.0 * math.pi * H0 * u2 + 2.0 * math.pi * H0**2 + math.pi * u2**2) / (
            2.0 * (H0 - u2)
        )

    def delta_perimeter(self, u2):  # Eq. 4.33
        return u2 * (math.pi * u2 + 4.0 * self.B0) / (2.0 * (self.H0 - u2))

    def flow_quadratic(self, strain: float):
        """``a u2^2 + b u2 + c = 0`` equivalent to Eq. 4.34 ``= strain``."""
        return math.pi, 4.0 * self.B0 + 2.0 * strain * self.L0, -2.0 * strain * self.L0 * self.H0

    @staticmethod
    def contact_pressure(sigma_v, T, B):
        """Vertical equilibrium with ``sigma_v2* = sigma_h*`` gives ``p_v* = sigma_v*`` (Eq. 4.37)."""
        return sigma_v


def _positive_root(a: float, b: float, c: float) -> float:
    """The positive root of ``a x^2 + b x + c`` for ``a > 0 > c``, free of cancellation."""
    d = math.sqrt(b * b - 4.0 * a * c)
    return (-b + d) / (2.0 * a) if b < 0.0 else -2.0 * c / (b + d)


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class SoilbagResponse:
    """State of a compressed soilbag (SI units, per metre depth).

    Array-valued if ``u2`` was an array, floats otherwise.

    Attributes
    ----------
    u2 : vertical compression [m]
    H : current height ``H0 - u2`` [m] (Eq. 4.2 / 4.30)
    B : current width [m]: M&L ``B`` (Eq. 4.4); semicircle model the flat width
        ``B*`` (Eq. 4.31), which is also the contact width with the platens
    perimeter : current bag length ``L`` [m] (Eq. 4.5 / 4.32)
    dL : ``L - L0`` [m] (Eq. 4.6 / 4.33)
    dL_over_L0 : engineering strain of the bag [-] (Eq. 4.7 / 4.34)
    sigma_bag : tensile stress of the bag [Pa] (Eq. 4.8, capped by Eq. 4.10)
    T : tensile force of the bag ``sigma_bag t`` [N/m] (Eq. 4.8)
    sigma_h, sigma_v : horizontal and vertical stress of the filling [Pa], compression
        positive (Eq. 4.16-4.17 / 4.35, 4.37)
    p_v : platen pressure [Pa], positive in compression (Eq. 4.22-4.23, 4.27 / 4.39)
    F_v : platen force ``p_v B`` [N/m] (Eq. 4.24, 4.28); for the semicircle model
        with ``B = B*``
    yielded : True where ``sigma_bag`` has reached ``sigma_limit``
    L0 : initial perimeter [m] (Eq. 4.1 / 4.29)
    K : stress ratio used [-]
    """

    u2: np.ndarray | float
    H: np.ndarray | float
    B: np.ndarray | float
    perimeter: np.ndarray | float
    dL: np.ndarray | float
    dL_over_L0: np.ndarray | float
    sigma_bag: np.ndarray | float
    T: np.ndarray | float
    sigma_h: np.ndarray | float
    sigma_v: np.ndarray | float
    p_v: np.ndarray | float
    F_v: np.ndarray | float
    yielded: np.ndarray | bool
    L0: float
    K: float


@dataclass(frozen=True)
class FlowState:
    """State in which the bag stress first reaches ``sigma_limit`` (SI, per metre depth).

    ``u2`` [m], ``H`` [m], ``B`` [m] (``B*`` for the semicircle model), ``perimeter`` [m],
    ``T`` = ``T_limit`` [N/m], ``p_v`` [Pa], ``F_v = p_v B`` [N/m].
    """

    u2: float
    H: float
    B: float
    perimeter: float
    T: float
    p_v: float
    F_v: float


@dataclass(frozen=True)
class SemicircleInitialState:
    """Initial flat width ``B0_star`` [m], height ``H0`` [m], perimeter ``L0_star`` [m] and
    area ``V0_star`` [m^2 = m^3 per metre depth] of a semicircle-model bag (Eq. 4.29)."""

    kind: str
    B0_star: float
    H0: float
    L0_star: float
    V0_star: float


# --------------------------------------------------------------------------- shared model logic


def _respond(section, u2, K: float, bag: _Bag) -> SoilbagResponse:
    """Response of ``section`` at compression ``u2`` (shared by both models)."""
    u = _displacement(u2, section.H0)
    H = section.H0 - u
    B = section.width(u)
    dL = section.delta_perimeter(u)
    strain = dL / section.L0
    sigma_bag = bag.stress(strain)
    T = sigma_bag * bag.t
    sigma_h = 2.0 * T / H  # horizontal equilibrium, Eq. 4.14 / 4.35
    sigma_v = K * sigma_h  # stress ratio, Eq. 4.20-4.21
    p_v = section.contact_pressure(sigma_v, T, B)
    values = dict(
        u2=u, H=H, B=B, perimeter=section.perimeter(u), dL=dL, dL_over_L0=strain,
        sigma_bag=sigma_bag, T=T, sigma_h=sigma_h, sigma_v=sigma_v, p_v=p_v, F_v=p_v * B,
        yielded=sigma_bag >= bag.sigma_limit,
    )
    if u.ndim == 0:
        values = {k: (bool(v) if k == "yielded" else float(v)) for k, v in values.items()}
    return SoilbagResponse(**values, L0=section.L0, K=K)


def _flow(section, K: float, bag: _Bag) -> FlowState:
    """Flow state: closed-form root of ``dL/L0 = sigma_limit/E``, then the response there."""
    u2 = _positive_root(*section.flow_quadratic(bag.strain_flow))
    r = _respond(section, u2, K, bag)
    return FlowState(u2=r.u2, H=r.H, B=r.B, perimeter=r.perimeter, T=bag.sigma_limit * bag.t,
                     p_v=r.p_v, F_v=r.F_v)


def _rectangle(B0, H0) -> _Rectangle:
    B0, H0 = _positive("B0", B0), _positive("H0", H0)
    _require(B0 >= H0, "B0", f">= H0 = {H0:g} m (M&L model, section 4.1.1)", B0)
    return _Rectangle(B0, H0)


def _semicircle(B0_star, H0) -> _Semicircle:
    H0 = _positive("H0", H0)
    B0_star = float(B0_star)
    _require(math.isfinite(B0_star) and B0_star >= 0.0, "B0_star", "finite and >= 0", B0_star)
    return _Semicircle(B0_star, H0)


# --------------------------------------------------------------------------- public models


def matsuoka_liu(u2, B0, H0, *, K=None, phi_c=None, E=E_BAG, t=T_BAG, sigma_limit=SIGMA_LIMIT):
    """Matsuoka & Liu rectangular soilbag compressed by ``u2`` (Eq. 4.1-4.8, 4.14-4.24, 4.27-4.28).

    Parameters
    ----------
    u2 : float or array, vertical compression [m], ``0 <= u2 < H0``
    B0, H0 : initial width and height [m], ``B0 >= H0 > 0``
    K : stress ratio ``sigma_v/sigma_h`` [-], ``>= 1``; default from ``phi_c`` (Eq. 4.21)
    phi_c : critical friction angle [deg], default 30 (``K = 3``); give ``K`` or ``phi_c``
    E : bag modulus for plane strain [Pa] (Eq. 4.9); t : bag thickness [m];
    sigma_limit : bag limit tensile stress [Pa]

    Returns
    -------
    SoilbagResponse. ``B`` is the rectangle width (Eq. 4.4), which the model also takes
    as contact width with the platens, so ``F_v = p_v B`` (Eq. 4.24). Up to the flow
    state ``p_v`` is Eq. 4.22/4.23; afterwards ``sigma_bag = sigma_limit``,
    ``T = T_limit`` and ``p_v`` is Eq. 4.27, ``F_v`` Eq. 4.28.
    ``sigma_h``, ``sigma_v`` are Eq. 4.16-4.19 (``sigma_v = p_v + 2T/B``).
    """
    bag = _Bag(E, t, sigma_limit)
    return _respond(_rectangle(B0, H0), u2, _resolve_K(K, phi_c), bag)


def matsuoka_liu_flow(B0, H0, *, K=None, phi_c=None, E=E_BAG, t=T_BAG, sigma_limit=SIGMA_LIMIT):
    """Flow state of the M&L soilbag (Eq. 4.10-4.13, 4.25-4.26).

    ``u2`` is the positive root of Eq. 4.11 (Eq. 4.12, evaluated in an algebraically
    identical, cancellation-free form), ``H``, ``B`` are Eq. 4.13, ``p_v`` Eq. 4.25 [Pa]
    and ``F_v = p_v B`` Eq. 4.26 [N/m]. Arguments as for ``matsuoka_liu``.
    """
    bag = _Bag(E, t, sigma_limit)
    return _flow(_rectangle(B0, H0), _resolve_K(K, phi_c), bag)


def semicircle(u2, B0_star, H0, *, K=None, phi_c=None, E=E_BAG, t=T_BAG, sigma_limit=SIGMA_LIMIT):
    """Soilbag with lateral semicircles compressed by ``u2`` (Eq. 4.29-4.39).

    Parameters
    ----------
    u2 : float or array, vertical compression [m], ``0 <= u2 < H0``
    B0_star : initial width of the flat middle part [m], ``>= 0`` (0: circular section);
        see ``semicircle_initial_state`` for the thesis states A, B, C
    H0 : initial height = diameter of the semicircles [m], ``> 0``
    K, phi_c, E, t, sigma_limit : as for ``matsuoka_liu``; ``K`` is the stress ratio in
        the middle part (K = 1 in the semicircles is built into Eq. 4.37)

    Returns
    -------
    SoilbagResponse with ``B = B*`` (Eq. 4.31), ``dL_over_L0`` Eq. 4.34,
    ``sigma_h`` Eq. 4.35/4.38, ``sigma_v = p_v`` Eq. 4.37, ``p_v = K sigma_h`` Eq. 4.39.
    Only the flat part ``B*`` touches the platens (the semicircles are tangent to them),
    so the contact width is ``B*`` and ``F_v = p_v B*``. After the flow state the bag
    stays at ``sigma_limit`` and ``p_v = 2 K sigma_limit t / H`` (Eq. 4.39 with
    ``sigma_bag* = sigma_limit``, the analogue of Eq. 4.27).
    """
    bag = _Bag(E, t, sigma_limit)
    return _respond(_semicircle(B0_star, H0), u2, _resolve_K(K, phi_c), bag)


def semicircle_flow(B0_star, H0, *, K=None, phi_c=None, E=E_BAG, t=T_BAG, sigma_limit=SIGMA_LIMIT):
    """Flow state of the semicircle soilbag: Eq. 4.34 ``= sigma_limit/E`` solved for ``u2``.

    Eq. 4.34 set equal to ``s = sigma_limit/E`` is the quadratic
    ``pi u2^2 + (4 B0* + 2 s L0*) u2 - 2 s L0* H0 = 0`` whose positive root is returned
    with ``H`` (Eq. 4.30), ``B = B*`` (Eq. 4.31), ``p_v`` (Eq. 4.39) [Pa] and
    ``F_v = p_v B*`` [N/m]. Arguments as for ``semicircle``.
    """
    bag = _Bag(E, t, sigma_limit)
    return _flow(_semicircle(B0_star, H0), _resolve_K(K, phi_c), bag)


def semicircle_initial_state(B0, H0, kind: str) -> SemicircleInitialState:
    """Semicircle-model bag equivalent to the M&L rectangle ``B0 x H0`` [m] (section 4.1.2).

    ``kind``:
      * ``"A"``: same initial volume, ``B0* H0 + pi H0^2/4 = B0 H0`` (Eq. 4.1, 4.29);
      * ``"B"``: same initial perimeter, ``2 B0* + pi H0 = 2 (B0 + H0)``;
      * ``"C"``: same total width, ``B0* + H0 = B0``.

    Returns ``B0_star`` [m] with ``L0_star`` [m] and ``V0_star`` [m^2 per metre depth]
    from Eq. 4.29. ``ValueError`` if the resulting ``B0_star`` would be negative.
    """
    B0, H0 = _positive("B0", B0), _positive("H0", H0)
    rules = {
        "A": lambda: B0 - math.pi * H0 / 4.0,
        "B": lambda: B0 + H0 - math.pi * H0 / 2.0,
        "C": lambda: B0 - H0,
    }
    if kind not in rules:
        raise ValueError(f"kind must be one of 'A', 'B', 'C' (got {kind!r})")
    B0_star = rules[kind]()
    _require(B0_star >= 0.0, "B0_star", f">= 0 for kind {kind!r} (B0 too small for H0)", B0_star)
    s = _Semicircle(B0_star, H0)
    return SemicircleInitialState(kind=kind, B0_star=B0_star, H0=H0, L0_star=s.L0,
                                  V0_star=B0_star * H0 + math.pi * H0**2 / 4.0)
