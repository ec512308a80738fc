"""Thesis chapter 3: shearing of a granular layer against a rough base.

Case 1 (section 3.2: zero couple stress at the base) as the 1D column: the layer
(h0 = 4 cm, elements of 1.25 mm as in the thesis) is sheared by the base to u1B/h0 = 1.4
under a constant top pressure p0. Two parameter studies, as in the thesis:

* initial void ratio and grain size at p0 = 100 kPa (Figs. 3.5, 3.6): e0 in (0.6, 0.9) x
  d50 in (0.5, 1) mm, plus the two further combinations of the thesis table
  (e0, d50) = (0.55, 0.5 mm) and (0.72, 0.5 mm);
* vertical pressure (Figs. 3.7, 3.8): p0 = 100, 200, 400 kPa at e0 = 0.6, d50 = 1 mm.

Cases 2 and 3 (section 3.3: small and large bit-by-bit locking of the rotation at the
base) and the stratified layer (section 3.4: e0 = 0.62 in 3.75 <= x2 <= 5 mm, case 2
base) on the 2D periodic strip (`scenes.shear_strip`), e0 = 0.6, d50 = 1 mm, 100 kPa,
to u1B = 2 h0 as in the thesis. By default on one locking period (b = 25 mm) with 2.5 mm
elements and steps h0/250, which runs in minutes (``--strip-*`` options; the thesis:
b = 10 cm, 1.25 mm).

Written into ``--out``:

* ``history_<case>.csv`` (every increment: u1B/h0, height, sigma12, sigma22, phi_m,
  omega at the base, Newton iterations, band location/thickness, largest e) and
  ``profile_<case>.csv`` (nodal u1, omega and quadrature-point e, e_c, stresses and shear
  strain rate across the final column; x1 averages for the strip);
* ``fig3_5_profiles_e0_d50.png`` (u1/h0 and omega across the height), ``fig3_6_phi_m_e0_d50.png``,
  ``fig3_7_profiles_p0.png``, ``fig3_8_sigma12_phi_m_p0.png``, ``fig3_4_void_ratio.png``
  (e and e_c across the height, the 1D counterpart of the contour plot of Fig. 3.4);
* ``profiles_<case>.png``: the state across the layer at the end (u1/h0, omega, e and
  e_c, shear strain rate, stresses; x1 averages for the strip);
* 2D: ``fig3_10_strip_void_ratio.png`` and ``fig3_10_strip_rate.png`` (contour plots on
  the deformed strip of e and of the deviatoric strain rate, pyvista)
  and ``fig3_11_13_strip_profiles.png`` (x1-averaged u1/h0 and omega, phi_m against
  u1B/h0, with the 1D case 1 for reference, and phi_m along the interface at the end,
  Fig. 3.12);
* ``summary.csv`` and ``summary.md``: band thickness (three measures, in d50) and
  location, peak and final phi_m, e in the band, omega at the base, next to the thesis
  values, with the wall time and Newton statistics of each run.

A run that stops (step below the minimum) keeps what it reached, and the summary says
where and why. ``--quick`` shears to u1B/h0 = 0.4 (1D) and 0.2 (2D) with steps of h0/250
(a smoke run).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

import soilbag_fenicsx  # noqa: F401  (MPI before dolfinx)
from soilbag_fenicsx.fem.output import strain_rate_measures
from soilbag_fenicsx.fem.stepping import StepControl, StepSizeError
from soilbag_fenicsx.pictures import contour_figure, problem_grid
from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.kinds import build_shear_layer
from soilbag_fenicsx.scenes.shear_layer import stratified_e0, thesis_law
from soilbag_fenicsx.scenes.shear_strip import ShearStrip

H0 = 0.04
#: thesis section 3.2 (case 1: zero couple stress at the interface), e0 = 0.6, d50 = 1 mm,
#: p0 = 100 kPa: band about 7 d50 close to the base, e in the band about e_c = 0.76,
#: phi_m peaks and then tends towards phi_c = 30 deg.
THESIS = dict(thickness_d50=7.0, e_band=0.76, phi_c=30.0)

#: thesis sections 3.3-3.5 (e0 = 0.6, d50 = 1 mm, p0 = 100 kPa, u1B = 2 h0): band 10 d50
#: for cases 2 and 3, case 2 farther from the interface than case 1, case 3 close to the
#: middle of the layer; the stratified layer moves the band towards the looser layer.
THESIS_2D = dict(thickness_d50=10.0)
#: the 2D cases: base conditions of `ShearStrip` and the initial void ratio
STUDY_2D = {"case2": ("case2", 0.6), "case3": ("case3", 0.6),
            "stratified": ("case2", stratified_e0(0.6, 0.62, (3.75e-3, 5.0e-3)))}

STUDY_E0_D50 = [(0.6, 0.5e-3), (0.6, 1.0e-3), (0.9, 0.5e-3), (0.9, 1.0e-3),
                (0.55, 0.5e-3), (0.72, 0.5e-3)]
STUDY_P0 = [100e3, 200e3, 400e3]


def case_name(e0, d50, p0):
    return f"e{e0:.2f}_d{d50 * 1e3:.1f}mm_p{p0 / 1e3:.0f}kPa"


def parse(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/ch3_shear_layer"))
    ap.add_argument("--quick", action="store_true",
                    help="u1B/h0 = 0.4 with steps of h0/250 (smoke run)")
    ap.add_argument("--end", type=float, default=None, help="final u1B/h0 (thesis 1.4)")
    ap.add_argument("--steps-per-h0", type=float, default=None,
                    help="largest increment h0/N of u1B (default 1000, quick 250)")
    ap.add_argument("--element-size", type=float, default=1.25e-3, help="m (thesis 1.25 mm)")
    ap.add_argument("--K0", default="jaky",
                    help="initial sigma11/sigma22: 'jaky' (1 - sin phi_c) or a number (1 = "
                         "isotropic)")
    ap.add_argument("--cases", choices=("all", "base", "1d", "2d"), default="all",
                    help="'base': only the 1D e0 = 0.6, d50 = 1 mm, p0 = 100 kPa; '1d': the "
                         "column studies; '2d': the periodic-strip cases 2, 3 and stratified "
                         "(with the 1D base case as case 1); 'all': both")
    ap.add_argument("--strip-end", type=float, default=None,
                    help="final u1B/h0 of the 2D cases (thesis 2.0; quick 0.2)")
    ap.add_argument("--strip-element-size", type=float, default=2.5e-3,
                    help="m (thesis 1.25 mm; the default keeps the 2D runs to minutes)")
    ap.add_argument("--strip-width", type=float, default=0.025,
                    help="strip width b in m (thesis 0.1; one locking period 0.025 is the "
                         "same periodic problem unless the solution breaks the period)")
    ap.add_argument("--strip-steps-per-h0", type=float, default=250,
                    help="largest increment h0/N of u1B in the 2D cases")
    return ap.parse_args(argv)


def run_scene(scene, end, steps_per_h0, echo=None):
    """Shear ``scene`` to u1B/h0 = end with steps of at most h0/steps_per_h0; a run that
    stops keeps what it reached."""
    dmax = H0 / steps_per_h0
    control = StepControl(dmax, H0 * 1e-7, dmax)
    t0 = time.perf_counter()
    stop = "reached u1B/h0 = %.2f" % end
    try:
        res = scene.run(end * H0, control, echo=echo)
        rows = res.log.rows
        profile = res.profiles[-1]
    except StepSizeError as err:
        stop = f"stopped at u1B/h0 = {scene.u1B / H0:.3f}: {err}"
        rows = err.history.rows
        profile = scene.profile()
    wall = time.perf_counter() - t0
    return dict(scene=scene, history=scene.history.arrays(), profile=profile,
                band=scene.band(profile), stop=stop, wall=wall, attempts=len(rows),
                failed=sum(not r["converged"] for r in rows))


def run_case(e0, d50, p0, end, steps_per_h0, element_size, K0, echo=None):
    """One 1D case, built through its scene (`scenes.kinds.build_shear_layer`, the path of
    ``soilbag run`` on a shear_layer scene file)."""
    scene = build_shear_layer(resolve_scene({
        "kind": "shear_layer", "material": {"e0": e0, "d50": d50, "p_init": p0},
        "layer": {"h0": H0, "element_size": element_size, "K0": 0.0 if K0 is None else K0}}))
    return dict(e0=e0, d50=d50, p0=p0, **run_scene(scene, end, steps_per_h0, echo))


def run_strip_case(name, end, steps_per_h0, element_size, width, K0, echo=None):
    """One 2D case of STUDY_2D (e0 = 0.6 or stratified, d50 = 1 mm, p0 = 100 kPa), with
    ``grid``: the final strip for the contour plots (`strip_grid`; rank 0, None
    elsewhere)."""
    base, e0 = STUDY_2D[name]
    scene = ShearStrip(thesis_law(1e-3), e0, 100e3, b=width, h0=H0,
                       element_size=element_size, K0=K0, base=base)
    r = run_scene(scene, end, steps_per_h0, echo)
    return dict(e0=0.6, d50=1e-3, p0=100e3, grid=strip_grid(scene, r["history"]), **r)


def strip_grid(scene, history):
    """The current strip of ``scene`` (a `ShearStrip`) as a pyvista grid on rank 0 (None
    elsewhere; collective) with the cell means of e and of the deviatoric strain rate of
    the last increment per unit u1B, ddev_rate (1/m; NaN before the first increment)."""
    P = scene.problem
    u1B = history["u1B"]
    if P.last_increment is None or u1B.size < 2:
        rate = np.full(P.e_n.shape[0], np.nan)
    else:
        rate = strain_rate_measures(P.last_increment, u1B[-1] - u1B[-2])[1]
    return problem_grid(P, {"e": P.e_n, "ddev_rate": rate})


def main(argv=None):
    args = parse(argv)
    end = args.end if args.end is not None else (0.4 if args.quick else 1.4)
    steps = args.steps_per_h0 or (250 if args.quick else 1000)
    K0 = None if args.K0 == "jaky" else float(args.K0)
    out = args.out
    from mpi4py import MPI

    rank0 = MPI.COMM_WORLD.rank == 0
    if rank0:
        out.mkdir(parents=True, exist_ok=True)
    specs = [(0.6, 1.0e-3, 100e3)]          # the 1D base case (also the 2D reference)
    if args.cases in ("all", "1d"):
        specs = [(e0, d50, 100e3) for e0, d50 in STUDY_E0_D50] + [
            (0.6, 1.0e-3, p0) for p0 in STUDY_P0 if p0 != 100e3]
    results = {}
    for e0, d50, p0 in specs:
        name = case_name(e0, d50, p0)
        r = run_case(e0, d50, p0, end, steps, args.element_size, K0)
        results[(e0, d50, p0)] = r
        if rank0:
            _report(name, out, r)
    strip_end = args.strip_end if args.strip_end is not None else (0.2 if args.quick else 2.0)
    if args.cases in ("all", "2d"):
        for name in STUDY_2D:
            r = run_strip_case(name, strip_end, args.strip_steps_per_h0,
                               args.strip_element_size, args.strip_width, K0)
            results[name] = r
            if rank0:
                _report(f"strip_{name}", out, r)
    if rank0:
        _summary(out, results, end, steps, args)
        _figures(out, results)
        _strip_figures(out, results)
        for key, r in results.items():
            layer_profiles(out / f"profiles_{_name(key)}.png", r["profile"], _name(key))
        print((out / "summary.md").read_text())
    return results


def _report(name, out, r):
    h, b = r["history"], r["band"]
    print(f"{name}: {r['stop']}; {r['wall']:.1f} s, {len(h['u1B']) - 1} increments, "
          f"Newton mean {h['iterations'][1:].mean():.2f} max {h['iterations'].max():.0f}"
          f"; peak phi_m {h['phi_m'].max():.2f}, final {h['phi_m'][-1]:.2f} deg; band "
          f"{b.thickness_d50:.1f} d50 (rate), {b.thickness_e_d50:.1f} d50 (e) at "
          f"{b.location * 1e3:.2f} mm; e_center {b.e_center:.3f} (e_c "
          f"{b.e_c_center:.3f}), e_max {b.e_max:.3f}", flush=True)
    _write_history(out / f"history_{name}.csv", h)
    _write_profile(out / f"profile_{name}.csv", r["profile"])


def _write_history(path, h):
    keys = list(h)
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["u1B_over_h0"] + keys)
        for i in range(len(h["u1B"])):
            w.writerow([f"{h['u1B'][i] / H0:.6g}"] + [f"{h[k][i]:.10g}" for k in keys])


def _write_profile(path, pr):
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["kind", "x2", "u1_over_h0", "u2", "omega", "e", "e_c", "s11", "s22", "s33",
                    "s12", "s21", "m31", "m32", "shear_rate"])
        for x, u1, u2 in zip(pr.x2_u, pr.u1, pr.u2):
            w.writerow(["node_u", f"{x:.8g}", f"{u1 / H0:.8g}", f"{u2:.8g}"] + [""] * 11)
        for x, om in zip(pr.x2_w, pr.omega):
            w.writerow(["node_omega", f"{x:.8g}", "", "", f"{om:.8g}"] + [""] * 10)
        for i, x in enumerate(pr.x2_q):
            w.writerow(["qp", f"{x:.8g}", "", "", "", f"{pr.e[i]:.8g}", f"{pr.e_c[i]:.8g}"]
                       + [f"{v:.8g}" for v in pr.S[i]] + [f"{pr.rate[i]:.8g}"])


def _summary(out, results, end, steps, args):
    cols = ["case", "e0", "d50_mm", "p0_kPa", "u1B_over_h0_reached", "band_rate_d50",
            "band_gamma_d50", "band_e_d50", "band_location_mm", "on_base", "phi_m_peak",
            "u1B_over_h0_at_peak", "phi_m_final", "e_center", "e_c_center", "e_max",
            "x2_e_max_mm", "omega_base", "height_mm", "increments", "newton_mean",
            "newton_max", "failed_attempts", "wall_s", "stop"]
    rows = []
    for key, r in results.items():
        e0, d50, p0 = r["e0"], r["d50"], r["p0"]
        h, b = r["history"], r["band"]
        i = int(np.argmax(h["phi_m"]))
        rows.append([_name(key), e0, d50 * 1e3, p0 / 1e3, h["u1B"][-1] / H0,
                     b.thickness_d50, b.thickness_gamma_d50, b.thickness_e_d50,
                     b.location * 1e3, b.on_base, h["phi_m"][i], h["u1B"][i] / H0,
                     h["phi_m"][-1], b.e_center, b.e_c_center, b.e_max, b.x2_e_max * 1e3,
                     h["omega_B"][-1], h["h"][-1] * 1e3, len(h["u1B"]) - 1,
                     h["iterations"][1:].mean(), h["iterations"].max(), r["failed"],
                     r["wall"], r["stop"]])
    with (out / "summary.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for row in rows:
            w.writerow([f"{v:.6g}" if isinstance(v, float) else v for v in row])
    lines = [
        f"# Chapter 3: sheared layer. Case 1 (1D column): u1B/h0 = {end}, largest step "
        f"h0/{steps:g}, elements {args.element_size * 1e3:g} mm. Cases 2, 3 and "
        f"stratified (strip_*, 2D periodic strip of width {args.strip_width * 1e3:g} mm): "
        f"largest step h0/{args.strip_steps_per_h0:g}, elements "
        f"{args.strip_element_size * 1e3:g} mm. K0 = {args.K0}",
        "",
        "2D: profiles and band measures on x1-averaged fields, phi_m from the area-mean "
        "stresses (scenes/shear_strip.py).",
        "",
        "Band thickness in d50: *rate* = full width at half the excess of the shear strain "
        "rate of the last increment over a straight background fitted to the flanks of its "
        "profile (primary; one-sided on the base); *gamma* = same for the accumulated "
        "shear strain |du1/dx2|; *e* = zone where e has moved at least half-way from the "
        "far-field value to e_c. e_center: void ratio at the peak of the rate (the band "
        "centre), e_max: the largest void ratio (at the band edge for dense sand).",
        "",
        "| case | reached | band rate / gamma / e (d50) | at (mm) | peak phi_m (at u1B/h0) "
        "| final phi_m | e_center (e_c) | e_max (at mm) | omega_B (rad) | Newton mean/max | "
        "wall (s) |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for r in rows:
        lines.append(
            f"| {r[0]} | {r[4]:.2f} | {r[5]:.1f} / {r[6]:.1f} / {r[7]:.1f} | {r[8]:.2f} | "
            f"{r[10]:.2f} ({r[11]:.3f}) | {r[12]:.2f} | {r[13]:.3f} ({r[14]:.3f}) | "
            f"{r[15]:.3f} ({r[16]:.1f}) | {r[17]:.2f} | {r[20]:.2f}/{r[21]:.0f} | {r[23]:.0f} |")
    lines += [
        "",
        f"Thesis (e0 = 0.6, d50 = 1 mm, p0 = 100 kPa, u1B/h0 = 1.4): band about "
        f"{THESIS['thickness_d50']:.0f} d50 close to the base, e in the band about e_c = "
        f"{THESIS['e_band']}, phi_m peaks then tends towards phi_c = {THESIS['phi_c']:.0f} "
        "deg; thicker band for larger e0, d50 and p0; omega at the base larger for smaller "
        "e0, d50 and p0; peak phi_m higher for denser sand and lower p0, independent of d50 "
        "at e0 = 0.6; stationary phi_m independent of p0.",
        "",
        f"Thesis 2D (section 3.3-3.5, u1B = 2 h0): band {THESIS_2D['thickness_d50']:.0f} d50 "
        "for case 2 (small bit-by-bit locking) and case 3 (large), case 2 farther from the "
        "interface than case 1, case 3 close to the middle of the layer, e in the band about "
        "e_c = 0.76, the mean phi_m close to phi_c; stratified (e0 = 0.62 in 3.75-5 mm, "
        "case 2 base): the band moves towards the looser layer.",
    ]
    for r in rows:
        if not r[-1].startswith("reached"):
            lines.append(f"\n{r[0]}: {r[-1]}")
    (out / "summary.md").write_text("\n".join(lines) + "\n")


def _name(key):
    """File and table name of a result: the 1D case name or strip_<2D case>."""
    return case_name(*key) if isinstance(key, tuple) else f"strip_{key}"


def _figures(out, results):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    column = [k for k in results if isinstance(k, tuple)]
    groups = [("e0_d50", [k for k in column if k[2] == 100e3], "3_5", "3_6"),
              ("p0", [k for k in column if k[0] == 0.6 and k[1] == 1e-3], "3_7", "3_8")]
    for tag, keys, fprof, fphi in groups:
        if not keys:
            continue
        fig, ax = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
        for k in keys:
            pr = results[k]["profile"]
            lab = _label(k, tag)
            ax[0].plot(pr.u1 / H0, pr.x2_u * 100, label=lab)
            ax[1].plot(pr.omega, pr.x2_w * 100, label=lab)
        ax[0].set(xlabel="u1 / h0", ylabel="x2 (cm)", title="(a) horizontal displacement")
        ax[1].set(xlabel="omega_3^c (rad)", title="(b) Cosserat rotation")
        for a in ax:
            a.grid(alpha=0.3)
        ax[0].legend(fontsize=8)
        fig.suptitle(f"Fig. {fprof.replace('_', '.')}: profiles at the final u1B")
        fig.tight_layout()
        fig.savefig(out / f"fig{fprof}_profiles_{tag}.png", dpi=130)
        plt.close(fig)

        ncol = 2 if tag == "p0" else 1
        fig, ax = plt.subplots(1, ncol, figsize=(5.5 * ncol, 4.2), squeeze=False)
        ax = ax[0]
        for k in keys:
            h = results[k]["history"]
            if tag == "p0":
                ax[0].plot(h["u1B"] / H0, -h["sigma12"] / 1e3, label=_label(k, tag))
            ax[-1].plot(h["u1B"] / H0, h["phi_m"], label=_label(k, tag))
        ax[-1].axhline(THESIS["phi_c"], color="k", ls=":", lw=1, label="phi_c")
        ax[-1].set(xlabel="u1B / h0", ylabel="phi_m = arctan(sigma12/sigma22) (deg)")
        if tag == "p0":
            ax[0].set(xlabel="u1B / h0", ylabel="-sigma12 (kPa)", title="(a) shear stress")
            ax[1].set(title="(b) mobilized friction angle")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
        fig.suptitle(f"Fig. {fphi.replace('_', '.')}")
        fig.tight_layout()
        fig.savefig(out / f"fig{fphi}_{'sigma12_phi_m' if tag == 'p0' else 'phi_m'}_{tag}.png",
                    dpi=130)
        plt.close(fig)

    base = (0.6, 1e-3, 100e3)
    if base in results:
        pr = results[base]["profile"]
        b = results[base]["band"]
        fig, ax = plt.subplots(1, 2, figsize=(10, 4.5), sharey=True)
        ax[0].plot(pr.e, pr.x2_q * 1e3, "k.-", ms=3, label="e")
        ax[0].plot(pr.e_c, pr.x2_q * 1e3, "r--", label="e_c (Eq. 2.41)")
        ax[0].set(xlabel="void ratio", ylabel="x2 (mm)", ylim=(0, 20),
                  title="(a) void ratio (cf. Fig. 3.4: e ~ e_c = 0.76 in the band)")
        ax[1].plot(pr.rate / pr.rate.max(), pr.x2_q * 1e3, "b.-", ms=3,
                   label="shear strain rate / peak")
        ax[1].axhline(b.thickness * 1e3, color="b", ls=":", label="half-excess zone (rate)")
        ax[1].axhline(b.thickness_e * 1e3, color="k", ls=":", label="half-way zone (e)")
        ax[1].set(xlabel="normalized", title="(b) band measures")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "fig3_4_void_ratio.png", dpi=130)
        plt.close(fig)


def _strip_figures(out, results):
    """Figs. 3.10-3.13 of the 2D cases: contour plots of the void ratio and of the
    deviatoric strain rate on the deformed strip (current coordinates: the base has moved
    by u1B), x1-averaged u1/h0 and omega, phi_m against u1B, the stratified layer next to
    the homogeneous one."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [k for k in results if isinstance(k, str)]
    if not keys:
        return
    for field, what in (("e", "void ratio (lightest: e ~ e_c = 0.76 in the thesis)"),
                        ("ddev_rate", "deviatoric strain rate per unit u1B")):
        frames = [(results[k]["grid"], f"{k}, u1B/h0 = "
                                       f"{results[k]['history']['u1B'][-1] / H0:.2f}")
                  for k in keys]
        contour_figure(out / f"fig3_10_strip_{'void_ratio' if field == 'e' else 'rate'}.png",
                       frames, field, f"Deformed strip: {what} (cf. thesis Fig. 3.10)",
                       width=900, panel_height=300)

    fig, ax = plt.subplots(1, 4, figsize=(18, 4.5))
    for k in keys:
        pr, h = results[k]["profile"], results[k]["history"]
        ax[0].plot(pr.u1 / H0, pr.x2_u * 100, label=k)
        ax[1].plot(pr.omega, pr.x2_w * 100, label=k)
        ax[2].plot(h["u1B"] / H0, h["phi_m"], label=k)
        x1, phi = results[k]["scene"].base_phi_m()
        line, = ax[3].plot(x1 * 1e3, phi, label=k)
        ax[3].axhline(phi.mean(), color=line.get_color(), ls=":", lw=1)
    base = (0.6, 1e-3, 100e3)
    if base in results:
        pr, h = results[base]["profile"], results[base]["history"]
        lab = f"case 1 (column, {h['u1B'][-1] / H0:.2g} h0)"
        ax[0].plot(pr.u1 / H0, pr.x2_u * 100, "k:", label=lab)
        ax[1].plot(pr.omega, pr.x2_w * 100, "k:", label=lab)
        ax[2].plot(h["u1B"] / H0, h["phi_m"], "k:", label="case 1 (column)")
    ax[2].axhline(THESIS["phi_c"], color="k", ls="--", lw=1, label="phi_c")
    ax[0].set(xlabel="u1 / h0 (x1 mean)", ylabel="x2 (cm)",
              title="Figs. 3.11/3.13 (a): displacement")
    ax[1].set(xlabel="omega_3^c (rad, x1 mean)", title="Figs. 3.11/3.13 (b): rotation")
    ax[2].set(xlabel="u1B / h0", ylabel="phi_m (deg)", title="phi_m of the mean stresses")
    ax[3].set(xlabel="x1 (mm, initial)", ylabel="phi_m at the base (deg)",
              title="Fig. 3.12: phi_m along the interface (dotted: mean)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "fig3_11_13_strip_profiles.png", dpi=130)
    plt.close(fig)


#: profile panels: axis label -> (function of a `Profile` giving (values (n, k), heights
#: in m), the names of the k curves)
PROFILE_PANELS = {
    "u1 / h0": (lambda p: (p.u1 / H0, p.x2_u), ()),
    "omega_3^c (rad)": (lambda p: (p.omega, p.x2_w), ()),
    "void ratio": (lambda p: (np.column_stack([p.e, p.e_c]), p.x2_q),
                   ("e", "e_c (Eq. 2.41)")),
    "|d12 + d21| per u1B (1/m)": (lambda p: (p.rate, p.x2_q), ()),
    "normal stress (kPa)": (lambda p: (p.S[:, :2] / 1e3, p.x2_q), ("sigma11", "sigma22")),
    "shear stress (kPa)": (lambda p: (p.S[:, 3:5] / 1e3, p.x2_q), ("sigma12", "sigma21")),
    "mu32 (Pa m)": (lambda p: (p.S[:, 6], p.x2_q), ()),
}


def layer_profiles(path, profile, name):
    """The state across the layer (a `shear_layer.Profile`, x1 means for the strip):
    each panel of PROFILE_PANELS against x2 (mm), titled by the case ``name`` and u1B."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(PROFILE_PANELS), figsize=(2.6 * len(PROFILE_PANELS), 4.2),
                             sharey=True)
    for ax, (label, (get, names)) in zip(axes, PROFILE_PANELS.items()):
        values, x2 = get(profile)
        lines = ax.plot(values, x2 * 1e3, lw=1.2)
        for line, curve in zip(lines, names):
            line.set_label(curve)
        if names:
            ax.legend(fontsize=7)
        ax.set_xlabel(label, fontsize=8)
        ax.locator_params(axis="x", nbins=3)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("x2 (mm)")
    fig.suptitle(f"{name}: state across the layer at u1B/h0 = {profile.u1B / H0:.2f} "
                 "(cf. thesis Figs. 3.5, 3.11)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _label(k, tag):
    e0, d50, p0 = k
    if tag == "p0":
        return f"p0 = {p0 / 1e3:.0f} kPa"
    return f"e0 = {e0}, d50 = {d50 * 1e3:g} mm"


if __name__ == "__main__":
    main(sys.argv[1:])
