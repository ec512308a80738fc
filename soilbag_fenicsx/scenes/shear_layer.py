"""Shearing of an infinite granular layer against a rough base (thesis chapter 3, case 1).

The layer of initial height h0 lies on a rigid rough base that moves by u1B parallel to
the layer (the load parameter, m); the top carries the constant pressure p0. With
homogeneous interface conditions every field depends on x2 only (section 3.1), so the
layer is the 1D column of `soilbag_fenicsx.fem.column` on [0, h] (x2 = 0 the base):

* top (x2 = h): u1 = 0, omega = 0, sigma22 = -p0 (the height is free: dilatancy and
  contractancy change it);
* base (x2 = 0): u1 = u1B, u2 = 0 (grains captured by the rough surface) and mu32 = 0
  (``base="free"``, thesis case 1: no rotation resistance), or omega = 0
  (``base="locked"``, the homogeneous limit of the bit-by-bit locking).

Sign convention of the thesis: compression negative. The base moves in +x1 (u1B grows),
so the shear strain du1/dx2 and sigma12 are negative and phi_m = arctan(sigma12/sigma22)
is positive in the shearing direction.

Initial state (the thesis does not state it): sigma22 = -p0, sigma11 = sigma33 = K0 sigma22,
no shear and no couple stress, void ratio e0 (a number or a function of x2). The default
K0 = 1 - sin(phi_c) (Jaky; the oedometric K0 of the kernel is 0.49-0.51, docs/element_tests)
models a layer deposited and loaded one-dimensionally; ``K0=1`` gives the isotropic state
-p0 of the element tests.

Shear-band measure (`ShearColumn.band`), on the current column, x2 from the base:

* location: x2 of the largest shear strain rate |d12 + d21| = |du1/dx2| (the Cosserat
  rotation cancels) in the last increment: the currently active zone (Huang & Bauer 2003,
  as cited in section 3: the strain-rate distribution reflects the current band);
* thickness (the primary measure): the full width at half the excess of that rate over
  a straight background fitted to the flanks of its profile
  (`soilbag_fenicsx.shear_bands.half_excess_width`, the definition of the 2D band
  measure), piecewise-linear between the quadrature points and constant from the
  outermost points to the ends. A band on the base is one-sided (the zone starts at
  x2 = 0, ``on_base``) and its length is not doubled; nan without a ridge;
* thickness_gamma: the same for the accumulated shear strain |du1/dx2| (nodal u1);
* thickness_e: the zone where the void ratio has moved at least half-way from the far
  field (the top) towards e_c at the band centre, (e - e_far)/(e_c - e_far) >= 1/2: the
  history of dilatancy (dense) or contraction (loose), as the contour plot of Fig. 3.4;
  zero until the band centre has got half-way;
* e_center, e_c_center: the void ratio at the peak of the rate and e_c of Eq. 2.41 at the
  stress trace there; e_max and x2_e_max: the largest void ratio and where it is.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from ..fem.column import CosseratColumn, interval_column
from ..fem.parallel import global_mean_rows
from ..fem.stepping import StepControl, StepLog, run_steps
from ..material import QUARTZ_SAND, HypoplasticLaw, IntegratorSettings
from ..shear_bands import half_excess_width


@dataclass
class ShearHistory:
    """Per converged increment (row 0: the initial state). u1B (m), current height h (m),
    mean sigma12 and sigma22 (Pa; both are uniform across the column to solver tolerance),
    phi_m (degrees), Cosserat rotation at the base omega_B (rad), Newton iterations,
    the band measure of the state (location, thickness in m, by the strain rate) and the
    largest void ratio."""

    u1B: list = field(default_factory=list)
    h: list = field(default_factory=list)
    sigma12: list = field(default_factory=list)
    sigma22: list = field(default_factory=list)
    phi_m: list = field(default_factory=list)
    omega_B: list = field(default_factory=list)
    iterations: list = field(default_factory=list)
    band_location: list = field(default_factory=list)
    band_thickness: list = field(default_factory=list)
    e_max: list = field(default_factory=list)

    def arrays(self) -> dict:
        return {k: np.asarray(v, dtype=float) for k, v in self.__dict__.items()}


@dataclass
class Profile:
    """Fields across the height at one u1B (all ranks gathered, sorted by x2; m, rad, Pa).

    x2_u, u1, u2   nodal displacements (u1/h0 is the thesis plot)
    x2_w, omega    nodal Cosserat rotation
    x2_q, e, S, rate, e_c
                   quadrature points: void ratio, the 7 stress components, shear strain
                   rate |d12 + d21| of the last increment per unit increment of u1B (1/m),
                   critical void ratio of Eq. 2.41 at the local stress trace
    """

    u1B: float
    h: float
    x2_u: np.ndarray
    u1: np.ndarray
    u2: np.ndarray
    x2_w: np.ndarray
    omega: np.ndarray
    x2_q: np.ndarray
    e: np.ndarray
    S: np.ndarray
    rate: np.ndarray
    e_c: np.ndarray


@dataclass
class BandMeasure:
    """Shear band of one state (definitions in the module docstring); lengths in m on the
    current column, x2 measured from the base."""

    d50: float
    location: float           # x2 of the peak shear strain rate (last increment)
    on_base: bool             # the half-excess zone of the rate reaches the base
    thickness: float          # half-excess width of the rate (the primary measure)
    thickness_gamma: float    # half-excess width of the accumulated shear |du1/dx2|
    thickness_e: float        # e moved at least half-way from e_far towards e_c_center
    e_center: float           # void ratio at the peak of the rate
    e_c_center: float         # e_c (Eq. 2.41) at the stress trace there
    e_far: float              # void ratio at the top (outside the band)
    e_max: float              # largest void ratio in the column, and where
    x2_e_max: float

    @property
    def thickness_d50(self) -> float:
        return self.thickness / self.d50

    @property
    def thickness_gamma_d50(self) -> float:
        return self.thickness_gamma / self.d50

    @property
    def thickness_e_d50(self) -> float:
        return self.thickness_e / self.d50


@dataclass
class ShearResult:
    history: ShearHistory
    profiles: list            # Profile at the requested u1B (and at the end)
    log: StepLog
    band: BandMeasure         # of the final state


def _half_excess(x, f, length):
    """`half_excess_width` (m) of samples f at sorted x in (0, length), constant from the
    end samples to the ends, and whether its zone reaches x2 = 0."""
    pw = half_excess_width(np.concatenate([[0.0], x, [length]]),
                           np.concatenate([[f[0]], f, [f[-1]]]))
    return pw.width, bool(math.isfinite(pw.width) and not pw.closed[0])


def _zone_length(x, f, level, length):
    """Length of {x2 in [0, length] : f >= level} for samples f at sorted x in [0, length],
    piecewise-linear between the samples and constant from the end samples to the ends."""
    x = np.concatenate([[0.0], x, [length]])
    g = np.concatenate([[f[0]], f, [f[-1]]]) - level
    total = 0.0
    for i in range(x.size - 1):
        a, b = g[i], g[i + 1]
        dx = x[i + 1] - x[i]
        if a >= 0 and b >= 0:
            total += dx
        elif a >= 0 or b >= 0:
            total += dx * max(a, b) / (abs(a) + abs(b))
    return total


def thesis_law(d50: float = 1.0e-3, polar: bool = True, **settings) -> HypoplasticLaw:
    """Quartz sand (section 2.3.3) with the given d50 (m; chapter 3 base case 1 mm) and the
    rk23 tolerance 1e-7: with 1e-5 the sub-step sizes, which the consistent tangent holds
    fixed, once varied enough with the increment that Newton converged only linearly in
    the band (7-11 iterations instead of 3-4; docs/shear_layer.md). Measured now, with the
    schedule kept within an increment (`fem.material_points.MaterialPoints`), the base
    case to u1B/h0 = 1.4 takes 3049 Newton iterations at 1e-7 and 3050 at 1e-5
    (`benchmarks/schedule_reuse.py --layer-tol`); the tolerance stays, so that the
    chapter-3 results do not move."""
    settings = dict(dict(tol=1e-7, polar=polar), **settings)
    return HypoplasticLaw(dataclasses.replace(QUARTZ_SAND, d50=d50),
                          IntegratorSettings(**settings))


def stratified_e0(e0: float = 0.6, e_layer: float = 0.62,
                  x2_range: tuple = (3.75e-3, 5.0e-3)):
    """Initial void ratio of the stratified layer (thesis section 3.4): e_layer in
    x2_range[0] <= x2 <= x2_range[1] (m from the base; thesis 0.375-0.5 cm, e = 0.62),
    e0 elsewhere. Returns a callable of x2 (m)."""
    lo, hi = x2_range
    if not 0 <= lo < hi:
        raise ValueError(f"x2_range must satisfy 0 <= lo < hi (m), got {x2_range}")
    return lambda x2: np.where((x2 >= lo) & (x2 <= hi), e_layer, e0)


class ShearLayer:
    """What the 1D column and the 2D periodic strip (`scenes.shear_strip`) share: input
    checks and initial state, histories, the band measure and the driving.

    A subclass calls `_init_layer` first, builds ``self.problem`` (the FE problem, with
    its boundary conditions), then `_start`, and provides ``_range()`` (current x2 of the
    base and of the top, m), ``_means()`` (mean sigma12, sigma22, Pa), ``_omega_base()``
    (rad), ``profile()`` (a `Profile` across the height) and ``X2`` (the index of x2 in
    the interpolation points of the problem's mesh).
    """

    X2 = 0

    def _init_layer(self, law, e0, p0, h0, element_size, K0, comm, petsc_options):
        """Checks the inputs, sets the common attributes and returns the initial stress
        (7,) (sigma22 = -p0, sigma11 = sigma33 = K0 sigma22, Pa) and the PETSc options."""
        if not (isinstance(p0, (int, float)) and p0 > 0 and math.isfinite(p0)):
            raise ValueError(f"p0 must be a positive pressure in Pa, got {p0!r}")
        if not h0 > 0:
            raise ValueError(f"h0 must be > 0 (m), got {h0}")
        if not 0 < element_size <= h0:
            raise ValueError(f"element_size must lie in (0, h0], got {element_size}")
        params = getattr(law, "params", None)
        if K0 is None:
            K0 = 1.0 - math.sin(math.radians(params.phi_c)) if params is not None else 1.0
        if not K0 > 0:
            raise ValueError(f"K0 must be > 0, got {K0}")
        self.law, self.params = law, params
        self.p0, self.h0, self.K0 = float(p0), float(h0), float(K0)
        self.comm = comm
        S0 = np.zeros(7)
        S0[1] = -p0
        S0[0] = S0[2] = -K0 * p0
        # absolute Newton tolerance relative to the load scale: the residual (N/m) has a
        # round-off floor of ~1e-15 p0 x 1 m per entry, which the default 1e-10 N/m of
        # the 2D problem does not clear for p0 >~ 100 kPa and small increments
        options = {"snes_atol": 1e-12 * p0, **(petsc_options or {})}
        return S0, options

    def _check_initial_void_ratio(self):
        """Every initial e of the problem within [e_d, e_i] (Eq. 2.41) at the initial
        stress, for any form of e0 (number, function, per-cell field)."""
        if self.params is None or not hasattr(self.params, "limit_void_ratios"):
            return
        ei, _, ed = self.params.limit_void_ratios(-(1.0 + 2.0 * self.K0) * self.p0)
        e_n = self.problem.e_n
        lo = self.comm.allreduce(float(e_n.min(initial=np.inf)), op=MPI.MIN)
        hi = self.comm.allreduce(float(e_n.max(initial=-np.inf)), op=MPI.MAX)
        if not ed <= lo <= hi <= ei:
            raise ValueError(f"e0 (from {lo:.4f} to {hi:.4f}) is outside [e_d, e_i] = "
                             f"[{ed:.4f}, {ei:.4f}] at the initial stress")

    @staticmethod
    def _constant_or_field(e0):
        """A number, or a per-cell field with quadrature_values (fem.random_field)."""
        return e0 if hasattr(e0, "quadrature_values") else float(e0)

    def _start(self):
        self._check_initial_void_ratio()
        self.u1B = 0.0
        self._last = None           # (dw array, d_lambda) of the last committed increment
        self._rate = np.zeros(self.problem.rule.size)
        self.history = ShearHistory()
        self._record(0)

    # ----- state measures ----------------------------------------------------------------
    @property
    def height(self) -> float:
        lo, hi = self._range()
        return hi - lo

    def phi_m(self) -> float:
        s12, s22 = self._means()
        return float(np.degrees(np.arctan(s12 / s22)))

    def _e_c(self, S):
        if self.params is None:
            return np.full(S.shape[0], np.nan)
        return self.params.limit_void_ratios(S[:, :3].sum(axis=1))[1]

    def band(self, profile: Profile | None = None) -> BandMeasure:
        """Shear-band measure of the current state (definitions: module docstring)."""
        pr = profile or self.profile()
        d50 = self.params.d50 if self.params is not None else math.nan
        x0, x1 = self._range()
        hgt = x1 - x0
        x = pr.x2_q - x0
        nan = math.nan
        if pr.rate.max() > 0:
            ic = int(np.argmax(pr.rate))
            loc = float(x[ic])
            t, on_base = _half_excess(x, pr.rate, hgt)
            e_c_center = float(pr.e_c[ic])
        else:
            ic, loc, t, on_base, e_c_center = 0, nan, nan, False, nan
        xu = pr.x2_u - x0
        gam = np.abs(np.diff(pr.u1) / np.diff(xu))
        xm = 0.5 * (xu[1:] + xu[:-1])
        tg = _half_excess(xm, gam, hgt)[0] if gam.max() > 0 else nan
        e_far = float(pr.e[-1])
        if math.isfinite(e_c_center) and e_c_center != e_far:
            te = _zone_length(x, (pr.e - e_far) / (e_c_center - e_far), 0.5, hgt)
        else:
            te = nan
        im = int(np.argmax(pr.e))
        return BandMeasure(d50, loc, on_base, t, tg, te, float(pr.e[ic]), e_c_center, e_far,
                           float(pr.e[im]), float(x[im]))

    def _record(self, iterations):
        h = self.history
        s12, s22 = self._means()
        h.u1B.append(self.u1B)
        h.h.append(self.height)
        h.sigma12.append(s12)
        h.sigma22.append(s22)
        h.phi_m.append(float(np.degrees(np.arctan(s12 / s22))))
        h.omega_B.append(self._omega_base())
        h.iterations.append(iterations)
        if iterations == 0 and len(h.u1B) == 1:
            h.band_location.append(math.nan)
            h.band_thickness.append(math.nan)
            h.e_max.append(self.comm.allreduce(float(self.problem.e_n.max()), op=MPI.MAX))
            return
        b = self.band()
        h.band_location.append(b.location)
        h.band_thickness.append(b.thickness)
        h.e_max.append(b.e_max)

    # ----- driving -----------------------------------------------------------------------
    def _predictor(self, lam0, dlam):
        """First Newton guess when run_steps has no previous increment (the start and
        after a cut-back): the last committed increment scaled to dlam, or at the start
        the linear profile du1 = dlam (1 - x2/h) with the symmetric Cosserat rotation
        domega = dlam / (2 h) (zero Cosserat shear d12 - d21, as the element test)."""
        C = self.problem
        if self._last is not None:
            dw, d = self._last
            return dw * (dlam / d)
        lo, hi = self._range()
        hgt = hi - lo
        k = self.X2
        g = np.zeros_like(C.dw.x.array)
        fu = fem.Function(C.Vu)
        fu.interpolate(lambda x: np.vstack([dlam * (1.0 - (x[k] - lo) / hgt),
                                            np.zeros_like(x[0])]))
        g[C._u_map] = fu.x.array
        if C.omega is not None:
            fw = fem.Function(C.Vw)
            fw.interpolate(lambda x: np.full_like(x[0], dlam / (2.0 * hgt)))
            g[C._w_map] = fw.x.array
        return g

    def run(self, u1B_end: float, control: StepControl | None = None, profiles_at=(),
            echo=None, on_record=None) -> ShearResult:
        """Shear from the current u1B to ``u1B_end`` (m). ``profiles_at``: u1B values (m)
        at which to keep a `Profile` (increments are cut to land on them); the final
        state is always kept. ``control`` defaults to steps of h0/1000 (0.001 of u1B/h0)
        with cut-back down to h0 * 1e-7 (larger steps: see docs/shear_layer.md).
        ``on_record(history)``: called after each converged increment is added to the
        history (streamed output; an exception raised there ends the run)."""
        if not u1B_end > self.u1B:
            raise ValueError(f"u1B_end must exceed the current u1B = {self.u1B} m (monotonic "
                             f"shearing in +x1), got {u1B_end}")
        control = control or StepControl(self.h0 / 1000, self.h0 * 1e-7, self.h0 / 1000)
        C = self.problem
        log = StepLog(echo=echo)
        targets = sorted({float(t) for t in profiles_at if self.u1B < t < u1B_end})
        targets.append(float(u1B_end))
        profiles = []
        steps = [control.d_lambda]

        def on_commit(lam, rec):
            dl = lam - self.u1B
            self.u1B = lam
            self._last = (C.dw.x.array.copy(), dl)
            kin = C.last_increment
            self._rate = np.abs(kin[:, 2] + kin[:, 3]) / dl
            self._record(rec.iterations)
            steps.append(dl)
            if on_record is not None:
                on_record(self.history)

        for t in targets:
            # continue with the recent step size (the last one may be cut to land on t)
            d = max(steps[-3:])
            ctl = dataclasses.replace(control, d_lambda=min(max(d, control.d_min),
                                                            control.d_max))
            run_steps(C, t, ctl, on_commit=on_commit, log=log, lam_start=self.u1B,
                      predictor=self._predictor)
            profiles.append(self.profile())
        return ShearResult(self.history, profiles, log, self.band(profiles[-1]))


class ShearColumn(ShearLayer):
    """The sheared layer as a 1D Cosserat column (see module docstring).

    law           point law (`HypoplasticLaw`, `LinearCosseratElastic`, ...)
    e0            initial void ratio: number, callable of x2 (m) -> e0, or a per-cell
                  field (`soilbag_fenicsx.fem.random_field.RandomVoidRatio`); checked
                  against [e_d, e_i] (Eq. 2.41) at the initial stress
    p0            vertical pressure on the top (Pa, > 0)
    h0            initial height (m); element_size (m) gives round(h0 / element_size) cells
    K0            initial sigma11/sigma22 = sigma33/sigma22; None: 1 - sin(phi_c) of the
                  law's parameters (1 for a law without phi_c)
    base          "free" (mu32 = 0, case 1) or "locked" (omega = 0)
    u_degree, w_degree, quad_degree, large, petsc_options: see `CosseratColumn`
    """

    def __init__(self, law, e0, p0: float, *, h0: float = 0.04, element_size: float = 1.25e-3,
                 K0: float | None = None, base: str = "free", u_degree: int = 2,
                 w_degree: int = 2, quad_degree: int = 2, large: bool = True,
                 comm=MPI.COMM_WORLD, petsc_options=None):
        S0, options = self._init_layer(law, e0, p0, h0, element_size, K0, comm,
                                       petsc_options)
        if base not in ("free", "locked"):
            raise ValueError(f"base must be 'free' or 'locked', got {base!r}")
        self.base = base
        self.n_cells = max(1, int(round(h0 / element_size)))
        self.msh = interval_column(comm, h0, self.n_cells)
        e_init = (lambda x: np.asarray(e0(x), dtype=float) * np.ones_like(x)) if callable(e0) \
            else self._constant_or_field(e0)
        self.column = self.problem = C = CosseratColumn(
            self.msh, law, S0, e_init, u_degree=u_degree, w_degree=w_degree,
            quad_degree=quad_degree, large=large, petsc_options=options)
        U1, U2, Om = C.u_space(0), C.u_space(1), C.omega_space
        C.add_bc(U1, C.end_dofs(U1, "base")[0], rate=1.0)
        C.add_bc(U2, C.end_dofs(U2, "base")[0])
        C.add_bc(U1, C.end_dofs(U1, "top")[0])
        if Om is not None:
            C.add_bc(Om, C.end_dofs(Om, "top")[0])
            if base == "locked":
                C.add_bc(Om, C.end_dofs(Om, "base")[0])
        C.add_traction(lambda lam: -self.p0, "top")
        self._start()

    def _range(self):
        return self.column.column_range()

    def _means(self):
        S = global_mean_rows(self.comm, self.column.S_n)
        return float(S[3]), float(S[1])

    def _omega_base(self):
        C = self.column
        if C.omega is None:
            return 0.0
        x, w = C.gather_nodal(C.omega)
        return float(w[0])

    def profile(self) -> Profile:
        """The fields across the current column."""
        C = self.column
        u1 = C.u.sub(0).collapse()
        u2 = C.u.sub(1).collapse()
        x_u, v1 = C.gather_nodal(u1)
        _, v2 = C.gather_nodal(u2)
        if C.omega is not None:
            x_w, w = C.gather_nodal(C.omega)
        else:
            x_w, w = x_u, np.zeros_like(x_u)
        local = np.column_stack([C.e_n, C.S_n, self._rate])
        x_q, vals = C.gather_points(local)
        S = vals[:, 1:8]
        return Profile(self.u1B, self.height, x_u, v1, v2, x_w, w, x_q, vals[:, 0], S,
                       vals[:, 8], self._e_c(S))
