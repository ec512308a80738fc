"""Field output of a coarse soilbag run read with pyvista (`soilbag_fenicsx.results`):
the named fields at the initial, the sigma_limit and the last frame; the pyvista contour
plots cover the curved cells; the figure titles follow the interface."""

from pathlib import Path

import numpy as np
import pytest

from soilbag_fenicsx import cli
from soilbag_fenicsx.fem.output import cell_field_names
from soilbag_fenicsx.material import HypoplasticLaw
from soilbag_fenicsx.results import FieldSeries
from soilbag_fenicsx.soilbag_report import read_history

# curved cells (the default degree 2); a low sigma_limit is reached at the second
# increment (0.25, 0.375 mm, then on to 1 mm); fields_every keeps its default
SCENE = ("[geometry]\nh = 0.02\n[bag]\nsigma_limit = 0.8e6\n"
         "[loading]\nu2_end = 0.001\ndu_first = 2.5e-4\n")


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    base = tmp_path_factory.mktemp("fields")
    (base / "scene.toml").write_text(SCENE)
    assert cli.main(["run", str(base / "scene.toml"), "--out", str(base / "run")]) == 0
    return base / "run"


def test_field_series_has_initial_limit_and_final_frames(run):
    series = FieldSeries(run)
    hist = read_history(run / "history.csv")
    assert [f.labels for f in series.frames] == [("initial",), ("sigma_limit",), ("final",)]
    # the increments of the frames: the first one with the bag at sigma_limit (the second,
    # 0.25 + 0.375 mm), the last one (how many steps the yielded bag takes to 1 mm depends
    # on Newton's path there)
    yielded = int(np.argmax(hist["sigma_bag"] >= 0.8e6 * (1 - 1e-9)))
    final = hist["u2"].size - 1
    assert yielded == 2 and final > yielded
    assert [f.increment for f in series.frames] == [0, yielded, final]
    np.testing.assert_array_equal(series.u2, hist["u2"][[0, yielded, final]])
    assert series.at(0.00099) == 2 and series.labelled("sigma_limit") == 1
    for i in range(len(series)):
        grid = series.mesh(i)
        assert set(cell_field_names(HypoplasticLaw())) <= set(grid.cell_data), i
        assert {"u", "omega"} <= set(grid.point_data), i
        assert set(grid.celltypes) == {69}       # 6-node Lagrange triangles (VTK 69)
    first, last = series.mesh(0), series.mesh(2)
    assert np.allclose(first.point_data["u"], 0.0)
    # the frames are the deformed configuration: x = X + u, the top at H0 - u2
    reference = last.points[:, :2] - last.point_data["u"][:, :2]
    assert np.allclose(reference, first.points[:, :2], atol=1e-12)
    assert last.points[:, 1].max() == pytest.approx(0.10 - hist["u2"][-1], abs=1e-9)
    assert np.all(last.cell_data["p"] > 0) and np.all(np.isfinite(last.cell_data["ddev_rate"]))


def test_report_draws_the_contour_plots_profiles_and_histories(run):
    from soilbag_fenicsx.pictures import FIELDS
    from soilbag_fenicsx.soilbag_figures import PROFILE_GROUPS

    bag = read_history(run / "bag_stress_at_points.csv")       # the uniform bag: its history
    hist = read_history(run / "history.csv")
    np.testing.assert_array_equal(bag["u2"], hist["u2"])
    np.testing.assert_array_equal(bag["uniform"], hist["sigma_bag"])
    for name in ([f"fields_{f}.png" for f in FIELDS] + ["deformed_e.png", "point_histories.png",
                                                        "bag_stress_along_circumference.png",
                                                        "bag_stress_at_points.png"]
                 + [f"profiles_{s}.png" for s in PROFILE_GROUPS]):
        assert (run / name).stat().st_size > 10_000, name


def test_plot_command_draws_the_nearest_frame(run, tmp_path, capsys):
    assert cli.main(["plot", str(run), "--field", "s12", "--at", "0.0009"]) == 0
    out = run / "plot_s12_u2_0.10cm.png"
    assert out.stat().st_size > 10_000
    assert capsys.readouterr().out.strip() == (f"wrote {out} (frame 3 of 3: u2 = 0.100 cm, "
                                               "nearest to 0.090 cm)")
    (tmp_path / "history.csv").write_text((run / "history.csv").read_text())
    assert cli.main(["plot", str(tmp_path), "--at", "0.01"]) == cli.BAD_INPUT
    assert "has no fields.pvd" in capsys.readouterr().err


