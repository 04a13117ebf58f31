"""Compact column store for the analyser's per-window / per-event records.

Months of logs give millions of C_C windows; a Python dict per window costs ~0.6 kB, a row here
~0.1 kB. :class:`RecordStore` keeps one typed ``array.array`` per numeric column (``q`` int64,
``d`` float64, ``b`` bool) and interned codes for everything else (strings, reason tuples, None),
and still behaves as a read-only sequence of dicts (``len``, indexing, iteration, ``==``), so
callers that want dicts get them one at a time. Vectorised access: :meth:`column` (numpy array)
and :meth:`set_column`; :meth:`to_frame` builds a pandas DataFrame without making dicts.
"""

from __future__ import annotations

import array
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt


class _Missing:
    """Marker of a key absent from a row (a singleton that survives pickling, e.g. to Dask workers)."""

    def __reduce__(self) -> str:
        return "_MISSING"

    def __repr__(self) -> str:
        return "<missing>"


_MISSING = _Missing()


_ARRAY_TYPECODE = {np.dtype(np.float64).str: "d", np.dtype(np.int64).str: "q", np.dtype(np.bool_).str: "b"}
"""numpy dtype -> the typed column (array.array) that holds the same bytes: float64, int64, bool as signed char."""


class _ObjColumn:
    """Interned object column: codes (int32) into a table of distinct values."""

    __slots__ = ("codes", "index", "values")

    def __init__(self, n_before: int) -> None:
        self.values: list[Any] = [_MISSING]
        self.index: dict[Any, int] = {}
        self.codes = array.array("i", bytes(4 * n_before))

    def append(self, v: Any) -> None:
        key = tuple(v) if isinstance(v, list) else v
        try:
            code = self.index.get(key)
        except TypeError:  # unhashable: store as is
            self.values.append(v)
            self.codes.append(len(self.values) - 1)
            return
        if code is None:
            code = len(self.values)
            self.values.append(list(v) if isinstance(v, list) else v)
            self.index[key] = code
        self.codes.append(code)

    def extend(self, vals: list[Any]) -> None:
        """``append`` of each value, interning in one pass when every value is hashable (one lookup
        when all the values are equal, e.g. the position or the type of a run of records)."""
        index = self.index
        if len(vals) > 1 and vals.count(vals[0]) == len(vals):
            v = vals[0]
            key = tuple(v) if isinstance(v, list) else v
            try:
                code = index.get(key)
            except TypeError:
                code = -1
            if code != -1:
                if code is None:
                    code = len(self.values)
                    self.values.append(list(v) if isinstance(v, list) else v)
                    index[key] = code
                self.codes.extend(array.array("i", [code]) * len(vals))
                return
        try:
            keys = [tuple(v) if isinstance(v, list) else v for v in vals]
            codes = [index.get(k, -1) for k in keys]
        except TypeError:  # something unhashable: one at a time (nothing was changed yet)
            for v in vals:
                self.append(v)
            return
        if -1 in codes:  # new values, interned in order of first appearance as append does
            for j, c in enumerate(codes):
                if c == -1:
                    k = keys[j]
                    got = index.get(k)
                    if got is None:
                        v = vals[j]
                        got = len(self.values)
                        self.values.append(list(v) if isinstance(v, list) else v)
                        index[k] = got
                    codes[j] = got
        self.codes.extend(codes)

    def get(self, i: int) -> Any:
        v = self.values[self.codes[i]]
        return list(v) if isinstance(v, list) else v

    def __len__(self) -> int:
        return len(self.codes)


_TYPECODE = {bool: "b", int: "q", float: "d"}


def _norm(v: Any) -> Any:
    """Comparable form: NaN -> a marker, sequences -> tuples."""
    if isinstance(v, float) and v != v:
        return "__nan__"
    if isinstance(v, (list, tuple)):
        return tuple(_norm(x) for x in v)
    return v


