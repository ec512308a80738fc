"""Smoke test of demos/ch2_element_tests.py (quick mode) and physical sanity of its output."""

import csv
import importlib.util
import sys
from pathlib import Path

import numpy as np

DEMO = Path(__file__).resolve().parents[1] / "demos" / "ch2_element_tests.py"
PNGS = ("biaxial.png", "triaxial.png", "simple_shear.png")
CSVS = ("biaxial.csv", "triaxial.csv", "compression.csv", "simple_shear.csv", "summary.csv")


def _load_demo():
    spec = importlib.util.spec_from_file_location("ch2_element_tests", DEMO)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod   # the demo's dataclass needs its module registered
    spec.loader.exec_module(mod)
    return mod


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_quick_run_outputs_and_physics(tmp_path, capsys):
    demo = _load_demo()
    assert demo.main(["--quick", "--out", str(tmp_path)]) == 0
    stdout = capsys.readouterr().out
    assert "peak phi_m" in stdout and "e_c(p_end)" in stdout

    for name in PNGS:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name
    for name in CSVS:
        rows = _rows(tmp_path / name)
        assert len(rows) > 2, name

    summary = {(r["test"], r["state"], r["polar"]): r for r in _rows(tmp_path / "summary.csv")}
    assert all(r["status"] == "ok" for r in summary.values())
    for test in ("biaxial", "triaxial"):
        dense = {k: float(v) for k, v in summary[(test, "dense", "0")].items()
                 if k not in ("case", "test", "state", "status")}
        loose = {k: float(v) for k, v in summary[(test, "loose", "0")].items()
                 if k not in ("case", "test", "state", "status")}
        assert dense["p0_kPa"] == loose["p0_kPa"]
        # dense: higher peak, peak before the end, then softening; dilates after initial compaction
        assert dense["peak_phi_m_deg"] > loose["peak_phi_m_deg"] + 2.0
        assert dense["strain_at_peak"] < 0.10
        assert dense["phi_m_end_deg"] < dense["peak_phi_m_deg"]
        assert dense["e_end"] > dense["e_min"] + 0.01
        assert dense["e_end"] < dense["e_c_at_p_end"]
        # loose: contracts monotonically and stays looser than critical
        assert loose["e_end"] < loose["e0"] - 0.02
        assert loose["e_end"] == loose["e_min"]
        assert loose["e_end"] > loose["e_c_at_p_end"]

    # homogeneous simple shear: polar and non-polar coincide
    for state in ("dense", "loose"):
        a, b = summary[("simple_shear", state, "0")], summary[("simple_shear", state, "1")]
        for key in ("peak_phi_m_deg", "phi_m_end_deg", "e_end"):
            assert abs(float(a[key]) - float(b[key])) < 1e-6

    # compression paths reach ~5 MPa inside e_d <= e <= e_i
    comp = _rows(tmp_path / "compression.csv")
    p = np.array([float(r["p_kPa"]) for r in comp])
    e = np.array([float(r["e"]) for r in comp])
    ei = np.array([float(r["e_i"]) for r in comp])
    ed = np.array([float(r["e_d"]) for r in comp])
    assert abs(p.max() - demo.COMPRESSION_PMAX_KPA) < 0.01 * demo.COMPRESSION_PMAX_KPA
    assert np.all(e <= ei + 1e-12) and np.all(e >= ed - 1e-12)
