"""Return the C heap's free memory to the operating system (glibc ``malloc_trim``), no rclpy.

A long-running node's resident memory creeps although its live data is bounded: DDS and the
bag writer allocate and free ~1 MB buffers (chunks, sample batches) from two threads, and glibc
keeps the freed pages in its arenas. In a 2 h soak on 2026-12-16 the recorder's Python heap
(``tracemalloc``) stayed at 24.5 MiB while its RSS rose; one ``malloc_trim(0)`` in the running
process gave back 19 MiB. Nodes call :class:`HeapTrimmer` from a timer, off their critical path.
The trim alone did not make the recorder flat in the 24 h soak (docs/notes/reliability.md).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import time
from typing import Any

_LIBC: Any = None


def malloc_trim() -> bool:
    """``malloc_trim(0)`` of glibc; False (a no-op) where the C library has none (musl, macOS)."""
    global _LIBC
    if _LIBC is None:
        try:
            lib = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
            _LIBC = lib if hasattr(lib, "malloc_trim") else False
        except OSError:
            _LIBC = False
    if _LIBC is False:
        return False
    return bool(_LIBC.malloc_trim(0))


class HeapTrimmer:
    """Calls :func:`malloc_trim` at most once per ``period_s`` of wall time (0 = never)."""

    def __init__(self, period_s: float = 30.0) -> None:
        self.period_s = float(period_s)
        self._next = time.monotonic() + self.period_s
        self.calls = 0

    def maybe_trim(self) -> bool:
        """Trim if the period has elapsed since the last trim; True if a trim ran."""
        if self.period_s <= 0.0 or time.monotonic() < self._next:
            return False
        self._next = time.monotonic() + self.period_s
        self.calls += 1
        malloc_trim()
        return True
