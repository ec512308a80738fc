"""The scene kinds other than the soilbag (`scene_file.KINDS`), as the run pipeline sees them.

A kind is its sections in `scene_file.KIND_SCHEMAS` plus one `Kind` in `KINDS`: the
columns of its history with their units, the columns of its figure, and
``run(scene, out, record, stop, echo) -> None | str``, which runs the resolved scene,
hands every state to ``record`` (a dict by column, streamed to history.csv as it comes,
so that a crash keeps what was done), ends with `Interrupted` after the state in which
``stop.signum`` was found set (the SIGINT/SIGTERM of `checkpoint.StopRequest`), writes
its own further files into ``out`` and returns None if it reached its end, else why
not. `soilbag_fenicsx.cli` runs every kind alike (`cli._run_kind`: the folder and its
lock, scene.toml, versions.txt, history.csv and its units, summary.txt, history.png,
the exit code); the soilbag adds checkpoints, restart, MPI ranks, fields and its report
(`cli.run_scene`).

* ``element_test``: one element test of thesis chapter 2 (`element_test.run`) on the
  material card; material.e0 and material.p_init are the initial void ratio and isotropic
  stress. It runs in well under a second, so its states are recorded at its end and it
  does not look at ``stop``;
* ``shear_layer``: the granular layer of thesis section 3.2 as the 1D Cosserat column
  (`scenes.shear_layer.ShearColumn`) sheared by its base; material.p_init is the
  vertical pressure on top. Each converged increment is recorded as it is done; at the
  end the profile across the height is written (profile_nodes.csv, profile_points.csv,
  profile.png: the thesis Figs. 3.4-3.6 of one state).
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


class Interrupted(Exception):
    """A kind's run stopped on a signal after the state it had recorded last."""

    def __init__(self, signum: int, where: str):
        import signal

        self.signum = signum
        super().__init__(f"stopped by {signal.Signals(signum).name} after {where}")


def run_element_test(scene: dict, out, record, stop=None, echo=None):
    """The element test of a resolved ``element_test`` scene."""
    from .. import element_test

    m, t = scene["material"], scene["test"]
    reason = None
    try:
        rec = element_test.run(t["type"], m["e0"], m["p_init"], t["strain"],
                               steps=t["steps"], params=material_parameters(scene),
                               polar=m["polar"])
    except element_test.ElementTestError as err:
        rec, reason = err.record, str(err)
    cols, data = rec.as_table()
    for row in data:
        record(dict(zip(cols, map(float, row))))
    return reason


PROFILE_NODE_UNITS = {
    "x2": ("m", "height above the base (current column)"),
    "u1": ("m", "horizontal displacement"),
    "u2": ("m", "vertical displacement"),
    "omega": ("rad", "Cosserat rotation"),
}
PROFILE_POINT_UNITS = {
    "x2": ("m", "height above the base (current column, quadrature point)"),
    "e": ("1", "void ratio"),
    "e_c": ("1", "critical void ratio at the local stress trace (Eq. 2.41)"),
    **{c: ("Pa", f"stress component {c}") for c in ("s11", "s22", "s33", "s12", "s21")},
    "m31": ("N/m", "couple stress m31"),
    "m32": ("N/m", "couple stress m32"),
    "rate": ("1/m", "shear strain rate |d12 + d21| of the last increment per unit u1B"),
}


def write_profile(out, profile, h0: float, title: str) -> None:
    """The fields across the height of one shear-layer state (`shear_layer.Profile`):
    profile_nodes.csv (u and omega at the nodes; both are of degree 2 in the column),
    profile_points.csv (the quadrature-point values) with their units files, and
    profile.png (u1/h0, omega and e with e_c against x2/h0, thesis Figs. 3.4-3.6)."""
    from pathlib import Path

    import numpy as np

    from ..fem.output import HistoryWriter
    from ..run_folder import write_units
    from ..soilbag_figures import pyplot_agg
    from mpi4py import MPI

    out = Path(out)
    if not np.array_equal(profile.x2_u, profile.x2_w):
        raise ValueError("the profile output needs u and omega on the same nodes")
    nodes = np.column_stack([profile.x2_u, profile.u1, profile.u2, profile.omega])
    points = np.column_stack([profile.x2_q, profile.e, profile.e_c, profile.S, profile.rate])
    for name, units, data in (("profile_nodes.csv", PROFILE_NODE_UNITS, nodes),
                              ("profile_points.csv", PROFILE_POINT_UNITS, points)):
        table = HistoryWriter(out / name, list(units), MPI.COMM_SELF)
        for row in data:
            table.write(dict(zip(units, map(float, row))))
        write_units(out / name, units)
    plt = pyplot_agg()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8), sharey=True)
    axes[0].plot(profile.u1 / h0, profile.x2_u / h0, "k.-", ms=3, lw=1)
    axes[0].set_xlabel("u1 / h0")
    axes[1].plot(profile.omega, profile.x2_u / h0, "k.-", ms=3, lw=1)
    axes[1].set_xlabel("Cosserat rotation omega (rad)")
    axes[2].plot(profile.e, profile.x2_q / h0, "k.", ms=3, label="e")
    axes[2].plot(profile.e_c, profile.x2_q / h0, "r-", lw=1, label="e_c")
    axes[2].set_xlabel("void ratio")
    axes[2].legend()
    axes[0].set_ylabel("x2 / h0")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"{title}: profile at u1B = {profile.u1B * 1e3:.3f} mm")
    fig.tight_layout()
    fig.savefig(out / "profile.png", dpi=120)
    plt.close(fig)


