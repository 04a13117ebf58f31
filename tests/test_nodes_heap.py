"""track_sim.nodes.heap: malloc_trim gives freed C heap back to the OS (glibc), the trimmer's period."""

from __future__ import annotations

import ctypes.util
import time

import pytest

from track_sim.nodes.heap import HeapTrimmer, malloc_trim


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


@pytest.mark.skipif(not ctypes.util.find_library("c"), reason="no C library found")
def test_malloc_trim_returns_freed_heap_to_the_os() -> None:
    blocks = [bytes(4000) + bytes([i % 256]) for i in range(40_000)]  # ~160 MB of malloc'd blocks (> 512 B)
    keep = blocks[-1]  # pins the top of the heap so glibc cannot shrink it by itself at free()
    del blocks
    before = _rss_bytes()
    assert malloc_trim() is True
    after = _rss_bytes()
    assert keep
    assert before - after > 50 * 2**20, (before, after)


def test_trimmer_period() -> None:
    never = HeapTrimmer(0.0)
    assert not never.maybe_trim() and never.calls == 0
    t = HeapTrimmer(0.05)
    assert not t.maybe_trim()  # not before the first period
    time.sleep(0.06)
    assert t.maybe_trim() and not t.maybe_trim() and t.calls == 1
