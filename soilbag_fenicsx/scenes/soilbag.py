"""The soilbag of thesis section 4.2 under vertical compression.

Composition (each part only where this scene needs it):

* soil: any point law (hypoplastic for the thesis runs, the nearly incompressible fluid
  for the exact check against the semicircle model) in a `CosseratProblem`; the
  Cosserat rotation is present only if the law is micro-polar;
* bag: `UniformTensionBag` (frictionless interface: one uniform tension, Lagrange
  multiplier or lagged penalty coupling, zero couple stress on the boundary) or
  `InterlockedBag` (the bag shares the boundary nodes, its rotation tied to the Cosserat
  rotation) or `FrictionalBag` (Coulomb friction with angle ``friction_angle``; the
  interface pressure includes the platen and confinement pressures, so it needs the
  penalty platens);
* platens: `fem.platens.RigidPlatens`, bottom at x2 = 0 and top at x2 = H0 - u2,
  displaced sideways by u1; every boundary node, the flats included, is a unilateral
  contact candidate of both, by variable bounds on du2 (``contact="vi"``, exact,
  frictionless; solved as `CosseratProblem.bound_solver` says) or by a penalty on the
  penetration (``contact="penalty"``, stiffness ``contact_penalty`` in Pa/m), which also allows Coulomb or rough platens
  (``platen_friction``, ``platen_friction_angle``) and stages that hold the vertical
  force (``force_control``); the largest tensile contact reaction is recorded
  (``contact_tension``);
* with frictionless platens the horizontal sliding mode is removed by u1 = 0 at the
  bottom-centre vertex (the solution of a vertical compression is symmetric, so that
  reaction vanishes); with friction the platens hold it. The vertical translation is
  held by the two platens.

The load is a `fem.load_program.LoadProgram` of stages (a vertical compression to u2_end
is its one-stage case), each driven by a load parameter lambda, the platen travel (m);
for a single compression lambda = u2. Platen friction acts on the bag; a frictionless
soil-bag interface carries no tangential load, so it cannot be combined with platen
friction (a ValueError). The initial state is isotropic
-p_init (the law is singular at zero stress), in equilibrium by one of
``initial="confined"``: a confining pressure p_init on the bag boundary holds it and the
bag starts stress free (any shape); ``initial="pretensioned"``: the bag carries
T0 = p_init r, exact for a stadium (r = H0/2) whose semicircles then balance p_init.
An equilibration increment at u2 = 0 checks it. F_v is the platen reaction.

The start pressure is a numerical device only and must leave no load behind (the thesis
bag starts stress free; a confinement kept for the whole run raised F_v by 41 % at
u2 = 2 mm, docs/soilbag.md). The confining pressure is therefore ramped to zero over the
first ``confinement_release`` of platen travel (1 mm by default), while the platens and
the bag take the soil over. Releasing it at u2 = 0 with the platens holding does not work:
the unsupported flat sides then fail actively, the soil flows at vanishing stress and
the law's stiffness vanishes with it (measured: Newton and the point integrator fail
below about 50-65 Pa of confinement at h = 1 cm). What the start pressure still changes
is the soil's own stiffness, which grows with pressure (barotropy): see docs/soilbag.md
for F_v against p_init.

Newton stops when the residual norm (N/m) is below ``residual_tolerance`` times the
platen force F_v of the last converged increment (or 1e-9 E t of the bag, whichever is
larger), or below snes_rtol times the first residual. A tight absolute tolerance cannot
be met here: the tension cut-off and the contact active set are not smooth, and near
localization Newton ends in a two-cycle at 1e-7 to 1e-6 F_v (BENCHMARKS.md). Since the
stress is total, an imbalance left by one increment enters the next one's residual and is
removed there: it does not accumulate.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np
from dolfinx import fem

from ..fem.bag import InterlockedBag, UniformTensionBag
from ..fem.frictional_bag import DEFAULT_STICK_STIFFNESS, FrictionalBag
from ..fem.load_program import FORCE_TOLERANCE, LoadProgram, Segment, Stage
from ..fem.output import FieldWriter, HistoryWriter
from ..fem.platens import RigidPlatens
from ..fem.problem import CosseratProblem
from ..fem.stepping import StepControl, StepLog, StepperState, StepSizeError, run_steps
from ..material.truss import BagParameters
from ..wall_clock import WallClock

DEFAULT_CONFINEMENT_RELEASE = 1.0e-3   # m of platen travel (see the module docstring)
DEFAULT_DU_MAX = 5.0e-4   # largest increment of u2 (m): at h = 0.25 cm, steps of 0.25 or
                          # 1 mm move p_v and F_v by at most 1.4 %, 1 mm steps fail more
                          # attempts (docs/accuracy.md)


def step_control(du_first=5.0e-4, du_max=DEFAULT_DU_MAX, steady_increments=0,
                 limit_step=0.0) -> StepControl:
    """Step control of a soilbag run: first and largest increment of u2 (m), a first
    increment above the largest lowered to it (a largest step below the first used to
    be raised to the first: a scene asking for 0.25 mm steps ran 0.5 mm steps);
    cut-backs down to 1 um (or the first increment if smaller); the step grows also
    after ``steady_increments`` converged increments in a row that were not easy
    (`StepControl`; 0 = only after easy ones); the first increment at sigma_limit is
    at most ``limit_step`` long (m, `_LimitLocator`; 0 = any)."""
    first = min(du_first, du_max)
    return StepControl(first, min(1e-6, first), du_max, steady_increments=steady_increments,
                       limit_step=limit_step)


#: the largest bag stress has reached sigma_limit at this fraction of it (the bag stress is
#: capped at sigma_limit)
LIMIT_FRACTION = 0.999
#: u2 (m) of the thesis's field pictures (thesis section 4.2)
FIELD_STATES = (0.002, 0.005, 0.010, 0.019)


HISTORY_COLUMNS = ("u2", "F_v", "F_v_bottom", "p_v", "p_v_bottom", "contact_top",
                   "contact_bottom", "contact_tension", "L", "dL_over_L0", "T",
                   "T_over_T_limit", "sigma_bag", "sigma_bag_min", "sigma_bag_max",
                   "dV_over_V0", "u1", "F_h", "F_h_bottom", "sliding_top", "sliding_bottom",
                   "stage", "iterations", "seconds", "slip_max", "friction_max", "p_n_min",
                   "stick_fraction", "mobilisation_max", "blend_fraction", "tie_gap_error",
                   "sigma_bag_point_max")
#: the interface columns of a frictional bag (NaN for the other interfaces)
INTERFACE_COLUMNS = HISTORY_COLUMNS[-8:]


@dataclass
class SoilbagState:
    """Global results after a converged increment (SI units, forces per metre depth)."""

    u2: float
    F_v: float            # top platen force (N/m)
    F_v_bottom: float
    p_v: float            # mean top contact pressure F_v / contact width (Pa)
    p_v_bottom: float
    contact_top: float    # contact widths (m)
    contact_bottom: float
    contact_tension: float  # largest tensile nodal contact reaction (N/m); zero if sound
    L: float
    dL_over_L0: float
    T: float              # uniform tension, or its mean along the bag (interlocked)
    T_over_T_limit: float  # largest T over T_limit
    sigma_bag: float      # mean over the bag length
    sigma_bag_min: float
    sigma_bag_max: float
    dV_over_V0: float
    iterations: int
    seconds: float
    u1: float = 0.0       # top platen horizontal displacement (m)
    F_h: float = 0.0      # horizontal force of the top platen on the bag, along +x1 (N/m)
    F_h_bottom: float = 0.0
    sliding_top: float = 0.0     # sliding share of the top contact length (0..1)
    sliding_bottom: float = 0.0
    stage: int = 0        # index of the load-program stage (0 for the equilibration)
    slip_max: float = math.nan        # frictional bag: largest committed slip |s| (m),
    friction_max: float = math.nan    # largest friction stress |tau| (Pa),
    p_n_min: float = math.nan         # smallest interface pressure (Pa),
    stick_fraction: float = math.nan  # fraction of the interface points in stick
    mobilisation_max: float = math.nan  # largest |tau| / (tan(delta) p_n)
    blend_fraction: float = math.nan  # fraction of the interface points blended
    tie_gap_error: float = math.nan   # largest distance of a bag node from the soil's
    #                                   boundary beyond the tie's gap (m)
    sigma_bag_point_max: float = math.nan  # largest bag stress at a point (Pa; the
    #                                        facet means are sigma_bag_max)


class Soilbag:
    """Soilbag scene (see module docstring).

    sm          `soilbag_fenicsx.mesh_soilbag.SoilbagMesh` (rounded rectangle or stadium)
    law         point law of `soilbag_fenicsx.material.laws`
    e0, p_init  initial void ratio (a number, or a per-cell field such as
                `soilbag_fenicsx.fem.random_field.RandomVoidRatio`) and isotropic
                pressure (Pa)
    bag         BagParameters; ``bag_coupling`` "lagrange" or "penalty" (frictionless)
    friction_angle
                frictional bag: the interface friction angle delta (degrees, 90 = full
                stick), see `FrictionalBag`; needs ``contact="penalty"``;
                ``stick_stiffness`` its stick and normal-tie stiffness (Pa/m),
                ``slip_rotation`` the Cosserat rotation at slipping points ("tied" or
                "free"), ``cycling_points`` the rule for points that keep switching
                ("stick" or "blend")
    rotation_penalty, rotation_tie
                interlocked bag: the tie of the Cosserat rotation to the bag rotation,
                "lagrange" (default: a multiplier on the bag facets) or "penalty"
                (stiffness ``rotation_penalty`` N/m), see `InterlockedBag`; a ValueError
                for a frictionless interface, which has no rotation tie
    confinement_release
                platen displacement (m) over which the confining pressure of the
                "confined" initial state is ramped linearly to zero (default 1 mm, see
                the module docstring); None keeps it for the whole run (a comparison
                only: it loads the bag)
    contact     "vi" (SNES VI bounds) or "penalty" (``contact_penalty`` Pa/m)
    platen_friction, platen_friction_angle
                "frictionless", "coulomb" (angle in degrees) or "rough" (penalty
                contact only, see `fem.platens`)
    force_control
                build the top platen's u2 as an unknown, so that stages may hold F_v
                (penalty contact only)
    residual_tolerance
                Newton's absolute residual tolerance relative to the platen force
                (see the module docstring)
    """

    def __init__(self, sm, law, *, e0=0.60, p_init=1.0e4, initial="confined",
                 bag=BagParameters(), interface="frictionless", bag_coupling="lagrange",
                 rotation_penalty=None, rotation_tie=None, friction_angle=None,
                 stick_stiffness=DEFAULT_STICK_STIFFNESS, slip_rotation="tied",
                 cycling_points="stick",
                 confinement_release=DEFAULT_CONFINEMENT_RELEASE,
                 contact="vi", contact_penalty=1.0e12, platen_friction="frictionless",
                 platen_friction_angle=0.0, force_control=False, tangential_penalty=1.0e10,
                 residual_tolerance=1.0e-6,
                 large=True, u_degree=2, w_degree=1, quad_degree=2, petsc_options=None):
        if p_init < 0:
            raise ValueError(f"p_init must be >= 0 (Pa), got {p_init}")
        p_cut = getattr(getattr(law, "params", None), "p_cut", 0.0)
        if p_cut > 0 and p_init <= p_cut:
            # every point would start at the cut-off apex, where the tangent is zero: the
            # first compression increment has no soil stiffness and Newton diverges
            raise ValueError(f"p_init = {p_init} Pa must exceed the tension cut-off p_cut = "
                             f"{p_cut} Pa of the law")
        self.sm = sm
        self.H0 = sm.H0
        msh = sm.mesh
        self.comm = msh.comm
        S0 = np.zeros(7)
        S0[:3] = -p_init
        if not residual_tolerance >= 0:
            raise ValueError(f"residual_tolerance must be >= 0, got {residual_tolerance}")
        self.residual_tolerance = residual_tolerance
        # the floor of the absolute tolerance is on the scale of the bag force (N/m): the
        # initial residual of the equilibration increment is ~0, so rtol cannot stop it
        self._atol_floor = 1e-9 * bag.E * bag.t
        if platen_friction != "frictionless":
            # once the bag slides on both platens (F_h = tan(delta) F_v at each) its
            # horizontal position is free: MUMPS' null-pivot detection solves the singular
            # Newton system instead of failing (BENCHMARKS.md)
            petsc_options = {"mat_mumps_icntl_24": 1, **(petsc_options or {})}
        P = CosseratProblem(msh, law, lambda x: np.tile(S0, (x.shape[0], 1)), e0,
                            u_degree=u_degree, w_degree=w_degree, quad_degree=quad_degree,
                            large=large, petsc_options=petsc_options)
        P.absolute_tolerance = self._absolute_tolerance
        self.problem = P
        if initial not in ("confined", "pretensioned"):
            raise ValueError(f"initial must be 'confined' or 'pretensioned', got {initial!r}")
        if initial == "pretensioned" and not math.isclose(sm.r, sm.H0 / 2):
            raise ValueError("initial='pretensioned' is an equilibrium only for a stadium "
                             "(r = H0/2); use 'confined'")
        if confinement_release is not None and not confinement_release > 0:
            raise ValueError(f"confinement_release must be > 0 (m) or None, got "
                             f"{confinement_release}")
        if (initial == "confined" and p_init > 0 and confinement_release is not None
                and hasattr(law, "params") and not p_cut > 0):
            # released, the confinement leaves the unsupported flat sides at zero stress,
            # where a law without a tension cut-off is singular (the run stops there)
            raise ValueError("confinement_release needs a law with a tension cut-off "
                             "(p_cut > 0); with p_cut = 0 keep the confinement "
                             "(confinement_release=None)")
        self.confinement_release = confinement_release
        self.history: list[SoilbagState] = []
        self._observers = []
        self._p_confine = p_init if initial == "confined" else 0.0
        T0 = p_init * sm.r if initial == "pretensioned" else 0.0
        if interface == "frictionless":
            if rotation_tie is not None:
                raise ValueError(f"rotation_tie = {rotation_tie!r} needs interface="
                                 "'interlocked' (the frictionless bag has no rotation tie)")
            self.bag = UniformTensionBag(P, sm.ds("bag"), bag, T0=T0, coupling=bag_coupling)
        elif interface == "interlocked":
            if T0:
                raise ValueError("the interlocked bag starts stress free: use initial="
                                 "'confined'")
            self.bag = InterlockedBag(P, sm.ds("bag"), bag, rotation_penalty,
                                      rotation_tie or "lagrange")
        elif interface == "frictional":
            if T0 or rotation_tie is not None or friction_angle is None or contact != "penalty":
                raise ValueError("the frictional bag starts stress free (initial='confined'), "
                                 "has a penalty rotation tie in stick (no rotation_tie), "
                                 "needs friction_angle and contact='penalty' (the platen "
                                 "pressure presses the bag onto the soil)")
            self.bag = FrictionalBag(P, sm.ds("bag"), bag, friction_angle,
                                     pin_vertices=sm.vertex_tags.find(sm.tags["bottom_centre"]),
                                     rotation_penalty=rotation_penalty,
                                     stick_stiffness=stick_stiffness,
                                     slip_rotation=slip_rotation,
                                     cycling_points=cycling_points)
        else:
            raise ValueError(f"interface must be 'frictionless', 'interlocked' or "
                             f"'frictional', got {interface!r}")
        if friction_angle is not None and interface != "frictional":
            raise ValueError("friction_angle needs interface='frictional'")
        if platen_friction != "frictionless" and interface == "frictionless":
            raise ValueError("platen friction acts on the bag, and a frictionless bag "
                             "interface carries no tangential load: use interface="
                             "'interlocked'")
        self.platens = RigidPlatens(P, sm.facet_tags.indices, sm.ds("bag"), self.H0,
                                    contact=contact, penalty=contact_penalty,
                                    friction=platen_friction,
                                    friction_angle=platen_friction_angle,
                                    force_control=force_control,
                                    tangential_penalty=tangential_penalty)
        self.platens.set_segment(_rest())
        if self._p_confine > 0:
            # a uniform tension cannot balance -p_init on flat sides: a confining pressure
            # p_init on the bag holds it, and the bag starts stress free
            P.add_pressure(self._confinement_at, sm.ds("bag"))
        if interface == "frictional":
            # the platen and confinement pressures press the bag on the soil
            for load in P.pressures:
                self.bag.add_normal_pressure(load.constant)
            self.bag.add_normal_pressure(self.platens.pressure)
        if platen_friction == "frictionless":
            # u1 = 0 at the bottom-centre vertex removes the horizontal sliding mode
            U1 = P.u_space(0)
            pin = sm.vertex_tags.find(sm.tags["bottom_centre"])
            P.add_bc(U1, fem.locate_dofs_topological(U1, 0, pin))
        self.V0 = sm.area()
        self.finished = False     # whether `run` has completed its load program

    def _confinement_at(self, lam):
        """Confining pressure (Pa) on the bag at the load parameter lam: ramped to zero
        over the first ``confinement_release`` (m) of the top platen's u2."""
        rel = self.confinement_release
        if rel is None:
            return self._p_confine
        return self._p_confine * max(0.0, 1.0 - self.platens.u2_prescribed(lam) / rel)

    def _release_end(self, seg) -> tuple:
        """The load parameter of the stage ``seg`` at which the confinement's ramp ends
        (u2 = ``confinement_release``), if the stage compresses across it; else ()."""
        if self.confinement_release is None:
            return ()
        lam = seg.crosses_u2(self.confinement_release)
        return () if lam is None else (lam,)

    def _absolute_tolerance(self):
        """SNES atol of the next increment (N/m), see the module docstring."""
        F_v = abs(self.history[-1].F_v) if self.history else 0.0
        return max(self.residual_tolerance * F_v, self._atol_floor)

    # -- running ---------------------------------------------------------------------------
    def observe_before_commit(self, observer) -> None:
        """Call ``observer(lam, record, contact)`` on the initial equilibrium and on every
        converged increment before it is committed, while the mesh is still the one of
        the increment's start (the bag and interface quantities need it): lam the load
        parameter at its end, record the `IncrementRecord`, contact the platen reactions
        of the increment (the dict of `RigidPlatens.reactions`: u2 in m, F_v in N/m, ...).
        Observers run in the order they were added, on every rank (they may be
        collective)."""
        self._observers.append(observer)

    def _before_commit(self, lam, rec):
        self._contact = self.platens.reactions(lam)
        for observer in self._observers:
            observer(lam, rec, self._contact)

    def _record(self, lam, rec, stage=0):
        c = self._contact
        b = self.bag.state()
        st = SoilbagState(
            u2=c["u2"], F_v=c["F_v"], F_v_bottom=c["F_v_bottom"],
            p_v=c["F_v"] / c["contact_top"] if c["contact_top"] > 0 else math.nan,
            p_v_bottom=(c["F_v_bottom"] / c["contact_bottom"] if c["contact_bottom"] > 0
                        else math.nan),
            contact_top=c["contact_top"], contact_bottom=c["contact_bottom"],
            contact_tension=c["contact_tension"], L=b["L"], dL_over_L0=b["dL_over_L0"],
            T=b["T"], T_over_T_limit=b["T_over_T_limit"], sigma_bag=b["sigma_bag"],
            sigma_bag_min=b["sigma_bag_min"], sigma_bag_max=b["sigma_bag_max"],
            dV_over_V0=self.sm.area() / self.V0 - 1.0, iterations=rec.iterations,
            seconds=rec.seconds, u1=c["u1"], F_h=c["F_h"], F_h_bottom=c["F_h_bottom"],
            sliding_top=c["sliding_top"], sliding_bottom=c["sliding_bottom"], stage=stage,
            **{k: b[k] for k in INTERFACE_COLUMNS if k in b})
        self.history.append(st)
        return st

    def equilibrate(self, echo=None):
        """Solve the initial state at u2 = 0 (platens fixed) and commit it."""
        rec = self.problem.solve_increment(0.0, 0.0)
        if echo:
            echo(f"equilibration: {rec.message}, {rec.iterations} it")
        if not rec.converged:
            raise RuntimeError(f"initial equilibrium failed: {rec.message}")
        self._before_commit(0.0, rec)
        self.problem.commit()
        return self._record(0.0, rec)

    def run(self, program, control: StepControl, out_dir=None, fields_every=0, echo=None,
            log=None, checkpoint=None, resume=None, fields_at=(), clock=None):
        """Follow the load program ``program`` (a `LoadProgram`, or a number: the
        compression to that platen displacement u2_end, m) with the step control
        ``control`` (a stage's ``du_first``/``du_max`` override it there). With
        ``out_dir`` a history CSV (every increment, flushed) and, if ``fields_every`` > 0,
        the fields (`FieldWriter`: fields.pvd with its frames in fields/, and VTX
        fields.bp) are written: the initial state, every ``fields_every``-th increment,
        the first increment at or beyond each u2 of ``fields_at`` (m), the first one whose
        largest bag stress reaches sigma_limit, and the last one (the frame labels say
        which). ``checkpoint(stepper_state, log)`` runs after each committed increment and
        its history row; ``resume`` (a `StepperState`) continues a run whose state, history
        and ``log`` were loaded from a checkpoint (fields.pvd then continues from the
        checkpoint's increment; VTX goes to a new fields_from_<increment>.bp). ``clock``
        (a `WallClock`) receives the seconds of the initial equilibrium and of that output
        ("equilibrium", "fields and history"). Returns
        (history, step log); a `StepSizeError` keeps the history so far, a RuntimeError
        says a compress-to-force stage did not reach its force."""
        if not isinstance(program, LoadProgram):
            program = LoadProgram.compression(program)
        if not self.platens.force_control and any(
                st.kind == "hold_force" for st in program.stages):
            raise ValueError("a stage holds F_v: build the scene with force_control=True")
        writer = fields = None
        if out_dir is not None:
            writer = HistoryWriter(f"{out_dir}/history.csv", HISTORY_COLUMNS, self.comm,
                                   rows=[st.__dict__ for st in self.history])
            if fields_every:
                done = len(self.history) - 1
                name = "fields" if resume is None else f"fields_from_{done}"
                fields = FieldWriter(self.problem, f"{out_dir}/fields.pvd",
                                     f"{out_dir}/{name}.bp",
                                     keep_until=None if resume is None else done)
        written = {}    # increment -> label of the frames of this call
        clock = clock or WallClock()
        if not self.history:
            with clock.part("equilibrium"):
                st = self.equilibrate(echo)
            if writer:
                writer.write(st.__dict__)
            if fields:
                written[0] = "initial"
                fields.write(0.0, 0, None, "initial")
        log = log or StepLog()
        if echo and log.echo is None and log.echo_failures is None:
            log.echo_failures = echo
        t_start = time.perf_counter()
        if resume is None:
            last_row = self.history[-1]
            first = _stage_control(program.stages[0], control).d_lambda
            stepper = StepperState(last_row.u2, first, stage_start=last_row.u2)
            self._stage_start = (last_row.u1, last_row.u2)
        else:
            stepper = resume
            self._stage_start = self._position_before(stepper.stage)
        last = []     # u2, increment and d_lambda of the last committed increment
        frame_u1 = [""]  # its "u1 = ..." frame label in a shear stage
        n_stages = len(program.stages)

        def begin(index):
            seg = program.segment(index, stepper.stage_start, *self._stage_start)
            self.platens.set_segment(seg)
            target = (_ForceTarget(self, seg.stage.F_v)
                      if seg.stage.kind == "compress_to_force" else None)
            return seg, target

        def advance():
            """Stage done: the stepper moves to the next stage (before the checkpoint of
            this increment, so that a restart begins there)."""
            stepper.stage += 1
            stepper.stage_start = stepper.lam
            stepper.prev_dlam = None
            self._stage_start = (self.platens.u1, self.platens.u2)
            if stepper.stage < n_stages:
                stepper.d_lambda = _stage_control(program.stages[stepper.stage],
                                                  control).d_lambda

        def write_output(st):
            if writer:
                writer.write(st.__dict__)
            if fields:
                # frames are labelled by the platen's u2 (the load parameter is the travel)
                last[:] = [st.u2, len(self.history) - 1, log.rows[-1]["d_lambda"]]
                frame_u1[0] = f"u1 = {st.u1 * 100:.2f} cm" if st.u1 != 0.0 else ""
                label = self._frame_label(fields_every, fields_at)
                if label is not None:
                    label = ", ".join(filter(None, [frame_u1[0], label]))
                if label is not None:
                    written[last[1]] = label
                    fields.write(*last, label)

        def on_commit(lam, rec):
            st = self._record(lam, rec, seg.index)
            with clock.part("fields and history"):
                write_output(st)
            if echo:
                elapsed = time.perf_counter() - t_start
                done = (lam - seg.lam_start) / (seg.lam_end - seg.lam_start)
                stage = f"stage {seg.index + 1}/{n_stages}, " if n_stages > 1 else ""
                shear = (f"u1 = {st.u1 * 100:.3f} cm, F_h = {st.F_h / 1e3:.2f} kN/m, "
                         if n_stages > 1 else "")
                left = elapsed * (1.0 - done) / done if done > 0 else math.nan
                echo(f"{stage}u2 = {st.u2 * 100:.3f} cm ({done:.0%}): {shear}"
                     f"F_v = {st.F_v / 1e3:.2f} kN/m, sigma_bag = {st.sigma_bag / 1e6:.2f} "
                     f"MPa, {rec.iterations} it, {elapsed:.0f} s, about {left:.0f} s left at "
                     "this pace")
            at_end = lam >= seg.lam_end - 1e-12 * max(1.0, abs(seg.lam_end))
            if (target.reached if target is not None else at_end):
                advance()
            if checkpoint:
                checkpoint(stepper, log)

        def final_frame():
            if fields and last:
                labels = [written.get(last[1], frame_u1[0]), "final"]
                with clock.part("fields and history"):
                    fields.write(*last, ", ".join(filter(None, labels)))

        try:
            try:
                while stepper.stage < n_stages:
                    seg, target = begin(stepper.stage)
                    if target is not None and target.already_reached():
                        advance()
                        continue
                    stage_control = _stage_control(seg.stage, control)
                    locator = (_LimitLocator(self, stage_control.limit_step)
                               if stage_control.limit_step > 0 else None)
                    run_steps(self.problem, seg.lam_end, stage_control,
                              on_commit=on_commit, log=log, before_commit=self._before_commit,
                              predictor=self.platens.predictor, state=stepper,
                              event=_Events(target, locator), kinks=self._release_end(seg))
                    if stepper.stage == seg.index:
                        raise RuntimeError(
                            f"stage {seg.index + 1}: F_v = {seg.stage.F_v:g} N/m not reached "
                            f"by u2 = {program.u2_max!r} m (F_v = {self.history[-1].F_v:g})")
            except (StepSizeError, RuntimeError):
                final_frame()
                raise
            final_frame()
            self.finished = True
            if finish := getattr(checkpoint, "finish", None):
                finish(stepper, log)      # the end state is always checkpointed
        finally:
            if fields:
                fields.close()
        return self.history, log

    def _position_before(self, stage: int) -> tuple[float, float]:
        """Top platen (u1, u2) at the start of ``stage``: the last history row of an
        earlier stage, or the initial state."""
        rows = [st for st in self.history[1:] if st.stage < stage] or self.history[:1]
        return rows[-1].u1, rows[-1].u2

    def _frame_label(self, fields_every, fields_at):
        """Why the last committed increment is a field frame of `run` ("" for a regular
        one, "u2 = 0.5 cm", "sigma_limit", joined by ", "), None if it is none."""
        hist = self.history
        n = len(hist) - 1
        limit = LIMIT_FRACTION * self.bag.material.sigma_limit
        labels = [f"u2 = {u * 100:.1f} cm" for u in fields_at
                  if hist[-2].u2 < u * (1 - 1e-9) <= hist[-1].u2]
        if hist[-1].sigma_bag_max >= limit and all(st.sigma_bag_max < limit
                                                   for st in hist[:-1]):
            labels.append("sigma_limit")
        if labels or n % fields_every == 0:
            return ", ".join(labels)
        return None


