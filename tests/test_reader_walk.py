"""The compiled top-level walk of the MCAP reader (native.ChunkReader: zstd chunks decompressed, CRC
checked and scanned in one call per file block) reads exactly what the per-chunk path reads: the same
samples, stamps, frame ids, odometry and issues, on intact bags of every chunk layout and on randomly
corrupted ones (where it must hand every record it does not accept to the per-chunk path, which names
the problem). The values themselves are checked against rosbags in test_reader_decode.py."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from comfort_nodes import native
from comfort_nodes.analysis import fuzzing as fz
from comfort_nodes.analysis import testbags as tb
from comfort_nodes.io import bag_reader as br

pytestmark = pytest.mark.skipif(not native.ChunkReader.available, reason="libzstd or ISA-L not loadable")


def _bag(path: Path, chunk_size: int, compression: str = "zstd", duration_s: float = 12.0) -> Path:
    return tb.standard_bag(path, duration_s, chunk_size=chunk_size, compression=compression)


def _read(path: Path, compiled: bool, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """Everything iter_batches gives, per topic, and the issues."""
    walked = [0]
    read = native.ChunkReader.read

    def counting(self: native.ChunkReader, *a: Any) -> tuple[int, ...]:
        r = read(self, *a)
        walked[0] += r[2]
        return r

    with monkeypatch.context() as m:
        m.setattr(native.ChunkReader, "available", compiled)
        m.setattr(native.ChunkReader, "read", counting)
        src = br.open_bag(path)
        out: dict[str, Any] = {}
        for item in src.iter_batches():
            if isinstance(item, br.ReadBreak):
                out.setdefault("breaks", []).append(item.issue.describe())
            elif isinstance(item, tuple):
                out.setdefault(item[0], []).append((item[1].t_ns, item[1].chainage_m, item[1].speed_mps))
            else:
                out.setdefault(item.topic, []).append((item.log_time_ns, item.imu.t_ns, item.imu.linear_acceleration,
                                                       item.imu.frame_ids))
        out["issues"] = [i.describe() for i in src.issues]
        src.close()
    out["walked"] = walked[0]
    return out


def _same(a: dict[str, Any], b: dict[str, Any], what: str) -> None:
    a, b = dict(a), dict(b)
    a.pop("walked"), b.pop("walked")
    assert a.keys() == b.keys(), what
    assert a["issues"] == b["issues"], what
    assert a.get("breaks") == b.get("breaks"), what
    for topic in a:
        if topic in ("issues", "breaks"):
            continue
        for k in range(len(a[topic][0])):
            if isinstance(a[topic][0][k], tuple):  # frame ids per batch
                assert set().union(*(x[k] for x in a[topic])) == set().union(*(x[k] for x in b[topic])), what
                continue
            np.testing.assert_array_equal(np.concatenate([x[k] for x in a[topic]]),
                                          np.concatenate([x[k] for x in b[topic]]), err_msg=f"{what} {topic} field {k}")


@pytest.mark.parametrize("chunk_size,compression", [(48 * 1024, "zstd"), (4 * 1024, "zstd"), (1 << 20, "zstd"),
                                                    (3 << 20, "zstd"), (48 * 1024, "none"), (48 * 1024, "lz4")])
def test_walk_reads_what_the_per_chunk_path_reads(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                  chunk_size: int, compression: str) -> None:
    bag = _bag(tmp_path / "b", chunk_size, compression, duration_s=12.0 if chunk_size < 1 << 20 else 60.0)
    fast, slow = _read(bag, True, monkeypatch), _read(bag, False, monkeypatch)
    _same(fast, slow, f"{chunk_size} {compression}")
    assert not fast["issues"] and slow["walked"] == 0
    n_chunks = sum(r[1] == 0x06 for r in fz.top_level_records((bag / "b_0.mcap").read_bytes()))
    if compression == "lz4":
        assert fast["walked"] == 0  # lz4 chunks: the per-chunk path
    else:
        assert fast["walked"] >= n_chunks - 2, (fast["walked"], n_chunks)  # all but the first (schemas, channels)
    assert sum(x[1].size for x in fast["/imu/centre"]) == (2400 if chunk_size < 1 << 20 else 12000)


def test_walk_on_corrupted_bags(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Truncations, bit flips, dropped records, zeroed ranges (analysis.fuzzing): same reads, same issues."""
    good = _bag(tmp_path / "good", 16 * 1024)
    data = (good / "good_0.mcap").read_bytes()
    rng = np.random.default_rng(77)
    for case in range(48):
        kind = fz.KINDS[case % len(fz.KINDS)]
        bad, what = fz.corrupt(data, rng, kind)
        p = tmp_path / f"c{case}.mcap"
        p.write_bytes(bad)
        try:
            slow = _read(p, False, monkeypatch)
        except br.BagOpenError:
            with pytest.raises(br.BagOpenError):
                _read(p, True, monkeypatch)
            continue
        _same(_read(p, True, monkeypatch), slow, f"case {case} ({what})")


def test_walk_stops_at_a_crc_mismatch(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A chunk whose stored CRC-32 does not match its data is left to the per-chunk path, which skips
    and reports it; the chunks around it are read by the walk."""
    good = _bag(tmp_path / "good", 16 * 1024)
    data = bytearray((good / "good_0.mcap").read_bytes())
    chunks = [r for r in fz.top_level_records(bytes(data)) if r[1] == 0x06]
    off, _op, _ln = chunks[len(chunks) // 2]
    data[off + 9 + 24] ^= 0xFF  # uncompressed_crc
    p = tmp_path / "crc.mcap"
    p.write_bytes(bytes(data))
    fast = _read(p, True, monkeypatch)
    _same(fast, _read(p, False, monkeypatch), "crc")
    assert any("CRC mismatch" in i for i in fast["issues"])