def test_section_profile_follows_the_material_line(run):
    from soilbag_fenicsx.results import section

    grid = FieldSeries(run).mesh(-1)
    u2 = read_history(run / "history.csv")["u2"][-1]
    prof = section(grid, 0.15, ["p", "omega", "u"], n=41)
    assert prof["x2"].size == 41 and prof["X2"][0] == pytest.approx(0.0, abs=1e-6)
    assert prof["X2"][-1] == pytest.approx(0.10, abs=1e-6)
    assert prof["x2"].max() == pytest.approx(0.10 - u2, abs=1e-6)
    # the line has moved with the body: outward (u1 > 0), to x1 = X1 + u1
    assert np.all(prof["u"] > 0)
    inner = slice(1, -1)     # at the boundary the two searches may pick other cells
    cells = [grid.find_containing_cell((0.15 + u1, x2, 0.0))
             for u1, x2 in zip(prof["u"][inner], prof["x2"][inner])]
    np.testing.assert_array_equal(prof["p"][inner], grid.cell_data["p"][cells])
    assert np.ptp(prof["omega"]) > 0                  # point data, interpolated


def test_point_history_follows_the_material_point(run):
    from soilbag_fenicsx.results import history

    series = FieldSeries(run)
    X = (0.15, 0.03)
    h = history(series, X, ["e", "p"])
    np.testing.assert_array_equal(h["u2"], series.u2)
    assert h["e"][0] == pytest.approx(0.60) and h["p"][0] == pytest.approx(1e4)
    # at the end the point has moved by u: the cell holding X + u(X) in the deformed frame
    last = series.mesh(-1)
    start = series.mesh(0)
    near = np.argmin(np.linalg.norm(start.points[:, :2] - X, axis=1))
    moved = np.array(X) + last.point_data["u"][near, :2]
    cell = last.find_containing_cell((*moved, 0.0))
    assert h["e"][-1] == last.cell_data["e"][cell]
    with pytest.raises(ValueError, match="no cell holds"):
        history(series, (0.5, 0.05), ["e"])
    # several points read in one pass over the frames: each the history of its own
    from soilbag_fenicsx.results import histories
    other = (0.0, 0.05)
    both = histories(series, {"X": X, "other": other}, ["e", "p"])
    for name, point in (("X", X), ("other", other)):
        alone = history(series, point, ["e", "p"])
        for key in ("u2", "e", "p"):
            np.testing.assert_array_equal(both[name][key], alone[key])
    assert not np.array_equal(both["X"]["p"], both["other"]["p"])


def _background_samples(grid, drawn=None, size=(2400, 700)):
    """Sample points inside the section of the frame ``grid`` (cell centroids and points a
    tenth of the way from each edge's mid-node to the centroid, i.e. next to the curved
    edges) that a rendered contour of e of ``drawn`` (default ``grid``) shows in the
    background colour: (number of such points, of all)."""
    import pyvista
    import vtk

    from soilbag_fenicsx.pictures import BACKGROUND, draw

    plotter = pyvista.Plotter(off_screen=True, window_size=size)
    plotter.set_background(BACKGROUND)
    draw(plotter, grid if drawn is None else drawn, "e", "u2")
    image = plotter.screenshot(return_img=True)
    cells = grid.points[grid.cells_dict[69]][:, :, :2] * 100       # cm
    centroid = cells[:, :3].mean(axis=1)
    samples = np.concatenate([centroid, *(0.9 * cells[:, k] + 0.1 * centroid
                                          for k in (3, 4, 5))])
    coord = vtk.vtkCoordinate()
    coord.SetCoordinateSystemToWorld()
    holes = 0
    for x, y in samples:
        coord.SetValue(x, y, 0.0)
        col, row = coord.GetComputedDisplayValue(plotter.renderer)
        holes += bool(np.all(image[size[1] - 1 - row, col] == 255))
    plotter.close()
    return holes, len(samples)


