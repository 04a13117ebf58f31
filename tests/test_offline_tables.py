"""Long tables are written a slice at a time (outputs.TABLE_SLICE_ROWS): the CSV text equals that of one
frame of every row, byte for byte, and the Parquet file reads back as the same table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from comfort_nodes.analysis import outputs
from comfort_nodes.analysis.records import RecordStore

T0 = 1_700_000_000_000_000_000


def _store(n: int, seed: int) -> RecordStore:
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        r = {"position": ("front_bogie", "centre", "rear_bogie")[i % 3], "kind": "P", "index": i // 3,
             "t_start_ns": T0 + i * 333_333_333, "t_end_ns": T0 + i * 333_333_333 + 4_995_000_000,
             "cc_x": float(rng.random()), "valid": bool(rng.random() > 0.1),
             "reasons": [] if rng.random() > 0.1 else ["gap", "nonfinite"],
             # object columns whose slices alone would give pandas another dtype than the whole column
             "comfort_class": "very comfortable" if i < n // 2 else None,
             "mixed": None if i < 3 * n // 4 else (1 if i % 2 else 2.5),
             "late_int": None if i < n // 3 else 7,
             "type": "ComfortWindow"}
        if i == 5:
            r["rare"] = "x"
        rows.append(r)
    st = RecordStore()
    st.extend(rows)
    st.set_column("chainage_m", np.where(rng.random(n) > 0.5, rng.random(n), np.nan))
    return st


@pytest.mark.parametrize(("n", "slice_rows"), [(1000, 97), (600, 200), (450, 449)])
def test_sliced_table_equals_one_frame(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, n: int, slice_rows: int) -> None:
    st = _store(n, seed=n)
    one, sliced = tmp_path / "one", tmp_path / "sliced"
    one.mkdir()
    sliced.mkdir()
    f1: dict[str, str] = {}
    outputs._write_table(outputs._frame(st, T0), one / "cc", f1)  # noqa: SLF001 - the unsliced path
    monkeypatch.setattr(outputs, "TABLE_SLICE_ROWS", slice_rows)
    f2: dict[str, str] = {}
    outputs._write_store(st, T0, sliced / "cc", f2)  # noqa: SLF001
    assert f1 == f2
    assert (one / "cc.csv").read_bytes() == (sliced / "cc.csv").read_bytes()
    a, b = pd.read_parquet(one / "cc.parquet"), pd.read_parquet(sliced / "cc.parquet")
    assert list(a.dtypes) == list(b.dtypes)
    assert a.equals(b)


def test_integer_beyond_int64_keeps_the_csv_and_names_the_parquet_error(tmp_path: Path) -> None:
    """A column holding an integer >= 2^63 (e.g. a corrupt counter) cannot go to Parquet: the CSV is
    still written with the exact value, and the Parquet error is reported instead of exit code 4."""
    st = RecordStore()
    st.extend([{"type": "ComfortWindow", "t_start_ns": T0, "count": 1},
                {"type": "ComfortWindow", "t_start_ns": T0 + 1, "count": 2**64}])
    files: dict[str, str] = {}
    outputs._write_store(st, T0, tmp_path / "cc", files)  # noqa: SLF001
    assert files["cc_csv"] == "cc.csv" and "cc_parquet" not in files
    assert "too large" in files["cc_parquet_error"]
    assert str(2**64) in (tmp_path / "cc.csv").read_text()
    assert not (tmp_path / "cc.parquet").exists()
