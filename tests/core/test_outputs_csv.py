"""results.output writes each table column by column with a fast path for floats; the bytes
must be those of ``csv.writer`` row by row with ``solution.cell`` (what the tables were written
with before, docs/format.md §4)."""

from __future__ import annotations

import csv
import random

import pytest

from aerotri_core.results.output import _write_csv
from aerotri_core.solution import COLUMNS, cell


def reference(path, columns, rows) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(columns)
        for r in rows:
            w.writerow([cell(r.get(c)) for c in columns])


def floats(rng: random.Random, n: int) -> list[float]:
    edges = [0.0, -0.0, 1e-3, -1e-3, 0.0009999996, 0.0010000004, 1 / 128, 0.0078125, 2.5, 1e9, -1e9,
             999999999.9999995, 123456789.1234565, 1e16, 1e300, 5e-324, float("nan"), float("inf"), -float("inf")]
    return edges + [rng.uniform(-1, 1) * 10.0 ** rng.randint(-12, 14) for _ in range(n)] + \
        [k / 2**20 for k in range(-50000, 50000, 3)]


def test_same_bytes_as_csv_writer_on_random_and_edge_values(tmp_path):
    rng = random.Random(7)
    values = floats(rng, 60000)
    ids = ["1", "0012", "a,b", 'q"uote', "line\nbreak", "cr\rx", "", "é", "  spaced "]
    rows = [{"photo": ids[i % len(ids)], "point": i, "vx_um": v, "w_x": None if i % 11 == 0 else -v,
             "blunder": "yes" if i % 13 == 0 else "", "x_mm": True if i % 17 == 0 else v * 3}
            for i, v in enumerate(values)]
    columns = ["photo", "point", "vx_um", "w_x", "blunder", "x_mm", "missing"]
    reference(tmp_path / "ref.csv", columns, rows)
    _write_csv(tmp_path / "new.csv", columns, rows)
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()


@pytest.mark.parametrize("table", list(COLUMNS))
def test_same_bytes_on_the_sample_solution(sample_solution, table, tmp_path):
    rows = sample_solution.table(table)
    assert rows
    reference(tmp_path / "ref.csv", COLUMNS[table], rows)
    _write_csv(tmp_path / "new.csv", COLUMNS[table], rows)
    assert (tmp_path / "new.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
