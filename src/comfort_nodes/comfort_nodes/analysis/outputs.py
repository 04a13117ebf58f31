"""Files written per bag: ``summary.json`` (versioned schema), CSV and Parquet tables, figures, report.

Layout of OUT (one bag) or OUT/<bag> (several bags)::

    summary.json        schema "comfort-analyze/summary", schema_version "1.0" (see SUMMARY_SCHEMA)
    cc.csv / .parquet   one row per C_C window (per second with the default hop): position, kind,
                        index, t_start_ns, t_end_ns, t_rel_s, cc_x, cc_y, cc_z (m/s^2), valid,
                        reasons, comfort_class, chainage_m, speed_mps
    nmv.csv / .parquet  one row per 5-minute block: NmvBlock (N_MV, N_VD, a95_*, a50_*) and NvaBlock
                        (N_VA) rows, ``type`` column tells which
    events.csv / .parquet  discrete events: position, kind, axis, source, threshold, peak, duration,
                        t_peak_ns, chainage_m, p_de, valid, reasons
    quality.csv         every data-quality issue (file, topic, kind, message, start/end time)
    spectra.csv         one-third-octave band RMS per position/kind and axis with the boundaries
    fig_*.png           figures (matplotlib, Agg)
    report.html         self-contained report (figures embedded as base64 PNG)

Exit codes (comfort-analyze): see :data:`EXIT_CODES`.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from comfort_nodes.analysis.offline import SCHEMA_ID, SCHEMA_VERSION, BagResult, jsonable

EXIT_OK = 0
EXIT_WARNINGS = 1
EXIT_USAGE = 2
EXIT_UNREADABLE = 3
EXIT_INTERNAL = 4
EXIT_CODES = {
    EXIT_OK: "every bag analysed, no data-quality warning",
    EXIT_WARNINGS: "analysed, with data-quality warnings (some windows invalid or data lost; see quality.csv)",
    EXIT_USAGE: "usage error (bad option, unreadable mapping file)",
    EXIT_UNREADABLE: "at least one input unreadable or without usable IMU data (the others were analysed)",
    EXIT_INTERNAL: "internal error (a bug: please report with the bag)",
}

SUMMARY_SCHEMA: dict[str, str] = {
    "schema": "always 'comfort-analyze/summary'",
    "schema_version": "semantic version of this layout; a major bump breaks readers",
    "generated": "{tool, version, utc}",
    "bag": "{path, storage, start_ns, end_ns, duration_s, start_utc, n_imu_messages, topics[]}",
    "vehicle / line": "from the mapping file (empty if not given)",
    "core": "{stand_in: bool (true = NOT EN 12299 numbers), config: ComfortPipeline config used}",
    "sensors": "[{topic, position, kind, rotation, scale_to_mps2, mapping, ignored, frame_ids}]",
    "status": "{exit_code, fatal, n_issues, windows_total, windows_invalid, blocks_invalid, events}",
    "issues": "[{file, topic, kind, message, start_ns, end_ns, severity}]",
    "positions": "{position: core PositionSummary (N_MV run and blocks, N_VD, N_VA, ISO 2631 a_w/VDV/MTVV/a_v, "
                 "Wz, events) + {valid, invalid_reasons, windows, windows_invalid}}",
    "spectra": "{position/kind: {topic, fc_hz[], nominal_hz[], band_rms_mps2{x,y,z}[], boundaries_8h{...}[], ...}}",
    "event_averages": "{position/rule: seed 003 eq. 2 average of the body-frame acceleration around the event peaks: "
                      "u_s[], mean_mps2{x,y,z}[], std_mps2{x,y,z}[], m, skipped, half_width_s}",
    "files": "relative names of the tables, figures and report",
}


def exit_code(bags: list[BagResult]) -> int:
    """Process exit code for a set of results (see :data:`EXIT_CODES`)."""
    if any(i.kind == "internal error" for b in bags for i in b.issues):
        return EXIT_INTERNAL
    if any(b.fatal or b.n_imu_messages == 0 for b in bags):
        return EXIT_UNREADABLE
    if any(b.has_warnings for b in bags):
        return EXIT_WARNINGS
    return EXIT_OK


def _utc(ns: int | None) -> str | None:
    if ns is None:
        return None
    return _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.UTC).isoformat()


def position_status(res: BagResult) -> dict[str, dict[str, Any]]:
    """Per position: window counts and whether the whole-run numbers can be trusted."""
    out: dict[str, dict[str, Any]] = {}
    w = res.windows
    if not len(w):
        return out
    # interned codes, not object arrays of every window (a 90-hour log has a million windows)
    valid = w.column("valid", True).astype(bool)
    rc, rv = w.codes("reasons", None)
    whole_record = {"wrong_unit", "gravity_level"}
    for (p,), m in w.first_seen("position", defaults=("",)):
        bad = m & ~valid
        rs: set[str] = set()
        for c in np.unique(rc[bad]).tolist():
            rs.update(rv[c] or [])
        n, nbad = int(m.sum()), int(bad.sum())
        out[str(p)] = {"windows": n, "windows_invalid": nbad, "invalid_reasons": sorted(rs),
                       "valid": not (whole_record & rs) and n > 0 and nbad < n}
    return out


def _n_invalid(store: Any) -> int:
    return int((~store.column("valid", True).astype(bool)).sum()) if len(store) else 0


def summary_dict(res: BagResult, files: dict[str, str] | None = None) -> dict[str, Any]:
    """The ``summary.json`` content (see :data:`SUMMARY_SCHEMA`)."""
    from comfort_nodes import __version__ as ver  # type: ignore[attr-defined]

    pstat = position_status(res)
    core_pos = dict(res.core_summary.get("positions", {}) or {})
    positions: dict[str, Any] = {}
    for pos in sorted(set(core_pos) | set(pstat)):
        positions[pos] = {**(core_pos.get(pos) or {}), **pstat.get(pos, {"valid": False, "windows": 0,
                                                                          "windows_invalid": 0, "invalid_reasons": []})}
    duration = (res.end_ns - res.start_ns) / 1e9 if res.start_ns is not None and res.end_ns is not None else 0.0
    return jsonable({
        "schema": SCHEMA_ID,
        "schema_version": SCHEMA_VERSION,
        "generated": {"tool": "comfort-analyze", "version": ver,
                      "utc": _dt.datetime.now(tz=_dt.UTC).isoformat(timespec="seconds")},
        "bag": {"path": res.path, "storage": res.storage, "start_ns": res.start_ns, "end_ns": res.end_ns,
                "duration_s": duration, "start_utc": _utc(res.start_ns), "n_imu_messages": res.n_imu_messages,
                "topics": res.topics},
        "vehicle": res.vehicle,
        "line": res.line,
        "core": {"stand_in": res.core_stand_in, "config": res.core_config,
                 "weighting_source": res.core_summary.get("weighting_source")},
        "sensors": res.sensors,
        "status": {"exit_code": exit_code([res]), "fatal": res.fatal, "n_issues": len(res.issues),
                   "windows_total": len(res.windows),
                   "windows_invalid": _n_invalid(res.windows),
                   "blocks_invalid": _n_invalid(res.blocks),
                   "events": len(res.events), "elapsed_s": res.elapsed_s},
        "issues": [vars(i) for i in res.issues],
        "positions": positions,
        "spectra": res.spectra,
        "event_averages": res.event_averages,
        "files": files or {},
    })


TABLE_SLICE_ROWS = 50_000
"""Tables longer than this are written a slice at a time (CSV appended, one Parquet row group per slice):
a frame of every window of a 90-hour log (~1 M rows) plus its Arrow copy took ~500 B a row, more than the
rest of the analysis. The CSV text is the same as one frame's (object columns keep the dtype the whole
column gives); the Parquet file holds the same table in several row groups."""


def _frame(rows: Any, t0: int | None, start: int = 0, stop: int | None = None,
           dtypes: dict[str, Any] | None = None) -> Any:
    import pandas as pd

    if hasattr(rows, "to_frame"):
        df = rows.to_frame(start, stop, dtypes) if (start or stop is not None or dtypes) else rows.to_frame()
    else:
        df = pd.DataFrame([{k: (";".join(map(str, v)) if isinstance(v, list) else v) for k, v in r.items()} for r in rows])
    if not df.empty and t0 is not None:
        tcol = "t_end_ns" if "t_end_ns" in df else ("t_peak_ns" if "t_peak_ns" in df else None)
        if tcol is not None:
            df.insert(0, "t_rel_s", (df[tcol].astype("int64") - t0) / 1e9)
    if "reasons" in df:
        df["reasons"] = df["reasons"].fillna("").astype(str)
    return df


def _write_store(rows: Any, t0: int | None, base: Path, files: dict[str, str]) -> None:
    """One table from a record store or a list of dicts (sliced when long, see TABLE_SLICE_ROWS)."""
    n = len(rows)
    if not hasattr(rows, "object_dtypes") or n <= TABLE_SLICE_ROWS:
        _write_table(_frame(rows, t0), base, files)
        return
    dtypes = rows.object_dtypes()
    csv = base.with_suffix(".csv")
    pq_path = base.with_suffix(".parquet")
    writer = None
    pq_error: str | None = None
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:
        pq_error = str(exc)
    try:
        for k, start in enumerate(range(0, n, TABLE_SLICE_ROWS)):
            df = _frame(rows, t0, start, start + TABLE_SLICE_ROWS, dtypes)
            df.to_csv(csv, index=False, header=k == 0, mode="w" if k == 0 else "a")
            if pq_error is None:
                try:
                    if writer is None:
                        # Arrow types of the whole columns (a slice of an object column may be all None)
                        fields = []
                        for name in df.columns:
                            if name in dtypes:
                                col = _frame_column(rows, t0, name, dtypes)
                                fields.append(pa.field(name, pa.Array.from_pandas(col).type))
                                del col
                            else:
                                fields.append(pa.Schema.from_pandas(df[[name]], preserve_index=False).field(name))
                        schema = pa.schema(fields, metadata=pa.Schema.from_pandas(df, preserve_index=False).metadata)
                        writer = pq.ParquetWriter(pq_path, schema)
                    writer.write_table(pa.Table.from_pandas(df, schema=writer.schema, preserve_index=False))
                except (ValueError, TypeError, OverflowError, pa.ArrowException) as exc:  # mixed types, ints >= 2^63: CSV only
                    pq_error = str(exc)
            del df
    finally:
        if writer is not None:
            writer.close()
    files[base.name + "_csv"] = csv.name
    if pq_error is None:
        files[base.name + "_parquet"] = pq_path.name
    else:
        pq_path.unlink(missing_ok=True)
        files[base.name + "_parquet_error"] = pq_error


def _frame_column(rows: Any, t0: int | None, name: str, dtypes: dict[str, Any]) -> Any:
    """The distinct values of one column as ``_frame`` gives them (for the whole column's Arrow type;
    RecordStore.frame_column_values)."""
    col = rows.frame_column_values(name, dtypes.get(name))
    if name == "reasons":
        col = col.fillna("").astype(str)
    return col


def _write_table(df: Any, base: Path, files: dict[str, str]) -> None:
    df.to_csv(base.with_suffix(".csv"), index=False)
    files[base.name + "_csv"] = base.with_suffix(".csv").name
    try:
        df.to_parquet(base.with_suffix(".parquet"), index=False)
        files[base.name + "_parquet"] = base.with_suffix(".parquet").name
    except (ImportError, ValueError, TypeError, OverflowError) as exc:  # mixed types, ints >= 2^63: CSV only
        files[base.name + "_parquet_error"] = str(exc)


def spectra_rows(res: BagResult) -> list[dict[str, Any]]:
    rows = []
    for key, sp in res.spectra.items():
        for i, fc in enumerate(sp["fc_hz"]):
            row: dict[str, Any] = {"channel": key, "topic": sp["topic"], "fc_hz": fc, "nominal_hz": sp["nominal_hz"][i]}
            for ax in "xyz":
                row[f"rms_{ax}_mps2"] = sp["band_rms_mps2"][ax][i]
            for bk, bv in sp["boundaries_8h"].items():
                row[bk.replace("/", "_")] = bv[i]
            rows.append(row)
    return rows


def write_bag_outputs(res: BagResult, out: Path, figures: bool = True, report: bool = True) -> dict[str, Any]:
    """Write every file of one bag into ``out``; returns the summary dict."""
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, str] = {}
    t0 = res.start_ns
    tables = {"cc": res.windows, "nmv": res.blocks, "events": res.events}
    for name, rows in tables.items():
        _write_store(rows, t0, out / name, files)
    import pandas as pd

    q = [vars(i) for i in res.issues] + [{"file": res.path, "topic": r.get("position", ""), "kind": "core quality",
                                          "message": ";".join(r.get("reasons") or []), "start_ns": r.get("t_start_ns"),
                                          "end_ns": r.get("t_end_ns"), "severity": "warning"} for r in res.core_quality]
    pd.DataFrame(q, columns=["file", "topic", "kind", "message", "start_ns", "end_ns", "severity"]).to_csv(
        out / "quality.csv", index=False)
    files["quality_csv"] = "quality.csv"
    pd.DataFrame(spectra_rows(res)).to_csv(out / "spectra.csv", index=False)
    files["spectra_csv"] = "spectra.csv"
    figs: dict[str, Path] = {}
    if figures:
        from comfort_nodes.analysis.figures import make_figures

        figs = make_figures(res, out)
        files.update({f"fig_{k}": v.name for k, v in figs.items()})
    if report:
        files["report"] = "report.html"
    summ = summary_dict(res, files)
    (out / "summary.json").write_text(json.dumps(summ, indent=1, allow_nan=False))
    if report:
        from comfort_nodes.analysis.report import write_report

        write_report(res, summ, figs, out / "report.html")
    return summ


def finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


__all__ = ["EXIT_CODES", "SUMMARY_SCHEMA", "exit_code", "summary_dict", "write_bag_outputs"]
