"""Run a soilbag scene to its end and write its results folder (shared by the demos
and the command line): history.csv and log.csv, the figures of the history against the
analytical models, the figures of the field frames (`field_pictures`) and of the bag
stress (`BagRecord`; both drawn by `soilbag_fenicsx.soilbag_figures`, at the thesis
positions and titled by the run's interface), the shear bands measured
(`soilbag_fenicsx.shear_bands`) on the deviatoric strain rate of the last increment at the
thesis states u2 = 0.2, 0.5 and 1.9 cm, where sigma_bag first reaches sigma_limit and at
the end of the run, and summary.txt (u2 at sigma_limit against the thesis FE value of the
run's interface)."""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import numpy as np

from . import analytical, shear_report
from .checkpoint import RunInterrupted
from .fem.bag import InterlockedBag
from .fem.frictional_bag import FrictionalBag
from .fem.parallel import gather_on_rank0
from .fem.stepping import StepSizeError
from .scenes.soilbag import FIELD_STATES, LIMIT_FRACTION
from .soilbag_figures import THESIS_FIGURES, title
from .wall_clock import WallClock

KEY_RESULTS = "key_results.json"
THESIS = {   # thesis section 4.2, FE results (compared with, never tuned to); u2 in m
    "frictionless": dict(u2_limit=0.019, dV="< 1 %", thickness="12.5-16 d50",
                         inclination={0.002: "51-52 deg", 0.005: "57-59 deg",
                                      0.019: "52-53 deg"}),
    "interlocked": dict(u2_limit=0.014),
}


def thesis_limit_text(interface: str) -> str:
    """The thesis's u2 at sigma_limit for ``interface``; the frictional interface is not
    computed there, so both of its limits."""
    if interface in THESIS:
        return f"thesis {interface} FE: {THESIS[interface]['u2_limit'] * 100:.1f} cm"
    return ("not computed in the thesis; its limits: frictionless "
            f"{THESIS['frictionless']['u2_limit'] * 100:.1f} cm, interlocked "
            f"{THESIS['interlocked']['u2_limit'] * 100:.1f} cm")


def interface_of(bag) -> str:
    """"frictionless", "interlocked" or "frictional": the interface of a scene's bag."""
    if isinstance(bag, FrictionalBag):
        return "frictional"
    return "interlocked" if isinstance(bag, InterlockedBag) else "frictionless"


#: u2 (m) of the thesis band measurements (frictionless bag, strain-rate fields)
BAND_STATES = (0.002, 0.005, 0.019)