def test_curved_cell_contour_has_no_background_holes(run):
    import pyvista

    grid = FieldSeries(run).mesh(-1)
    holes, n = _background_samples(grid)
    assert n == 4 * grid.n_cells and holes == 0
    # the same cells drawn straight (corner nodes only) leave the curved edges uncovered
    straight = pyvista.UnstructuredGrid({pyvista.CellType.TRIANGLE: grid.cells_dict[69][:, :3]},
                                        grid.points)
    straight.cell_data["e"] = grid.cell_data["e"]
    assert _background_samples(grid, straight)[0] > 0


def _history(u2, sigma):
    from soilbag_fenicsx.scenes.soilbag import HISTORY_COLUMNS, SoilbagState

    return [SoilbagState(**{**dict.fromkeys(HISTORY_COLUMNS, 1.0), "u2": u, "sigma_bag": s,
                            "sigma_bag_max": s}) for u, s in zip(u2, sigma)]


@pytest.mark.parametrize("interface", ["frictionless", "interlocked"])
def test_figure_titles_follow_the_interface_and_mark_sigma_limit(tmp_path, monkeypatch,
                                                                  interface):
    import matplotlib.figure

    from soilbag_fenicsx import soilbag_report
    from soilbag_fenicsx.mesh_soilbag import build_mesh

    drawn = []
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda fig, path, **kw: drawn.append((Path(path).name, fig)))
    # sigma_limit = 70 MPa reached at 1.0 cm
    hist = _history([0.0, 0.005, 0.010, 0.015], [0.0, 30e6, 69.99e6, 70e6])
    soilbag_report._figures(tmp_path, hist, build_mesh("rounded", h=0.05), interface, 70e6)
    titles = {name: fig._suptitle.get_text() for name, fig in drawn}
    figure = {"frictionless": ("4.14", "4.15"), "interlocked": ("4.27", "4.29")}[interface]
    name = interface.capitalize()
    assert titles == {"fig4_14_bag.png": f"{name} soilbag: perimeter and bag stress (cf. "
                                         f"thesis Fig. {figure[0]})",
                      "fig4_15_pv_volume.png": f"{name} soilbag: vertical pressure and "
                                               f"volume (cf. thesis Fig. {figure[1]})"}
    bag_stress = dict(drawn)["fig4_14_bag.png"].axes[1]
    lines = {line.get_label(): line for line in bag_stress.get_lines()}
    assert list(lines["sigma_limit"].get_ydata()) == [70.0, 70.0]
    assert list(lines["reached at u2 = 1.00 cm"].get_xdata()) == [1.0, 1.0]
    assert ("FE max" in lines) == (interface == "interlocked")


@pytest.mark.parametrize("interface", ["frictionless", "interlocked"])
def test_field_figure_titles_follow_the_interface(run, monkeypatch, interface):
    """Every figure drawn from the fields and of the bag names the interface and that
    interface's thesis figure, whatever run it is drawn from (the run is frictionless)."""
    import matplotlib.figure

    from soilbag_fenicsx import pictures, soilbag_figures, soilbag_report

    titles = {}

    def savefig(fig, path, **kw):
        text = fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title()
        titles[Path(path).name] = text

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", savefig)
    monkeypatch.setattr(pictures, "contour_figure",
                        lambda path, frames, field, title, **kw: titles.update(
                            {Path(path).name: title}))
    soilbag_report.field_pictures(run, interface)
    rows = [(0.0, np.array([[0.0, 0.1], [0.2, 0.05]]), np.array([1e6, 2e6]))]
    soilbag_report._bag_figures(run, _history([0.0], [1e6]), rows, 70e6, 0.10, interface)
    expected = {f"profiles_{stem}.png": fig[interface]
                for stem, (fig, _) in soilbag_figures.PROFILE_GROUPS.items()}
    figures = soilbag_figures.THESIS_FIGURES[interface]
    expected.update({f"fields_{f}.png": figures["fields"].get(f) for f in pictures.FIELDS})
    expected.update({"deformed_e.png": figures["deformed"],
                     "point_histories.png": figures["points"],
                     "bag_stress_along_circumference.png": figures["distribution"],
                     "bag_stress_at_points.png": figures["bag_points"]})
    assert set(titles) == set(expected)
    other = ({"frictionless", "interlocked"} - {interface}).pop()
    assert expected["fields_e.png"] == {"frictionless": "4.21", "interlocked": "4.35"}[interface]
    for name, text in titles.items():
        assert text.startswith(f"{interface.capitalize()} soilbag: "), name
        assert (text.endswith(f"(cf. thesis Fig. {expected[name]})") if expected[name]
                else "thesis" not in text), name
        assert other not in text.lower(), name


