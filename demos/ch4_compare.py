"""Thesis sections 4.2.2 and 4.2.3: FE soilbags against the analytical models, and the
frictionless against the interlocked interface (cf. Figs. 4.25-4.26 and 4.29-4.30).

Reads the history.csv written by ``ch4_soilbag_frictionless.py`` and
``ch4_soilbag_interlocked.py`` (run them first) and plots p_v, F_v, sigma_bag and dL/L0
against u2 with the Matsuoka & Liu model and the semicircle model (state A) for the same
B0 x H0 (K from phi_c = 30 deg via Eq. 4.21). Writes compare_pv.png, compare_bag.png and
compare.csv (the FE values with the analytical ones at the same u2) into ``--out``.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from soilbag_fenicsx import analytical

B0, H0 = 0.40, 0.10


def read_history(path: Path) -> dict[str, np.ndarray]:
    if not path.exists():
        raise SystemExit(f"{path} not found: run the corresponding ch4_soilbag_* demo first")
    with path.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path} has no rows")
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frictionless", type=Path,
                    default=Path("results/ch4_soilbag_frictionless/history.csv"))
    ap.add_argument("--interlocked", type=Path,
                    default=Path("results/ch4_soilbag_interlocked/history.csv"))
    ap.add_argument("--out", type=Path, default=Path("results/ch4_compare"))
    args = ap.parse_args(argv)
    runs = {"FE frictionless": read_history(args.frictionless),
            "FE interlocked": read_history(args.interlocked)}
    args.out.mkdir(parents=True, exist_ok=True)
    u_max = max(r["u2"].max() for r in runs.values())
    ua = np.linspace(1e-6, u_max, 200)
    ml = analytical.matsuoka_liu(ua, B0, H0)
    sc = analytical.semicircle(ua, analytical.semicircle_initial_state(B0, H0, "A").B0_star, H0)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    styles = {"FE frictionless": "k-", "FE interlocked": "r-"}
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for name, r in runs.items():
        ax[0].plot(r["u2"] * 100, r["p_v"] / 1e3, styles[name], label=name)
        ax[1].plot(r["u2"] * 100, r["F_v"] / 1e3, styles[name], label=name)
    ax[0].plot(ua * 100, ml.p_v / 1e3, "b--", label="Matsuoka & Liu")
    ax[0].plot(ua * 100, sc.p_v / 1e3, "g:", label="semicircle A")
    ax[1].plot(ua * 100, ml.F_v / 1e3, "b--", label="Matsuoka & Liu")
    ax[1].plot(ua * 100, sc.F_v / 1e3, "g:", label="semicircle A")
    ax[0].set(xlabel="u2 (cm)", ylabel="mean p_v (kPa)", title="(a) vertical pressure")
    ax[1].set(xlabel="u2 (cm)", ylabel="F_v (kN/m)", title="(b) vertical force")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend()
    fig.suptitle("Soilbag 40 x 10 cm: FE against analytical (cf. Figs. 4.25-4.26)")
    fig.tight_layout()
    fig.savefig(args.out / "compare_pv.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for name, r in runs.items():
        ax[0].plot(r["u2"] * 100, r["sigma_bag"] / 1e6, styles[name], label=name + " (mean)")
        if "sigma_bag_max" in r:
            ax[0].plot(r["u2"] * 100, r["sigma_bag_max"] / 1e6, styles[name], lw=0.8,
                       alpha=0.6, label=name + " (max)")
        ax[1].plot(r["u2"] * 100, r["dL_over_L0"], styles[name], label=name)
    ax[0].plot(ua * 100, ml.sigma_bag / 1e6, "b--", label="Matsuoka & Liu")
    ax[0].axhline(70, color="gray", ls="-.", lw=0.8, label="sigma_limit")
    ax[1].plot(ua * 100, ml.dL_over_L0, "b--", label="Matsuoka & Liu")
    ax[0].set(xlabel="u2 (cm)", ylabel="sigma_bag (MPa)", title="(a) bag stress")
    ax[1].set(xlabel="u2 (cm)", ylabel="dL/L0", title="(b) perimeter")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "compare_bag.png", dpi=130)
    plt.close(fig)

    with (args.out / "compare.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["run", "u2", "p_v", "p_v_ML", "p_v_semicircleA", "sigma_bag",
                    "sigma_bag_ML", "F_v", "F_v_ML"])
        for name, r in runs.items():
            u = np.maximum(r["u2"], 1e-9)
            m = analytical.matsuoka_liu(u, B0, H0)
            c = analytical.semicircle(u, analytical.semicircle_initial_state(B0, H0, "A").B0_star,
                                      H0)
            for k in range(len(u)):
                w.writerow([name, r["u2"][k], r["p_v"][k], m.p_v[k], c.p_v[k], r["sigma_bag"][k],
                            m.sigma_bag[k], r["F_v"][k], m.F_v[k]])
    print(f"wrote compare_pv.png, compare_bag.png, compare.csv to {args.out}")


if __name__ == "__main__":
    main(sys.argv[1:])
