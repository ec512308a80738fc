"""The runners of the scene kinds other than the soilbag (`scene_file.KINDS`).

A kind is its sections in `scene_file.KIND_SCHEMAS` plus one runner here:
``run(scene, out, echo) -> (rows, columns, units, stop)`` runs the resolved scene and
returns its history (one row per state: a list of value tuples in the order of
``columns``), the units of the columns (``{column: (unit, meaning)}``) and ``stop`` (None
if it reached its end, else why not), and the columns of its figure (`FIGURES`: the
loading column and the columns drawn against it). `soilbag_fenicsx.cli` writes
history.csv, its units, summary.txt and history.png (`history_figure`) from them, so
that ``soilbag run`` runs every kind alike. The
soilbag itself (checkpoints, fields, report) is run by `cli.run_scene`.

* ``element_test``: one element test of thesis chapter 2 (`element_test.run`) on the
  material card; material.e0 and material.p_init are the initial void ratio and isotropic
  stress;
* ``shear_layer``: the granular layer of thesis section 3.2 as the 1D Cosserat column
  (`scenes.shear_layer.ShearColumn`) sheared by its base; material.p_init is the
  vertical pressure on top.
"""

from __future__ import annotations

import dataclasses

from ..material import HypoplasticLaw, IntegratorSettings
from ..scene_file import material_parameters

ELEMENT_TEST_UNITS = {   # the columns of `element_test.ElementTestRecord.as_table`
    "strain": ("1", "loading strain (axial shortening, or shear strain gamma)"),
    **{c: ("Pa", f"stress component {c}") for c in ("s11", "s22", "s33", "s12", "s21")},
    "m31": ("N/m", "couple stress m31"),
    "m32": ("N/m", "couple stress m32"),
    "e": ("1", "void ratio"),
    "eps_v": ("1", "volumetric strain (negative = compaction)"),
    "phi_m": ("deg", "mobilized friction angle"),
}

SHEAR_LAYER_UNITS = {   # the fields of `scenes.shear_layer.ShearHistory`
    "u1B": ("m", "base displacement"),
    "h": ("m", "layer height"),
    "sigma12": ("Pa", "shear stress (mean over the column)"),
    "sigma22": ("Pa", "vertical stress (mean over the column)"),
    "phi_m": ("deg", "mobilized friction angle"),
    "omega_B": ("rad", "Cosserat rotation at the base"),
    "iterations": ("1", "Newton iterations of the increment"),
    "band_location": ("m", "height of the shear band centre (strain rate)"),
    "band_thickness": ("m", "shear band thickness (strain rate)"),
    "e_max": ("1", "largest void ratio"),
}


def run_element_test(scene: dict, out, echo=None):
    """The element test of a resolved ``element_test`` scene."""
    from .. import element_test

    m, t = scene["material"], scene["test"]
    stop = None
    try:
        rec = element_test.run(t["type"], m["e0"], m["p_init"], t["strain"],
                               steps=t["steps"], params=material_parameters(scene),
                               polar=m["polar"])
    except element_test.ElementTestError as err:
        rec, stop = err.record, str(err)
    cols, data = rec.as_table()
    return [tuple(map(float, row)) for row in data], cols, ELEMENT_TEST_UNITS, stop


def run_shear_layer(scene: dict, out, echo=None):
    """The sheared layer of a resolved ``shear_layer`` scene (the law with the rk23
    tolerance 1e-7 of `scenes.shear_layer.thesis_law`)."""
    from ..fem.stepping import StepControl, StepSizeError
    from .shear_layer import ShearColumn, thesis_law

    m, lay, ld = scene["material"], scene["layer"], scene["loading"]
    settings = dataclasses.asdict(thesis_law().settings)
    settings["polar"] = m["polar"]
    law = HypoplasticLaw(material_parameters(scene), IntegratorSettings(**settings))
    column = ShearColumn(law, m["e0"], m["p_init"], h0=lay["h0"],
                         element_size=lay["element_size"], K0=lay["K0"] or None,
                         base=lay["base"])
    stop = None
    try:
        column.run(ld["u1B_end"], StepControl(ld["du_max"], lay["h0"] * 1e-7, ld["du_max"]),
                   echo=echo)
    except StepSizeError as err:
        stop = str(err)
    h = column.history.arrays()
    cols = list(SHEAR_LAYER_UNITS)
    rows = list(zip(*(map(float, h[c]) for c in cols)))
    return rows, cols, SHEAR_LAYER_UNITS, stop


RUNNERS = {"element_test": run_element_test, "shear_layer": run_shear_layer}

#: per kind: the loading column and the columns drawn against it in history.png (the
#: thesis figures of the kind: Fig. 2.6-2.9 for the element tests, 3.3-3.6 for the layer)
FIGURES = {
    "element_test": ("strain", ("phi_m", "eps_v", "e", "s22")),
    "shear_layer": ("u1B", ("phi_m", "h", "omega_B", "band_thickness")),
}


def history_figure(path, kind: str, columns, rows, units, title: str):
    """history.png of a kind: one panel per column of `FIGURES` against its loading
    column, axes labelled with the meaning and unit of each column (`units`). Returns
    the path (nothing is drawn for a history without states)."""
    import numpy as np

    from ..soilbag_figures import pyplot_agg

    if not rows:
        return None
    x_name, names = FIGURES[kind]
    data = np.asarray(rows, dtype=float)
    x = data[:, list(columns).index(x_name)]
    plt = pyplot_agg()
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6))
    for ax, name in zip(axes, names):
        ax.plot(x, data[:, list(columns).index(name)], "k.-", ms=3, lw=1)
        ax.set_xlabel(f"{units[x_name][1]} ({units[x_name][0]})")
        ax.set_ylabel(f"{units[name][1]} ({units[name][0]})")
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