class RecordStore(Sequence[dict[str, Any]]):
    """Append dicts, read dicts or numpy columns (see module docstring)."""

    def __init__(self, rows: Iterable[dict[str, Any]] = ()) -> None:
        self._cols: dict[str, array.array[Any] | _ObjColumn] = {}
        self._n = 0
        for r in rows:
            self.append(r)

    # -- writing ----------------------------------------------------------------------------------
    def _to_object(self, key: str) -> _ObjColumn:
        col = self._cols[key]
        if isinstance(col, _ObjColumn):
            return col
        obj = _ObjColumn(0)
        tc = col.typecode
        for v in col:
            obj.append(bool(v) if tc == "b" else v)
        self._cols[key] = obj
        return obj

    def append(self, rec: dict[str, Any]) -> None:
        for key, v in rec.items():
            col = self._cols.get(key)
            if col is None:
                tc = _TYPECODE.get(type(v))
                if tc is not None and self._n == 0:
                    col = array.array(tc)
                else:
                    col = _ObjColumn(0)
                    for _ in range(self._n):
                        col.append(_MISSING)
                self._cols[key] = col
            if isinstance(col, _ObjColumn):
                col.append(v)
                continue
            tc = col.typecode
            ok = type(v) is bool if tc == "b" else (type(v) is int if tc == "q" else type(v) is float)
            if not ok or (tc == "q" and not -(2**63) <= v < 2**63):
                self._to_object(key).append(v)
            else:
                col.append(v)
        if len(rec) != len(self._cols):  # keys absent from this record
            for key in list(self._cols):
                col = self._cols[key]
                if len(col) <= self._n:
                    (col if isinstance(col, _ObjColumn) else self._to_object(key)).append(_MISSING)
        self._n += 1

    def extend(self, rows: Sequence[dict[str, Any]]) -> None:
        """Append many rows; the same result as ``append`` on each, one column at a time when the rows
        share this store's keys in order (a run of one record type), else row by row."""
        if not rows:
            return
        keys = tuple(rows[0])
        if any(tuple(r) != keys for r in rows):
            for r in rows:
                self.append(r)
            return
        self.extend_columns(keys, {key: [r[key] for r in rows] for key in keys}, len(rows))

    def extend_columns(self, keys: Sequence[str], cols: dict[str, Any], n: int) -> None:
        """``extend`` of ``n`` rows given as columns (lists, or 1-D numpy arrays for numeric columns, which go
        into a typed column as their bytes): row i is ``{key: cols[key][i] for key in keys}``
        (the same store as ``append`` of each row, without building the rows when their keys are the store's)."""
        if n <= 0:
            return
        keys = tuple(keys)
        if self._n == 0 and not self._cols:
            cols = {key: v.tolist() if isinstance(v, np.ndarray) else v for key, v in cols.items()}
            self.append({key: cols[key][0] for key in keys})  # creates the columns with their types
            if n == 1:
                return
            cols = {key: cols[key][1:] for key in keys}
            n -= 1
        if tuple(self._cols) != keys:
            for i in range(n):
                self.append({key: cols[key][i] for key in keys})
            return
        for key in keys:
            col = self._cols[key]
            vals = cols[key]
            if isinstance(col, _ObjColumn):
                col.extend(vals)
                continue
            tc = col.typecode
            if isinstance(vals, np.ndarray):  # a numeric array into its typed column as raw bytes
                if vals.ndim == 1 and _ARRAY_TYPECODE.get(vals.dtype.str) == tc:
                    col.frombytes(vals.tobytes())
                    continue
                vals = vals.tolist()
            if set(map(type, vals)) == {bool if tc == "b" else (int if tc == "q" else float)} and (
                    tc != "q" or (-(2**63) <= min(vals) and max(vals) < 2**63)):
                col.extend(vals)  # type: ignore[arg-type]
                continue
            obj = self._to_object(key)  # a value of another type: the object column, as append does
            obj.extend(vals)
        self._n += n

    # -- reading ----------------------------------------------------------------------------------
    def __len__(self) -> int:
        return self._n

    def _row(self, i: int) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for key, col in self._cols.items():
            if isinstance(col, _ObjColumn):
                v = col.get(i)
                if v is _MISSING:
                    continue
                out[key] = v
            elif col.typecode == "b":
                out[key] = bool(col[i])
            else:
                out[key] = col[i]
        return out

    def __getitem__(self, i: int | slice) -> Any:
        if isinstance(i, slice):
            return [self._row(j) for j in range(*i.indices(self._n))]
        if i < 0:
            i += self._n
        if not 0 <= i < self._n:
            raise IndexError(i)
        return self._row(i)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        for i in range(self._n):
            yield self._row(i)

    def __eq__(self, other: object) -> bool:
        """Row-by-row equality of the same keys and values (NaN equals NaN)."""
        if isinstance(other, list):
            other = RecordStore(other)
        if not isinstance(other, RecordStore):
            return NotImplemented
        if len(self) != len(other) or set(self._cols) != set(other._cols):
            return False
        for key in self._cols:
            a, b = self.column(key), other.column(key)
            if a.dtype == np.float64 and b.dtype == np.float64:
                if not np.array_equal(a, b, equal_nan=True):
                    return False
            elif a.dtype != object and b.dtype != object:
                if not np.array_equal(a, b):
                    return False
            elif [_norm(x) for x in a] != [_norm(x) for x in b]:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"RecordStore({self._n} rows, columns {list(self._cols)})"

    def keys(self) -> list[str]:
        return list(self._cols)

    def column(self, key: str, default: Any = None) -> npt.NDArray[Any]:
        """Column as a numpy array (object dtype for non-numeric columns; ``default`` where absent)."""
        col = self._cols.get(key)
        if col is None:
            return np.full(self._n, default, dtype=object)
        if isinstance(col, _ObjColumn):
            vals = np.empty(len(col.values), dtype=object)
            for j, v in enumerate(col.values):
                vals[j] = default if v is _MISSING else v
            return vals[np.frombuffer(col.codes, dtype=np.int32)] if self._n else np.empty(0, dtype=object)
        dt = {"b": np.bool_, "q": np.int64, "d": np.float64}[col.typecode]
        return np.frombuffer(col, dtype=np.int8 if col.typecode == "b" else dt).astype(dt) if self._n else np.empty(0, dt)

    def codes(self, key: str, default: Any = None) -> tuple[npt.NDArray[np.int32], list[Any]]:
        """Column ``key`` as ``(codes, values)`` with ``values[codes[i]]`` the value of row i (``default``
        where absent): an int32 array instead of an object array of every row (figures and summaries of
        a 90-hour log group a million windows by position this way). A numeric column is coded by its
        distinct values."""
        col = self._cols.get(key)
        if col is None:
            return np.zeros(self._n, np.int32), [default]
        if isinstance(col, _ObjColumn):
            vals = [default if v is _MISSING else v for v in col.values]
            return (np.frombuffer(col.codes, dtype=np.int32).copy() if self._n else np.empty(0, np.int32)), vals
        uniq, inv = np.unique(self.column(key), return_inverse=True)
        return inv.astype(np.int32).reshape(-1), uniq.tolist()

    def first_seen(self, *keys: str, defaults: Sequence[Any] = ()) -> list[tuple[tuple[Any, ...], npt.NDArray[np.bool_]]]:
        """The distinct value combinations of columns ``keys`` in order of first appearance, each with
        its row mask (from the codes: a bincount and one mask per combination, no sort of every row).
        ``defaults`` stand for absent values (None if not given)."""
        if not self._n:
            return []
        combo = np.zeros(self._n, np.int64)
        tables: list[list[Any]] = []
        size = 1
        for j, key in enumerate(keys):
            c, vals = self.codes(key, defaults[j] if j < len(defaults) else None)
            combo *= len(vals)
            combo += c
            tables.append(vals)
            size *= len(vals)
        present = np.flatnonzero(np.bincount(combo, minlength=size)).tolist()
        out: dict[tuple[Any, ...], npt.NDArray[np.bool_]] = {}
        for u in sorted(present, key=lambda c: int(np.argmax(combo == c))):
            vals_u: list[Any] = []
            v = u
            for vals in reversed(tables):
                vals_u.append(vals[v % len(vals)])
                v //= len(vals)
            key_u = tuple(reversed(vals_u))
            m = combo == u
            if key_u in out:  # equal values under different codes (a default equal to a value): one group
                out[key_u] |= m
            else:
                out[key_u] = m
        return list(out.items())

    def int_column_since(self, key: str, start: int) -> npt.NDArray[np.int64] | None:
        """Rows ``start:`` of a plain int64 column (a copy), or None if the column is absent or not int64."""
        col = self._cols.get(key)
        if col is None or isinstance(col, _ObjColumn) or col.typecode != "q":
            return None
        view = np.frombuffer(col, dtype=np.int64)
        out = view[start:].copy()
        del view  # release the buffer export: the array.array must stay resizable
        return out

    def float_column(self, key: str) -> npt.NDArray[np.float64]:
        """Numeric column as float64 with NaN for None / absent."""
        c = self.column(key)
        if c.dtype != object:
            return c.astype(np.float64)
        return np.array([np.nan if v is None or not isinstance(v, (int, float)) else float(v) for v in c], dtype=np.float64)

    def set_column(self, key: str, values: Sequence[Any] | npt.NDArray[Any]) -> None:
        """Replace (or add) a whole column."""
        if len(values) != self._n:
            raise ValueError(f"column {key!r}: {len(values)} values for {self._n} rows")
        arr = np.asarray(values)
        if arr.dtype == np.float64:
            self._cols[key] = array.array("d", arr.tobytes())
        elif arr.dtype == np.bool_:
            self._cols[key] = array.array("b", arr.astype(np.int8).tobytes())
        elif arr.dtype == np.int64:
            self._cols[key] = array.array("q", arr.tobytes())
        else:
            obj = _ObjColumn(0)
            for v in values:
                obj.append(v)
            self._cols[key] = obj

    def set_values(self, key: str, indices: Iterable[int], values: Iterable[Any]) -> None:
        """Set ``key`` of the rows ``indices`` (the column becomes an object column if needed)."""
        col = self._cols.get(key)
        if col is None:
            col = _ObjColumn(0)
            for _ in range(self._n):
                col.append(_MISSING)
            self._cols[key] = col
        for i, v in zip(indices, values, strict=True):
            i = int(i)
            if isinstance(col, _ObjColumn):
                col.append(v)
                col.codes[i] = col.codes.pop()
                continue
            tc = col.typecode
            ok = type(v) is bool if tc == "b" else (type(v) is int if tc == "q" else type(v) in (float, int))
            if ok:
                col[i] = v
            else:
                col = self._to_object(key)
                col.append(v)
                col.codes[i] = col.codes.pop()

    def to_frame(self, start: int = 0, stop: int | None = None, dtypes: dict[str, Any] | None = None) -> Any:
        """pandas DataFrame with one column per key (lists joined with ';') of rows ``start:stop``;
        ``dtypes`` forces the dtype of object columns (:meth:`object_dtypes`: what the whole column gives,
        so slices write the same text as one frame of every row)."""
        import pandas as pd

        stop = self._n if stop is None else min(stop, self._n)
        whole = start == 0 and stop == self._n
        data: dict[str, Any] = {}
        for key, col in self._cols.items():
            if isinstance(col, _ObjColumn):
                vals = [None if v is _MISSING else (";".join(map(str, v)) if isinstance(v, (list, tuple)) else v)
                        for v in col.values]
                codes = col.codes if whole else col.codes[start:stop]
                lst = [vals[c] for c in codes]
                data[key] = lst if dtypes is None or key not in dtypes else pd.Series(lst, dtype=dtypes[key])
            elif whole:
                data[key] = self.column(key)
            else:
                dt = {"b": np.bool_, "q": np.int64, "d": np.float64}[col.typecode]
                view = np.frombuffer(col, dtype=np.int8 if col.typecode == "b" else dt)
                data[key] = view[start:stop].astype(dt)  # a copy
                del view
        return pd.DataFrame(data)

    def _frame_values(self, col: _ObjColumn) -> list[Any]:
        vals = [None if v is _MISSING else (";".join(map(str, v)) if isinstance(v, (list, tuple)) else v)
                for v in col.values]
        return [vals[c] for c in col.codes]

    def frame_column(self, key: str) -> Any:
        """The whole column as a pandas Series, as :meth:`to_frame` of every row gives it."""
        import pandas as pd

        col = self._cols[key]
        return pd.Series(self._frame_values(col) if isinstance(col, _ObjColumn) else self.column(key))

    def _used_frame_values(self, col: _ObjColumn) -> list[Any]:
        """Each distinct value the rows of ``col`` hold, once, as :meth:`to_frame` writes it."""
        used = np.unique(np.frombuffer(col.codes, dtype=np.int32)).tolist() if len(col.codes) else []
        vals = col.values
        return [None if vals[c] is _MISSING else (";".join(map(str, vals[c])) if isinstance(vals[c], (list, tuple))
                                                  else vals[c]) for c in used]

    def frame_column_values(self, key: str, dtype: Any = None) -> Any:
        """A pandas Series of each distinct value of column ``key`` once (as :meth:`to_frame` writes it;
        with ``dtype``, the dtype :meth:`object_dtypes` gives the whole column): what pandas and Arrow
        infer a column's type from. Their inference looks at which kinds of value occur (str, None, int,
        float, bool, ...), not at how often or in which order, so this Series gives the same dtype and
        Arrow type as :meth:`frame_column`, without a Python list of every row (~66 MB at a million rows)."""
        import pandas as pd

        col = self._cols[key]
        if not isinstance(col, _ObjColumn):
            return pd.Series(np.unique(self.column(key)))
        return pd.Series(self._used_frame_values(col), dtype=dtype)

    def object_dtypes(self) -> dict[str, Any]:
        """The pandas dtype :meth:`to_frame` of every row gives each object column (inferred from the
        distinct values, see :meth:`frame_column_values`)."""
        import pandas as pd

        return {key: pd.Series(self._used_frame_values(col)).dtype for key, col in self._cols.items()
                if isinstance(col, _ObjColumn)}
