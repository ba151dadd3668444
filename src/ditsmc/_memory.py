"""Memory a run will need, checked against what the machine has before the run starts.

A run that cannot fit would otherwise compute for seconds and then die with a MemoryError deep
inside NumPy or the engine (or meet the OOM killer, which Linux's overcommit lets it reach).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["available_bytes", "check_memory", "format_bytes", "format_count"]


def available_bytes() -> tuple[int, str] | None:
    """Memory a new allocation can get without swapping, in bytes, and where the figure is from.

    ``MemAvailable`` of ``/proc/meminfo`` (Linux: free memory plus the caches the kernel can
    drop), else ``os.sysconf`` free physical pages; ``None`` where neither exists.
    """
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024, "MemAvailable in /proc/meminfo"
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"), "os.sysconf free pages"
    except (AttributeError, OSError, ValueError):
        return None


def _big(x: int | float) -> str:
    """A number past 1e15 as a power of ten (an int too big for a float included)."""
    try:
        return f"{float(x):.3g}"
    except OverflowError:
        return f"10^{len(str(int(x))) - 1}"


def format_bytes(n: int | float) -> str:  # noqa: PYI041 (ints past the float range too)
    """``n`` bytes in words: '3.92 GB', '2.4e+304 B'."""
    if n >= 10**15:
        return f"{_big(n)} B"
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def format_count(n: int) -> str:
    """A count with thousands separators, or as a power of ten once it has more than 15 digits."""
    return f"{n:,}" if n < 10**15 else _big(n)


def check_memory(needed: int, what: str, advice: str) -> None:
    """Raise ValueError if ``needed`` bytes exceed the memory available.

    Parameters
    ----------
    needed : int
        Bytes the run will hold at its peak.
    what : str
        What needs them, for the message (e.g. "keep_trajectories=True for 10 runs x 1,000 steps").
    advice : str
        What the caller can change.
    """
    avail = available_bytes()
    if avail is None or needed <= avail[0]:
        return
    raise ValueError(f"{what} needs about {format_bytes(needed)} of memory, and {format_bytes(avail[0])} is "
                     f"available ({avail[1]}): {advice}")
