"""RecordStore.extend (bulk append used by the analyser) gives the same store as append row by row."""

from __future__ import annotations

import math

import numpy as np

from comfort_nodes.analysis.records import RecordStore


def _rows(rng: np.random.Generator, n: int) -> list[dict]:
    vals = [1, -3, 2**63, 1.5, math.nan, True, False, "a", "b", None, ["x", "y"], ("x", "y"), [["u"]], {"k": 1}]
    keys = ["i", "f", "s", "v", "r"]
    out = []
    for _ in range(n):
        if rng.random() < 0.8:  # a run of one record type (the analyser's case)
            out.append({"i": int(rng.integers(-5, 5)), "f": float(rng.standard_normal()), "s": "p",
                        "v": bool(rng.random() < 0.5), "r": ["gap"] if rng.random() < 0.3 else []})
        else:
            ks = [k for k in keys if rng.random() < 0.8]
            out.append({k: vals[int(rng.integers(0, len(vals)))] for k in ks})
    return out


def _same(a: RecordStore, b: RecordStore) -> bool:
    return len(a) == len(b) and a.keys() == b.keys() and [repr(r) for r in a] == [repr(r) for r in b] and \
        all(a.column(k).dtype == b.column(k).dtype for k in a.keys())


def test_extend_equals_append() -> None:
    rng = np.random.default_rng(0)
    for case in range(300):
        rows = _rows(rng, int(rng.integers(0, 40)))
        a, b = RecordStore(), RecordStore()
        for r in rows:
            a.append(r)
        k = 0
        while k < len(rows):
            step = int(rng.integers(1, 12))
            b.extend(rows[k : k + step])
            k += step
        assert _same(a, b), case


def test_extend_of_equal_values_equals_append() -> None:
    """Runs whose object column holds one value (the position, the type, an empty reasons list): the
    one-lookup path of _ObjColumn.extend interns exactly as append does, also for values equal across
    types (1, 1.0, True), the same NaN object, unhashable values and values seen before."""
    nan = math.nan
    cases = [["p"] * 5, [[]] * 4, [["gap"], ["gap"]], [1, 1.0, True], [nan, nan, nan], [{"k": 1}, {"k": 1}],
             [None] * 3, [("x",), ["x"]], [float("nan"), float("nan")]]
    for vals in cases:
        for prefix in ([], [{"o": vals[0]}], [{"o": "q"}, {"o": 7}]):
            rows = prefix + [{"o": v} for v in vals]
            a, b = RecordStore(), RecordStore()
            for r in rows:
                a.append(r)
            b.extend(prefix)
            b.extend([{"o": v} for v in vals])
            assert _same(a, b), (vals, prefix)


def test_extend_columns_of_arrays_equals_lists() -> None:
    """Numeric columns given as numpy arrays (the analyser's C_C windows) make the same store as the same
    values given as lists: float64, int64 and bool arrays go into their typed columns as bytes (NaN and
    -0.0 kept), any other dtype or a column of another type goes through the list path."""
    rng = np.random.default_rng(3)
    keys = ("i", "f", "v", "s", "u")
    for case in range(60):
        a, b = RecordStore(), RecordStore()
        for _ in range(4):
            n = int(rng.integers(1, 9))
            f = rng.standard_normal(n)
            f[rng.random(n) < 0.2] = np.nan
            f[rng.random(n) < 0.1] = -0.0
            cols = {"i": rng.integers(-2**62, 2**62, n), "f": f, "v": rng.random(n) < 0.5,
                    "s": ["p"] * n, "u": rng.integers(0, 9, n).astype(np.uint16 if case % 2 else np.float64)}
            a.extend_columns(keys, {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in cols.items()}, n)
            b.extend_columns(keys, cols, n)
        assert _same(a, b), case
        np.testing.assert_array_equal(a.column("f"), b.column("f"))
        assert np.array_equal(np.signbit(a.column("f")), np.signbit(b.column("f")))
