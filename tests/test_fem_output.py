"""Output writers: history CSV rows survive, field frames hold the named fields."""

import csv

import numpy as np
import pytest
from mpi4py import MPI

from soilbag_fenicsx.fem.output import (FieldWriter, HistoryWriter, cell_field_names,
                                        cell_averages, read_pvd)
from soilbag_fenicsx.material import HypoplasticLaw
from soilbag_fenicsx.scenes.homogeneous_block import HomogeneousBlock


def test_history_writer_flushes_every_row(tmp_path):
    w = HistoryWriter(tmp_path / "h.csv", ["u2", "F_v"], MPI.COMM_WORLD)
    w.write({"u2": 0.1, "F_v": 2.0})
    rows = list(csv.reader((tmp_path / "h.csv").open()))    # readable before any close
    assert rows == [["u2", "F_v"], ["0.1", "2.0"]]
    with pytest.raises(KeyError, match="F_v"):
        w.write({"u2": 0.2})


def test_field_writer_and_cell_averages(tmp_path):
    import pyvista

    block = HomogeneousBlock(HypoplasticLaw(), 0.6, 100e3, nx=2, ny=2)
    fw = FieldWriter(block.problem, tmp_path / "f.pvd", tmp_path / "f.bp")
    fw.write(0.0, 0, None, "initial")
    block.run(0.004, 2)
    fw.write(0.004, 2, 0.002)
    fw.close()
    assert (tmp_path / "f.bp").is_dir() and (tmp_path / "f_cells.bp").is_dir()
    frames = read_pvd(tmp_path / "f.pvd")
    assert [(f["timestep"], f["increment"], f["label"]) for f in frames] == [
        (0.0, 0, "initial"), (0.004, 2, "")]
    first, last = (pyvista.read(tmp_path / f["file"]) for f in frames)
    # the components of the law's declared state variables, p and the rates
    fields = {"e", "s11", "s22", "s33", "s12", "s21", "m31", "m32", "p", "dvol_rate",
              "ddev_rate", "curv_rate", "k31_rate", "k32_rate"}
    assert set(cell_field_names(HypoplasticLaw())) == fields
    assert fields <= set(last.cell_data) and {"u", "omega"} <= set(last.point_data)
    assert np.all(np.isnan(first.cell_data["dvol_rate"]))     # no increment yet
    P = block.problem
    avg = cell_averages(P.rule, P.S_n)
    np.testing.assert_allclose(avg, np.tile(P.S_n.mean(axis=0), (avg.shape[0], 1)),
                               rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(last.cell_data["p"], -avg[:, :3].mean(axis=1), rtol=1e-12)
    rate = last.cell_data["dvol_rate"]
    assert np.all(np.isfinite(rate)) and np.any(rate != 0)


def test_rate_fields_hold_the_curvature_components():
    from soilbag_fenicsx.fem.output import RATE_NAMES, rate_fields

    rng = np.random.default_rng(3)
    inc = rng.standard_normal((8, 7))
    fields = dict(zip(RATE_NAMES, rate_fields(inc, 0.5)))
    np.testing.assert_array_equal(fields["k31_rate"], inc[:, 4] / 0.5)
    np.testing.assert_array_equal(fields["k32_rate"], inc[:, 5] / 0.5)
    np.testing.assert_allclose(np.hypot(fields["k31_rate"], fields["k32_rate"]),
                               fields["curv_rate"], rtol=1e-15)
    np.testing.assert_allclose(fields["dvol_rate"], (inc[:, 0] + inc[:, 1]) / 0.5)
