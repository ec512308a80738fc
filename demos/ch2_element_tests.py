"""Thesis chapter 2: homogeneous element tests on the micro-polar hypoplastic kernel.

Dense (e0 = 0.60) and loose (e0 = 0.85) quartz sand (thesis section 2.3.3 constants) at
p0 = 50, 100, 200, 400 kPa, sheared to 15 % axial strain in the plane-strain biaxial test
(the FE-relevant one) and the drained triaxial test, plus isotropic and oedometric
compression from the same loose and dense states up to 5 MPa and a simple-shear test to
gamma = 1, polar against non-polar. See ``soilbag_fenicsx.element_test`` for what each test
prescribes.

Writes into ``--out`` (default ``results/ch2_element_tests/``):

* ``biaxial.png``, ``triaxial.png``: (a) stress ratio s22/s11, (b) phi_m, (c) eps_v, (d) e
  against the axial strain, (e) e - e_c(p) against the axial strain, (f) e against p (log)
  with the e_i, e_c, e_d lines of Eq. 2.41, the compression paths and the shear paths;
* ``simple_shear.png``: phi_m and e against gamma, polar and non-polar;
* ``biaxial.csv``, ``triaxial.csv``, ``compression.csv``, ``simple_shear.csv``: the histories
  (one long CSV each, one ``case`` per test run; stresses in kPa, compression negative);
* ``summary.csv``: the table printed to stdout (peak phi_m, strain at peak, phi_m at the
  end, final e, e_c at the final mean pressure).

Usage: ``python demos/ch2_element_tests.py [--out DIR] [--quick]``; the full run takes a few
seconds, ``--quick`` (p0 = 100 kPa only, coarse steps) is the smoke test.
"""

from __future__ import annotations

import argparse
import csv
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from soilbag_fenicsx import element_test as et  # noqa: E402
from soilbag_fenicsx.material import QUARTZ_SAND  # noqa: E402

PARAMS = QUARTZ_SAND
DENSE_E0 = 0.60
LOOSE_E0 = 0.85
PRESSURES_KPA = (50, 100, 200, 400)
AXIAL_STRAIN = 0.15
GAMMA_MAX = 1.0
SIMPLE_SHEAR_P0_KPA = 100
COMPRESSION_P0_KPA = 50
COMPRESSION_PMAX_KPA = 5000
COLORS = {50: "tab:blue", 100: "tab:green", 200: "tab:orange", 400: "tab:red"}
STYLES = {"dense": "-", "loose": "--"}


@dataclass
class Case:
    name: str
    test: str
    state: str            # "dense" or "loose"
    e0: float
    p0_kpa: float
    polar: bool
    record: et.ElementTestRecord
    failure: str | None   # kernel message if the run stopped early
    seconds: float


def limit_void_ratios(p_pa):
    """(e_i, e_c, e_d) of Eq. 2.41 at the mean pressure p (Pa, > 0)."""
    return PARAMS.limit_void_ratios(-3.0 * np.asarray(p_pa, dtype=float))


def admissible_e0(e0: float, p0_kpa: float, notes: list[str]) -> float:
    """e0 clipped into [e_d, e_i] at p0 (Eq. 2.41); a clip is recorded in ``notes``."""
    ei, _, ed = limit_void_ratios(p0_kpa * 1e3)
    ei, ed = float(ei), float(ed)
    if e0 > ei:
        new = float(np.floor(ei * 1e4) / 1e4)
        notes.append(f"e0 = {e0} is looser than e_i = {ei:.4f} at p0 = {p0_kpa:g} kPa: using e0 = {new}")
        return new
    if e0 < ed:
        new = float(np.ceil(ed * 1e4) / 1e4)
        notes.append(f"e0 = {e0} is denser than e_d = {ed:.4f} at p0 = {p0_kpa:g} kPa: using e0 = {new}")
        return new
    return e0