def run_and_report(scene, program, control, out: Path, fields_every=0, echo=None,
                   checkpoint=None, resume=None, log=None):
    """Run ``scene`` (a `scenes.soilbag.Soilbag`) through ``program`` (a
    `fem.load_program.LoadProgram`, or the platen displacement u2_end, m) with
    ``control`` and write
    the results into ``out`` (collective under MPI; files written by rank 0). A run that
    stops at the minimum step keeps its history and says why. ``checkpoint`` (a
    `soilbag_fenicsx.checkpoint.Checkpointer`), ``resume`` and ``log`` (from
    `checkpoint.load`) are passed on to `Soilbag.run`. A run stopped by a signal after an
    increment (`RunInterrupted`) gets the same results as one that stopped short (the
    summary says so and how to continue), then the exception propagates. If the run
    crashes, log.csv is written, the history and the last checkpoint stay, and the
    exception propagates. Returns the history."""
    from .fem.stepping import StepLog

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    comm = scene.comm
    stats = scene.sm.statistics()
    log = log or StepLog()
    rows_before = len(log.rows)     # a restarted run's log holds the earlier attempts
    t0 = time.perf_counter()
    n_stages = len(getattr(program, "stages", (program,)))
    stop = ("reached the final displacement" if n_stages == 1
            else f"completed the load program of {n_stages} stages")
    clock = WallClock()
    bag = BagRecord(scene)
    along_bag = InterfaceRecord(scene) if isinstance(scene.bag, FrictionalBag) else None
    probe = BandProbe(scene, checkpoint, bag, clock, log_path=out / "log.csv")
    interrupted = None
    try:
        hist, _ = scene.run(program, control, out_dir=out, fields_every=fields_every,
                            echo=echo, log=log, checkpoint=probe, resume=resume,
                            fields_at=FIELD_STATES, clock=clock)
    except StepSizeError as err:
        hist = scene.history
        stop = f"stopped: {err}"
    except RunInterrupted as err:     # collective: every rank stops after the increment
        hist, interrupted = scene.history, err
        stop = str(err)
    except BaseException:
        if comm.rank == 0:
            _write_log(out / "log.csv", log.rows)
        raise
    if log.rows and (not probe.states or probe.states[-1][1] != hist[-1].u2):
        probe.measure("end of run", log.rows[-1]["d_lambda"])
    wall = time.perf_counter() - t0
    bands = probe.states
    dist = bag.rows[-1][1:] if comm.rank == 0 and bag.rows[-1][1] is not None else None
    sigma_limit = scene.bag.material.sigma_limit
    d50 = getattr(getattr(scene.problem.law, "params", None), "d50", float("nan"))
    interface = interface_of(scene.bag)
    # the pictures of the fields read the written frames: the ranks share them, rank 0
    # last, since it also draws the others
    t_figures = time.perf_counter()
    field_pictures(out, interface, (comm.rank + 1) % comm.size, comm.size)
    if comm.rank == 0:
        _write_log(out / "log.csv", log.rows)
        if along_bag is not None:
            along_bag.write(out, scene.sm.H0)
        _figures(out, hist, scene.sm, interface, sigma_limit)
        _bag_figures(out, hist, bag.rows, sigma_limit, scene.sm.H0, interface)
    comm.barrier()
    figures = time.perf_counter() - t_figures
    if comm.rank == 0:
        seconds = dict(increments=sum(r["seconds"] for r in log.rows[rows_before:]),
                       **clock.seconds)
        # the rest of the run: recording each increment (reactions, bag), the step control
        seconds["other"] = wall - sum(seconds.values())
        seconds["figures"] = figures
        _summary(out / "summary.txt", hist, stop, wall, stats, bands, sigma_limit, d50,
                 interface, checkpoint, restarted=resume is not None, log_rows=log.rows,
                 seconds=seconds)
        _shear_results(out, hist, sigma_limit, interface)
        _key_results(out / KEY_RESULTS, scene, stats, bands, dist, sigma_limit, d50,
                     seconds=dict(run=wall, **seconds))
        print((out / "summary.txt").read_text(), flush=True)
    if interrupted is not None:
        raise interrupted
    return hist


def _shear_results(out, hist, sigma_limit, interface):
    """The capacity line in summary.txt and shear_Fh_u1.png, for a run with a shear part
    (`shear_report`)."""
    cap = shear_report.capacity(hist, sigma_limit)
    if cap is None:
        return
    with (out / "summary.txt").open("a") as f:
        f.write(f"shear: {cap.describe()}\n")
    shear_report.shear_figure(out / "shear_Fh_u1.png", hist,
                              f"{interface.capitalize()} soilbag sheared on top")


