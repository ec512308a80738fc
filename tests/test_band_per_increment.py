"""Smoke test of benchmarks/band_per_increment.py on a coarse soilbag: one row per
increment inside the window and none outside, each measured like `soilbag run`'s band
states (the same `BandProbe.measure`), and the measure of the report's 0.5 cm state is
the row of that increment."""

import csv
import runpy
from pathlib import Path

import pytest

from soilbag_fenicsx.scene_file import resolve_scene
from soilbag_fenicsx.scenes.soilbag_build import build_soilbag
from soilbag_fenicsx.soilbag_report import BandProbe

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "band_per_increment.py"


def test_one_row_per_increment_in_the_window(tmp_path):
    out = tmp_path / "bands.csv"
    module = runpy.run_path(str(BENCH), run_name="band_per_increment_smoke")
    module["main"](["--h", "0.04", "--u2", "0.006", "--window", "0.002", "0.005",
                    "--out", str(out)])
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    u2 = [float(r["u2_cm"]) / 100 for r in rows]
    assert len(rows) >= 3 and u2 == sorted(u2)
    assert 0.002 - 1e-12 <= u2[0] and u2[-1] <= 0.005 + 1e-12

    # the same scene through the report's own probe: its 0.5 cm state is a row above
    built = build_soilbag(resolve_scene({"geometry": {"h": 0.04},
                                         "loading": {"u2_end": 0.006}}))
    probe = BandProbe(built.scene)
    built.scene.run(built.program, built.control, checkpoint=probe)
    label, at, bands = next(s for s in probe.states if s[0] == "u2 = 0.5 cm")
    row = next(r for r in rows if float(r["u2_cm"]) / 100 == pytest.approx(at, abs=1e-12))
    assert row["resolved"] == str(bands.resolved) and row["reason"] == bands.reason
    assert len({float(r["u2_cm"]) for r in rows}) == len(rows)