def test_thesis_positions_lie_inside_the_bag(run):
    """The sections cross the undeformed section from the bottom to the top, the tracked
    elements lie inside it and the bag points on its top boundary."""
    from soilbag_fenicsx.results import section
    from soilbag_fenicsx.soilbag_figures import BAG_POINTS, SECTIONS, TRACKED_POINTS

    grid = FieldSeries(run).mesh(0)
    assert list(SECTIONS) == ["0-0", "1-1", "4-4"]
    assert list(TRACKED_POINTS) == ["EL.A", "EL.B", "EL.C", "EL.D", "EL.E"]
    assert list(BAG_POINTS) == ["Bag.0", "Bag.3", "Bag.4"]
    for name, x1 in SECTIONS.items():
        prof = section(grid, x1, ["e"])
        assert prof["X2"].size == 101, name
        assert prof["X2"][0] < 1e-6 and prof["X2"][-1] > 0.10 - 1e-6, name
    for name, (x1, x2) in TRACKED_POINTS.items():
        assert 0.0 < x2 < 0.10 and grid.find_containing_cell((x1, x2, 0.0)) >= 0, name
    for name, (x1, x2) in BAG_POINTS.items():
        assert grid.find_containing_cell((x1, x2 - 1e-4, 0.0)) >= 0, name
        assert grid.find_containing_cell((x1, x2 + 1e-4, 0.0)) < 0, name


def test_bag_states_at_the_thesis_states_limit_and_end():
    from soilbag_fenicsx.soilbag_report import bag_states

    u2 = [0.0, 0.0021, 0.006, 0.012, 0.013]
    hist = _history(u2, [0.0, 1e6, 2e6, 70e6, 70e6])
    states, (u, points) = bag_states(hist, [(x, None, None) for x in u2], 70e6)
    assert [s[0] for s in states] == ["u2 = 0.21 cm", "u2 = 0.60 cm",
                                      "sigma_limit, u2 = 1.20 cm", "end, u2 = 1.30 cm"]
    assert [s[1] for s in states] == [None] * 4 and states[2][2] == 70e6
    np.testing.assert_array_equal(points["uniform"], [0.0, 1e6, 2e6, 70e6, 70e6])
    # a bag with a distribution: the cells nearest to Bag.0 (0, 10 cm), Bag.3, Bag.4
    # (the limit is that of the history's sigma_bag_max, not of the rows' largest value)
    x = np.array([[0.0, 0.1], [0.135, 0.1], [0.18, 0.1], [0.2, 0.05]])
    rows = [(u, x + 0.001 * k, np.array([1.0, 2.0, 3.0, 80.0]) * 1e6 * (k + 1))
            for k, u in enumerate(u2[:3])]
    states, (u, points) = bag_states(hist, rows, 70e6)
    assert [s[0] for s in states] == ["u2 = 0.21 cm", "u2 = 0.60 cm"]   # the end is 0.6 cm
    np.testing.assert_array_equal(points["Bag.3"], [2e6, 4e6, 6e6])
    np.testing.assert_array_equal(points["Bag.4"], [3e6, 6e6, 9e6])


def test_html_report_is_self_contained_and_holds_every_figure(run):
    import base64
    import re

    assert cli.main(["report", str(run)]) == 0
    md = (run / "report.md").read_text()
    page = (run / "report.html").read_text()
    figures = re.findall(r"^!\[[^\]]*\]\(([^)]+)\)$", md, flags=re.M)
    # the run's own 18 figures, and any that `soilbag plot` drew into the folder before
    assert figures == sorted(p.name for p in run.glob("*.png")) and len(figures) >= 18
    sources = re.findall(r'src="([^"]*)"', page)
    assert all(s.startswith("data:image/png;base64,") for s in sources)
    assert not re.search(r"<(link|script)\b", page) and "url(" not in page
    embedded = [base64.b64decode(s.split(",", 1)[1]) for s in sources]
    assert embedded == [(run / name).read_bytes() for name in figures]
    assert "<table>" in page and "Key results against the thesis" in page


