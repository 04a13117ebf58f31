"""Recorder file splits: memory stays bounded over many splits; the split timing and the soak's parsing of it.

Found by the session-5 soak (docs/notes/reliability.md): every finished file kept its
``zstandard.ZstdCompressor`` (native context, ~0.8 MiB after its first chunk) because BagWriter keeps
finished files for ``metadata.yaml``; in-process, 60 splits took RSS 48.7 -> 98.9 MiB (0.84 MiB a split),
after the fix 48.7 -> 49.0 MiB. The read-back uses the ``mcap`` library's reader (not ours).
"""

from __future__ import annotations

import ctypes.util
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from comfort_nodes.io.mcap_writer import BagWriter
from track_sim.nodes.heap import malloc_trim

ROOT = Path(__file__).resolve().parents[1]


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def _payloads(n: int = 64, size: int = 330) -> list[bytes]:
    rng = np.random.default_rng(0)  # incompressible bytes: zstd works on every chunk
    return [bytes(rng.integers(0, 256, size, dtype=np.uint8)) for _ in range(n)]


def _write_until(w: BagWriter, files: int, payloads: list[bytes], t0_ns: int = 10**12) -> int:
    t, i = t0_ns, 0
    while w.rollover_count < files:
        w.write("/imu/centre", payloads[i % len(payloads)], t, t)
        t += 250_000
        i += 1
    return i


def test_finished_files_release_compressor_and_buffers(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "b", max_bagfile_size_bytes=200_000, flush_thread=False)
    w.add_topic("/imu/centre", "sensor_msgs/msg/Imu", "[]")
    n = _write_until(w, 4, _payloads())
    assert w.rollover_count == 4 and w.last_rollover_s > 0.0
    done = list(w._done_files)
    assert len(done) == 4
    for f in done:
        assert f.closed and f._compress is None and f.pending_bytes == 0 and not f._chunk_index_records
    w.close()
    total = 0
    for path in sorted((tmp_path / "b").glob("*.mcap")):
        with path.open("rb") as fh:
            total += sum(1 for _ in make_reader(fh).iter_messages())
    assert total == n  # every message in some file, the finished ones still readable


@pytest.mark.skipif(not ctypes.util.find_library("c") or sys.platform != "linux", reason="glibc /proc RSS")
def test_rss_flat_over_many_splits(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "b", max_bagfile_size_bytes=1_000_000, flush_thread=False)
    w.add_topic("/imu/centre", "sensor_msgs/msg/Imu", "[]")
    payloads = _payloads()
    _write_until(w, 5, payloads)  # warm-up: imports, first contexts, arenas
    malloc_trim()
    before = _rss_bytes()
    _write_until(w, 45, payloads)  # 40 more splits: 0.84 MiB each = +34 MiB before the fix
    malloc_trim()
    grown = _rss_bytes() - before
    w.close()
    assert grown < 6 * 2**20, f"RSS grew {grown / 2**20:.1f} MiB over 40 splits"


def _bench_soak():  # benchmarks/ is not a package
    spec = importlib.util.spec_from_file_location("bench_soak", ROOT / "benchmarks" / "bench_soak.py")
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


def test_soak_parses_the_recorder_split_lines() -> None:
    log = ("[INFO] [1000.5] [comfort_recorder]: recording /imu/centre [sensor_msgs/msg/Imu]\n"
           "[INFO] [1046.25] [comfort_recorder]: split: file 1 started; the previous file finished in 57.9 ms; "
           "largest queue batch in this period 506 messages (periods without a split: 6854)\n")
    assert _bench_soak().split_times(log, 1000.0) == [[46.2, 0.0579]]


def test_rollover_fsync_runs_off_the_writing_thread(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The finished file's fsync (1.78 s at the 1 GiB split of the 24 h soak) does not hold the writer; close()
    still waits for it, so every file is synced and complete when close() returns."""
    import os
    import threading
    import time

    calls: list[tuple[str, float]] = []
    real_fsync = os.fsync

    def slow_fsync(fd: int) -> None:
        calls.append((threading.current_thread().name, time.monotonic()))
        time.sleep(0.3)
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", slow_fsync)
    w = BagWriter(tmp_path / "b", max_bagfile_size_bytes=200_000, flush_thread=False)
    w.add_topic("/imu/centre", "sensor_msgs/msg/Imu", "[]")
    n = _write_until(w, 3, _payloads())
    # the three finished files were synced (or are being synced) by bag-sync threads, never by this one
    assert all(name.startswith("bag-sync:") for name, _ in calls), calls
    t_close = time.monotonic()
    w.close()
    names = [name for name, _ in calls]
    assert sum(x.startswith("bag-sync:") for x in names) == 3, names
    me = threading.current_thread().name
    assert all(t >= t_close for name, t in calls if name == me)  # only close() (last file, metadata.yaml)
    assert not any(t.is_alive() for t in threading.enumerate() if t.name.startswith("bag-sync:"))
    total = 0
    for path in sorted((tmp_path / "b").glob("*.mcap")):
        with path.open("rb") as fh:
            total += sum(1 for _ in make_reader(fh).iter_messages())
    assert total == n
