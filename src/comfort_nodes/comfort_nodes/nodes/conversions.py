"""Message <-> array conversions for the ROS shell (no rclpy import: plain numpy on CDR bytes).

* ``sensor_msgs/Imu`` CDR (the functions live in :mod:`track_sim.nodes.imu_msgs`, re-exported here) (XCDR1, little endian, ROS 2 Jazzy layout) is encoded and decoded in
  batches with numpy: every message of one topic has the same ``frame_id`` and therefore the same
  length, so a batch of N messages is an ``(N, L)`` byte matrix whose columns are fixed fields.
  This is what lets the simulator publish and the monitor consume >10 kmsg/s from Python.
  The layout is checked against ``rclpy.serialization`` in ``tests/test_nodes_conversions.py``.
* Pipeline outputs (dataclasses or dicts) become plain JSON-able dicts (:func:`to_record`), the
  single representation used for the ``/comfort/...`` JSON topics and the JSONL/CSV output files
  that live, replay and offline runs are compared on.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from typing import Any

# sensor_msgs/Imu and std_msgs/String CDR and stamps: track_sim.nodes.imu_msgs (the simulator uses
# them too; comfort_nodes depends on track_sim, not the reverse), re-exported here
from track_sim.nodes.imu_msgs import (  # noqa: F401
    CDR_LE_HEADER,
    decode_imu_batch,
    encode_imu_batch,
    imu_layout,
    ns_to_stamp,
    stamp_to_ns,
    string_cdr,
)
from track_sim.nodes.imu_msgs import plain as _plain

_RECORD: Any = None  # comfort_nodes.analysis.offline.record, imported on first use (False: unavailable)


def to_record(output: Any) -> dict[str, Any]:
    """A pipeline output (dataclass or dict) as a plain JSON-able dict with a ``type`` key.

    Uses the offline analyser's normalisation (``comfort_nodes.analysis.offline.record``: class
    name as ``type``, 3-vectors expanded to ``_x/_y/_z``) so live, replayed and offline records
    have the same fields; non-finite floats become None / "inf".

    Equal to ``_plain(record(output))``: that record is a flat dict, so its str / int / bool /
    None / float values are handled here without the generic recursion (5x faster on the ~25
    event records a C_C hop gives per topic); anything else still goes through :func:`_plain`.
    """
    global _RECORD
    if _RECORD is None:
        try:
            from comfort_nodes.analysis.offline import record as _rec

            _RECORD = _rec
        except ImportError:
            _RECORD = False
    if _RECORD is False:
        rec = _plain(output)
        if not isinstance(rec, dict):
            rec = {"value": rec}
        rec.setdefault("type", type(output).__name__ if not isinstance(output, dict) else "record")
        return rec
    out: dict[str, Any] = {}
    for k, v in _RECORD(output).items():
        tv = type(v)
        if tv is str or tv is int or tv is bool or v is None:
            out[str(k)] = v
        elif tv is float:
            out[str(k)] = v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
        else:
            out[str(k)] = _plain(v)
    return out


def record_key(rec: dict[str, Any]) -> tuple[Any, ...]:
    """Identity of an output record for live/replay/offline comparison: type, position, channel, time."""
    t = None
    for name in ("t_end_ns", "t_ns", "end_ns", "t_peak_ns", "t_start_ns", "block_end_ns"):
        if name in rec:
            t = rec[name]
            break
    return (rec.get("type"), rec.get("position"), rec.get("kind"), rec.get("axis"), rec.get("source"),
            rec.get("threshold_mps2"), t, rec.get("index"))


#: the encoder ``json.dumps(rec, sort_keys=True, allow_nan=False)`` builds per call, built once
_ENCODER = json.JSONEncoder(sort_keys=True, allow_nan=False)


def dumps(rec: dict[str, Any]) -> str:
    """Deterministic JSON (sorted keys, repr floats: round-trips to the same double)."""
    return _ENCODER.encode(rec)


def numeric_leaves(rec: Any, prefix: str = "") -> Iterable[tuple[str, Any]]:
    """(dotted name, value) of every leaf of a record, for field-by-field comparison."""
    if isinstance(rec, dict):
        for k in sorted(rec):
            yield from numeric_leaves(rec[k], f"{prefix}{k}.")
    elif isinstance(rec, list):
        for i, v in enumerate(rec):
            yield from numeric_leaves(v, f"{prefix}{i}.")
    else:
        yield prefix.rstrip("."), rec
