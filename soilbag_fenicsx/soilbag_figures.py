"""Figures of a soilbag run at the thesis's positions (section 4.2): profiles of the field
frames along the vertical sections 0-0, 1-1 and 4-4, the state at the tracked elements
EL.A-EL.E over the frames, and the bag stress along the circumference and at the bag
points Bag.0, Bag.3, Bag.4. Every title names the run's interface and the thesis figure
of that interface (`THESIS_FIGURES`).

The thesis marks these positions only in its Fig. 4.12 (the undeformed soilbag); the
coordinates below are derived from what its text says (docs/user_guide.md gives the
derivation and its uncertainty). All positions are material: (X1, X2) in m in the
undeformed section (B0 = 40 cm, H0 = 10 cm, corner radius r = 2 cm, centre of the bottom
at the origin).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: half width (m) over which a vertical line crosses the whole height: B0/2 - r
FLAT_HALF_WIDTH = 0.18
#: sections 0-0 ... 4-4 equally spaced from the middle (0-0) to the side (4-4) over the
#: flat half width; the thesis draws 0-0, 1-1 and 4-4. Name -> X1 (m) of the material line
SECTIONS = {f"{k}-{k}": k * FLAT_HALF_WIDTH / 4 for k in (0, 1, 4)}
#: tracked elements: name -> (X1, X2) (m). EL.A, EL.B, EL.C at mid-height of 0-0, 1-1
#: and 4-4; EL.D, EL.E near the bottom and the top of 1-1
TRACKED_POINTS = {"EL.A": (0.0, 0.05), "EL.B": (SECTIONS["1-1"], 0.05),
                  "EL.C": (SECTIONS["4-4"], 0.05), "EL.D": (SECTIONS["1-1"], 0.01),
                  "EL.E": (SECTIONS["1-1"], 0.09)}
#: bag points at the top ends of the sections 0-0, 3-3 and 4-4: name -> (X1, X2) (m)
BAG_POINTS = {"Bag.0": (0.0, 0.10), "Bag.3": (3 * FLAT_HALF_WIDTH / 4, 0.10),
              "Bag.4": (FLAT_HALF_WIDTH, 0.10)}
#: profile figures: file stem -> (thesis figure of each interface, none for the
#: frictional one, fields); a field is
#: cell or point data name -> (axis label, factor to the drawn unit)
PROFILE_GROUPS = {
    "state": ({"frictionless": "4.16", "interlocked": "4.30"},
              {"e": ("e", 1.0), "omega": ("omega (rad)", 1.0),
               "ddev_rate": ("||d^d|| per u2 (1/m)", 1.0)}),
    "curvature": ({"frictionless": "4.17", "interlocked": "4.31"},
                  {"k31_rate": ("k31 per u2 (1/m^2)", 1.0),
                   "k32_rate": ("k32 per u2 (1/m^2)", 1.0),
                   "curv_rate": ("|k| per u2 (1/m^2)", 1.0)}),
    "normal_stress": ({"frictionless": "4.18", "interlocked": "4.32"},
                      {"s11": ("sigma11 (kPa)", 1e-3), "s22": ("sigma22 (kPa)", 1e-3),
                       "s33": ("sigma33 (kPa)", 1e-3)}),
    "shear_couple_stress": ({"frictionless": "4.19", "interlocked": "4.33"},
                            {"s12": ("sigma12 (kPa)", 1e-3), "s21": ("sigma21 (kPa)", 1e-3),
                             "m31": ("mu31 (Pa m)", 1.0), "m32": ("mu32 (Pa m)", 1.0)}),
}
#: thesis figures of the other pictures, by interface; "fields": of the contour plots
#: (a field without a thesis figure has none), "deformed": of the deformed section
THESIS_FIGURES = {
    "frictionless": dict(bag="4.14", pv_volume="4.15", distribution="4.13", points="4.24",
                         bag_points="4.14(b)", deformed="4.20",
                         fields={"e": "4.21", "dvol_rate": "4.22", "ddev_rate": "4.23"}),
    "interlocked": dict(bag="4.27", pv_volume="4.29", distribution="4.28", points="4.37",
                        bag_points="4.27(b)", deformed="4.34",
                        fields={"e": "4.35", "ddev_rate": "4.36"}),
    # beyond the thesis: no figure to compare with
    "frictional": dict(bag=None, pv_volume=None, distribution=None, points=None,
                       bag_points=None, deformed=None, fields={}),
}
#: line styles of the states, as the thesis: solid, long dashed, short dashed, then more
STYLES = ("-", (0, (8, 3)), (0, (3, 2)), "-.", ":")


def title(interface: str, what: str, figure: str | None) -> str:
    """Figure title: the run's interface, what is drawn and the thesis figure (None:
    none)."""
    cf = "" if figure is None else f" (cf. thesis Fig. {figure})"
    return f"{interface.capitalize()} soilbag: {what}{cf}"


def pyplot_agg():
    """matplotlib.pyplot on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def profile_figures(out, frames, interface):
    """One PNG ``profiles_<group>.png`` per PROFILE_GROUPS entry: a row per field, a
    column per section of SECTIONS, the field against the current height x2 (cm) along
    the material line, one curve per (frame grid, label) of ``frames``. Returns the
    paths."""
    from .results import section

    plt = pyplot_agg()
    paths = []
    for stem, (figure, fields) in PROFILE_GROUPS.items():
        fig, axes = plt.subplots(len(fields), len(SECTIONS), squeeze=False, sharey=True,
                                 figsize=(3.6 * len(SECTIONS), 2.7 * len(fields) + 0.6))
        for col, (name, x1) in enumerate(SECTIONS.items()):
            for (grid, label), style in zip(frames, STYLES):
                prof = section(grid, x1, fields)
                for row, (field, (axis, factor)) in enumerate(fields.items()):
                    axes[row, col].plot(prof[field] * factor, prof["x2"] * 100, color="k",
                                        ls=style, label=label)
                    axes[row, col].set_xlabel(axis)
                    axes[row, col].locator_params(axis="x", nbins=4)
            axes[0, col].set_title(f"section {name} (X1 = {x1 * 100:.1f} cm)", fontsize=10)
        for ax in axes.flat:
            ax.grid(alpha=0.3)
        for ax in axes[:, 0]:
            ax.set_ylabel("x2 (cm)")
        axes[0, 0].legend(fontsize=8)
        fig.suptitle(title(interface, "profiles across the sections", figure.get(interface)))
        fig.tight_layout()
        paths.append(_save(fig, Path(out) / f"profiles_{stem}.png"))
    return paths