def _rest() -> Segment:
    """The platens at rest in the initial state (the equilibration increment)."""
    return Segment(-1, Stage(u2=0.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _stage_control(stage: Stage, control: StepControl) -> StepControl:
    """The step control of a stage: ``control`` with the stage's own du_first/du_max."""
    if stage.du_first is None and stage.du_max is None:
        return control
    first = control.d_lambda if stage.du_first is None else stage.du_first
    largest = control.d_max if stage.du_max is None else stage.du_max
    own = step_control(first, largest)
    return dataclasses.replace(control, d_lambda=own.d_lambda, d_min=own.d_min,
                               d_max=own.d_max)


class _LimitLocator:
    """Event (`run_steps`) that locates the first increment at sigma_limit: an
    increment that takes the largest bag stress from below LIMIT_FRACTION sigma_limit to
    it with a step longer than ``step`` (m of the load parameter) is retried with half
    of it (not below ``step``). So the first state at sigma_limit in the history is at
    most ``step`` beyond the one before it: without it the ideally plastic bag, whose
    stress stops at the limit, gives u2 at sigma_limit only to within the step of that
    increment (up to du_max)."""

    reached = False     # it never ends the run

    def __init__(self, scene: Soilbag, step: float):
        self.scene = scene
        self.step = step
        self.limit = LIMIT_FRACTION * scene.bag.material.sigma_limit

    def retry_step(self, lam0: float, dlam: float):
        if (dlam <= self.step * (1 + 1e-9)
                or self.scene.history[-1].sigma_bag_max >= self.limit
                or self.scene.bag.iterate_stress_max() < self.limit):
            return None
        return max(0.5 * dlam, self.step)


class _Events:
    """The events of one stage (`run_steps`) as one: the shortest retry any of them asks
    for, and ``reached`` when one of them is."""

    def __init__(self, *events):
        self.events = [e for e in events if e is not None]

    def retry_step(self, lam0: float, dlam: float):
        retries = [r for e in self.events if (r := e.retry_step(lam0, dlam)) is not None]
        return min(retries) if retries else None

    @property
    def reached(self) -> bool:
        return any(e.reached for e in self.events)


class _ForceTarget:
    """Event of a compress-to-force stage (`run_steps`): an increment whose F_v passes
    the target by more than FORCE_TOLERANCE is retried with the secant step that lands on
    it; ``reached`` once F_v is within the tolerance."""

    def __init__(self, scene: Soilbag, F_v: float):
        self.scene = scene
        self.F_v = F_v
        self.reached = False

    def already_reached(self) -> bool:
        return self.scene.history[-1].F_v >= self.F_v * (1 - FORCE_TOLERANCE)

    def retry_step(self, lam0: float, dlam: float):
        F1 = self.scene.platens.reactions(lam0 + dlam)["F_v"]
        if F1 <= self.F_v * (1 + FORCE_TOLERANCE):
            self.reached = F1 >= self.F_v * (1 - FORCE_TOLERANCE)
            return None
        F0 = self.scene.history[-1].F_v
        return dlam * (self.F_v - F0) / (F1 - F0)