def run_case(name, test, state, e0, p0_kpa, strain, steps, polar=False) -> Case:
    t0 = time.perf_counter()
    failure = None
    try:
        rec = et.run(test, e0, p0_kpa * 1e3, strain, steps=steps, params=PARAMS, polar=polar)
    except et.ElementTestError as exc:
        rec, failure = exc.record, str(exc)
    return Case(name, test, state, e0, p0_kpa, polar, rec, failure, time.perf_counter() - t0)


def run_compression(name, test, state, e0, p0_kpa, pmax_kpa, steps) -> Case:
    """Isotropic/oedometric compression from p0 until the mean pressure reaches pmax.

    A first coarse run with a generous strain finds the strain at pmax (log-interpolated);
    the second run applies exactly that strain in ``steps`` increments.
    """
    t0 = time.perf_counter()
    strain = 0.05 if test == "isotropic" else 0.2
    for _ in range(6):
        try:
            probe = et.run(test, e0, p0_kpa * 1e3, strain, steps=100, params=PARAMS)
        except et.ElementTestError as exc:
            probe = exc.record
        if probe.p[-1] >= pmax_kpa * 1e3:
            break
        strain = min(2.0 * strain, 0.9)
    target = np.interp(np.log(pmax_kpa * 1e3), np.log(probe.p), probe.strain)
    case = run_case(name, test, state, e0, p0_kpa, float(target), steps)
    case.seconds = time.perf_counter() - t0
    return case


# --------------------------------------------------------------------------- output


HISTORY_COLUMNS = ("case", "test", "state", "e0", "p0_kPa", "polar", "strain",
                   "s11_kPa", "s22_kPa", "s33_kPa", "s12_kPa", "s21_kPa", "m31_N_per_m",
                   "m32_N_per_m", "p_kPa", "e", "eps_v", "phi_m_deg", "stress_ratio_s22_s11",
                   "e_i", "e_c", "e_d")


