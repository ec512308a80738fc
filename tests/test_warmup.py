"""``soilbag warmup``: the kernels and forms of a scene compiled ahead of its first run."""

import json
from pathlib import Path

from soilbag_fenicsx import cli

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "scenes" / "coarse_smoke.toml"


def _cache_files(info):
    return {p for key in ("numba_cache", "ffcx_cache") for p in Path(info[key]).rglob("*")
            if p.is_file() and p.suffix in (".nbi", ".nbc", ".so")}


def test_warmup_leaves_nothing_to_compile_for_the_run(tmp_path, capsys):
    assert cli.main(["warmup", str(SMOKE)]) == cli.OK
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert info["scene"] == str(SMOKE) and info["seconds"] > 0
    before = _cache_files(info)
    assert any(p.suffix == ".nbi" for p in before) and any(p.suffix == ".so" for p in before)
    # the scene's own run (2 cm mesh, report included) adds no kernel and no form
    assert cli.main(["run", str(SMOKE), "--out", str(tmp_path / "run")]) == cli.OK
    assert _cache_files(info) == before


def test_warmup_of_a_missing_scene_is_bad_input(tmp_path, capsys):
    assert cli.main(["warmup", str(tmp_path / "none.toml")]) == cli.BAD_INPUT
    assert "scene file not found" in capsys.readouterr().err
