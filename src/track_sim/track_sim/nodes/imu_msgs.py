"""``sensor_msgs/Imu`` and ``std_msgs/String`` CDR with numpy, and ``builtin_interfaces/Time`` stamps
(no rclpy import): shared by the simulator (``track_sim.nodes.sim_node``) and the comfort nodes
(re-exported by ``comfort_nodes.nodes.conversions``).

``sensor_msgs/Imu`` CDR (XCDR1, little endian, ROS 2 Jazzy layout) is encoded and decoded in
batches: every message of one topic has the same ``frame_id`` and therefore the same length, so a
batch of N messages is an ``(N, L)`` byte matrix whose columns are fixed fields. The layout is
checked against ``rclpy.serialization`` in ``tests/test_nodes_conversions.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

CDR_LE_HEADER = b"\x00\x01\x00\x00"
#: Bytes from the start of the aligned body (after the string) to the end of an Imu message:
#: orientation 4 f8, orientation_covariance 9 f8, angular_velocity 3 f8, its covariance 9 f8,
#: linear_acceleration 3 f8, its covariance 9 f8 = 37 doubles.
_IMU_TAIL_DOUBLES = 37


def _align8(n: int) -> int:
    return (n + 7) & ~7


def imu_layout(frame_id: str) -> tuple[int, int]:
    """(offset of the first double, total length) in bytes of an Imu CDR message with ``frame_id``.

    Offsets count from the start of the buffer (4-byte encapsulation header included); CDR
    alignment is relative to the end of that header.
    """
    strlen = len(frame_id.encode()) + 1
    body = _align8(12 + strlen)
    return 4 + body, 4 + body + 8 * _IMU_TAIL_DOUBLES


def encode_imu_batch(
    frame_id: str,
    t_ns: np.ndarray,
    acc_mps2: np.ndarray,
    gyro_radps: np.ndarray | None = None,
    acc_cov: Sequence[float] | None = None,
    gyro_cov: Sequence[float] | None = None,
) -> np.ndarray:
    """Serialize N ``sensor_msgs/Imu`` messages at once; returns an ``(N, L)`` uint8 matrix.

    REP 145: no orientation estimate is provided, so ``orientation_covariance[0] = -1``;
    covariances left at zero mean "unknown"; accelerations include gravity.
    """
    t_ns = np.asarray(t_ns, dtype=np.int64)
    n = t_ns.shape[0]
    first, length = imu_layout(frame_id)
    out = np.zeros((n, length), dtype=np.uint8)
    out[:, :4] = np.frombuffer(CDR_LE_HEADER, dtype=np.uint8)
    sec = np.floor_divide(t_ns, 1_000_000_000)
    nsec = t_ns - sec * 1_000_000_000
    out[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(n, 4)
    out[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(n, 4)
    fid = frame_id.encode() + b"\x00"
    out[:, 12:16] = np.frombuffer(np.array([len(fid)], dtype="<u4").tobytes(), dtype=np.uint8)
    out[:, 16:16 + len(fid)] = np.frombuffer(fid, dtype=np.uint8)
    tail = np.zeros((n, _IMU_TAIL_DOUBLES), dtype="<f8")
    tail[:, 3] = 1.0  # orientation = identity quaternion (x, y, z, w), the message default
    tail[:, 4] = -1.0  # orientation_covariance[0] = -1: orientation not provided (REP 145)
    if gyro_radps is not None:
        tail[:, 13:16] = gyro_radps
    if gyro_cov is not None:
        tail[:, 16:25] = np.asarray(gyro_cov, dtype=float).reshape(9)
    tail[:, 25:28] = acc_mps2
    if acc_cov is not None:
        tail[:, 28:37] = np.asarray(acc_cov, dtype=float).reshape(9)
    out[:, first:] = tail.view(np.uint8).reshape(n, 8 * _IMU_TAIL_DOUBLES)
    return out


def decode_imu_batch(messages: Sequence[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Decode serialized ``sensor_msgs/Imu`` messages -> (t_ns (N,), acc_mps2 (N,3), gyro_radps (N,3), frame_ids).

    Fast path when all messages share one length (one frame_id); otherwise message by message.
    Raises ``ValueError`` naming the message index for a buffer that is not little-endian CDR Imu.
    """
    n = len(messages)
    if n == 0:
        empty = np.zeros((0, 3))
        return np.zeros(0, dtype=np.int64), empty, empty.copy(), []
    lengths = {len(m) for m in messages}
    if len(lengths) == 1:
        length = lengths.pop()
        raw = np.frombuffer(b"".join(messages), dtype=np.uint8).reshape(n, length)
        return _decode_uniform(raw)
    parts = [_decode_uniform(np.frombuffer(m, dtype=np.uint8).reshape(1, len(m))) for m in messages]
    return (
        np.concatenate([p[0] for p in parts]),
        np.concatenate([p[1] for p in parts]),
        np.concatenate([p[2] for p in parts]),
        [p[3][0] for p in parts],
    )


def _decode_uniform(raw: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    n, length = raw.shape
    if length < 16 or raw[0, 1] != 1:
        raise ValueError(f"message 0 is not little-endian CDR sensor_msgs/Imu ({length} bytes)")
    strlen = int(raw[0, 12:16].view("<u4")[0])
    frame_id = raw[0, 16:16 + max(strlen - 1, 0)].tobytes().decode(errors="replace")
    first, expected = imu_layout(frame_id)
    if length != expected:
        raise ValueError(f"message of {length} bytes is not sensor_msgs/Imu (expected {expected} for frame '{frame_id}')")
    sec = np.ascontiguousarray(raw[:, 4:8]).view("<i4").reshape(n).astype(np.int64)
    nsec = np.ascontiguousarray(raw[:, 8:12]).view("<u4").reshape(n).astype(np.int64)
    tail = np.ascontiguousarray(raw[:, first:]).view("<f8").reshape(n, _IMU_TAIL_DOUBLES)
    return sec * 1_000_000_000 + nsec, tail[:, 25:28].copy(), tail[:, 13:16].copy(), [frame_id] * n


def string_cdr(text: str) -> bytes:
    """``std_msgs/String`` serialized as rmw does (XCDR1 little endian: 4-byte encapsulation header,
    uint32 length including the NUL, UTF-8 bytes, NUL; no trailing padding), for
    ``Publisher.publish(bytes)``: skips building a message object and rclpy's conversion of it.
    Checked against ``rclpy.serialization.serialize_message`` in ``tests/test_nodes_fast_paths.py``."""
    data = text.encode()
    return b"".join((CDR_LE_HEADER, (len(data) + 1).to_bytes(4, "little"), data, b"\x00"))


def stamp_to_ns(sec: int, nanosec: int) -> int:
    """builtin_interfaces/Time -> int nanoseconds."""
    return int(sec) * 1_000_000_000 + int(nanosec)


def ns_to_stamp(t_ns: int) -> tuple[int, int]:
    """int nanoseconds -> (sec, nanosec) for builtin_interfaces/Time."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return sec, nsec


def plain(value: Any) -> Any:
    """Dataclasses, dicts, sequences and numpy values as JSON-able Python data (non-finite floats: None,
    "inf", "-inf"; enums: their name)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return [plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if hasattr(value, "value") and hasattr(value, "name") and not isinstance(value, (int, float, str)):
        return value.name  # enums
    return value
