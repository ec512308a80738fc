"""Thesis section 4.1: the analytical soilbag models, table of 4.1.1 and Figs. 4.2-4.10.

Writes into ``--out`` (default ``results/ch4_analytical/``):

* ``table_4_1_1.csv``: the flow states for L0 = 100 cm, K = 3, B0/H0 = 5, 4, 3, 1, our
  values next to the thesis values (also printed to stdout, in cm, kPa, kN per m);
* ``fig4_2.png`` (+ csv): dL/L0 against u2/H0, B0/H0 = 4, high and low range;
* ``fig4_5.png`` (+ ``fig4_5a.csv``, ``fig4_5b.csv``): F_v/T against B/H and against K (Eq. 4.24);
* ``fig4_6.png`` (+ csv): dL/L0, sigma_bag/sigma_limit, p_v/p_vflow, F_v/F_vflow against
  u2/H0 for B0/H0 = 1, 3, 4, 5 (L0 = 100 cm);
* ``fig4_7.png`` (+ csv): T/T_limit and p_v/p_vflow against dL/L0, u2/H0 <= 0.2, B0/H0 = 4;
* ``fig4_10.png`` (+ csv): sigma_bag/sigma_limit and p_v/p_vflow against u2 for M&L and the
  semicircle models A, B, C (B0 = 40 cm, H0 = 10 cm), all normalised by the M&L p_vflow.

Usage: ``soilbag analytic [--out DIR]`` or ``python demos/ch4_analytical.py [--out DIR]``
(the demo wraps this module); runs in a few seconds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from . import analytical as an  # noqa: E402

L0 = 1.0  # m, initial perimeter of the table and Fig. 4.6
K = 3.0
RATIOS = (5, 4, 3, 1)  # B0/H0 of the table

# Thesis table of section 4.1.1, for comparison only (never used in a computation):
# B0 cm, H0 cm, (u2)_flow cm, H_flow cm, B_flow cm, p_vflow kPa, F_vflow kN
THESIS_TABLE = {
    5: (41.7, 8.3, 1.3, 7.0, 49.6, 1714, 849),
    4: (40.0, 10.0, 1.7, 8.3, 48.3, 1434, 692),
    3: (37.5, 12.5, 2.4, 10.1, 46.5, 1159, 538),
    1: (25.0, 25.0, 6.4, 18.7, 38.0, 565, 214),
}
COLUMNS = ("B0_cm", "H0_cm", "u2_flow_cm", "H_flow_cm", "B_flow_cm", "p_vflow_kPa", "F_vflow_kN")


def dims(ratio: float, L0: float = L0) -> tuple[float, float]:
    """B0, H0 [m] of a rectangle with perimeter L0 and B0/H0 = ratio (Eq. 4.1)."""
    H0 = L0 / (2.0 * (1.0 + ratio))
    return ratio * H0, H0


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")


# --------------------------------------------------------------------------- table


def flow_table() -> list[dict]:
    rows = []
    for ratio in RATIOS:
        B0, H0 = dims(ratio)
        f = an.matsuoka_liu_flow(B0, H0, K=K)
        ours = (B0 * 100, H0 * 100, f.u2 * 100, f.H * 100, f.B * 100, f.p_v / 1e3, f.F_v / 1e3)
        row = {"B0_over_H0": ratio}
        for name, o, t in zip(COLUMNS, ours, THESIS_TABLE[ratio]):
            row[name] = o
            row[name + "_thesis"] = t
        rows.append(row)
    return rows


def write_table(path: Path, rows: list[dict]) -> None:
    names = list(rows[0])
    with open(path, "w") as fh:
        fh.write(",".join(names) + "\n")
        for r in rows:
            fh.write(",".join(f"{r[n]:.6g}" if isinstance(r[n], float) else str(r[n]) for n in names) + "\n")


def print_table(rows: list[dict]) -> None:
    print("Flow state of the M&L soilbag, L0 = 100 cm, K = 3, E = 533 MPa, t = 0.3 mm, "
          "sigma_limit = 70 MPa (thesis section 4.1.1)")
    print("ours / thesis")
    head = ["B0/H0", "B0 [cm]", "H0 [cm]", "u2flow [cm]", "Hflow [cm]", "Bflow [cm]",
            "pvflow [kPa]", "Fvflow [kN/m]"]
    print("  ".join(f"{h:>15}" for h in head))
    for r in rows:
        cells = [f"{r['B0_over_H0']:>15}"]
        for name in COLUMNS:
            digits = 0 if name.startswith(("p_", "F_")) else 1
            cells.append(f"{r[name]:>7.{digits}f} /{r[name + '_thesis']:>6.{digits}f}")
        print("  ".join(cells))
    print("Row B0/H0 = 1 of the thesis does not follow Eq. 4.12-4.13 (volume not conserved) and "
          "F_vflow of row 3 is 538.8 by Eq. 4.26: see docs/analytical.md.")


# --------------------------------------------------------------------------- figures


def fig4_2(out: Path) -> None:
    B0, H0 = dims(4)
    x = np.linspace(0.0, 0.9, 181)
    r = an.matsuoka_liu(x * H0, B0, H0, K=K)
    write_csv(out / "fig4_2.csv", {"u2_over_H0": x, "dL_over_L0": r.dL_over_L0})
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.8))
    for ax, xmax, title in zip(axes, (0.9, 0.2), ("(a) higher range of $u_2$", "(b) lower range of $u_2$")):
        m = x <= xmax + 1e-12
        ax.plot(x[m], r.dL_over_L0[m], "k-")
        ax.set(xlabel="$u_2/H_0$", ylabel=r"$\Delta L/L_0$", title=title, xlim=(0, xmax))
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 4.2: M&L model, $B_0/H_0 = 4$ (Eq. 4.7)")
    fig.tight_layout()
    fig.savefig(out / "fig4_2.png", dpi=120)
    plt.close(fig)


def fig4_5(out: Path) -> None:
    bh = np.linspace(1.0, 6.0, 51)
    Ks = np.arange(1, 6)
    kk = np.linspace(1.0, 5.0, 41)
    bhs = (1, 2, 3, 4, 5)
    a = {f"Fv_over_T_K{k}": an.force_ratio(bh, k) for k in Ks}
    b = {f"Fv_over_T_BH{v}": np.array([an.force_ratio(v, k) for k in kk]) for v in bhs}
    write_csv(out / "fig4_5a.csv", {"B_over_H": bh, **a})
    write_csv(out / "fig4_5b.csv", {"K": kk, **b})
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    for k in Ks:
        ax1.plot(bh, a[f"Fv_over_T_K{k}"], label=f"K = {k}")
    ax1.set(xlabel="$B/H$", ylabel="$F_v/T$", title="(a) for different K")
    for v in bhs:
        ax2.plot(kk, b[f"Fv_over_T_BH{v}"], label=f"B/H = {v}")
    ax2.set(xlabel="$K$", ylabel="$F_v/T$", title="(b) for different B/H")
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 4.5: normalised compression force $F_v/T = 2(KB/H - 1)$ (Eq. 4.24)")
    fig.tight_layout()
    fig.savefig(out / "fig4_5.png", dpi=120)
    plt.close(fig)


def fig4_6(out: Path) -> None:
    x = np.linspace(0.0, 0.5, 201)
    cols = {"u2_over_H0": x}
    panels = (("dL_over_L0", r"$\Delta L/L_0$"), ("sigma_over_limit", r"$\sigma_{bag}/\sigma_{bag}^{limit}$"),
              ("pv_over_pvflow", r"$p_v/p_{v\,flow}$"), ("Fv_over_Fvflow", r"$F_v/F_{v\,flow}$"))
    for ratio in (1, 3, 4, 5):
        B0, H0 = dims(ratio)
        r = an.matsuoka_liu(x * H0, B0, H0, K=K)
        f = an.matsuoka_liu_flow(B0, H0, K=K)
        cols[f"dL_over_L0_r{ratio}"] = r.dL_over_L0
        cols[f"sigma_over_limit_r{ratio}"] = r.sigma_bag / an.SIGMA_LIMIT
        cols[f"pv_over_pvflow_r{ratio}"] = r.p_v / f.p_v
        cols[f"Fv_over_Fvflow_r{ratio}"] = r.F_v / f.F_v
    write_csv(out / "fig4_6.csv", cols)
    fig, axes = plt.subplots(2, 2, figsize=(9, 7))
    for ax, (key, label), letter in zip(axes.flat, panels, "abcd"):
        for ratio in (1, 3, 4, 5):
            ax.plot(x, cols[f"{key}_r{ratio}"], label=f"$B_0/H_0 = {ratio}$")
        ax.set(xlabel="$u_2/H_0$", ylabel=label, title=f"({letter})", xlim=(0, x[-1]))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[1, 0].set_ylim(0, 4)
    axes[1, 1].set_ylim(0, 4)
    fig.suptitle("Fig. 4.6: M&L model, K = 3, $L_0$ = 100 cm, t = 0.3 mm, "
                 r"$\sigma_{bag}^{limit}$ = 70 MPa, E = 533 MPa")
    fig.tight_layout()
    fig.savefig(out / "fig4_6.png", dpi=120)
    plt.close(fig)


def fig4_7(out: Path) -> None:
    B0, H0 = dims(4)
    x = np.linspace(0.0, 0.2, 201)
    r = an.matsuoka_liu(x * H0, B0, H0, K=K)
    f = an.matsuoka_liu_flow(B0, H0, K=K)
    T_ratio = r.T / (an.SIGMA_LIMIT * an.T_BAG)
    p_ratio = r.p_v / f.p_v
    write_csv(out / "fig4_7.csv", {"u2_over_H0": x, "dL_over_L0": r.dL_over_L0,
                                   "T_over_Tlimit": T_ratio, "pv_over_pvflow": p_ratio})
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    ax1.plot(r.dL_over_L0, T_ratio, "k-")
    ax1.set(ylabel=r"$T/T_{limit}$", title="(a)")
    ax2.plot(r.dL_over_L0, p_ratio, "k-")
    ax2.set(ylabel=r"$p_v/p_{v\,flow}$", title="(b)")
    for ax in (ax1, ax2):
        ax.set_xlabel(r"$\Delta L/L_0$")
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 4.7: M&L model, $B_0/H_0 = 4$, $u_2/H_0 \\leq 0.2$")
    fig.tight_layout()
    fig.savefig(out / "fig4_7.png", dpi=120)
    plt.close(fig)


def fig4_10(out: Path) -> None:
    B0, H0 = 0.40, 0.10
    u2 = np.linspace(0.0, 0.03, 151)
    p_ref = an.matsuoka_liu_flow(B0, H0, K=K).p_v
    curves = {"M&L": an.matsuoka_liu(u2, B0, H0, K=K)}
    for kind in "ABC":
        st = an.semicircle_initial_state(B0, H0, kind)
        curves[f"model {kind}"] = an.semicircle(u2, st.B0_star, H0, K=K)
    cols = {"u2_m": u2}
    for name, r in curves.items():
        tag = name.replace("model ", "").replace("&", "")
        cols[f"sigma_over_limit_{tag}"] = r.sigma_bag / an.SIGMA_LIMIT
        cols[f"pv_over_ML_pvflow_{tag}"] = r.p_v / p_ref
    write_csv(out / "fig4_10.csv", cols)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.8))
    styles = {"M&L": "k-", "model A": "b--", "model B": "r-.", "model C": "g:"}
    for name, r in curves.items():
        ax1.plot(u2 * 100, r.sigma_bag / an.SIGMA_LIMIT, styles[name], label=name)
        ax2.plot(u2 * 100, r.p_v / p_ref, styles[name], label=name)
    ax1.set(ylabel=r"$\sigma_{bag}/\sigma_{bag}^{limit}$", title="(a)")
    ax2.set(ylabel=r"$p_v\,/\,p_{v\,flow}$ of M&L", title=r"(b) normalised by the M&L $p_{v\,flow}$")
    for ax in (ax1, ax2):
        ax.set_xlabel("$u_2$ [cm]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 4.10: $B_0$ = 40 cm, $H_0$ = 10 cm, K = 3; every $p_v$ curve divided by "
                 f"the M&L $p_{{v\\,flow}}$ = {p_ref / 1e3:.0f} kPa", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "fig4_10.png", dpi=120)
    plt.close(fig)


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/ch4_analytical"),
                        help="output folder for PNG and CSV files (default: %(default)s)")
    args = parser.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    rows = flow_table()
    write_table(out / "table_4_1_1.csv", rows)
    print_table(rows)
    for fig in (fig4_2, fig4_5, fig4_6, fig4_7, fig4_10):
        fig(out)
    print(f"wrote {len(list(out.glob('*.png')))} PNG and {len(list(out.glob('*.csv')))} CSV files to {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
