"""Batch decoding of serialized ``sensor_msgs/msg/Imu`` (CDR) with numpy.

After its variable-length ``header.frame_id`` string, ``sensor_msgs/Imu`` has a fixed layout of
37 float64 (OMG CDR 1.0 / XCDR1, which ROS 2 rmw implementations use for ``cdr`` messages):

=========================================  ===========================================
offset (from the end of the 4-byte header)  field
=========================================  ===========================================
0                                           header.stamp.sec (int32)
4                                           header.stamp.nanosec (uint32)
8                                           header.frame_id length L incl. NUL (uint32)
12                                          frame_id bytes (L)
o = align8(12 + L)                          orientation x, y, z, w (4 float64)
o + 32                                      orientation_covariance (9 float64)
o + 104                                     angular_velocity x, y, z (3 float64)
o + 128                                     angular_velocity_covariance (9 float64)
o + 200                                     linear_acceleration x, y, z (3 float64)
o + 224                                     linear_acceleration_covariance (9 float64)
o + 296                                     end
=========================================  ===========================================

Messages are grouped by (byte order, frame_id length) so each group is decoded with one
fancy-indexed gather and a ``view`` as float64; no Python work per message. The rosbags
type store (``Stores.ROS2_JAZZY``) is the general fallback and the test oracle
(:func:`decode_imu_rosbags`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

IMU_MSGTYPE = "sensor_msgs/msg/Imu"
_TAIL = 296  # bytes of the 37 float64 after frame_id
_FIELDS = {
    "orientation": (0, 4),
    "orientation_covariance": (32, 9),
    "angular_velocity": (104, 3),
    "angular_velocity_covariance": (128, 9),
    "linear_acceleration": (200, 3),
    "linear_acceleration_covariance": (224, 9),
}
ALL_FIELDS: tuple[str, ...] = tuple(_FIELDS)


class ImuDecodeError(ValueError):
    """A serialized message that is not a well-formed CDR ``sensor_msgs/Imu``."""


@dataclass
class ImuArrays:
    """Decoded IMU messages as arrays (SI units as in REP 145: rad/s, m/s^2; t_ns = header stamp).

    Fields not requested from :func:`decode_imu_buffer` are empty ``(0, k)`` arrays.
    ``bad_index`` holds the input positions of messages that could not be decoded.
    """

    t_ns: npt.NDArray[np.int64]
    linear_acceleration: npt.NDArray[np.float64]
    angular_velocity: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 3)))
    orientation: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 4)))
    orientation_covariance: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 9)))
    angular_velocity_covariance: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 9)))
    linear_acceleration_covariance: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty((0, 9)))
    frame_ids: tuple[str, ...] = ()
    bad_index: npt.NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))

    def __len__(self) -> int:
        return int(self.t_ns.shape[0])


def byte_view(buf: npt.NDArray[np.uint8], dtype: str) -> npt.NDArray[Any]:
    """A view of ``buf`` whose element i is the ``dtype`` value starting at byte i (stride 1 byte).

    Lets one fancy index ``view[offsets]`` read unaligned fields at arbitrary byte offsets without
    building an (n, itemsize) gather array.
    """
    size = np.dtype(dtype).itemsize
    n = max(buf.shape[0] - size + 1, 0)
    return np.ndarray((n,), dtype=dtype, buffer=buf, offset=0, strides=(1,))


def _u32(buf: npt.NDArray[np.uint8], offs: npt.NDArray[np.int64], big: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    le = byte_view(buf, "<u4")[offs].astype(np.int64)
    if not big.any():
        return le
    be = byte_view(buf, ">u4")[offs].astype(np.int64)
    return np.where(big, be, le)


def _field_view(block: npt.NDArray[Any], byte_offset: int, dtype: str) -> npt.NDArray[Any]:
    """Column ``dtype`` at ``byte_offset`` of every row of a contiguous 1-D array of fixed-size
    rows (e.g. gathered ``V16`` message heads): a strided view, no copy."""
    return np.ndarray(block.shape, dtype=dtype, buffer=block, offset=byte_offset, strides=block.strides)


def gather_rows(buf: npt.NDArray[np.uint8], offsets: npt.NDArray[np.int64], width: int) -> npt.NDArray[np.void]:
    """``buf[o : o + width]`` for every ``o`` of ``offsets`` as one contiguous ``V<width>`` array
    (one fancy-indexed pass over ``buf``: the cost is per row, nearly independent of ``width`` up
    to ~64 bytes, so neighbouring fields are read together). Offsets must satisfy
    ``0 <= o <= len(buf) - width``."""
    return byte_view(buf, f"V{width}")[offsets]


def decode_imu_buffer(
    buf: npt.NDArray[np.uint8] | bytes | memoryview,
    offsets: npt.ArrayLike,
    lengths: npt.ArrayLike,
    fields: Sequence[str] = ("linear_acceleration",),
) -> ImuArrays:
    """Decode the CDR ``sensor_msgs/Imu`` messages at ``buf[offsets[i] : offsets[i] + lengths[i]]``.

    ``fields`` picks which of :data:`ALL_FIELDS` to decode (the stamp is always decoded).
    Messages with an unknown encapsulation, an implausible frame_id length or too few bytes are
    left out and listed in ``bad_index``; the output keeps the input order otherwise. (The MCAP
    reader decodes little-endian batches in its record scan, io.record_kernels, and calls this
    general decoder for anything else.)

    Reads: one gather of the 16-byte heads and one gather per requested field (all its float64
    at once), whatever the byte order; messages are grouped by (byte order, frame_id length).
    """
    u8 = np.frombuffer(buf, dtype=np.uint8) if not isinstance(buf, np.ndarray) else buf
    off = np.asarray(offsets, dtype=np.int64)
    ln = np.asarray(lengths, dtype=np.int64)
    unknown = [f for f in fields if f not in _FIELDS]
    if unknown:
        raise ValueError(f"unknown Imu fields {unknown}; choose from {ALL_FIELDS}")
    size = u8.shape[0]
    ok = (ln >= 4 + 12 + 1 + _TAIL) & (off >= 0) & (off + ln <= size)
    all_in = bool(ok.all())
    if size < 16:
        ok[:] = False
        heads = np.zeros(off.shape, "V16")
    else:
        heads = gather_rows(u8, off if all_in else np.where(ok, off, 0), 16)
    # bytes 0-1 of the encapsulation header: 00 01 = CDR_LE, 00 00 = CDR_BE
    hdr = _field_view(heads, 0, "<u2")
    le = hdr == 0x0100
    big = hdr == 0
    any_big = bool(big.any())
    ok &= le | big
    flen = _field_view(heads, 12, "<u4").astype(np.int64)
    if any_big:
        flen = np.where(big, _field_view(heads, 12, ">u4"), flen)
    pay = 4
    data_off = pay + ((12 + flen + 7) // 8) * 8  # align8 relative to the payload start
    ok &= (flen >= 1) & (data_off + _TAIL <= ln)
    all_ok = bool(ok.all())
    idx_ok = np.arange(off.shape[0]) if all_ok else np.flatnonzero(ok)
    bad = np.empty(0, np.int64) if all_ok else np.flatnonzero(~ok).astype(np.int64)

    m = idx_ok.shape[0]
    t_ns = np.empty(m, np.int64)
    out: dict[str, npt.NDArray[np.float64]] = {}
    groups: list[tuple[int, npt.NDArray[np.int64], npt.NDArray[np.int64] | slice]] = []
    if m:
        # one group per (byte order, frame_id length): inside a group every field sits at the same offset
        key = flen * 2 + big if all_ok else flen[idx_ok] * 2 + big[idx_ok]
        k0 = int(key[0])
        if bool((key == k0).all()):
            groups.append((k0, idx_ok, slice(None)))
        else:
            for k in np.unique(key).tolist():
                where = np.flatnonzero(key == k)
                groups.append((int(k), idx_ok[where], where))
    single = len(groups) == 1 and isinstance(groups[0][2], slice)
    if not single:
        out = {f: np.empty((m, _FIELDS[f][1])) for f in fields}
    for k, sel, dst in groups:
        order = ">" if k & 1 else "<"
        whole = all_ok and isinstance(dst, slice)
        base = off if whole else off[sel]  # all messages: no gather copy
        hd = heads if whole else heads[sel]
        t = _field_view(hd, 4, order + "i4").astype(np.int64) * 1_000_000_000 + _field_view(hd, 8, order + "u4")
        if single:
            t_ns = t
        else:
            t_ns[dst] = t
        d0 = pay + ((12 + (k >> 1) + 7) // 8) * 8
        for f in fields:
            rel, cnt = _FIELDS[f]
            vals = gather_rows(u8, base + (d0 + rel), 8 * cnt).view(order + "f8").reshape(-1, cnt)
            if single:
                out[f] = vals if order == "<" and np.dtype("<f8") == np.float64 else vals.astype(np.float64)
            else:
                out[f][dst] = vals
    for f in fields:
        out.setdefault(f, np.empty((0, _FIELDS[f][1])))
    frame_ids: tuple[str, ...] = ()
    if groups:
        seen: dict[str, None] = {}
        for k, sel, _ in groups:  # one decode per group is enough for reporting
            i = int(sel[0])
            raw = bytes(u8[off[i] + 16 : off[i] + 16 + (k >> 1) - 1])
            seen[raw.decode("utf-8", "replace")] = None
        frame_ids = tuple(seen)
    return ImuArrays(t_ns=t_ns, frame_ids=frame_ids, bad_index=bad,
                     linear_acceleration=out.get("linear_acceleration", np.empty((0, 3))),
                     **{f: v for f, v in out.items() if f != "linear_acceleration"})


def decode_imu_messages(datas: Sequence[bytes | memoryview], fields: Sequence[str] = ALL_FIELDS) -> ImuArrays:
    """Decode a list of serialized ``sensor_msgs/Imu`` messages (one ``bytes`` each)."""
    lengths = np.fromiter((len(d) for d in datas), dtype=np.int64, count=len(datas))
    offsets = np.zeros(len(datas), np.int64)
    if len(datas) > 1:
        np.cumsum(lengths[:-1], out=offsets[1:])
    return decode_imu_buffer(b"".join(datas), offsets, lengths, fields)


def decode_imu_rosbags(datas: Sequence[bytes | memoryview]) -> ImuArrays:
    """Reference decoder: rosbags' type store (Stores.ROS2_JAZZY) message by message.

    The general fallback and the oracle for :func:`decode_imu_buffer`; raises nothing, lists
    undecodable messages in ``bad_index``.
    """
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    rows: list[tuple[int, list[float]]] = []
    bad: list[int] = []
    frames: dict[str, None] = {}
    for i, d in enumerate(datas):
        try:
            msg: Any = ts.deserialize_cdr(bytes(d), IMU_MSGTYPE)
        except Exception:  # noqa: BLE001 - any malformed input is reported, not raised
            bad.append(i)
            continue
        frames[msg.header.frame_id] = None
        o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
        vals = [o.x, o.y, o.z, o.w, *msg.orientation_covariance, w.x, w.y, w.z,
                *msg.angular_velocity_covariance, a.x, a.y, a.z, *msg.linear_acceleration_covariance]
        rows.append((msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, vals))
    arr = np.array([r[1] for r in rows], dtype=np.float64).reshape(-1, 37)
    return ImuArrays(
        t_ns=np.array([r[0] for r in rows], dtype=np.int64),
        orientation=arr[:, 0:4], orientation_covariance=arr[:, 4:13],
        angular_velocity=arr[:, 13:16], angular_velocity_covariance=arr[:, 16:25],
        linear_acceleration=arr[:, 25:28], linear_acceleration_covariance=arr[:, 28:37],
        frame_ids=tuple(frames), bad_index=np.array(bad, dtype=np.int64),
    )


def encode_imu(
    t_ns: int, frame_id: str, acc: Sequence[float], gyro: Sequence[float] = (0.0, 0.0, 0.0),
    orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0), big_endian: bool = False,
) -> bytes:
    """Serialize one ``sensor_msgs/Imu`` as CDR (covariances zero); for tests and benchmarks."""
    order = ">" if big_endian else "<"
    fid = frame_id.encode() + b"\0"
    head = np.array([t_ns // 1_000_000_000], order + "i4").tobytes() + \
        np.array([t_ns % 1_000_000_000, len(fid)], order + "u4").tobytes() + fid
    head += b"\0" * (((len(head) + 7) // 8) * 8 - len(head))
    tail = np.zeros(37, order + "f8")
    tail[0:4] = orientation
    tail[13:16] = gyro
    tail[25:28] = acc
    return (b"\x00\x00" if big_endian else b"\x00\x01") + b"\x00\x00" + head + tail.tobytes()


ODOMETRY_MSGTYPE = "nav_msgs/msg/Odometry"


@dataclass
class OdometryArrays:
    """``nav_msgs/Odometry`` reduced to what comfort analysis uses (project convention, ARCHITECTURE.md):
    ``chainage_m`` = pose.pose.position.x, ``speed_mps`` = twist.twist.linear.x, t_ns = header stamp."""

    t_ns: npt.NDArray[np.int64]
    chainage_m: npt.NDArray[np.float64]
    speed_mps: npt.NDArray[np.float64]
    bad_index: npt.NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))


def decode_odometry_buffer(
    buf: npt.NDArray[np.uint8] | bytes | memoryview, offsets: npt.ArrayLike, lengths: npt.ArrayLike,
) -> OdometryArrays:
    """Batch decode of CDR ``nav_msgs/Odometry``: header, child_frame_id, then a fixed block.

    Layout after the payload start: stamp (8), frame_id (4 + L1), align4, child_frame_id (4 + L2),
    align8, pose.pose.position x,y,z (3 f8), orientation (4 f8), pose covariance (36 f8),
    twist.twist.linear x,y,z (3 f8) ... Grouped by (byte order, L1, L2) as for Imu.
    """
    u8 = np.frombuffer(buf, dtype=np.uint8) if not isinstance(buf, np.ndarray) else buf
    off = np.asarray(offsets, dtype=np.int64)
    ln = np.asarray(lengths, dtype=np.int64)
    size = u8.shape[0]
    ok = (ln >= 4 + 20 + 8 * 49) & (off >= 0) & (off + ln <= size)
    so = np.where(ok, off, 0)
    ok &= (u8[so] == 0) & (u8[np.minimum(so + 1, max(size - 1, 0))] <= 1) if size else ok
    big = u8[np.minimum(so + 1, max(size - 1, 0))] == 0 if size else ok
    l1 = _u32(u8, np.where(ok, so + 12, 0), big) if off.size else np.empty(0, np.int64)
    p2 = ((12 + l1 + 3) // 4) * 4  # child_frame_id length, relative to the payload start
    ok &= (l1 >= 1) & (p2 + 8 <= ln)
    l2 = _u32(u8, np.where(ok, so + 4 + p2, 0), big) if off.size else np.empty(0, np.int64)
    p3 = 4 + ((p2 + 4 + l2 + 7) // 8) * 8
    twist_rel = 8 * (3 + 4 + 36)
    ok &= (l2 >= 1) & (p3 + twist_rel + 8 * 42 <= ln)
    idx = np.flatnonzero(ok)
    t = np.empty(idx.size, np.int64)
    pos = np.empty(idx.size)
    spd = np.empty(idx.size)
    if idx.size:
        key = (p3[idx] << 1) | big[idx]
        for k in np.unique(key):
            dst = np.flatnonzero(key == k)
            base = off[idx[dst]]
            order = ">" if k & 1 else "<"
            d0 = int(k >> 1)
            st = gather_rows(u8, base + 4, 8)  # one row gather per field (see gather_rows)
            t[dst] = _field_view(st, 0, order + "i4").astype(np.int64) * 1_000_000_000 + \
                _field_view(st, 4, order + "u4").astype(np.int64)
            pos[dst] = gather_rows(u8, base + d0, 8).view(order + "f8")
            spd[dst] = gather_rows(u8, base + (d0 + twist_rel), 8).view(order + "f8")
    return OdometryArrays(t_ns=t, chainage_m=pos, speed_mps=spd, bad_index=np.flatnonzero(~ok).astype(np.int64))