def _write_log(path, rows):
    """log.csv from the `StepLog` rows, through a temporary file renamed over it (a run
    killed while writing leaves the previous log whole)."""
    if not rows:
        return
    tmp = path.with_name(path.name + ".tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def first_limit_index(sigma_bag_max, sigma_limit):
    """Index of the first increment whose largest bag stress reaches sigma_limit (Pa),
    to 0.1 %; None if none does."""
    reached = np.flatnonzero(np.asarray(sigma_bag_max) >= LIMIT_FRACTION * sigma_limit)
    return int(reached[0]) if reached.size else None


def limit_u2(u2, sigma_bag_max, sigma_limit):
    """"u2 at sigma_limit": the platen displacement (m) at which the largest bag stress
    first reaches sigma_limit (Pa; None if never), from the per-increment columns u2 and
    sigma_bag_max. This is the one definition used by the summary, the report, the
    thesis table and the demos. The bag stress is capped at sigma_limit, so within the
    increment where it is first reached the crossing is extrapolated with the slope of
    the increment before (clipped to that increment); the value then does not depend on
    where the increments end."""
    u2, sig = np.asarray(u2, dtype=float), np.asarray(sigma_bag_max, dtype=float)
    i = first_limit_index(sig, sigma_limit)
    if i is None:
        return None
    if i < 2 or not sig[i - 1] > sig[i - 2]:
        return float(u2[i])
    slope = (sig[i - 1] - sig[i - 2]) / (u2[i - 1] - u2[i - 2])
    return float(min(max(u2[i - 1] + (sigma_limit - sig[i - 1]) / slope, u2[i - 1]), u2[i]))


def history_limit_u2(hist, sigma_limit):
    """`limit_u2` of a list of `SoilbagState` rows."""
    return limit_u2([st.u2 for st in hist], [st.sigma_bag_max for st in hist], sigma_limit)


class BandProbe:
    """Called after each committed increment (as ``checkpoint`` of `Soilbag.run`): the
    shear bands (`shear_bands.measure` on the deviatoric strain rate of that increment)
    at the first increment at or beyond each u2 of BAND_STATES and at the first increment
    whose largest bag stress reaches sigma_limit, then `BagRecord.record` of ``bag`` (if
    any) and the wrapped ``checkpoint`` (if any). ``log_path`` (if given) is rewritten
    with the attempts so far before each checkpoint, so that a killed run keeps the log of
    every committed increment next to its history. ``states``: (label, u2 in m,
    `ShearBands` on rank 0, None elsewhere) in the order measured (collective)."""

    def __init__(self, scene, checkpoint=None, bag=None, clock=None, log_path=None):
        self.scene = scene
        self.log_path = log_path
        self.checkpoint = checkpoint
        self.bag = bag
        self.clock = clock or WallClock()
        self.states = []
        done = scene.history[-1] if scene.history else None     # a restarted run
        self._pending = [u for u in BAND_STATES if done is None or u > done.u2]
        self._limit = done is not None and any(
            st.sigma_bag_max >= LIMIT_FRACTION * scene.bag.material.sigma_limit
            for st in scene.history)

    def __call__(self, stepper, log):
        st = self.scene.history[-1]
        d_lambda = log.rows[-1]["d_lambda"]
        while self._pending and st.u2 >= self._pending[0] * (1 - 1e-9):
            self.measure(f"u2 = {self._pending.pop(0) * 100:.1f} cm", d_lambda)
        limit = LIMIT_FRACTION * self.scene.bag.material.sigma_limit
        if not self._limit and st.sigma_bag_max >= limit:
            self._limit = True
            self.measure("sigma_limit", d_lambda)
        if self.bag is not None:
            with self.clock.part("bag record"):
                self.bag.record()
        if self.log_path is not None and self.scene.comm.rank == 0:
            with self.clock.part("checkpoints"):
                _write_log(self.log_path, log.rows)
        if self.checkpoint is not None:
            with self.clock.part("checkpoints"):
                self.checkpoint(stepper, log)

    def finish(self, stepper, log):
        """End of a run that reached its final load: the wrapped checkpoint's `finish`."""
        if self.checkpoint is not None:
            self.checkpoint.finish(stepper, log)

    def measure(self, label, d_lambda):
        """Measure the current state under ``label`` (``d_lambda``: its load step, m)."""
        from . import shear_bands
        from .fem.output import band_cells

        with self.clock.part("band measures"):
            cells = gather_on_rank0(self.scene.comm,
                                    *band_cells(self.scene.problem, d_lambda))
            result = None if cells is None else shear_bands.measure(*cells)
        self.states.append((label, self.scene.history[-1].u2, result))


class BagRecord:
    """sigma_bag along the bag at the start and after each `record` (collective):
    ``rows`` on rank 0, (u2 in m, x (n, 2) of the bag cells in m, sigma_bag (n,) in Pa),
    with x and sigma_bag None for a bag of uniform tension (its value is the history's
    sigma_bag); empty on the other ranks."""

    def __init__(self, scene):
        self.scene = scene
        self.rows = []
        self.record()

    def record(self):
        """Append the current state (collective)."""
        scene = self.scene
        u2 = scene.history[-1].u2 if scene.history else 0.0
        if not hasattr(scene.bag, "distribution"):
            if scene.comm.rank == 0:
                self.rows.append((u2, None, None))
            return
        joined = gather_on_rank0(scene.comm, *scene.bag.distribution())
        if joined is not None:
            self.rows.append((u2, *joined))


class InterfaceRecord:
    """The frictional interface along the bag (`FrictionalBag.interface_distribution`:
    x1, x2 in m, g_T in m, tau and p_n in Pa, stick 0/1, sigma_bag in Pa per point) of
    the first converged increment at or beyond each u2 of FIELD_STATES, of the first one
    whose largest bag stress reaches sigma_limit, and of the last one. Recorded before each commit (an
    observer of `Soilbag.observe_before_commit`: the values need the mesh of the
    increment's start), collective; ``states`` [(label, u2 in m, rows)] on rank 0. After
    a restart it holds the states after the restart only."""

    COLUMNS = ("x1", "x2", "g_T", "tau", "p_n", "stick", "sigma_bag")

    def __init__(self, scene):
        self.scene = scene
        self.states = []
        self.last = None
        done = scene.history[-1].u2 if scene.history else -1.0
        self._pending = [u for u in FIELD_STATES if u > done]
        self._limit = False
        scene.observe_before_commit(self)

    def __call__(self, lam, rec, contact):
        scene = self.scene
        u2 = contact["u2"]
        sigma_max = scene.bag.truss_state()["sigma_bag_max"]
        rows = gather_on_rank0(scene.comm, scene.bag.interface_distribution())
        if rows is None:
            return
        self.last = (f"end, u2 = {u2 * 100:.2f} cm", u2, rows)
        while self._pending and u2 >= self._pending[0] * (1 - 1e-9):
            self._pending.pop(0)
            self.states.append((f"u2 = {u2 * 100:.2f} cm", u2, rows))
        if not self._limit and sigma_max >= LIMIT_FRACTION * scene.bag.material.sigma_limit:
            self._limit = True
            self.states.append((f"sigma_limit, u2 = {u2 * 100:.2f} cm", u2, rows))

    def write(self, out: Path, H0: float):
        """interface_along_bag.csv (label, u2 in m and the COLUMNS per point) and
        interface_along_bag.png (rank 0; nothing before the first increment)."""
        from . import soilbag_figures

        states = list(self.states)
        if self.last is not None and (not states or states[-1][1] != self.last[1]):
            states.append(self.last)
        if not states:
            return
        with (out / "interface_along_bag.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["state", "u2", *self.COLUMNS])
            for label, u2, rows in states:
                w.writerows([label, u2, *r] for r in rows)
        soilbag_figures.interface_along_bag(out / "interface_along_bag.png",
                                            [(label, rows) for label, _, rows in states],
                                            self.scene.bag.friction_angle, H0)


def bag_states(hist, rows, sigma_limit):
    """The states of the bag-stress figures from the history ``hist`` (`SoilbagState`
    rows) and the `BagRecord` rows: [(label, x or None, sigma_bag)] at the first row at
    or beyond each u2 of FIELD_STATES, where the largest bag stress first reaches
    sigma_limit (Pa) and at the end, in the order of u2; and the histories at the bag
    points, (u2 (m), {name: sigma_bag (Pa)}): the bag cells nearest to BAG_POINTS in the
    first row (the start of the run; on a restart, the restart state) (one curve "uniform" for a bag of uniform tension)."""
    from .soilbag_figures import BAG_POINTS

    by_u2 = {st.u2: st.sigma_bag_max for st in hist}
    if rows[0][1] is None:
        u2 = np.array([st.u2 for st in hist])
        sigma = np.array([st.sigma_bag for st in hist])
        points = {"uniform": sigma}
        values = [(None, s) for s in sigma]
    else:
        u2 = np.array([r[0] for r in rows])
        x0 = rows[0][1]
        near = {name: int(np.argmin(np.linalg.norm(x0 - X, axis=1)))
                for name, X in BAG_POINTS.items()}
        points = {name: np.array([r[2][i] for r in rows]) for name, i in near.items()}
        values = [(r[1], r[2]) for r in rows]
    sig_max = np.array([by_u2[u] for u in u2])
    chosen = {}
    for u in FIELD_STATES:
        i = np.flatnonzero(u2 >= u * (1 - 1e-9))
        if i.size:
            chosen.setdefault(int(i[0]), f"u2 = {u2[i[0]] * 100:.2f} cm")
    i = first_limit_index(sig_max, sigma_limit)
    if i is not None:
        chosen[i] = f"sigma_limit, u2 = {u2[i] * 100:.2f} cm"
    chosen.setdefault(u2.size - 1, f"end, u2 = {u2[-1] * 100:.2f} cm")
    states = [(chosen[i], *values[i]) for i in sorted(chosen)]
    return states, (u2, points)


def _bag_figures(out, hist, rows, sigma_limit, H0, interface):
    """bag_stress_along_circumference.png, bag_stress_at_points.png and its data
    bag_stress_at_points.csv (u2 in m, sigma_bag in Pa; `bag_states`)."""
    from . import soilbag_figures

    states, (u2, points) = bag_states(hist, rows, sigma_limit)
    with (out / "bag_stress_at_points.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["u2", *points])
        w.writerows(zip(u2, *points.values()))
    soilbag_figures.bag_distribution(out / "bag_stress_along_circumference.png", states,
                                     sigma_limit, H0, interface)
    soilbag_figures.bag_point_histories(out / "bag_stress_at_points.png", u2, points,
                                        sigma_limit, interface)


def _point_stress_text(st, sigma_limit) -> str:
    """For a bag with point stresses (the frictional bag) whose facet means stay below
    sigma_limit: the largest point stress, if a point reached sigma_limit; else ""."""
    point = st.sigma_bag_point_max
    if not (math.isfinite(point) and point >= LIMIT_FRACTION * sigma_limit):
        return ""
    return (f"; a point of the bag reached it ({point / 1e6:.2f} MPa; the largest facet "
            f"mean {st.sigma_bag_max / 1e6:.2f} MPa)")


def _summary(path, hist, stop, wall, stats, bands, sigma_limit, d50, interface,
             checkpoint=None, restarted=False, log_rows=(), seconds=None):
    last = hist[-1]
    u2_lim = history_limit_u2(hist, sigma_limit)
    thesis = thesis_limit_text(interface)
    lines = [
        f"run: {stop}",
        f"mesh: {stats['cells']} cells (h = {stats['h'] * 100:.2f} cm), wall time {wall:.0f} s"
        + (" (since the restart)" if restarted else "")
        + _seconds_text(seconds),
        f"last u2 = {last.u2 * 100:.3f} cm: F_v = {last.F_v / 1e3:.1f} kN/m, p_v = "
        f"{last.p_v / 1e3:.0f} kPa, sigma_bag = {last.sigma_bag / 1e6:.2f} MPa (min "
        f"{last.sigma_bag_min / 1e6:.2f}, max {last.sigma_bag_max / 1e6:.2f}), "
        f"dL/L0 = {last.dL_over_L0:.4f}, dV/V0 = {last.dV_over_V0:.2e}",
        f"sigma_limit first reached at u2 = {u2_lim * 100:.2f} cm ({thesis})"
        if u2_lim is not None else
        f"sigma_limit not reached up to u2 = {last.u2 * 100:.2f} cm ({thesis})"
        + _point_stress_text(last, sigma_limit),
    ]
    lines += [f"shear bands at {label} (measured at u2 = {u2 * 100:.2f} cm on the deviatoric "
              f"strain rate of that increment, soilbag_fenicsx.shear_bands): {b.describe(d50)}"
              for label, u2, b in bands]
    if not bands:
        lines.append("shear bands: no committed increment measured")
    far = [r for r in log_rows if r.get("converged") and r.get("points_below_e_d_far", 0)]
    if far:
        lines.append(
            f"warning: material: {len(far)} increments evaluated the law below e_d far from "
            f"the tension cut-off apex (f_d = 0 there; up to "
            f"{max(r['points_below_e_d_far'] for r in far)} points, column "
            "points_below_e_d_far of log.csv; docs/material.md)")
    if checkpoint is not None:
        lines.append(checkpoint.summary())
    path.write_text("\n".join(lines) + "\n")


def _seconds_text(seconds):
    """" (increments 61.0 s, fields and history 1.2 s, ...), then the figures 25 s" of the
    parts of a run's wall time (``seconds``: name -> s, "figures" after the run)."""
    if not seconds:
        return ""
    during = ", ".join(f"{k} {v:.1f} s" for k, v in seconds.items() if k != "figures")
    after = f", then the figures {seconds['figures']:.0f} s" if "figures" in seconds else ""
    return f" ({during}){after}"


def _band_record(label, u2, b):
    def num(v):
        return float(v) if np.isfinite(v) else None

    return dict(label=label, u2=u2, resolved=b.resolved, reason=b.reason,
                inclination_deg=num(b.inclination_deg), thickness=num(b.thickness),
                element_size=num(b.element_size),
                segments=sum(s.resolved for s in b.segments))


def _key_results(path, scene, stats, bands, dist, sigma_limit, d50, seconds=None):
    """KEY_RESULTS (JSON) with what the thesis table needs beyond history.csv:
    sigma_limit, d50, B0, H0, h, the shear bands of each measured state (`BandProbe`)
    and where sigma_bag is largest at the end of the run (SI units; None where not
    available), and ``seconds``: the wall seconds of the run ("run", from the first
    increment to the end of the load), of its attempted increments and of the parts of
    `WallClock` (the figures after the run)."""
    where = None
    if dist is not None:
        x, s = dist
        i = int(np.argmax(s))
        where = dict(x1=float(x[i, 0]), x2=float(x[i, 1]), sigma_bag=float(s[i]))
    data = dict(sigma_limit=sigma_limit, d50=d50,
                B0=scene.sm.B0, H0=scene.sm.H0, h=stats["h"],
                sigma_bag_max_at=where,
                bands=[_band_record(label, u2, b) for label, u2, b in bands],
                seconds={k: round(v, 2) for k, v in (seconds or {}).items()})
    path.write_text(json.dumps(data, indent=1) + "\n")


# ---------------------------------------------------------------------------------------
# the table of key results against the thesis (DESIGN section 9)
# ---------------------------------------------------------------------------------------

def read_history(path) -> dict[str, np.ndarray]:
    """history.csv as columns of floats (one entry per converged increment)."""
    with Path(path).open(newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path} has no data rows")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def _cm(x):
    return f"{x * 100:.2f} cm"


def thesis_table(hist: dict, key: dict | None, sigma_limit: float, interface: str,
                 against: dict | None = None) -> list[str]:
    """Markdown lines: the key results of a run next to the thesis values.

    hist      columns of history.csv (`read_history`)
    key       KEY_RESULTS of the run (None: the field-based rows say so; with
              ``band_resolved`` false the band rows say it is not resolved)
    against   history columns of a frictionless run, for the interlocked p_v comparison
    """
    u2, last = hist["u2"], hist["u2"][-1]
    i = first_limit_index(hist["sigma_bag_max"], sigma_limit)
    u2_lim = limit_u2(u2, hist["sigma_bag_max"], sigma_limit)
    upto = slice(None, None if i is None else i + 1)
    dv = hist["dV_over_V0"][upto]
    dv_ext = float(dv[np.argmax(np.abs(dv))])
    ml = analytical.matsuoka_liu(np.array([max(last, 1e-9)]),
                                 key["B0"] if key else 0.40, key["H0"] if key else 0.10)
    pv_ml = float(ml.p_v[0])
    not_reached = f"not reached (run ended at u2 = {_cm(last)})"
    rows = [("u2 at which sigma_bag (max) reaches sigma_limit",
             _cm(u2_lim) if u2_lim is not None else not_reached,
             _cm(THESIS[interface]["u2_limit"]) if interface in THESIS
             else thesis_limit_text(interface))]

    def expected(text):
        """The thesis column: the interlocked FE's, which a frictional run can only be
        set against."""
        return text if interface == "interlocked" else f"not computed (interlocked: {text})"

    bands = key.get("bands") if key else None
    if interface == "frictionless":
        rows.append(("dV/V0 of largest magnitude" + (" up to sigma_limit" if u2_lim else ""),
                     f"{dv_ext * 100:.2f} %", THESIS["frictionless"]["dV"]))
        rows.append((f"p_v at u2 = {_cm(last)} against Matsuoka & Liu (K = 3)",
                     f"{hist['p_v'][-1] / 1e3:.0f} kPa (M&L {pv_ml / 1e3:.0f} kPa)",
                     "close to the analytical model"))
        if not bands:
            rows.append(("shear bands", "not available", _thesis_band(None)))
        for b in bands or ():
            rows.append((f"shear band at {b['label']} (u2 = {_cm(b['u2'])})",
                         _band_text(b, key), _thesis_band(b["label"])))
    else:
        at = key.get("sigma_bag_max_at") if key else None
        rows.append(("where sigma_bag is largest (end of run)",
                     "not available" if at is None else
                     f"x1 = {_cm(at['x1'])}, x2 = {_cm(at['x2'])} "
                     f"({at['sigma_bag'] / 1e6:.1f} MPa; mid-length is x1 = 0)",
                     expected("at mid-length")))
        rows.append(("shear bands (end of run)",
                     _band_text(bands[-1], key) if bands else "not available",
                     expected("no discrete shear band")))
        if against is None:
            pv = (f"{hist['p_v'][-1] / 1e3:.0f} kPa at {_cm(last)} (M&L {pv_ml / 1e3:.0f} "
                  "kPa); no frictionless run given (soilbag report DIR --against DIR2)")
        else:
            u = min(last, float(against["u2"][-1]))
            mine = float(np.interp(u, u2, hist["p_v"]))
            other = float(np.interp(u, against["u2"], against["p_v"]))
            pv = (f"{mine / 1e3:.0f} kPa against {other / 1e3:.0f} kPa frictionless at "
                  f"u2 = {_cm(u)} ({'higher' if mine > other else 'not higher'})")
        rows.append(("p_v", pv, expected("higher than frictionless")))
    thesis = (f"thesis ({interface} FE)" if interface in THESIS
              else "thesis (frictionless and interlocked FE only)")
    lines = [f"| quantity | this run | {thesis} |", "|---|---|---|"]
    lines += [f"| {q} | {v} | {t} |" for q, v, t in rows]
    return lines


def _thesis_band(label):
    """Thesis band of the frictionless bag at a `BandProbe` state label (sigma_limit is
    reached at u2 = 1.9 cm there); all states for None or the end of the run."""
    thesis = THESIS["frictionless"]
    by_label = {f"u2 = {u * 100:.1f} cm": v for u, v in thesis["inclination"].items()}
    by_label["sigma_limit"] = thesis["inclination"][thesis["u2_limit"]]
    incl = by_label.get(label) or ", ".join(f"{v} at u2 = {_cm(u)}"
                                            for u, v in thesis["inclination"].items())
    return f"inclination {incl}; thickness {thesis['thickness']}"


def _band_text(b, key):
    """Table cell of a KEY_RESULTS band record."""
    if not b["resolved"]:
        return f"not resolved: {b['reason']}"
    return (f"{b['inclination_deg']:.1f} deg, {b['thickness'] / key['d50']:.1f} d50 "
            f"({b['thickness'] * 1e3:.1f} mm; elements {b['element_size'] * 1e3:.1f} mm)")


def _figures(out, hist, sm, interface, sigma_limit):
    """fig4_14_bag.png and fig4_15_pv_volume.png of the history ``hist`` against the
    analytical models, titled by the ``interface``; the bag-stress curve marks
    sigma_limit (Pa) and the u2 where it is first reached (`history_limit_u2`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    u2 = np.array([s.u2 for s in hist])
    ua = np.linspace(1e-6, max(u2.max(), 1e-4), 200)
    B0, H0 = sm.B0, sm.H0
    ml = analytical.matsuoka_liu(ua, B0, H0)
    sc = analytical.semicircle(ua, analytical.semicircle_initial_state(B0, H0, "A").B0_star, H0)
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(u2 * 100, [s.dL_over_L0 for s in hist], "k-o", ms=3, label="FE")
    ax[0].plot(ua * 100, ml.dL_over_L0, "b--", label="Matsuoka & Liu")
    ax[0].plot(ua * 100, sc.dL_over_L0, "g:", label="semicircle A")
    ax[0].set(xlabel="u2 (cm)", ylabel="dL/L0", title="(a) perimeter")
    ax[1].plot(u2 * 100, [s.sigma_bag / 1e6 for s in hist], "k-o", ms=3, label="FE mean")
    if interface != "frictionless":     # the tension varies along the bag
        ax[1].plot(u2 * 100, [s.sigma_bag_max / 1e6 for s in hist], "k--", label="FE max")
    ax[1].axhline(sigma_limit / 1e6, color="r", ls="--", lw=1, label="sigma_limit")
    u2_lim = history_limit_u2(hist, sigma_limit)
    if u2_lim is not None:
        ax[1].axvline(u2_lim * 100, color="r", ls=":", lw=1,
                      label=f"reached at u2 = {u2_lim * 100:.2f} cm")
    ax[1].plot(ua * 100, ml.sigma_bag / 1e6, "b--", label="Matsuoka & Liu")
    ax[1].plot(ua * 100, sc.sigma_bag / 1e6, "g:", label="semicircle A")
    ax[1].set(xlabel="u2 (cm)", ylabel="sigma_bag (MPa)", title="(b) bag stress")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend()
    fig.suptitle(title(interface, "perimeter and bag stress",
                       THESIS_FIGURES[interface]["bag"]))
    fig.tight_layout()
    fig.savefig(out / "fig4_14_bag.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(u2 * 100, [s.p_v / 1e3 for s in hist], "k-o", ms=3, label="FE top, mean")
    ax[0].plot(u2 * 100, [s.p_v_bottom / 1e3 for s in hist], "r-", lw=1, label="FE bottom")
    ax[0].plot(ua * 100, ml.p_v / 1e3, "b--", label="Matsuoka & Liu (K = 3)")
    ax[0].plot(ua * 100, sc.p_v / 1e3, "g:", label="semicircle A (K = 3)")
    ax[0].set(xlabel="u2 (cm)", ylabel="p_v (kPa)", title="(a) vertical pressure")
    ax[1].plot(u2 * 100, [s.dV_over_V0 * 100 for s in hist], "k-o", ms=3)
    ax[1].set(xlabel="u2 (cm)", ylabel="dV/V0 (%)", title="(b) volume change")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend()
    fig.suptitle(title(interface, "vertical pressure and volume",
                       THESIS_FIGURES[interface]["pv_volume"]))
    fig.tight_layout()
    fig.savefig(out / "fig4_15_pv_volume.png", dpi=130)
    plt.close(fig)


#: frame labels of the profiles: the thesis draws them at u2 = 0.2, 0.5 cm and where
#: sigma_bag reaches sigma_limit (1.9 cm frictionless, 1.4 cm interlocked)
PROFILE_STATES = ("u2 = 0.2 cm", "u2 = 0.5 cm", "sigma_limit")


def _shear_label(labels) -> str:
    """The "u1 = ... cm" label of a field frame of a shear stage ("" for none)."""
    return next((label for label in labels if label.startswith("u1 = ")), "")


def field_pictures(out, interface, part=0, parts=1):
    """Figures from the field frames of the run in ``out`` (none without fields.pvd),
    titled by the run's ``interface``: contour plots fields_<field>.png
    (`pictures.contour_figure`) of every field of `pictures.FIELDS`, one panel per frame at
    the thesis u2 states (FIELD_STATES) the run reached (a run sheared on top: at the
    first, middle and last frame of the shear); deformed_e.png, the void ratio
    of the last frame; the profiles along the sections
    (`soilbag_figures.profile_figures`) at the frames of PROFILE_STATES;
    point_histories.png at the tracked elements over all frames. A run that reached
    none of the states is drawn at its last frame. Of these pictures (in that order) only
    every ``parts``-th, from the ``part``-th on, is drawn: the ranks of a run share them.
    Returns the paths written."""
    from . import pictures, soilbag_figures
    from .results import PVD, FieldSeries

    if not (Path(out) / PVD).is_file():
        return []
    series = FieldSeries(out)
    last = len(series) - 1

    def frames(labels):
        found = [series.labelled(label) for label in labels]
        return sorted({i for i in found if i is not None}) or [last]

    contours = frames(f"u2 = {u * 100:.1f} cm" for u in FIELD_STATES)
    sheared = [i for i, f in enumerate(series.frames) if _shear_label(f.labels)]
    if sheared:
        # a shear load on top: the first, the middle and the last frame of the shear
        contours = sorted({sheared[0], sheared[len(sheared) // 2], sheared[-1]})
    profiles = frames(PROFILE_STATES)
    grids = {}

    def panel(i):
        if i not in grids:
            grids[i] = series.mesh(i)
        frame = series.frames[i]
        limit = " (sigma_limit)" if "sigma_limit" in frame.labels else ""
        shear = _shear_label(frame.labels)
        return grids[i], f"u2 = {frame.u2 * 100:.2f} cm{limit}" + (f", {shear}" if shear
                                                                    else "")

    # the thesis has no pictures of a soilbag sheared on top
    figures = {"fields": {}, "deformed": None} if sheared else THESIS_FIGURES[interface]

    def contour(field):
        return [pictures.contour_figure(out / f"fields_{field}.png",
                                        [panel(i) for i in contours], field,
                                        title(interface, pictures.FIELDS[field][0],
                                              figures["fields"].get(field)))]

    drawings = [lambda field=field: contour(field) for field in pictures.FIELDS]
    drawings.append(lambda: [pictures.contour_figure(
        out / "deformed_e.png", [panel(last)], "e",
        title(interface, "void ratio on the deformed section", figures["deformed"]))])
    drawings.append(lambda: soilbag_figures.profile_figures(out, [panel(i) for i in profiles],
                                                            interface))
    drawings.append(lambda: [soilbag_figures.point_histories(out / "point_histories.png",
                                                             series, interface)])
    return [path for draw in drawings[part::parts] for path in draw()]