def test_frame_labels_at_the_thesis_states_and_sigma_limit():
    from types import SimpleNamespace

    from soilbag_fenicsx.scenes.soilbag import FIELD_STATES, Soilbag

    def label(u2, sigma, every=5):
        hist = [SimpleNamespace(u2=u, sigma_bag_max=s) for u, s in zip(u2, sigma)]
        scene = SimpleNamespace(history=hist,
                                bag=SimpleNamespace(material=SimpleNamespace(sigma_limit=70e6)))
        return Soilbag._frame_label(scene, every, FIELD_STATES)

    assert label([0.0, 0.0015, 0.0021], [0, 1e6, 2e6]) == "u2 = 0.2 cm"
    assert label([0.0, 0.002, 0.0025], [0, 1e6, 2e6]) is None      # 0.2 cm was the one before
    assert label([0.0, 0.0018, 0.0052], [0, 1e6, 69.99e6]) == "u2 = 0.2 cm, u2 = 0.5 cm, " \
                                                                "sigma_limit"
    assert label([0.0, 0.015, 0.016], [0, 70e6, 70e6]) is None     # reached before
    assert label([0.0] * 5 + [0.001], [0] * 6) == ""                # every 5th increment


def test_curved_cells_are_cut_into_pieces_of_at_most_four_pixels():
    import pyvista

    from soilbag_fenicsx import pictures

    # 40 x 10 cells of 1 cm: 4 pixels a cell at 400 pixels/m
    grid = pyvista.Plane(i_size=0.4, j_size=0.1, i_resolution=40,
                         j_resolution=10).cast_to_unstructured_grid()
    pixels_per_m = (100, 399, 401, 799, 801, 1599, 1601, 1e5)
    levels = [pictures.subdivision(grid, ppm) for ppm in pixels_per_m]
    assert levels == [0, 0, 1, 1, 2, 2, 3, pictures.MAX_SUBDIVISION]


def test_the_ranks_share_the_field_pictures(run, monkeypatch):
    from soilbag_fenicsx import pictures, soilbag_figures, soilbag_report

    monkeypatch.setattr(pictures, "contour_figure", lambda path, *a, **kw: Path(path).name)
    monkeypatch.setattr(soilbag_figures, "profile_figures",
                        lambda out, panels, interface: ["profiles"])
    monkeypatch.setattr(soilbag_figures, "point_histories", lambda path, *a: Path(path).name)
    every = soilbag_report.field_pictures(run, "frictionless")
    shares = [soilbag_report.field_pictures(run, "frictionless", part, 3) for part in range(3)]
    assert len(every) == len(pictures.FIELDS) + 3 and all(shares)
    assert sorted(sum(shares, [])) == sorted(every)      # each picture drawn once


def test_the_summary_says_where_the_wall_time_went(run):
    import csv
    import json

    seconds = json.loads((run / "key_results.json").read_text())["seconds"]
    log = list(csv.DictReader((run / "log.csv").open()))
    assert seconds["increments"] == pytest.approx(sum(float(r["seconds"]) for r in log),
                                                  abs=0.01)
    during = {k: v for k, v in seconds.items() if k not in ("run", "figures")}
    assert {"equilibrium", "fields and history", "checkpoints", "band measures"} <= set(during)
    # no part counted twice: what is left of the run's wall time is not negative (the
    # seconds are rounded to 0.01 s)
    assert seconds["other"] >= 0 and sum(during.values()) == pytest.approx(seconds["run"],
                                                                           abs=0.05)
    assert seconds["figures"] > 0
    line = (run / "summary.txt").read_text().splitlines()[1]
    assert "(increments " in line and "then the figures" in line


def test_the_summary_names_a_point_at_sigma_limit():
    """With the facet means short of sigma_limit, the summary says that a point of the
    bag reached it (the frictional bag's stress varies within a facet); not for a point
    below it, nor for a bag without point stresses (NaN)."""
    from types import SimpleNamespace

    from soilbag_fenicsx.soilbag_report import _point_stress_text

    text = _point_stress_text(SimpleNamespace(sigma_bag_point_max=70e6,
                                              sigma_bag_max=69e6), 70e6)
    assert text == "; a point of the bag reached it (70.00 MPa; the largest facet mean 69.00 MPa)"
    for point in (69.8e6, float("nan")):
        assert _point_stress_text(SimpleNamespace(sigma_bag_point_max=point,
                                                  sigma_bag_max=65e6), 70e6) == ""
