"""Compiled (numba) kernels of the MCAP read path: walking the records of decompressed chunks and
decoding fixed-layout ``sensor_msgs/Imu`` CDR, one pass each, no Python per record.

Byte layouts implemented:
- MCAP record (MCAP specification, "Records"): opcode (uint8), length (uint64 LE), body. A Message
  body is channel_id (uint16), sequence (uint32), log_time (uint64), publish_time (uint64), data; so
  the data of a message record at ``p`` starts at ``p + 31`` and is ``length - 22`` bytes long.
- ``sensor_msgs/Imu`` in CDR (little-endian XCDR1, as :mod:`comfort_nodes.io.imu_cdr` documents):
  4-byte encapsulation header ``00 01 00 00``, stamp (int32 sec, uint32 nanosec), frame_id (uint32
  length L incl. NUL, L bytes), then 37 float64 aligned to 8 bytes relative to the payload start;
  linear_acceleration at 200 bytes into them.
- ``nav_msgs/Odometry`` in CDR: stamp, frame_id, child_frame_id (aligned to 4), then the pose
  (position, orientation, 36 covariance) and twist float64 aligned to 8 (imu_cdr.decode_odometry_buffer).

These kernels are the fast path only: anything they do not accept (a big-endian message, a
malformed one) makes them report "not all accepted", and the caller takes the general numpy path
in :func:`comfort_nodes.io.imu_cdr.decode_imu_buffer`, which names the problem. Results are the
same bytes the numpy path produces (integers exact; float64 copied, not computed).

numba was added for this (``cache=True``: compiled once per machine into ``__pycache__``): the
numpy path needs a fancy-indexed gather per field and a sort per record group, ~0.5 s per hour of
3-IMU log, against ~0.03 s here (benchmarks/bench_analyze.py).
"""

from __future__ import annotations

import sys

import numpy as np
import numpy.typing as npt
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

OP_MESSAGE = 0x05
MSG_HEAD = 31  # opcode, length, channel_id, sequence, log_time, publish_time
MSG_MIN_LEN = 22  # a message body without data
WALK_OK, WALK_HEADER_CUT, WALK_OVERRUN = 0, 1, 2
_IMU_TAIL = 296  # 37 float64
_ACC_REL = 200  # linear_acceleration within the float64 block
_TWIST_REL = 8 * (3 + 4 + 36)  # nav_msgs/Odometry: twist.twist.linear after pose (position, orientation, covariance)
DECODE_IMU, DECODE_ODOMETRY = 1, 2  # what the scan decodes on a channel (``decode[channel id]``)


if sys.byteorder != "little":  # pragma: no cover - the loads below read little-endian fields natively
    raise ImportError("record_kernels: little-endian host required")


def _unaligned_load(width: int):  # type: ignore[no-untyped-def]
    """An intrinsic ``load(buf, pos)``: the ``width``-bit unsigned integer at byte ``pos`` of a uint8
    array, one unaligned machine load (byte-by-byte assembly costs ~5x more in the record scan)."""

    @intrinsic
    def load(typingctx, buf_t, pos_t):  # type: ignore[no-untyped-def]
        ret = types.uint64 if width == 64 else types.uint32
        sig = ret(buf_t, pos_t)

        def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
            ary = context.make_array(signature.args[0])(context, builder, args[0])
            ptr = builder.bitcast(builder.gep(ary.data, [args[1]]), ir.IntType(width).as_pointer())
            return builder.load(ptr, align=1)

        return sig, codegen

    return load


_u64 = _unaligned_load(64)
_u32_raw = _unaligned_load(32)


@njit(cache=True, nogil=True, inline="always")
def _u32(b: npt.NDArray[np.uint8], p: int) -> np.int64:
    return np.int64(_u32_raw(b, p))


@njit(cache=True, nogil=True, inline="always")
def _stamp_ns(b: npt.NDArray[np.uint8], o: int) -> np.int64:
    """builtin_interfaces/Time of a little-endian CDR header at payload ``o``: int32 sec, uint32 nanosec."""
    sec = _u32(b, o + 4)
    if sec >= 2**31:
        sec -= 2**32
    return sec * 1_000_000_000 + _u32(b, o + 8)


