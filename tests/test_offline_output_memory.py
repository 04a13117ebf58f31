"""Output phase of long logs without whole-column Python objects: the C_C figures' min/max envelope
(figures.envelope_index), grouping by interned codes (RecordStore.first_seen) and the table types
inferred from distinct values (RecordStore.frame_column_values). Oracles: the plain computations they
replace (every point / dict.fromkeys over the rows / pandas and Arrow inference over the whole column)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from comfort_nodes.analysis.figures import envelope_index
from comfort_nodes.analysis.records import RecordStore


@pytest.mark.parametrize(("n", "bins"), [(100_000, 2000), (332_000, 2000), (10_001, 2000), (9_999, 2000), (12_345, 7)])
def test_envelope_keeps_every_bin_extreme_and_break(n: int, bins: int) -> None:
    rng = np.random.default_rng(n)
    y = np.cumsum(rng.normal(size=n))
    y[rng.random(n) < 0.002] = np.nan  # isolated invalid windows
    for a in rng.integers(0, n - 50, 20):
        y[a : a + rng.integers(1, 50)] = np.nan  # invalid runs
    idx = envelope_index(y, bins)
    assert np.all(np.diff(idx) > 0) and idx[0] == 0 and idx[-1] == n - 1
    if n <= 5 * bins:
        assert idx.size == n
        return
    assert idx.size <= 5 * bins
    c = -(-n // bins)
    kept = np.zeros(n, bool)
    kept[idx] = True
    for b0 in range(0, n, c):
        seg, k = y[b0 : b0 + c], kept[b0 : b0 + c]
        fin = np.isfinite(seg)
        if fin.any():  # the drawn points span the same range as all points of the bin
            assert np.nanmin(seg[k]) == seg[fin].min() and np.nanmax(seg[k]) == seg[fin].max()
        if not fin.all():  # a line break in the bin stays a line break
            assert (~np.isfinite(seg[k])).any()


def test_first_seen_equals_row_grouping() -> None:
    rng = np.random.default_rng(3)
    rows = []
    for i in range(3000):
        r = {"position": ["b", "a", "c", None][int(rng.integers(0, 4))] if i > 10 else "z", "x": i}
        if rng.random() > 0.2:
            r["kind"] = ["P", "A", ""][int(rng.integers(0, 3))]
        rows.append(r)
    st = RecordStore(rows)
    got = st.first_seen("position", "kind", defaults=("", "P"))
    pos = [r.get("position", "") for r in rows]
    kind = [r.get("kind", "P") for r in rows]
    want = list(dict.fromkeys(zip(pos, kind, strict=True)))
    assert [k for k, _ in got] == want
    for key, m in got:
        assert np.array_equal(m, np.array([(p, q) == key for p, q in zip(pos, kind, strict=True)]))
    assert [k for k, _ in st.first_seen("nothing")] == [(None,)]
    assert RecordStore().first_seen("position") == []


@pytest.mark.parametrize("values", [
    ["a", "b", None], ["a", "b"], [None, None], [True, False], [True, None], [1, 2, None], [1, 2], [1, 2.5, None],
    [[], ["gap"], ["gap", "nonfinite"]], [1, "a"], [2**70, 1], [float("nan"), 1.0],
])
def test_distinct_values_give_the_whole_columns_types(values: list) -> None:
    rng = np.random.default_rng(len(values))
    rows = [{"v": values[int(rng.integers(0, len(values)))]} for _ in range(5000)]
    rows[0] = {"v": values[0]}
    for j, v in enumerate(values):  # every value occurs
        rows[1 + j] = {"v": v}
    st = RecordStore(rows)
    if "v" not in st.object_dtypes():
        pytest.skip("numeric column: typed array, not inferred")
    whole = st.frame_column("v")
    dt = st.object_dtypes()["v"]
    assert dt == whole.dtype
    distinct = st.frame_column_values("v", dt)
    assert distinct.dtype == whole.dtype

    def arrow_type(s: pd.Series) -> object:
        try:
            return pa.Array.from_pandas(s).type
        except Exception as exc:  # noqa: BLE001 - the same failure is what counts
            return type(exc)

    assert arrow_type(distinct) == arrow_type(whole)