def build_shear_layer(scene: dict, comm=None):
    """The `scenes.shear_layer.ShearColumn` of a resolved ``shear_layer`` scene: the
    material card with the rk23 settings of `scenes.shear_layer.thesis_law` (tolerance
    1e-7), e0 and the top pressure p_init of the card, the layer section (K0 = 0: Jaky's
    1 - sin phi_c). Collective on ``comm`` (default COMM_WORLD)."""
    from .shear_layer import ShearColumn, thesis_law

    m, lay = scene["material"], scene["layer"]
    settings = dataclasses.asdict(thesis_law().settings)
    settings["polar"] = m["polar"]
    law = HypoplasticLaw(material_parameters(scene), IntegratorSettings(**settings))
    extra = {} if comm is None else {"comm": comm}
    return ShearColumn(law, m["e0"], m["p_init"], h0=lay["h0"],
                       element_size=lay["element_size"], K0=lay["K0"] or None,
                       base=lay["base"], **extra)


def run_shear_layer(scene: dict, out, record, stop=None, echo=None):
    """The sheared layer of a resolved ``shear_layer`` scene (`build_shear_layer`); its
    profile at the last state (`write_profile`), also after a stop."""
    from ..fem.stepping import StepControl, StepSizeError

    lay, ld = scene["layer"], scene["loading"]
    column = build_shear_layer(scene)
    cols = list(SHEAR_LAYER_UNITS)

    def on_record(history):
        record({c: float(getattr(history, c)[-1]) for c in cols})
        if stop is not None and stop.signum:
            raise Interrupted(stop.signum, f"the increment to u1B = {history.u1B[-1]:.6g} m")

    on_record(column.history)   # the initial state
    reason = None
    try:
        column.run(ld["u1B_end"], StepControl(ld["du_max"], lay["h0"] * 1e-7, ld["du_max"]),
                   echo=echo, on_record=on_record)
    except StepSizeError as err:
        reason = str(err)
    finally:
        write_profile(out, column.profile(), lay["h0"], "shear_layer")
    return reason


@dataclasses.dataclass(frozen=True)
class Kind:
    """A scene kind as the run pipeline sees it: ``units`` {column: (unit, meaning)} of
    its history.csv in column order, ``figure`` (the loading column and the columns
    drawn against it in history.png) and its ``run`` (see the module docstring)."""

    units: dict
    figure: tuple
    run: object

    @property
    def columns(self) -> list:
        return list(self.units)


#: per kind; the figures are those of the thesis for the kind (Figs. 2.6-2.9 for the
#: element tests, 3.3-3.6 for the layer)
KINDS = {
    "element_test": Kind(ELEMENT_TEST_UNITS, ("strain", ("phi_m", "eps_v", "e", "s22")),
                         run_element_test),
    "shear_layer": Kind(SHEAR_LAYER_UNITS, ("u1B", ("phi_m", "h", "omega_B", "band_thickness")),
                        run_shear_layer),
}


def history_figure(path, kind: str, columns, rows, units, title: str):
    """history.png of a kind: one panel per column of its `Kind.figure` against its loading
    column, axes labelled with the meaning and unit of each column (`units`). Returns
    the path (nothing is drawn for a history without states)."""
    import numpy as np

    from ..soilbag_figures import pyplot_agg

    if not rows:
        return None
    x_name, names = KINDS[kind].figure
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