def write_histories(path: Path, cases: list[Case]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(HISTORY_COLUMNS)
        for c in cases:
            r = c.record
            ei, ec, ed = limit_void_ratios(r.p)
            ratio = r.S[:, 1] / r.S[:, 0]
            for k in range(len(r.strain)):
                s = r.S[k]
                w.writerow([c.name, c.test, c.state, c.e0, c.p0_kpa, int(c.polar),
                            f"{r.strain[k]:.8g}", *(f"{v / 1e3:.8g}" for v in s[:5]),
                            *(f"{v:.8g}" for v in s[5:]), f"{r.p[k] / 1e3:.8g}", f"{r.e[k]:.8g}",
                            f"{r.eps_v[k]:.8g}", f"{r.phi_m[k]:.8g}", f"{ratio[k]:.8g}",
                            f"{ei[k]:.8g}", f"{ec[k]:.8g}", f"{ed[k]:.8g}"])


SUMMARY_COLUMNS = ("case", "test", "state", "polar", "p0_kPa", "peak_phi_m_deg", "strain_at_peak", "phi_m_end_deg", "e0",
                   "e_min", "e_end", "p_end_kPa", "e_c_at_p_end", "status")


def summary_rows(cases: list[Case]) -> list[dict]:
    rows = []
    for c in cases:
        r = c.record
        i = int(np.argmax(r.phi_m))
        rows.append({
            "case": c.name, "test": c.test, "state": c.state, "polar": int(c.polar),
            "p0_kPa": float(c.p0_kpa), "peak_phi_m_deg": float(r.phi_m[i]), "strain_at_peak": float(r.strain[i]),
            "phi_m_end_deg": float(r.phi_m[-1]), "e0": c.e0, "e_min": float(r.e.min()),
            "e_end": float(r.e[-1]), "p_end_kPa": float(r.p[-1] / 1e3),
            "e_c_at_p_end": float(limit_void_ratios(r.p[-1])[1]),
            "status": "ok" if c.failure is None else f"stopped at strain {r.strain[-1]:.4f}: {c.failure}",
        })
    return rows


def write_summary(path: Path, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=SUMMARY_COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


def print_summary(rows: list[dict]) -> None:
    head = f"{'case':<48} {'peak phi_m':>10} {'at strain':>9} {'end phi_m':>9} {'e0':>6} {'final e':>8} {'e_c(p_end)':>10}"
    print(head)
    print("-" * len(head))
    for r in rows:
        line = (f"{r['case']:<48} {r['peak_phi_m_deg']:>10.2f} {r['strain_at_peak']:>9.4f} "
                f"{r['phi_m_end_deg']:>9.2f} {r['e0']:>6.3f} {r['e_end']:>8.4f} {r['e_c_at_p_end']:>10.4f}")
        if r["status"] != "ok":
            line += "  (" + r["status"] + ")"
        print(line)


# --------------------------------------------------------------------------- figures


def _limit_lines(ax, pmin_kpa=10.0, pmax_kpa=1.0e4):
    p = np.logspace(np.log10(pmin_kpa), np.log10(pmax_kpa), 200)
    for y, label in zip(limit_void_ratios(p * 1e3), ("$e_i$", "$e_c$", "$e_d$")):
        ax.plot(p, y, color="0.6", lw=2.0, zorder=1)
        ax.annotate(label, (p[-1], y[-1]), xytext=(3, 0), textcoords="offset points",
                    va="center", fontsize=9, color="0.3", annotation_clip=False)


def _compression_paths(ax, compression: list[Case]):
    styles = {"isotropic": dict(color="k", lw=1.0), "oedometer": dict(color="tab:purple", lw=1.0)}
    for c in compression:
        r = c.record
        ax.plot(r.p / 1e3, r.e, zorder=2, **styles[c.test])


def shear_figure(path: Path, test: str, cases: list[Case], compression: list[Case]) -> None:
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.2))
    (a_ratio, a_phi, a_epsv), (a_e, a_psi, a_ep) = axes
    for c in cases:
        r = c.record
        kw = dict(color=COLORS.get(int(c.p0_kpa), "k"), ls=STYLES[c.state], lw=1.4)
        x = 100.0 * r.strain
        a_ratio.plot(x, r.S[:, 1] / r.S[:, 0], **kw)
        a_phi.plot(x, r.phi_m, **kw)
        a_epsv.plot(x, 100.0 * r.eps_v, **kw)
        a_e.plot(x, r.e, **kw)
        a_psi.plot(x, r.e - limit_void_ratios(r.p)[1], **kw)
        a_ep.plot(r.p / 1e3, r.e, **kw)
        a_ep.plot(r.p[-1] / 1e3, r.e[-1], marker="o", ms=3.5, color=kw["color"])
        if c.failure is not None:
            a_phi.plot(x[-1], r.phi_m[-1], "kx")
    a_phi.axhline(PARAMS.phi_c, color="0.4", lw=0.8, ls=":")
    a_psi.axhline(0.0, color="0.4", lw=0.8, ls=":")
    xlabel = r"axial strain $-\varepsilon_{22}$ (%)"
    a_ratio.set(xlabel=xlabel, ylabel=r"$\sigma_{22}/\sigma_{11}$ (axial / lateral)",
                title="(a) stress ratio")
    a_phi.set(xlabel=xlabel, ylabel=r"$\varphi_m$ (deg)", title="(b) mobilized friction angle")
    a_epsv.set(xlabel=xlabel, ylabel=r"$\varepsilon_v$ (%)  (< 0: compaction)",
               title="(c) volumetric strain")
    a_e.set(xlabel=xlabel, ylabel="void ratio $e$", title="(d) void ratio")
    a_psi.set(xlabel=xlabel, ylabel=r"$e - e_c(p)$", title="(e) distance to the critical void ratio")
    for ax in (a_ratio, a_phi, a_epsv, a_e, a_psi):
        ax.set_xlim(0, 100.0 * AXIAL_STRAIN)
    _limit_lines(a_ep)
    _compression_paths(a_ep, compression)
    a_ep.set_xscale("log")
    a_ep.set(xlabel="mean pressure $p$ (kPa)", ylabel="void ratio $e$", xlim=(10, 1.0e4), ylim=(0.25, 1.45),
             title="(f) $e$-$p$ plane, Eq. 2.41 limits")
    for ax in axes.flat:
        ax.grid(alpha=0.3, which="both" if ax is a_ep else "major")

    pressures = sorted({int(c.p0_kpa) for c in cases})
    h_p = [Line2D([], [], color=COLORS.get(p, "k"), lw=1.4, label=f"$p_0$ = {p} kPa") for p in pressures]
    e0s = {c.state: c.e0 for c in cases}
    h_d = [Line2D([], [], color="0.3", ls=STYLES[s], lw=1.4, label=f"{s}, $e_0$ = {e0s[s]:.2f}")
           for s in ("dense", "loose") if s in e0s]
    h_d.append(Line2D([], [], color="0.4", lw=0.8, ls=":",
                      label=rf"$\varphi_c = {PARAMS.phi_c:g}°$ (triaxial critical state)"))
    a_ratio.legend(handles=h_p, fontsize=8, loc="lower right")
    a_phi.legend(handles=h_d, fontsize=8, loc="lower right")
    h_c = [Line2D([], [], color="0.6", lw=2.0, label="$e_i$, $e_c$, $e_d$ (Eq. 2.41)"),
           Line2D([], [], color="k", lw=1.0, label="isotropic compression"),
           Line2D([], [], color="tab:purple", lw=1.0, label="oedometric compression"),
           Line2D([], [], color="0.3", lw=1.4, marker="o", ms=3.5, label=f"{test} path (end: dot)")]
    a_ep.legend(handles=h_c, fontsize=7, loc="upper right", framealpha=0.9)
    title = {"biaxial": "Plane-strain biaxial test ($\\varepsilon_{33} = 0$, $\\sigma_{11} = -p_0$)",
             "triaxial": "Drained triaxial test ($\\sigma_{11} = \\sigma_{33} = -p_0$)"}[test]
    fig.suptitle(f"{title}, quartz sand (thesis 2.3.3), micro-polar hypoplastic kernel")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def simple_shear_figure(path: Path, cases: list[Case]) -> None:
    fig, (a_phi, a_e) = plt.subplots(1, 2, figsize=(11, 4.3))
    colors = {"dense": "tab:blue", "loose": "tab:red"}
    dev = []
    for state in ("dense", "loose"):
        pair = {c.polar: c for c in cases if c.state == state}
        if not pair:
            continue
        for polar, c in sorted(pair.items()):
            r = c.record
            if polar:
                kw = dict(ls="none", marker="o", ms=4, mfc="none", markevery=max(1, len(r.strain) // 20))
            else:
                kw = dict(ls="-", lw=1.4)
            lab = f"{state} ($e_0$ = {c.e0:.2f}), {'polar' if polar else 'non-polar'}"
            a_phi.plot(r.strain, r.phi_m, color=colors[state], label=lab, **kw)
            a_e.plot(r.strain, r.e, color=colors[state], label=lab, **kw)
        if len(pair) == 2:
            a, b = pair[False].record, pair[True].record
            n = min(len(a.strain), len(b.strain))
            dev.append(float(np.max(np.abs(a.phi_m[:n] - b.phi_m[:n]))))
        ec_end = limit_void_ratios(pair[False].record.p)[1] if False in pair else None
        if ec_end is not None:
            a_e.plot(pair[False].record.strain, ec_end, color=colors[state], ls=":", lw=0.9)
    a_phi.axhline(PARAMS.phi_c, color="0.4", lw=0.8, ls=":")
    a_phi.set(xlabel=r"shear strain $\gamma = \partial u_1/\partial x_2$",
              ylabel=r"$\varphi_m$ (deg)", title="(a) mobilized friction angle", xlim=(0, GAMMA_MAX))
    a_e.set(xlabel=r"shear strain $\gamma = \partial u_1/\partial x_2$", ylabel="void ratio $e$",
            title="(b) void ratio (dotted: $e_c$ at the current $p$)", xlim=(0, GAMMA_MAX))
    for ax in (a_phi, a_e):
        ax.grid(alpha=0.3)
    a_phi.legend(fontsize=8, loc="lower right")
    note = (f"max |phi_m polar - non-polar| = {max(dev):.1e} deg: homogeneous deformation, "
            "no curvature, no couple stresses" if dev else "")
    fig.suptitle(f"Simple shear, $\\sigma_{{22}} = -{SIMPLE_SHEAR_P0_KPA}$ kPa, polar vs non-polar\n{note}",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/ch2_element_tests"),
                        help="output folder for PNG and CSV files (default: %(default)s)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: p0 = 100 kPa only and coarse steps")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()

    pressures = (100,) if args.quick else PRESSURES_KPA
    steps = 60 if args.quick else 300
    # simple shear: >= 200 steps to gamma = 1. With larger increments the mixed-control Newton
    # of the polar test (omega from s12 = s21, starting at omega = 0) diverges in the first
    # step for the loose sample (element_test.run, see docs/element_tests.md).
    steps_ss = 200 if args.quick else 400
    steps_comp = 60 if args.quick else 300
    notes: list[str] = []

    jobs = []  # (kind, args) in run order, for the progress counter
    for test in ("biaxial", "triaxial"):
        for p0 in pressures:
            for state, e0 in (("dense", DENSE_E0), ("loose", LOOSE_E0)):
                jobs.append(("shear", test, state, admissible_e0(e0, p0, notes), p0))
    for test in ("isotropic", "oedometer"):
        for state, e0 in (("dense", DENSE_E0), ("loose", LOOSE_E0)):
            jobs.append(("compression", test, state, admissible_e0(e0, COMPRESSION_P0_KPA, notes),
                         COMPRESSION_P0_KPA))
    for state, e0 in (("dense", DENSE_E0), ("loose", LOOSE_E0)):
        for polar in (False, True):
            jobs.append(("simple_shear", polar, state, admissible_e0(e0, SIMPLE_SHEAR_P0_KPA, notes),
                         SIMPLE_SHEAR_P0_KPA))
    for n in dict.fromkeys(notes):
        print("note:", n)

    groups: dict[str, list[Case]] = {"biaxial": [], "triaxial": [], "compression": [], "simple_shear": []}
    for i, (kind, a, state, e0, p0) in enumerate(jobs, 1):
        if kind == "shear":
            name = f"{a} {state} e0={e0:.2f} p0={p0:g}kPa"
            c = run_case(name, a, state, e0, p0, AXIAL_STRAIN, steps)
            groups[a].append(c)
        elif kind == "compression":
            name = f"{a} {state} e0={e0:.2f} p0={p0:g}kPa"
            c = run_compression(name, a, state, e0, p0, COMPRESSION_PMAX_KPA, steps_comp)
            groups["compression"].append(c)
        else:
            name = f"simple_shear {'polar' if a else 'non-polar'} {state} e0={e0:.2f} p0={p0:g}kPa"
            c = run_case(name, "simple_shear", state, e0, p0, GAMMA_MAX, steps_ss, polar=a)
            groups["simple_shear"].append(c)
        r = c.record
        status = "ok" if c.failure is None else f"STOPPED at strain {r.strain[-1]:.4f}: {c.failure}"
        print(f"[{i:2d}/{len(jobs)}] {name:<50} {c.seconds:6.2f} s  "
              f"phi_m peak {r.peak_phi_m:5.2f}  e_end {r.e[-1]:.4f}  p_end {r.p[-1] / 1e3:8.1f} kPa  {status}",
              flush=True)

    for key, cases in groups.items():
        write_histories(out / f"{key}.csv", cases)
    for test in ("biaxial", "triaxial"):
        shear_figure(out / f"{test}.png", test, groups[test], groups["compression"])
    simple_shear_figure(out / "simple_shear.png", groups["simple_shear"])

    rows = summary_rows(groups["biaxial"] + groups["triaxial"] + groups["simple_shear"])
    write_summary(out / "summary.csv", rows)
    print()
    print_summary(rows)
    print(f"\nwrote {len(list(out.glob('*.png')))} PNG and {len(list(out.glob('*.csv')))} CSV files "
          f"to {out} in {time.perf_counter() - t_start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