def point_histories(path, series, interface):
    """Mean pressure and void ratio against u2 at TRACKED_POINTS over the frames of
    ``series`` (a `results.FieldSeries`)."""
    from .results import histories

    plt = pyplot_agg()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    tracked = histories(series, TRACKED_POINTS, ("e", "p"))
    for name, X in TRACKED_POINTS.items():
        h = tracked[name]
        label = f"{name} ({X[0] * 100:.1f}, {X[1] * 100:.1f}) cm"
        ax[0].plot(h["u2"] * 100, h["p"] / 1e3, "o-", ms=3, label=label)
        ax[1].plot(h["u2"] * 100, h["e"], "o-", ms=3, label=label)
    ax[0].set(xlabel="u2 (cm)", ylabel="p = -sigma_kk/3 (kPa)", title="(a) mean pressure")
    ax[1].set(xlabel="u2 (cm)", ylabel="e", title="(b) void ratio")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    fig.suptitle(title(interface, "tracked elements", THESIS_FIGURES[interface]["points"]))
    fig.tight_layout()
    return _save(fig, path)


def angle(x, H0):
    """Position angle (deg) of points ``x`` (n, 2; m) around the centre (0, H0/2):
    0 = right side, 90 = top."""
    x = np.asarray(x, dtype=float)
    return np.degrees(np.arctan2(x[:, 1] - H0 / 2, x[:, 0]))


