"""Accuracy against cost of the hypoplastic point integrators (rk23 against the theta method).

Fixed strain paths from a dense isotropic state (e0 = 0.60, p = 100 kPa), each applied as N
equal increments D_total / N (and spin increments W_total / N), integrated with
`soilbag_fenicsx.material.update` on one material point:

* ``a_nonpolar``      non-polar, plane strain, d22 = -0.05 (axial), d11 = +0.02 in total;
* ``b_polar``         polar, D = [-0.02, 0.01, 0, 0.02, -0.01, 20, -10] (k in 1/m,
                      d50 = 0.5 mm) in total, total macro-spin 0.01 rad;
* ``b_polar_nospin``  diagnostic: path b without the spin, which separates the integrator
                      error from the error of applying each spin increment as a rotation
                      before the integration of the increment (first order in dW).

Reference: rk23 at tol = 1e-12 with N = 2000 increments, checked against N = 4000 and 8000.
Knobs: rk23 tol in (1e-2 ... 1e-8) at N = 10 and N = 100; theta method (theta = 0.5 and 1.0,
eps_tol = 1e-8) over N in (1 ... 500); rk23 at the default tol over N.

Error: max over the increment ends k/N of the path of |S - S_ref| / |S_ref| (stress part,
the first 5 components), also at the path end only, and the same for the couple stresses
(m31, m32) of the polar paths. Cost: wall time per point-path without the tangent, measured
on a batch of identical points (up to 20000, fewer for long paths, so that every
measurement lasts about the same) updated in chunks of 1000 points per call; all
configurations interleaved (shuffled) in each of 3 repeats. The machine is shared, so the
reported ``time_us`` sums over the increments the minimum call time over chunks and
repeats (all chunks of an increment do identical work; preemption is filtered at the ~1 ms
granularity of one call); ``time_us_total`` is the plain minimum over repeats of the batch
wall time. A second table times single FE-sized increments (norm 1e-4 and 1e-3) from the
mid-path reference state with and without the consistent tangent. A last diagnostic
compares, on path b, the kernel's treatment of the spin (rotate by dW, then integrate)
with a symmetric splitting emulated through the public API.

Writes into ``--out`` (default ``results/benchmarks/point_integrator/``): ``path_errors.csv``,
``reference.csv``, ``fe_increment.csv``, ``spin_split.csv``, ``error_vs_time.png``,
``couple_stress_error_vs_time.png``, ``run_info.txt``; prints a summary.

Usage: ``NUMBA_NUM_THREADS=1 python benchmarks/accuracy/point_integrator.py [--out DIR]
[--quick]`` (full run 2-3 min on 2 shared cores; ``--quick`` a few seconds, used by
tests/test_benchmark_smoke.py). See benchmarks/accuracy/README.md for the results.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import gc
import math
import os
import platform
import random
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import NullFormatter  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from provenance import git_head  # noqa: E402
from soilbag_fenicsx.material import (QUARTZ_SAND, IntegratorSettings,  # noqa: E402
                                      update)

P0 = 100.0e3
E0 = 0.60
S_ISO = np.array([-P0, -P0, -P0, 0.0, 0.0, 0.0, 0.0])
D50 = QUARTZ_SAND.d50
DEFAULT_TOL = IntegratorSettings().tol


@dataclass(frozen=True)
class StrainPath:
    name: str
    label: str
    D_total: np.ndarray   # [d11, d22, d33, d12, d21, k31, k32], curvatures in 1/m
    spin: float           # total macro-spin W12 (rad)
    polar: bool

    @property
    def norm(self) -> float:
        """Kernel norm of the total increment (curvatures times d50)."""
        d = self.D_total.copy()
        d[5:] *= D50
        return float(np.linalg.norm(d))


PATHS = {
    "a_nonpolar": StrainPath("a_nonpolar", "(a) non-polar biaxial-like: d22=-5%, d11=+2%",
                             np.array([0.02, -0.05, 0.0, 0.0, 0.0, 0.0, 0.0]), 0.0, False),
    "b_polar": StrainPath("b_polar", "(b) polar shear + curvature, spin 0.01",
                          np.array([-0.02, 0.01, 0.0, 0.02, -0.01, 20.0, -10.0]), 0.01, True),
    "b_polar_nospin": StrainPath("b_polar_nospin", "(b') polar path b without spin",
                                 np.array([-0.02, 0.01, 0.0, 0.02, -0.01, 20.0, -10.0]), 0.0,
                                 True),
}


@dataclass(frozen=True)
class Plan:
    paths: tuple
    N_list: tuple
    tols: tuple
    tol_N: tuple
    thetas: tuple
    ref_N: int
    ref_tol: float
    check_N: tuple
    points: int
    chunk: int
    target_s: float
    repeats: int
    fe_repeats: int
    fe_sizes: tuple
    fe_tols: tuple
    fe_points: int
    split_N: tuple


FULL = Plan(paths=tuple(PATHS), N_list=(1, 2, 5, 10, 20, 50, 100, 200, 500),
            tols=(1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8), tol_N=(10, 100), thetas=(0.5, 1.0),
            ref_N=2000, ref_tol=1e-12, check_N=(4000, 8000), points=20000, chunk=1000,
            target_s=0.2, repeats=3, fe_repeats=5, fe_sizes=(1e-4, 1e-3),
            fe_tols=(1e-3, 1e-4, 1e-5, 1e-6), fe_points=20000, split_N=(10, 100, 1000, 4000))

QUICK = Plan(paths=("a_nonpolar", "b_polar"), N_list=(1, 10), tols=(1e-2, 1e-4, 1e-6),
             tol_N=(10,), thetas=(0.5, 1.0), ref_N=200, ref_tol=1e-10, check_N=(400,),
             points=200, chunk=100, target_s=0.01, repeats=2, fe_repeats=2,
             fe_sizes=(1e-3,),
             fe_tols=(1e-4,), fe_points=200, split_N=(10, 100, 400))


@dataclass
class Config:
    path: str
    knob: str          # curve of the plot
    N: int
    settings: IntegratorSettings
    # filled in by the accuracy run
    err_S: float = math.nan
    err_S_end: float = math.nan
    err_m: float = math.nan
    err_m_end: float = math.nan
    sub_per_inc: float = math.nan
    sub_per_path: float = math.nan
    status: str = "ok"
    n_points: int = 0
    S_end: np.ndarray | None = None
    times: list = dataclasses.field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    time_robust: float = math.nan

    @property
    def time_us(self) -> float:
        return self.time_robust * 1e6

    @property
    def time_us_total(self) -> float:
        return min(self.times) * 1e6 if self.times else math.nan


def _settings(polar, scheme="rk23", **kw) -> IntegratorSettings:
    return IntegratorSettings(scheme=scheme, polar=polar, **kw)


def knob_label(knob: str) -> str:
    return {"rk23_tol_N10": "rk23, tol 1e-2..1e-8, N=10",
            "rk23_tol_N100": "rk23, tol 1e-2..1e-8, N=100",
            "theta0.5_N": "theta=0.5, eps_tol=1e-8, over N",
            "theta1.0_N": "theta=1.0, eps_tol=1e-8, over N",
            "rk23_default_N": f"rk23, tol={DEFAULT_TOL:g} (default), over N"}.get(knob, knob)


def build_configs(plan: Plan) -> list[Config]:
    configs = []
    for name in plan.paths:
        polar = PATHS[name].polar
        for N in plan.tol_N:
            for tol in plan.tols:
                configs.append(Config(name, f"rk23_tol_N{N}", N, _settings(polar, tol=tol)))
        for theta in plan.thetas:
            for N in plan.N_list:
                configs.append(Config(name, f"theta{theta:.1f}_N", N,
                                      _settings(polar, "theta", theta=theta, eps_tol=1e-8)))
        for N in plan.N_list:
            configs.append(Config(name, "rk23_default_N", N, _settings(polar, tol=DEFAULT_TOL)))
    return configs


# --------------------------------------------------------------------------- integration


def run_path(path: StrainPath, N: int, settings: IntegratorSettings, n_points: int = 1):
    """Apply the path as N increments to n_points identical points.

    Returns (history (N, 7) of point 0 at the increment ends, substeps (N,) of point 0,
    status message, all points identical and ok).
    """
    S = np.tile(S_ISO, (n_points, 1))
    e = np.full(n_points, E0)
    D = np.tile(path.D_total / N, (n_points, 1))
    dW = path.spin / N
    hist = np.empty((N, 7))
    sub = np.empty(N)
    for k in range(N):
        res = update(S, e, D, dW, settings=settings, tangent=False)
        if not res.ok:
            i, msg = res.failures()[0]
            return hist[:k], sub[:k], f"increment {k + 1}/{N}: {msg}"
        S, e = res.S, res.e
        hist[k] = S[0]
        sub[k] = res.substeps[0]
    return hist, sub, "ok"


def timed_path(path: StrainPath, N: int, settings: IntegratorSettings, n_points: int,
               chunk: int):
    """Time the path on n_points identical points, updated in chunks of ``chunk`` points.

    Returns (t, S_end): t (N, n_chunks) wall times (s) of every update call (increment k,
    chunk j), and the end state of point 0 (None unless all points succeeded with the
    same end state). All chunks of one increment do identical work, so the minimum over
    chunks (and repeats) is the cost of that increment free of preemption by other
    processes, at the millisecond granularity of one call.
    """
    n_chunks = max(1, n_points // chunk)
    n_points = n_chunks * chunk
    S = np.tile(S_ISO, (n_points, 1))
    e = np.full(n_points, E0)
    D = np.tile(path.D_total / N, (chunk, 1))
    dW = path.spin / N
    t = np.empty((N, n_chunks))
    ok = True
    gc.disable()    # no collection inside a measurement (gc.collect() itself costs ~0.1 s)
    try:
        for k in range(N):
            for j in range(n_chunks):
                sl = slice(j * chunk, (j + 1) * chunk)
                t0 = time.perf_counter()
                res = update(S[sl], e[sl], D, dW, settings=settings, tangent=False)
                t[k, j] = time.perf_counter() - t0
                S[sl], e[sl] = res.S, res.e
                ok = ok and res.ok
    finally:
        gc.enable()
    same = ok and bool(np.all(S == S[0]))
    return t, (S[0].copy() if same else None)


def rel(a, b) -> float:
    nb = np.linalg.norm(b)
    return float(np.linalg.norm(a - b) / nb) if nb > 0 else math.nan


def path_errors(hist, ref_hist, N, ref_N):
    """(max over path, end) relative errors of the stress and couple-stress parts."""
    stride = ref_N // N
    ref = ref_hist[stride - 1::stride]
    eS = [rel(h[:5], r[:5]) for h, r in zip(hist, ref)]
    em = [rel(h[5:], r[5:]) for h, r in zip(hist, ref)]
    return max(eS), eS[-1], (max(em) if not np.isnan(em).all() else math.nan), em[-1]


def references(plan: Plan):
    """Reference histories and their convergence check against finer N."""
    refs, rows = {}, []
    for name in plan.paths:
        path = PATHS[name]
        st = _settings(path.polar, tol=plan.ref_tol)
        t0 = time.perf_counter()
        hist, sub, status = run_path(path, plan.ref_N, st)
        if status != "ok":
            raise RuntimeError(f"reference of {name} failed: {status}")
        refs[name] = hist
        row = {"path": name, "ref_N": plan.ref_N, "ref_tol": plan.ref_tol,
               "ref_substeps_per_inc": float(sub.mean())}
        for Nc in plan.check_N:
            h, _, status = run_path(path, Nc, st)
            if status != "ok":
                raise RuntimeError(f"reference check of {name} at N={Nc} failed: {status}")
            row[f"diff_S_N{Nc}"] = rel(hist[-1][:5], h[-1][:5])
            row[f"diff_m_N{Nc}"] = rel(hist[-1][5:], h[-1][5:]) if path.polar else math.nan
        row["time_s"] = time.perf_counter() - t0
        for k, c in enumerate(("s11", "s22", "s33", "s12", "s21", "m31", "m32")):
            row[f"end_{c}"] = float(hist[-1][k])
        rows.append(row)
    return refs, rows


def accuracy(configs, refs, plan):
    for c in configs:
        if plan.ref_N % c.N:
            raise ValueError(f"N={c.N} does not divide the reference N={plan.ref_N}")
        hist, sub, status = run_path(PATHS[c.path], c.N, c.settings)
        c.status = status
        if status != "ok":
            continue
        c.err_S, c.err_S_end, c.err_m, c.err_m_end = path_errors(hist, refs[c.path], c.N,
                                                                 plan.ref_N)
        if not PATHS[c.path].polar:
            c.err_m = c.err_m_end = math.nan
        c.S_end = hist[-1].copy()
        c.sub_per_inc = float(sub.mean())
        c.sub_per_path = float(sub.sum())


def timing(configs, plan, seed=1):
    """Interleaved timing: every repeat runs all configurations in a new random order.

    A pilot run on one chunk sizes each batch so that one measurement lasts about
    ``plan.target_s`` (at most ``plan.points`` points) and checks that the batch
    reproduces the single-point accuracy run bit for bit. Reported per point-path:
    ``time_us`` = sum over increments of the minimum call time over chunks and repeats,
    divided by the chunk size (robust against preemption); ``time_us_total`` = minimum
    over repeats of the whole batch wall time divided by the number of points.
    """
    rng = random.Random(seed)
    todo = [c for c in configs if c.ok]
    for c in todo:
        t, S_end = timed_path(PATHS[c.path], c.N, c.settings, plan.chunk, plan.chunk)
        if S_end is None or not np.array_equal(S_end, c.S_end):
            raise RuntimeError(f"batch run of {c.path} {c.knob} N={c.N} differs from the "
                               "single-point run")
        per_point = t.sum() / plan.chunk
        c.n_points = int(min(plan.points, max(plan.chunk, plan.target_s / per_point)))
    best = {}
    for _ in range(plan.repeats):
        order = todo[:]
        rng.shuffle(order)
        for c in order:
            t, _ = timed_path(PATHS[c.path], c.N, c.settings, c.n_points, plan.chunk)
            c.n_points = t.shape[1] * plan.chunk
            c.times.append(t.sum() / c.n_points)
            inc = t.min(axis=1)
            best[id(c)] = inc if id(c) not in best else np.minimum(best[id(c)], inc)
    for c in todo:
        c.time_robust = float(best[id(c)].sum() / plan.chunk)


# --------------------------------------------------------------------------- FE increments


def fe_increments(refs, plan, seed=2):
    """Single FE-sized increments from the mid-path reference state, with/without tangent."""
    rows = []
    jobs = []
    for name in plan.paths:
        path = PATHS[name]
        ref = refs[name]
        k_mid = plan.ref_N // 2 - 1
        S_mid = ref[k_mid]
        e_mid = (1.0 + E0) * math.exp(path.D_total[:3].sum() * (k_mid + 1) / plan.ref_N) - 1.0
        for size in plan.fe_sizes:
            scale = size / path.norm
            D = path.D_total * scale
            dW = path.spin * scale
            exact = update(S_mid, e_mid, D, dW, settings=_settings(path.polar, tol=1e-12),
                           tangent=False)
            dS_ref = exact.S[0] - S_mid
            cand = [(f"rk23 tol={t:g}", _settings(path.polar, tol=t)) for t in plan.fe_tols]
            cand += [(f"theta={th:.1f}", _settings(path.polar, "theta", theta=th, eps_tol=1e-8))
                     for th in plan.thetas]
            for label, st in cand:
                res = update(S_mid, e_mid, D, dW, settings=st, tangent=True)
                row = {"path": name, "increment_norm": size, "config": label,
                       "status": "ok" if res.ok else res.failures()[0][1],
                       "substeps": int(res.substeps[0])}
                if res.ok:
                    dS = res.S[0] - S_mid
                    row["err_dS"] = rel(dS[:5], dS_ref[:5])
                    row["err_S"] = rel(res.S[0][:5], exact.S[0][:5])
                    row["err_dm"] = rel(dS[5:], dS_ref[5:]) if path.polar else math.nan
                    row["times_plain"], row["times_tangent"] = [], []
                    jobs.append((row, S_mid, e_mid, D, dW, st))
                rows.append(row)
    rng = random.Random(seed)
    n = plan.chunk
    n_chunks = max(1, plan.fe_points // n)
    for _ in range(plan.fe_repeats):
        order = [(j, t) for j in jobs for t in (False, True)]
        rng.shuffle(order)
        for (row, S_mid, e_mid, D, dW, st), tangent in order:
            S = np.tile(S_mid, (n, 1))
            e = np.full(n, e_mid)
            Db = np.tile(D, (n, 1))
            ts = row["times_tangent" if tangent else "times_plain"]
            gc.disable()
            try:
                for _ in range(n_chunks):
                    t0 = time.perf_counter()
                    update(S, e, Db, dW, settings=st, tangent=tangent)
                    ts.append((time.perf_counter() - t0) / n)
            finally:
                gc.enable()
    for row in rows:
        for key in ("plain", "tangent"):
            ts = row.pop(f"times_{key}", None)
            row[f"time_{key}_us"] = min(ts) * 1e6 if ts else math.nan
    return rows


# --------------------------------------------------------------------------- spin splitting


def spin_split(plan, tol=1e-10):
    """Diagnostic of the spin treatment on path b (kernel untouched, public API only).

    The kernel rotates the state by the whole dW and then integrates the increment (a
    first-order "Lie" splitting). A symmetric "Strang" splitting is emulated by an update
    with dW/2 followed by a zero-strain update (a pure rotation) with the other dW/2.
    Errors at the path end against the Strang result at the finest N.
    """
    if "b_polar" not in plan.paths:
        return []
    path = PATHS["b_polar"]
    st_ref = _settings(True, tol=plan.ref_tol)
    zero = np.zeros(7)

    def run(N, strang, st):
        S, e = S_ISO.copy(), E0
        for _ in range(N):
            res = update(S, e, path.D_total / N, path.spin / N / (2 if strang else 1),
                         settings=st, tangent=False)
            if not res.ok:
                raise RuntimeError(f"spin-split run failed: {res.failures()[0]}")
            S, e = res.S[0], res.e[0]
            if strang:
                S = update(S, e, zero, path.spin / N / 2, settings=st, tangent=False).S[0]
        return S

    ref = run(plan.split_N[-1], True, st_ref)
    rows = []
    for N in plan.split_N[:-1]:
        st = _settings(True, tol=tol)
        row = {"path": "b_polar", "N": N, "tol": tol, "ref": f"strang N={plan.split_N[-1]}"}
        for name, strang in (("lie_kernel", False), ("strang_emulated", True)):
            S = run(N, strang, st)
            row[f"err_S_{name}"] = rel(S[:5], ref[:5])
            row[f"err_m_{name}"] = rel(S[5:], ref[5:])
        rows.append(row)
    return rows


# --------------------------------------------------------------------------- output

PATH_COLUMNS = ["path", "knob", "scheme", "N", "increment_norm", "tol", "theta", "eps_tol",
                "err_S", "err_S_end", "err_m", "err_m_end", "substeps_per_increment",
                "substeps_per_path", "time_us", "time_us_total", "time_us_repeats",
                "n_points", "status"]


def config_row(c: Config) -> dict:
    st = c.settings
    return {"path": c.path, "knob": c.knob, "scheme": st.scheme, "N": c.N,
            "increment_norm": PATHS[c.path].norm / c.N,
            "tol": st.tol if st.scheme == "rk23" else "",
            "theta": st.theta if st.scheme == "theta" else "",
            "eps_tol": st.eps_tol if st.scheme == "theta" else "",
            "err_S": c.err_S, "err_S_end": c.err_S_end, "err_m": c.err_m,
            "err_m_end": c.err_m_end, "substeps_per_increment": c.sub_per_inc,
            "substeps_per_path": c.sub_per_path, "time_us": c.time_us,
            "time_us_total": c.time_us_total,
            "time_us_repeats": " ".join(f"{t * 1e6:.4g}" for t in c.times),
            "n_points": c.n_points, "status": c.status}


def write_csv(file: Path, rows: list[dict], columns=None) -> None:
    columns = columns or list(rows[0])
    with open(file, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


KNOB_STYLE = {"rk23_tol_N10": ("C0", "o-"), "rk23_tol_N100": ("C1", "s-"),
              "theta0.5_N": ("C2", "^-"), "theta1.0_N": ("C3", "v-"),
              "rk23_default_N": ("C4", "D-")}


def plot(configs, ref_rows, plan, file: Path, key="err_S") -> None:
    """Log-log error against time, one panel per path, one curve per knob.

    ``key`` "err_S" (stress part) or "err_m" (couple stresses, polar paths only)."""
    names = [n for n in plan.paths if key == "err_S" or PATHS[n].polar]
    fig, axes = plt.subplots(1, len(names), figsize=(5.4 * len(names), 4.8), squeeze=False)
    ref_by_path = {r["path"]: r for r in ref_rows}
    what = "stress" if key == "err_S" else "couple stress"
    for ax, name in zip(axes[0], names):
        for knob, (color, style) in KNOB_STYLE.items():
            cs = [c for c in configs if c.path == name and c.knob == knob and c.ok]
            if not cs:
                continue
            t = [c.time_us for c in cs]
            err = [max(getattr(c, key), 1e-16) for c in cs]
            ax.loglog(t, err, style, color=color, ms=4, lw=1.2, label=knob_label(knob))
            for c, ti, ei in ((cs[0], t[0], err[0]), (cs[-1], t[-1], err[-1])):
                txt = (f"tol {c.settings.tol:g}" if knob.startswith("rk23_tol")
                       else f"N={c.N}")
                ax.annotate(txt, (ti, ei), fontsize=6.5, color=color,
                            xytext=(3, 3), textcoords="offset points")
        floor = ref_by_path[name][f"diff_{key[-1]}_N{plan.check_N[0]}"]
        ax.axhline(max(floor, 1e-16), color="0.5", ls=":", lw=1,
                   label=f"reference: N={plan.ref_N} vs N={plan.check_N[0]}")
        ax.set_title(PATHS[name].label, fontsize=9)
        ax.set_xlabel("wall time per point-path (us, without tangent)")
        ax.set_ylabel(f"max over path |{'S' if key == 'err_S' else 'm'} - ref| / |ref| ({what})")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.grid(True, which="major", alpha=0.4)
        ax.grid(True, which="minor", alpha=0.12)
    axes[0][0].legend(fontsize=7, loc="lower left")
    fig.suptitle(f"Point integrator, {what} error vs cost; reference: rk23 tol={plan.ref_tol:g}"
                 f" with N={plan.ref_N} increments; e0={E0}, p0={P0 / 1e3:g} kPa", fontsize=10)
    fig.tight_layout()
    fig.savefig(file, dpi=130)
    plt.close(fig)


def cheapest(configs, path, target, N_min=1):
    ok = [c for c in configs if c.path == path and c.ok and c.N >= N_min
          and c.err_S <= target]
    return min(ok, key=lambda c: c.time_us) if ok else None


def describe(c: Config) -> str:
    st = c.settings
    what = (f"rk23 tol={st.tol:g}" if st.scheme == "rk23"
            else f"theta={st.theta:g} (eps_tol={st.eps_tol:g})")
    return (f"{what}, N={c.N}: err {c.err_S:.2e}, {c.time_us:.3g} us/point-path, "
            f"{c.sub_per_inc:.2f} sub-steps/increment")


def summary(configs, ref_rows, fe_rows, plan, target) -> None:
    print("Reference convergence (relative difference at the path end):")
    for r in ref_rows:
        parts = [f"N={Nc}: S {r[f'diff_S_N{Nc}']:.2e}"
                 + (f", m {r[f'diff_m_N{Nc}']:.2e}" if not math.isnan(r[f"diff_m_N{Nc}"])
                    else "") for Nc in plan.check_N]
        print(f"  {r['path']:15s} ref N={r['ref_N']} tol={r['ref_tol']:g} vs " + "; ".join(parts))
    print()
    hdr = (f"{'path':15s} {'knob':15s} {'N':>4s} {'tol/theta':>9s} {'err_S':>9s} {'err_S_end':>9s}"
           f" {'err_m':>9s} {'sub/inc':>7s} {'us/path':>9s}")
    print(hdr)
    for c in configs:
        st = c.settings
        k = f"{st.tol:g}" if st.scheme == "rk23" else f"{st.theta:g}"
        if not c.ok:
            print(f"{c.path:15s} {c.knob:15s} {c.N:4d} {k:>9s} FAILED: {c.status}")
            continue
        print(f"{c.path:15s} {c.knob:15s} {c.N:4d} {k:>9s} {c.err_S:9.2e} {c.err_S_end:9.2e}"
              f" {c.err_m:9.2e} {c.sub_per_inc:7.2f} {c.time_us:9.3g}")
    print()
    print("Single FE-sized increments from the mid-path state (err of the stress increment):")
    print(f"  {'path':15s} {'|D|':>7s} {'config':15s} {'err_dS':>9s} {'sub':>4s}"
          f" {'us plain':>9s} {'us +C':>9s}")
    for r in fe_rows:
        if r["status"] != "ok":
            print(f"  {r['path']:15s} {r['increment_norm']:7.0e} {r['config']:15s} FAILED: "
                  f"{r['status']}")
            continue
        print(f"  {r['path']:15s} {r['increment_norm']:7.0e} {r['config']:15s} "
              f"{r['err_dS']:9.2e} {r['substeps']:4d} {r['time_plain_us']:9.3g}"
              f" {r['time_tangent_us']:9.3g}")
    print()
    print(f"Cheapest configuration with err_S <= {target:g}:")
    for name in plan.paths:
        c = cheapest(configs, name, target)
        print(f"  {name:15s} " + (describe(c) if c else "none"))
    n_fe = min((n for n in plan.N_list if n >= 50), default=max(plan.N_list))
    print(f"  ... among N >= {n_fe} (increments of FE size, |D| <~ 1e-3):")
    for name in plan.paths:
        c = cheapest(configs, name, target, N_min=n_fe)
        print(f"  {name:15s} " + (describe(c) if c else "none"))


def run_info(argv) -> str:
    head = git_head()
    import numba
    return (f"command: python benchmarks/accuracy/point_integrator.py {' '.join(argv)}\n"
            f"date: {time.strftime('%Y-%m-%d %H:%M:%S')}\ngit HEAD: {head}\n"
            f"python {platform.python_version()}, numpy {np.__version__}, numba "
            f"{numba.__version__}, {platform.machine()}, {len(os.sched_getaffinity(0))} cores\n")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/benchmarks/point_integrator"),
                        help="output folder (default: %(default)s)")
    parser.add_argument("--quick", action="store_true",
                        help="tiny version (few knob values, 200 points) for the smoke test")
    parser.add_argument("--target", type=float, default=1e-4,
                        help="error target of the printed conclusion (default: %(default)g)")
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(argv)
    plan = QUICK if args.quick else FULL
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    # warm the JIT (both schemes, both models, with and without tangent)
    for polar in (False, True):
        for scheme in ("rk23", "theta"):
            update(S_ISO, E0, PATHS["b_polar"].D_total * 1e-3, 1e-5,
                   settings=_settings(polar, scheme), tangent=True)
            update(S_ISO, E0, PATHS["b_polar"].D_total * 1e-3, 1e-5,
                   settings=_settings(polar, scheme), tangent=False)

    refs, ref_rows = references(plan)
    configs = build_configs(plan)
    accuracy(configs, refs, plan)
    timing(configs, plan)
    fe_rows = fe_increments(refs, plan)
    split_rows = spin_split(plan)

    write_csv(out / "path_errors.csv", [config_row(c) for c in configs], PATH_COLUMNS)
    write_csv(out / "reference.csv", ref_rows)
    write_csv(out / "fe_increment.csv", fe_rows)
    if split_rows:
        write_csv(out / "spin_split.csv", split_rows)
    plot(configs, ref_rows, plan, out / "error_vs_time.png")
    if any(PATHS[n].polar for n in plan.paths):
        plot(configs, ref_rows, plan, out / "couple_stress_error_vs_time.png", key="err_m")
    summary(configs, ref_rows, fe_rows, plan, args.target)
    if split_rows:
        print("\nSpin treatment on path b (rk23 tol=1e-10; error at the path end, stress):")
        for r in split_rows:
            print(f"  N={r['N']:5d}: kernel (rotate, then integrate) {r['err_S_lie_kernel']:.2e},"
                  f" symmetric split (emulated) {r['err_S_strang_emulated']:.2e}")
    (out / "run_info.txt").write_text(run_info(argv)
                                      + f"wall time: {time.perf_counter() - t_start:.0f} s\n")
    print(f"\nwrote {', '.join(sorted(f.name for f in out.iterdir()))} to {out}"
          f" ({time.perf_counter() - t_start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