@njit(cache=True, nogil=True)
def scan_records(buf, lo, hi, decode, rows, acc, n, others, k):  # type: ignore[no-untyped-def]
    """Walk the records of ``buf[lo:hi]`` (one decompressed chunk, just written, so in cache) and
    append a row per message record (length >= 22) to ``rows`` (shape (8, capacity): one contiguous
    array per column) from row ``n`` on:
    (offset, length, channel id, log_time, publish_time, stamp_ns, frame_id length, decoded), and by
    ``decode[channel id]``: DECODE_IMU, a well-formed little-endian Imu's stamp and linear_acceleration
    into ``acc``; DECODE_ODOMETRY, a little-endian Odometry's stamp, pose.pose.position.x and
    twist.twist.linear.x (``decoded`` = 1; 0 = left to the general decoder). Every other record is
    appended to ``others`` from row ``k`` on as (opcode, offset, length).

    ``rows``/``acc`` need room for (hi - lo) // 31 more rows and ``others`` for (hi - lo) // 9.
    Returns ``(n, k, status, stop)``: the new row counts, WALK_OK / WALK_HEADER_CUT (fewer than 9
    bytes left) / WALK_OVERRUN (a record claims more bytes than the chunk holds), and the offset
    where the walk stopped.
    """
    p = lo
    status = WALK_OK
    size = buf.shape[0]
    acc_u64 = acc.reshape(-1).view(np.uint64)  # float64 bits copied as little-endian words
    while p < hi:
        if p + 9 > hi:
            status = WALK_HEADER_CUT
            break
        ln = _u64(buf, p + 1)
        if ln > np.uint64(hi - p - 9):
            status = WALK_OVERRUN
            break
        m = np.int64(ln)
        op = buf[p]
        if op == OP_MESSAGE:
            if m >= MSG_MIN_LEN:
                c = np.int64(buf[p + 9]) | (np.int64(buf[p + 10]) << 8)
                rows[0, n] = p
                rows[1, n] = m
                rows[2, n] = c
                rows[3, n] = np.int64(_u64(buf, p + 15))
                rows[4, n] = np.int64(_u64(buf, p + 23))
                rows[7, n] = 0
                o = p + MSG_HEAD
                dl = m - MSG_MIN_LEN
                kind = decode[c]
                if kind == DECODE_IMU and dl >= 4 + 12 + 1 + _IMU_TAIL and o + dl <= size and buf[o] == 0 and buf[o + 1] == 1:
                    fl = _u32(buf, o + 12)
                    d = 4 + ((12 + fl + 7) // 8) * 8
                    if fl >= 1 and d + _IMU_TAIL <= dl:
                        rows[5, n] = _stamp_ns(buf, o)
                        rows[6, n] = fl
                        rows[7, n] = 1
                        src = o + d + _ACC_REL
                        for a in range(3):
                            acc_u64[3 * n + a] = _u64(buf, src + 8 * a)
                elif kind == DECODE_ODOMETRY and dl >= 4 + 20 + 8 * 49 and o + dl <= size and buf[o] == 0 and buf[o + 1] == 1:
                    l1 = _u32(buf, o + 12)
                    p2 = ((12 + l1 + 3) // 4) * 4  # child_frame_id, relative to the payload start
                    if l1 >= 1 and p2 + 8 <= dl:
                        l2 = _u32(buf, o + 4 + p2)
                        p3 = 4 + ((p2 + 4 + l2 + 7) // 8) * 8  # pose.pose.position
                        if l2 >= 1 and p3 + _TWIST_REL + 8 * 42 <= dl:
                            rows[5, n] = _stamp_ns(buf, o)
                            rows[6, n] = l1
                            rows[7, n] = 1
                            acc_u64[3 * n] = _u64(buf, o + p3)  # position.x: chainage
                            acc_u64[3 * n + 1] = _u64(buf, o + p3 + _TWIST_REL)  # twist.linear.x: speed
                            acc_u64[3 * n + 2] = 0
                n += 1
        else:
            others[k, 0] = op
            others[k, 1] = p
            others[k, 2] = m
            k += 1
        p += 9 + m
    return n, k, status, p


@njit(cache=True, nogil=True)
def group_by_channel(rows, acc):  # type: ignore[no-untyped-def]
    """``rows`` (columns as in :func:`scan_records`, shape (8, n)) and ``acc`` reordered by channel id, ascending, file order kept within a channel (a
    stable counting sort), and the groups as rows (channel id, start, end)."""
    n = rows.shape[1]
    top = 0
    for i in range(n):
        top = max(top, rows[2, i])
    counts = np.zeros(top + 1, np.int64)
    for i in range(n):
        counts[rows[2, i]] += 1
    ng = 0
    for c in range(top + 1):
        if counts[c]:
            ng += 1
    groups = np.empty((ng, 3), np.int64)
    nxt = np.empty(top + 1, np.int64)
    g = 0
    a = 0
    for c in range(top + 1):
        if counts[c]:
            groups[g, 0], groups[g, 1], groups[g, 2] = c, a, a + counts[c]
            nxt[c] = a
            a += counts[c]
            g += 1
    if ng <= 1:
        return rows, acc, groups
    dst = np.empty(n, np.int64)
    for i in range(n):
        c = rows[2, i]
        dst[i] = nxt[c]
        nxt[c] += 1
    out = np.empty((rows.shape[0], n), np.int64)
    for c in range(rows.shape[0]):
        for i in range(n):
            out[c, dst[i]] = rows[c, i]
    out_acc = np.empty((n, 3), np.float64)
    for i in range(n):
        for c in range(3):
            out_acc[dst[i], c] = acc[i, c]
    return out, out_acc, groups
