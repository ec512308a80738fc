"""Smoke run of benchmarks/soilbag_full.py (tiny mesh, one rank) so it cannot rot."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1] / "benchmarks"))
import soilbag_full  # noqa: E402


def test_soilbag_benchmark_writes_its_summary(tmp_path):
    (row,) = soilbag_full.main(["--h", "0.02", "--u2", "0.001", "--ranks", "1",
                                "--out", str(tmp_path)])
    assert row["increments"] == 2 and row["failed"] == 0 and row["newton"] > 0
    parts = row["law"] + row["residual"] + row["jacobian"] + row["rest"]
    assert abs(parts - row["run"]) < 0.3 and row["wall"] > row["run"]
    assert (tmp_path / "summary.csv").read_text().count("\n") == 2