def bag_distribution(path, states, sigma_limit, H0, interface):
    """sigma_bag against the position angle around the centre, one curve per
    ``states`` entry (label, x (n, 2) in m of the bag cells or None for the uniform
    frictionless bag, sigma_bag (Pa): array or the uniform value), sigma_limit (Pa)
    dashed, the angles of BAG_POINTS dotted."""
    plt = pyplot_agg()
    fig, ax = plt.subplots(figsize=(8, 4.8))
    for (label, x, sigma), style in zip(states, STYLES):
        if x is None:
            ax.plot([-180, 180], [sigma / 1e6] * 2, color="k", ls=style,
                    label=f"{label} (uniform)")
            continue
        a = angle(x, H0)
        order = np.argsort(a)
        ax.plot(a[order], np.asarray(sigma)[order] / 1e6, color="k", ls=style, label=label)
    ax.axhline(sigma_limit / 1e6, color="r", ls="--", label="sigma_limit")
    for name, a in zip(BAG_POINTS, angle(list(BAG_POINTS.values()), 0.10)):
        ax.axvline(a, color="0.5", ls=":", lw=1)
        ax.text(a, 0.02, name, rotation=90, transform=ax.get_xaxis_transform(), fontsize=8)
    ax.set(xlim=(-180, 180), xlabel="position angle around the centre (deg; 0 = right "
                                   "side, 90 = top)", ylabel="sigma_bag (MPa)")
    ax.set_title(title(interface, "bag stress along the circumference",
                       THESIS_FIGURES[interface]["distribution"]), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3)
    fig.tight_layout()
    return _save(fig, path)


def interface_along_bag(path, states, friction_angle, H0):
    """The frictional interface against the position angle around the centre, one curve
    per ``states`` entry (label, rows (n, 7): x1, x2 in m, relative tangential
    displacement g_T in m, friction stress tau in Pa, interface pressure p_n in Pa,
    stick 0/1, sigma_bag in Pa): g_T (mm), tau with the friction limit tan(delta) p_n
    (kPa, dotted), p_n (sigma_bag is not drawn here: bag_stress_along_circumference.png
    has its facet means)."""
    plt = pyplot_agg()
    fig, ax = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True)
    mu = math.tan(math.radians(friction_angle)) if friction_angle < 90.0 else None
    for (label, rows), style in zip(states, STYLES):
        a = angle(rows[:, :2], H0)
        o = np.argsort(a)
        ax[0].plot(a[o], rows[o, 2] * 1e3, color="k", ls=style, label=label)
        ax[1].plot(a[o], rows[o, 3] / 1e3, color="k", ls=style, label=label)
        if mu is not None:
            ax[1].plot(a[o], mu * np.maximum(rows[o, 4], 0.0) / 1e3, color="r", ls=style,
                       lw=0.7)
        ax[2].plot(a[o], rows[o, 4] / 1e3, color="k", ls=style, label=label)
    # the penalty platens concentrate the pressure at the node next to each contact edge
    # (peaks 10-50 times the pressure under the platen): clip those panels, say by how much
    for i, col, scale in ((1, 3, 1e3), (2, 4, 1e3)):
        values = np.concatenate([rows[:, col] for _, rows in states]) / scale
        lo, hi = np.percentile(values, [5, 95])
        span = max(hi - lo, 1e-12)
        top, bottom = hi + span, lo - 0.5 * span
        if values.max() > top or values.min() < bottom:
            ax[i].set_ylim(bottom, top)
            ax[i].text(0.01, 0.97, f"clipped: {values.min():.0f} .. {values.max():.0f} kPa "
                       "(single nodes at the platen edges)", transform=ax[i].transAxes,
                       va="top", fontsize=7)
    ax[0].set(ylabel="relative tangential\ndisplacement g_T (mm)")
    ax[1].set(ylabel="friction stress tau (kPa)\n(red: tan(delta) p_n)")
    ax[2].set(ylabel="interface pressure p_n (kPa)", xlim=(-180, 180),
              xlabel="position angle around the centre (deg; 0 = right side, 90 = top)")
    for a_ in ax:
        a_.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    delta = "full stick" if mu is None else f"delta = {friction_angle:g} deg"
    fig.suptitle(title("frictional", f"the interface along the bag ({delta})", None),
                 fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def bag_point_histories(path, u2, sigma, sigma_limit, interface):
    """sigma_bag against u2 at BAG_POINTS: ``u2`` (m) and ``sigma`` {name: values (Pa)}
    (one curve "uniform" for the frictionless bag), sigma_limit (Pa) dashed."""
    plt = pyplot_agg()
    fig, ax = plt.subplots(figsize=(7, 4))
    for (name, values), style in zip(sigma.items(), STYLES):
        ax.plot(np.asarray(u2) * 100, np.asarray(values) / 1e6, color="k", ls=style,
                label=name)
    ax.axhline(sigma_limit / 1e6, color="r", ls="--", label="sigma_limit")
    ax.set(xlabel="u2 (cm)", ylabel="sigma_bag (MPa)")
    ax.set_title(title(interface, "bag stress at the bag points",
                       THESIS_FIGURES[interface]["bag_points"]), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path):
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
