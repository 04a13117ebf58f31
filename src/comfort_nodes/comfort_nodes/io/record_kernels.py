"""Compiled kernels of the MCAP read path (C, comfort_nodes/_native.c via comfort_nodes.native): walking the records of decompressed chunks and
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

- MCAP ``Chunk`` (specification, "Chunk"): message_start_time, message_end_time, uncompressed_size
  (uint64), uncompressed_crc (uint32), compression (string), records (uint64 length + bytes).
  :class:`ChunkReader` walks the top-level records of a block of the file in C: each zstd (or
  uncompressed) chunk is decompressed by libzstd into the group buffer, its CRC-32 checked with
  ISA-L's crc32_gzip_refl and its records scanned as above, Message Index records skipped; it stops
  before any record it does not take this way and the per-chunk path reads that one.

These kernels are the fast path only: anything they do not accept (a big-endian message, a
malformed one) makes them report "not all accepted", and the caller takes the general numpy path
in :func:`comfort_nodes.io.imu_cdr.decode_imu_buffer`, which names the problem. Results are the
same bytes the numpy path produces (integers exact; float64 copied, not computed).

Why compiled: the numpy path needs a fancy-indexed gather per field and a sort per record group,
~0.5 s per hour of 3-IMU log, against ~0.05 s for this per-record loop (benchmarks/bench_analyze.py).
(It was numba first; numba's LLVM costs ~108 MB resident in every process, see _native.c.)
"""

from __future__ import annotations

from comfort_nodes.native import STOP_ROOM, ChunkReader, ScanRows, group_by_channel

__all__ = ["DECODE_IMU", "DECODE_ODOMETRY", "MSG_HEAD", "MSG_MIN_LEN", "WALK_HEADER_CUT", "WALK_OK", "WALK_OVERRUN",
           "STOP_ROOM", "ChunkReader", "ScanRows", "group_by_channel"]

MSG_HEAD = 31  # opcode, length, channel_id, sequence, log_time, publish_time
MSG_MIN_LEN = 22  # a message body without data
WALK_OK, WALK_HEADER_CUT, WALK_OVERRUN = 0, 1, 2  # ScanRows.scan's status: done, < 9 bytes left, a record overruns the chunk
DECODE_IMU, DECODE_ODOMETRY = 1, 2  # what the scan decodes on a channel (``decode[channel id]``)
