"""The scene-file table of docs/cli.md against the soilbag schema of `scene_file`: every
key has its row, every row is a key, and the allowed choices of a string key are the
schema's. The table is the user's reference, so it must not drift from the code."""

import re
from pathlib import Path

from soilbag_fenicsx.scene_file import KIND_SCHEMAS

DOC = Path(__file__).resolve().parents[1] / "docs" / "cli.md"
SECTIONS = ("geometry", "discretization", "material", "bag", "platens", "loading", "output")


def table_rows():
    """{key: row cells} of the scene table: rows whose first cell is `section.key`."""
    rows = {}
    for line in DOC.read_text().splitlines():
        # cells split at the unescaped pipes (a choice list writes \| inside a cell)
        cells = [c.strip() for c in re.split(r"(?<!\\)\|", line.strip().strip("|"))]
        m = re.fullmatch(r"`([a-z_0-9]+)\.([A-Za-z_0-9]+)`", cells[0]) if cells else None
        if m and m.group(1) in SECTIONS:
            rows[f"{m.group(1)}.{m.group(2)}"] = cells
    return rows


def test_every_scene_key_has_its_row_and_every_row_is_a_key():
    schema = KIND_SCHEMAS["soilbag"]
    keys = {f"{sec}.{key}" for sec, entries in schema.items() if sec in SECTIONS
            for key in entries}
    rows = table_rows()
    assert sorted(keys - set(rows)) == [], "keys without a row in docs/cli.md"
    assert sorted(set(rows) - keys) == [], "rows of docs/cli.md that are no key"


def test_the_choices_of_a_string_key_are_the_schemas():
    rows = table_rows()
    for sec, entries in KIND_SCHEMAS["soilbag"].items():
        for key, (_, kind, constraint) in entries.items():
            name = f"{sec}.{key}"
            if kind != "str" or not isinstance(constraint, tuple) or name not in rows:
                continue
            listed = set(re.findall(r'`"([^"]+)"`', rows[name][3]))
            assert listed == set(constraint), (name, listed, constraint)
